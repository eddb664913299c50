"""The RC-car thesis's Tables 3, 4 and 5 (DAgger against the incremental baseline) on the rc profile.

    python docs/dagger_tables.py results/seed002 results/dagger --seeds=0,1,2   # runs what is missing, prints
    python docs/dagger_tables.py results/seed002 results/dagger --seeds=0,1,2 --table  # only prints (exit 1 if a cell is empty)
    python docs/dagger_tables.py results/seed002 results/dagger --table --tables=4    # only Table 4
    python docs/dagger_tables.py results/seed002 results/dagger --tables=3 --iterations=4,8   # a smaller grid
    python docs/dagger_tables.py results/seed002 results/dagger --tables=4 --cell=4,-0.02     # Table 4 at a chosen cell
    python docs/dagger_tables.py results/seed002 results/dagger --tables=3 --runs=baseline    # one of Table 3's runs
    python docs/dagger_tables.py results/seed002 results/dagger --table --tables=3 --plot=t3.png  # and a picture

The first folder holds the initial models and recordings: the seed002 study's output
(``runs/weak/seed=S``, ``runs/pilotnet/seed=S``, ``data/human10``) or the layout of
``docs/seed002_tables.py`` (``weak_sS``, ``pilotnet_sS``, ``human10``). The weak PilotNet (one
lap of human-like driving) starts Tables 3-4, the PilotNet trained on the 10-lap static
recording Table 5; seed S of every run starts from seed S's models (``--seeds``, default 0),
and its outputs go to ``seed=S/`` of the second folder. Tables 3-4's baseline adds frames of
the static recording drive by drive, each drive in time order (the RC-car thesis's "sequential
datasets"): ``human10``, then for the stages it is too short for (Table 4 at N = 12 needs
12 x 1,600 rows, ``human10`` has 9,627) ``static/human10_more``, more laps of its demonstrator
with its settings on training tracks (another seed), recorded once. Table 5's incremental arm
adds frames its static model has not seen: 10 new human-like laps on the static recording's tracks
(``table5/human10_unseen``, another seed; ``table5/human10_unseen_more`` where they fall short
of N = 12 x 800 rows), so both arms of Table 5 fine-tune on new data.

Tables 4 and 5 use Table 3's best DAgger cell (the RC-car thesis: "the best found iteration
count and decay constant"), chosen on ``seed002-val`` (each run's kept iteration's
validation score, the mean over every seed's complete Table 3), never on a suite the tables
report, and kept in ``best_cell.json`` by their first run, so their seeds can run apart
(``--seeds=S``, one per core) at one cell; ``--cell`` runs
Table 4 at another (kept in ``cell.json``), as a smaller grid where the best cell's iteration
lengths take too long. Each cell states the iteration its run kept (DAgger's with that
iteration's beta; 0 is the start model). With 3 or more seeds a cell is the mean +- std
over seeds, and each DAgger cell gets a verdict on the RC-car thesis's claim (fewer interventions than the baseline at the same
iteration count; Welch's interval, drivelab.study.stats.verdict), as does the pooled grid
(each seed's mean difference over the grid's cells, a t interval over the seeds:
drivelab.study.stats.paired_verdict - the cells of one seed share its start model and runs);
Table 4 gets one per iteration length, Table 5 one against each of its other two models.

Table 3 is printed twice from the same runs: with the iteration each run kept on
``seed002-val`` (the protocol of drivelab's studies), and with the policy after the N-th
iteration, unselected (the RC-car thesis's own protocol; the run's ``last_driver.pt``
evaluated on the same suite where the kept iteration is an earlier one). Five validation
laps rarely separate policies that need 0-3 interventions in 25, so the kept iteration is
often an early one; the second table says what N itself does.

Iteration counts are prefixes of one run: DAgger's iterations and its beta_i = exp(c i)
do not depend on N, so the run for N = 4 is resumed to 8, then to 12 (``--resume
--iterations``), and each stage's result (best-of-prefix on ``seed002-val``, evaluated on
``seed002-laps``) is kept as ``N=<n>.json`` - the same numbers as separate runs, a third
of the compute. Every step is a drivelab command, printed before it runs, and skipped
when its output exists.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

from drivelab.data import read_udacity
from drivelab.data.images import decode
from drivelab.files import atomic_write
from drivelab.study.stats import paired_verdict, runs_text, verdict

DRIVELAB = [sys.executable, "-m", "drivelab.cli"]
ITERATIONS = [4, 8, 12]
DECAYS = [-0.02, -0.05, -0.08]
LENGTHS = [400, 800, 1600]  # the RC-car thesis: 400, 600, 800, 1200, 1600, 2000 (a subset on 2 cores)
SEEDS = [0]


def sh(args: list[str]) -> None:
    print("$ drivelab " + " ".join(args[len(DRIVELAB):]), flush=True)
    subprocess.run(args, check=True, stdout=subprocess.DEVNULL)


def model(seed002: Path, name: str, seed: int) -> Path:
    """Seed ``seed``'s run of ``name``: the study's layout, else docs/seed002_tables.py's."""
    study = seed002 / "runs" / name / f"seed={seed}"
    return study if study.exists() else seed002 / f"{name}_s{seed}"


def recording(seed002: Path, name: str) -> Path:
    study = seed002 / "data" / name
    return study if study.exists() else seed002 / name


def staged(out: Path, flags: list[str], stages: list[int], suites: str = "seed002-laps", last: bool = False) -> None:
    """One run resumed through ``stages`` iteration counts, each stage's result kept; with
    ``last``, also the last iteration's policy where it is not the kept one (``last_N=<n>/``)."""
    seed = flags[flags.index("--seed") + 1]
    for n in stages:
        if (out / f"N={n}.json").exists():
            continue
        started = (out / "checkpoints").exists()
        cmd = [*DRIVELAB, "train", "dagger", "--out", str(out), "--iterations", str(n), "--json"]
        sh(cmd + ["--resume"] if started else cmd + flags + ["--eval-suite", suites])
        if last and (out / "last_driver.pt").exists():
            sh([*DRIVELAB, "eval", str(out / "last_driver.pt"), "--suite", suites, "--seed", seed,
                "--out", str(out / f"last_N={n}"), "--no-videos", "--json"])
        shutil.copy(out / "result.json", out / f"N={n}.json")  # last: a stage cut off before it is redone


def last_result(out: Path, n: int) -> Path:
    """The result of the policy after iteration ``n`` (the RC-car thesis's protocol): its own
    evaluation, else the stage's result where the kept iteration was the last."""
    own, stage = out / f"last_N={n}" / "results.json", out / f"N={n}.json"
    if not own.exists() and stage.exists() and json.loads(stage.read_text()).get("last_driver") is False:
        return stage
    return own


def table3(seed002: Path, root: Path) -> None:
    for s in SEEDS:
        t3 = root / f"seed={s}" / "table3"
        weak = ["--init", str(model(seed002, "weak", s)), "--seed", str(s)]
        if "baseline" in RUNS:
            staged(t3 / "baseline", [*weak, "--baseline", "incremental", *data_flags(static_laps(seed002, root))],
                   ITERATIONS, last=True)
        for k in range(1, len(ITERATIONS) + 1):  # every decay at N = 4 before any at 8: a cut-off grid is a whole row
            for c in [c for c in DECAYS if str(c) in RUNS]:
                staged(t3 / f"decay={c}", [*weak, "--decay", str(c)], ITERATIONS[:k], last=True)


RUNS = ["baseline", *map(str, DECAYS)]  # --runs=baseline,-0.02: Table 3's runs to run; one run per invocation
# goes through every N before the next starts, so a grid spread over sessions loses at most the run in flight
CELL: list = []  # --cell=N,c: Table 4 at this cell instead of Table 3's best (a smaller grid)


def table4_cell(root: Path, run: bool = False) -> tuple[int, float]:
    """``--cell``'s (kept in cell.json, so later prints use it), else Table 3's best."""
    chosen = root / "cell.json"
    if CELL:
        root.mkdir(parents=True, exist_ok=True)
        chosen.write_text(json.dumps([int(CELL[0]), float(CELL[1])]))
    if chosen.exists():
        n, c = json.loads(chosen.read_text())
        return int(n), float(c)
    return best_cell(root, run)[0]


def best_cell(root: Path, run: bool = False) -> tuple[tuple[int, float], list[int]]:
    """The DAgger cell of Table 3 with the fewest interventions per lap on seed002-val (each run's
    kept iteration's validation, the mean over every seed under ``root`` whose Table 3 is
    complete; on a tie fewer iterations first, then the decay listed first), and those seeds.
    The first run of Table 4 or 5 keeps it in best_cell.json with its seeds, so every seed of
    those tables uses one cell - run together or one seed per core - and a seed added later
    does not move it; it refuses while a seed's Table 3 is unfinished. Without one, a print
    shows the cell so far."""
    frozen = root / "best_cell.json"
    if frozen.exists():
        kept = json.loads(frozen.read_text())
        return (int(kept["cell"][0]), float(kept["cell"][1])), kept["seeds"]
    runs = {s: {(n, c): val_ipl(root / f"seed={s}" / "table3" / f"decay={c}" / f"N={n}.json")
                for n in ITERATIONS for c in DECAYS}
            for s in sorted(int(d.name[5:]) for d in root.glob("seed=*") if (d / "table3").is_dir())}
    complete = [s for s, vals in runs.items() if None not in vals.values()]
    unfinished = [s for s in runs if s not in complete]
    if run and (unfinished or not complete):
        which = (f"Table 3 of seed {unfinished[0]} under {root} is not complete yet" if unfinished
                 else f"no seed's Table 3 under {root} is complete yet")
        sys.exit(f"Tables 4 and 5 run at Table 3's best cell on seed002-val over every seed's grid: {which} "
                 "(or give Table 4 a --cell=N,c)")
    if not complete:
        return (ITERATIONS[-1], DECAYS[0]), []
    means = {k: float(np.mean([runs[s][k] for s in complete])) for k in runs[complete[0]]}
    choice = min(means, key=lambda k: (means[k], k[0]))
    if run:
        atomic_write(frozen, json.dumps({  # Tables 4 and 5 may start side by side
            "cell": list(choice), "seeds": complete, "chosen_on": "seed002-val",
            "val_interventions_per_lap": {f"N={n} decay={c}": round(v, 4) for (n, c), v in means.items()}},
            indent=1) + "\n")
    return choice, complete


def val_ipl(path: Path) -> float | None:
    return json.loads(path.read_text()).get("best_val_interventions_per_lap") if path.exists() else None


def table4_dirs(root: Path, seed: int, m: int, c: float) -> tuple[Path, Path]:
    """The baseline's and DAgger's run folders at iteration length ``m``: 800 is Table 3's."""
    d = root / f"seed={seed}" / ("table3" if m == 800 else f"table4/length={m}")
    return d / "baseline", d / f"decay={c}"


def table4(seed002: Path, root: Path) -> None:
    n, c = table4_cell(root, run=True)
    for s in SEEDS:
        weak = ["--init", str(model(seed002, "weak", s)), "--seed", str(s)]
        for m in LENGTHS:
            base, dagger = table4_dirs(root, s, m, c)
            length = ["--iteration-length", str(m)]
            staged(base, [*weak, "--baseline", "incremental", *data_flags(static_laps(seed002, root)), *length],
                   [n])
            staged(dagger, [*weak, "--decay", str(c), *length], [n])


STATIC_ROWS = 12 * 1600  # the full grid's longest baseline stage: Table 4 at N = 12, m = 1,600


def rows_of(folder: Path) -> int:
    return len(read_udacity(folder))  # the rows the baseline reads


def laps_for(rows: int, like: Path) -> int:
    """Laps of ``like``'s kind that hold ``rows`` rows (a lap's rows vary with its track: one spare)."""
    laps = len(json.loads((like / "drivelab.json").read_text())["track_seeds"])
    return -(-rows * laps // rows_of(like)) + 1


def record_like(like: Path, out: Path, laps: int, seed: int, tracks: list[int] | None = None) -> Path:
    """``laps`` laps of ``like``'s demonstrator with its settings and frame size, on ``tracks``
    (else on training tracks drawn by ``seed``), recorded once: into this process's partial
    folder renamed when complete, as the grid's seeds may run side by side (the simulator being
    exact, a recording that lost the race is the same and is dropped)."""
    if not (out / "driving_log.csv").exists():
        meta = json.loads((like / "drivelab.json").read_text())
        height, width = decode(read_udacity(like).paths["center"][0]).shape[:2]
        partial = out.with_name(f"{out.name}.partial-{os.getpid()}")
        sh([*DRIVELAB, "record", "expert", "--demonstrator", "human-like", "--realism", meta["realism"], "--style",
            meta["style"], "--every", str(meta["every"]), "--laps", str(laps), "--seed", str(seed),
            *(["--tracks", ",".join(map(str, tracks))] if tracks else []), "--height", str(height), "--width",
            str(width), "--out", str(partial)])
        try:
            partial.rename(out)
        except OSError:  # another process's recording came first
            shutil.rmtree(partial)
    return out


def static_laps(seed002: Path, root: Path) -> list[Path]:
    """The static recordings Tables 3-4's baseline draws from, in order: ``human10``, then - as it
    is shorter than the longest stage - enough more laps of its demonstrator on training tracks
    (another seed), so a stage within ``human10``'s rows sees only ``human10``."""
    human10 = recording(seed002, "human10")
    short = max(STATIC_ROWS, max(ITERATIONS) * max(LENGTHS)) - rows_of(human10)
    if short <= 0:
        return [human10]
    seed = json.loads((human10 / "drivelab.json").read_text())["seed"] + 300
    return [human10, record_like(human10, root / "static" / "human10_more", laps_for(short, human10), seed)]


def unseen_laps(seed002: Path, root: Path) -> list[Path]:
    """10 new human-like laps on the tracks of the static model's recording (another seed), and
    more on them (a third seed) where those fall short of Table 5's longest stage (N = 12 x 800)."""
    human10 = recording(seed002, "human10")
    meta = json.loads((human10 / "drivelab.json").read_text())
    out = [record_like(human10, root / "table5" / "human10_unseen", len(meta["track_seeds"]), meta["seed"] + 100,
                       meta["track_seeds"])]
    short = max(ITERATIONS) * 800 - rows_of(out[0])
    if short > 0:
        out.append(record_like(human10, root / "table5" / "human10_unseen_more", laps_for(short, human10),
                               meta["seed"] + 200, meta["track_seeds"]))
    return out


def data_flags(recordings: list[Path]) -> list[str]:
    return [x for r in recordings for x in ("--data", str(r))]


def table5(seed002: Path, root: Path) -> None:
    (n, c), _ = best_cell(root, run=True)
    for s in SEEDS:
        t5 = root / f"seed={s}" / "table5"
        static = model(seed002, "pilotnet", s)
        if not (t5 / "static" / "results.json").exists():
            sh([*DRIVELAB, "eval", str(static), "--suite", "seed002-endurance", "--seed", str(s),  # as its tuned arms
                "--out", str(t5 / "static"), "--no-videos", "--json"])
        full = ["--init", str(static), "--seed", str(s)]
        staged(t5 / "incremental",
               [*full, "--baseline", "incremental", *data_flags(unseen_laps(seed002, root))], [n], "seed002-endurance")
        staged(t5 / f"decay={c}", [*full, "--decay", str(c)], [n], "seed002-endurance")


# -- the tables ------------------------------------------------------------------------
def summary(path: Path, suite: str = "seed002-laps") -> dict | None:
    if not path.exists():
        return None
    data = json.loads(path.read_text())
    return (data["eval"][suite] if "eval" in data else data)["summary"]


def kept(path: Path) -> str:
    """The iteration a run kept on seed002-val: "kept i (beta b)" for DAgger, "kept i" for the
    baseline, "kept 0 (the start model)" where no iteration beat it; "" for a static model."""
    data = json.loads(path.read_text())
    i, betas = data.get("best_iteration"), data.get("betas")
    if i is None:
        return ""
    if i == 0:
        return "kept 0 (the start model)"
    return f"kept {i} (beta {betas[i - 1]:.2f})" if betas else f"kept {i}"


def values(paths: list[Path], key: str, missing: list, suite: str = "seed002-laps") -> list[float | None]:
    """``key`` of each seed's result ('-' cells noted in ``missing``)."""
    out = []
    for path in paths:
        s = summary(path, suite)
        if s is None:
            missing.append(path)
        out.append(None if s is None else s[key])
    return out


def cell(paths: list[Path], missing: list, key: str = "interventions_per_lap", suite: str = "seed002-laps",
         spec: str = "{:.2f}", notes: bool = True, kept_notes: bool = True) -> str:
    """The seeds' values; with ``notes``, one seed's intervention count and the kept iterations."""
    xs = values(paths, key, missing, suite)
    if all(x is None for x in xs):
        return "-"
    text = runs_text(xs, spec, count=len(paths) > 1)
    if not notes:
        return text
    found = [p for p, x in zip(paths, xs) if x is not None]
    if len(paths) == 1:
        text += f" ({summary(found[0], suite)['interventions']})"
    notes = [k for p in found if (k := kept(p))] if kept_notes else []
    return text + (", " + "; ".join(notes) if notes else "")


def seeds_note() -> str:
    return f"seed {SEEDS[0]}" if len(SEEDS) == 1 else f"{len(SEEDS)} seeds ({', '.join(map(str, SEEDS))})"


def protocols(root: Path) -> dict:
    """Table 3's two protocols: each arm's result files at N, one a seed."""
    def kept_at(name: str, n: int) -> list[Path]:
        return [root / f"seed={s}" / "table3" / name / f"N={n}.json" for s in SEEDS]

    def last_at(name: str, n: int) -> list[Path]:
        return [last_result(root / f"seed={s}" / "table3" / name, n) for s in SEEDS]

    return {"the iteration kept on seed002-val": kept_at, "the policy after the N-th iteration": last_at}


def plot_table3(root: Path, path: Path) -> Path:
    """Table 3 as a picture: each seed's run (a point, one marker a seed) and the mean over
    seeds (a line) per arm against N, one panel a protocol."""
    from drivelab.eval.plots import _pyplot, _save

    plt = _pyplot()
    arms = [("incremental baseline", "baseline", "black")] + \
        [(f"DAgger, decay {c}", f"decay={c}", colour) for c, colour in zip(DECAYS, ("#1f77b4", "#2ca02c", "#d62728"))]
    markers = list(zip("os^Dv", ("circle", "square", "triangle", "diamond", "wedge"), SEEDS))  # one a seed
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), dpi=100, sharey=True)
    for ax, (title, at) in zip(axes, protocols(root).items()):
        for k, (label, name, colour) in enumerate(arms):
            x = np.array(ITERATIONS, dtype=float) + (k - (len(arms) - 1) / 2) * 0.25  # arms side by side at each N
            runs = np.array([[np.nan if v is None else v for v in values(at(name, n), "interventions_per_lap", [])]
                             for n in ITERATIONS])  # N x seeds
            ax.plot(x, np.nanmean(runs, axis=1), color=colour, label=label)
            for j, (marker, _, _) in enumerate(markers):
                ax.scatter(x, runs[:, j], color=colour, marker=marker, s=18, alpha=0.6)
        ax.set_xticks(ITERATIONS)
        ax.set_xlabel(f"DAgger iterations N ({', '.join(f'{shape} seed {seed}' for _, shape, seed in markers)})")
        ax.set_title(title)
    axes[0].set_ylabel("interventions per lap on seed002-laps")
    axes[0].legend(fontsize=8)
    return _save(plt, fig, path)


def table3_text(root: Path, missing: list) -> list[str]:
    kept_at, last_at = protocols(root).values()
    head = f"interventions per lap on seed002-laps (in 25 laps), iteration length 800, {seeds_note()}"
    return grid_text(f"Table 3: {head}; the iteration kept on seed002-val", kept_at, missing) + ["", ""] + \
        grid_text(f"Table 3, the RC-car thesis's protocol (the policy after the N-th iteration, beta "
                  f"exp(c (N - 1)) at its last): {head}", last_at, missing, kept_notes=False)


def grid_text(title: str, at, missing: list, kept_notes: bool = True) -> list[str]:
    """Table 3's grid of ``at(arm, n)``'s results, then the RC-car thesis's claim (DAgger fewer
    interventions than the baseline) per cell and pooled."""
    rows = [("incremental baseline", "baseline")] + [(f"DAgger, decay {c}", f"decay={c}") for c in DECAYS]
    out = [title, "", "| iterations | " + " | ".join(map(str, ITERATIONS)) + " |", "|---|" + "---:|" * len(ITERATIONS)]
    out += [f"| {name} | " + " | ".join(cell(at(d, n), missing, kept_notes=kept_notes) for n in ITERATIONS) + " |"
            for name, d in rows]
    out += ["", "| DAgger below the baseline | " + " | ".join(map(str, ITERATIONS)) + " |",
            "|---|" + "---|" * len(ITERATIONS)]
    ignore: list = []
    per_seed: list[list[float | None]] = [[] for _ in SEEDS]  # DAgger - baseline, cell by cell
    for c in DECAYS:
        words = []
        for n in ITERATIONS:
            x, y = values(at(f"decay={c}", n), "interventions_per_lap", ignore), \
                values(at("baseline", n), "interventions_per_lap", ignore)
            for k, (a, b) in enumerate(zip(x, y)):
                per_seed[k].append(None if a is None or b is None else a - b)
            words.append(verdict_text(verdict(x, y, higher_is_better=False), "per lap"))
        out.append(f"| decay {c} | " + " | ".join(words) + " |")
    # the seeds are the independent units: the cells of one seed share its weak start model and the
    # baseline's runs, and N = 4, 8, 12 are prefixes of one run, so a seed is its mean difference over
    # the grid (a seed with a cell missing is left out), tested against 0
    diffs = [float(np.mean(d)) if d and None not in d else None for d in per_seed]
    pooled = paired_verdict(diffs, [0.0] * len(diffs), higher_is_better=False)
    out += ["", f"Pooled over the grid (each seed's mean of every DAgger cell minus the baseline at its "
                f"iteration count, a t interval over the seeds): {verdict_text(pooled, 'interventions per lap')}"]
    return out


def verdict_text(v: dict, unit: str) -> str:
    """A verdict and, where it has one, the interval of the difference it rests on."""
    if v["low"] is None:
        return v["verdict"]
    return f"{v['verdict']}, difference {v['diff']:+.2f} [{v['low']:+.2f}, {v['high']:+.2f}] {unit}"


def table4_text(root: Path, missing: list) -> list[str]:
    n, c = table4_cell(root)
    out = [f"Table 4: interventions per lap by iteration length (N = {n}, decay {c}), {seeds_note()}", "",
           "| iteration length | incremental baseline | DAgger | DAgger below the baseline |", "|---:|---:|---:|---|"]
    for m in LENGTHS:
        base = [table4_dirs(root, s, m, c)[0] / f"N={n}.json" for s in SEEDS]
        dagger = [table4_dirs(root, s, m, c)[1] / f"N={n}.json" for s in SEEDS]
        claim = verdict(values(dagger, "interventions_per_lap", []), values(base, "interventions_per_lap", []),
                        higher_is_better=False)
        out.append(f"| {m} | {cell(base, missing)} | {cell(dagger, missing)} | "
                   f"{verdict_text(claim, 'per lap')} |")
    return out


def table5_text(root: Path, missing: list) -> list[str]:
    (n, c), chosen_on = best_cell(root)
    over = f"seed {chosen_on[0]}" if len(chosen_on) == 1 else f"the mean over seeds {', '.join(map(str, chosen_on))}"
    how = (f"Table 3's cell with the fewest interventions per lap on seed002-val, {over}" if chosen_on
           else "no Table 3 grid is complete yet")
    out = [f"Table 5: interventions per 5 minutes on seed002-endurance (2 x 20 simulated minutes), "
           f"N = {n}, decay {c} ({how}), {seeds_note()}",
           "", "| model | interventions / 5 min | MLHP |", "|---|---:|---:|"]
    arms = {}
    for name, rel in (("statically trained (PilotNet, 10 laps)", Path("static") / "results.json"),
                      ("incrementally tuned (10 new laps)", Path("incremental") / f"N={n}.json"),
                      ("DAgger fine-tuned", Path(f"decay={c}") / f"N={n}.json")):
        paths = [root / f"seed={s}" / "table5" / rel for s in SEEDS]
        arms[name] = values(paths, "interventions_per_5min", [], "seed002-endurance")
        out.append(f"| {name} | {cell(paths, missing, 'interventions_per_5min', 'seed002-endurance')} | "
                   f"{cell(paths, [], 'mlhp_mean', 'seed002-endurance', '{:.3f}', notes=False)} |")
    static, incremental, dagger = arms.values()
    out.append("")
    for name, other in (("statically trained", static), ("incrementally tuned", incremental)):
        claim = verdict(dagger, other, higher_is_better=False)
        out.append(f"DAgger fine-tuned below the {name} model (Welch's interval): "
                   f"{verdict_text(claim, 'interventions per 5 minutes')}")
    return out


def tables(root: Path, parts=("3", "4", "5")) -> tuple[str, list[Path]]:
    """The tables' text and the result files their empty cells wait for."""
    missing: list[Path] = []
    texts = {"3": table3_text, "4": table4_text, "5": table5_text}
    return "\n\n".join("\n".join(texts[p](root, missing)) for p in sorted(parts)), missing


def option(name: str, default: str) -> str:
    return next((a.split("=", 1)[1] for a in sys.argv if a.startswith(f"--{name}=")), default)


if __name__ == "__main__":
    seed002, root = Path(sys.argv[1]), Path(sys.argv[2])
    parts = option("tables", "3,5,4").split(",")
    ITERATIONS[:] = [int(x) for x in option("iterations", "4,8,12").split(",")]
    SEEDS[:] = [int(x) for x in option("seeds", "0").split(",")]
    CELL[:] = option("cell", "").split(",") if option("cell", "") else []
    RUNS[:] = option("runs", ",".join(RUNS)).split(",")
    if unknown := set(RUNS) - {"baseline", *map(str, DECAYS)}:
        sys.exit(f"--runs: {', '.join(sorted(unknown))} is not a Table 3 run; they are baseline, "
                 + ", ".join(map(str, DECAYS)))
    if "--table" not in sys.argv:
        root.mkdir(parents=True, exist_ok=True)
        for part in parts:
            {"3": table3, "4": table4, "5": table5}[part](seed002, root)
    text, missing = tables(root, parts)
    print(text)
    if plot := option("plot", ""):
        print(f"Table 3 drawn in {plot_table3(root, Path(plot))}")
    if missing:  # a partial table is printed, but a rebuild of the results page keeps the published one
        sys.exit(f"{len(missing)} cells have no result yet, e.g. {missing[0]}")
