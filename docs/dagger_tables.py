"""The RC-car thesis's Tables 3, 4 and 5 (DAgger against the incremental baseline) on the rc profile.

    python docs/dagger_tables.py runs/seed002 runs/dagger          # runs what is missing, prints the tables
    python docs/dagger_tables.py runs/seed002 runs/dagger --table  # only prints the tables (exit 1 if a cell is empty)
    python docs/dagger_tables.py runs/seed002 runs/dagger --table --tables=4  # only Table 4
    python docs/dagger_tables.py runs/seed002 runs/dagger --tables=3 --iterations=4,8   # a smaller grid
    python docs/dagger_tables.py runs/seed002 runs/dagger --tables=4 --cell=4,-0.02   # Table 4 at a chosen cell

The initial models come from ``docs/seed002_tables.py``: the weak PilotNet (``weak_s0``,
one lap of human-like driving) for Tables 3-4, the PilotNet trained on the 10-lap static
recording (``pilotnet_s0``) for Table 5. Tables 3-4's baseline adds frames of that recording
(``human10``, in order); Table 5's incremental arm adds frames its static model has not seen:
10 new human-like laps on the static recording's tracks (``table5/human10_unseen``, another
seed), so both arms of Table 5 fine-tune on new data.

Tables 4 and 5 use Table 3's best DAgger cell (the RC-car thesis: "the best found iteration
count and decay constant"), chosen on ``seed002-val`` (each run's kept iteration's
validation score), never on a suite the tables report; ``--cell`` runs Table 4 at another
(kept in ``cell.json``), as a smaller grid where the best cell's iteration lengths take too
long. Each DAgger cell states the iteration it kept and that iteration's beta.

Iteration counts are prefixes of one run: DAgger's iterations and its beta_i = exp(c i)
do not depend on N, so the run for N = 4 is resumed to 8, then to 12 (``--resume
--iterations``), and each stage's result (best-of-prefix on ``seed002-val``, evaluated on
``seed002-laps``) is kept as ``N=<n>.json`` - the same numbers as separate runs, a third
of the compute. Every step is a drivelab command, printed before it runs, and skipped
when its output exists.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

DRIVELAB = [sys.executable, "-m", "drivelab.cli"]
ITERATIONS = [4, 8, 12]
DECAYS = [-0.02, -0.05, -0.08]
LENGTHS = [400, 800, 1600]  # the RC-car thesis: 400, 600, 800, 1200, 1600, 2000 (a subset on 2 cores)


def sh(args: list[str]) -> None:
    print("$ drivelab " + " ".join(args[len(DRIVELAB):]), flush=True)
    subprocess.run(args, check=True, stdout=subprocess.DEVNULL)


def staged(out: Path, flags: list[str], stages: list[int], suites: str = "seed002-laps") -> None:
    """One run resumed through ``stages`` iteration counts, each stage's result kept."""
    for n in stages:
        if (out / f"N={n}.json").exists():
            continue
        started = (out / "checkpoints").exists()
        cmd = [*DRIVELAB, "train", "dagger", "--out", str(out), "--iterations", str(n), "--json"]
        sh(cmd + ["--resume"] if started else cmd + flags + ["--eval-suite", suites])
        shutil.copy(out / "result.json", out / f"N={n}.json")


def table3(seed002: Path, root: Path) -> None:
    weak = ["--init", str(seed002 / "weak_s0")]
    staged(root / "table3" / "baseline", [*weak, "--baseline", "incremental", "--data", str(seed002 / "human10")],
           ITERATIONS)
    for k in range(1, len(ITERATIONS) + 1):  # every decay at N = 4 before any at 8: a cut-off grid is a whole row
        for c in DECAYS:
            staged(root / "table3" / f"decay={c}", [*weak, "--decay", str(c)], ITERATIONS[:k])


CELL: list = []  # --cell=N,c: Table 4 at this cell instead of Table 3's best (a smaller grid)


def table4_cell(root: Path) -> tuple[int, float]:
    """``--cell``'s (kept in cell.json, so later prints use it), else Table 3's best."""
    chosen = root / "cell.json"
    if CELL:
        root.mkdir(parents=True, exist_ok=True)
        chosen.write_text(json.dumps([int(CELL[0]), float(CELL[1])]))
    if chosen.exists():
        n, c = json.loads(chosen.read_text())
        return int(n), float(c)
    return best_cell(root)


def best_cell(root: Path) -> tuple[int, float]:
    """The DAgger cell of Table 3 with the fewest interventions per lap on seed002-val (the
    kept iteration's validation; fewer iterations first on a tie)."""
    cells = {(n, c): val_ipl(root / "table3" / f"decay={c}" / f"N={n}.json") for n in ITERATIONS for c in DECAYS}
    cells = {k: v for k, v in cells.items() if v is not None}
    return min(cells, key=lambda k: (cells[k], k[0])) if cells else (12, -0.02)


def val_ipl(path: Path) -> float | None:
    return json.loads(path.read_text()).get("best_val_interventions_per_lap") if path.exists() else None


def table4_dirs(root: Path, m: int, c: float) -> tuple[Path, Path]:
    """The baseline's and DAgger's run folders at iteration length ``m``: 800 is Table 3's."""
    d = root / "table3" if m == 800 else root / "table4" / f"length={m}"
    return d / "baseline", d / f"decay={c}"


def table4(seed002: Path, root: Path) -> None:
    n, c = table4_cell(root)
    weak = ["--init", str(seed002 / "weak_s0")]
    for m in LENGTHS:
        base, dagger = table4_dirs(root, m, c)
        length = ["--iteration-length", str(m)]
        staged(base, [*weak, "--baseline", "incremental", "--data", str(seed002 / "human10"), *length], [n])
        staged(dagger, [*weak, "--decay", str(c), *length], [n])


def unseen_laps(seed002: Path, root: Path) -> Path:
    """10 new human-like laps on the tracks of the static model's recording (another seed)."""
    out = root / "table5" / "human10_unseen"
    if not (out / "driving_log.csv").exists():
        meta = json.loads((seed002 / "human10" / "drivelab.json").read_text())
        sh([*DRIVELAB, "record", "expert", "--demonstrator", "human-like", "--realism", meta["realism"], "--style",
            meta["style"], "--every", str(meta["every"]), "--laps", str(len(meta["track_seeds"])),
            "--tracks", ",".join(map(str, meta["track_seeds"])), "--seed", str(meta["seed"] + 100),
            "--out", str(out)])
    return out


def table5(seed002: Path, root: Path) -> None:
    n, c = best_cell(root)
    static = root / "table5" / "static"
    if not (static / "results.json").exists():
        sh([*DRIVELAB, "eval", str(seed002 / "pilotnet_s0"), "--suite", "seed002-endurance", "--out", str(static),
            "--no-videos", "--json"])
    full = ["--init", str(seed002 / "pilotnet_s0")]
    staged(root / "table5" / "incremental",
           [*full, "--baseline", "incremental", "--data", str(unseen_laps(seed002, root))], [n], "seed002-endurance")
    staged(root / "table5" / f"decay={c}", [*full, "--decay", str(c)], [n], "seed002-endurance")


def summary(path: Path, suite: str = "seed002-laps") -> dict | None:
    if not path.exists():
        return None
    data = json.loads(path.read_text())
    return (data["eval"][suite] if "eval" in data else data)["summary"]


def cell(path: Path, missing: list) -> str:
    """Interventions per lap, with the count in the suite's laps ('-' and noted in ``missing``);
    a DAgger run also says the iteration it kept and its beta."""
    s = summary(path)
    if s is None:
        missing.append(path)
        return "-"
    return f"{s['interventions_per_lap']:.2f} ({s['interventions']}){kept(path)}"


def kept(path: Path) -> str:
    """", kept i (beta b)" for a DAgger result that names its kept iteration, else ""."""
    data = json.loads(path.read_text())
    i, betas = data.get("best_iteration"), data.get("betas")
    if not i or not betas:
        return ""
    return f", kept {i} (beta {betas[i - 1]:.2f})"


def table3_text(root: Path, missing: list) -> list[str]:
    t3 = root / "table3"
    rows = [("incremental baseline", t3 / "baseline")] + [(f"DAgger, decay {c}", t3 / f"decay={c}") for c in DECAYS]
    return ["Table 3: interventions per lap on seed002-laps (in 25 laps), iteration length 800", "",
            "| iterations | " + " | ".join(map(str, ITERATIONS)) + " |", "|---|" + "---:|" * len(ITERATIONS)] + \
           [f"| {name} | " + " | ".join(cell(d / f"N={n}.json", missing) for n in ITERATIONS) + " |" for name, d in rows]


def table4_text(root: Path, missing: list) -> list[str]:
    n, c = table4_cell(root)
    out = [f"Table 4: interventions per lap by iteration length (N = {n}, decay {c})", "",
           "| iteration length | incremental baseline | DAgger |", "|---:|---:|---:|"]
    for m in LENGTHS:
        base, dagger = table4_dirs(root, m, c)
        out.append(f"| {m} | {cell(base / f'N={n}.json', missing)} | {cell(dagger / f'N={n}.json', missing)} |")
    return out


def table5_text(root: Path, missing: list) -> list[str]:
    t5 = root / "table5"
    n, c = best_cell(root)
    out = [f"Table 5: interventions per 5 minutes on seed002-endurance (2 x 20 simulated minutes), "
           f"N = {n}, decay {c} (Table 3's cell with the fewest interventions per lap on seed002-val)", "",
           "| model | interventions / 5 min | interventions | MLHP |", "|---|---:|---:|---:|"]
    for name, path in (("statically trained (PilotNet, 10 laps)", t5 / "static" / "results.json"),
                       ("incrementally tuned", t5 / "incremental" / f"N={n}.json"),
                       ("DAgger fine-tuned", t5 / f"decay={c}" / f"N={n}.json")):
        s = summary(path, "seed002-endurance")
        if s is None:
            missing.append(path)
        out.append(f"| {name} | " + ("- | - | - |" if s is None else
                                     f"{s['interventions_per_5min']:.2f} | {s['interventions']} | "
                                     f"{s['mlhp_mean']:.3f}{kept(path)} |"))
    return out


def tables(root: Path, parts=("3", "4", "5")) -> tuple[str, list[Path]]:
    """The tables' text and the result files their empty cells wait for."""
    missing: list[Path] = []
    texts = {"3": table3_text, "4": table4_text, "5": table5_text}
    return "\n\n".join("\n".join(texts[p](root, missing)) for p in sorted(parts)), missing


if __name__ == "__main__":
    seed002, root = Path(sys.argv[1]), Path(sys.argv[2])
    parts = next((a.split("=", 1)[1] for a in sys.argv if a.startswith("--tables=")), "3,5,4").split(",")
    ITERATIONS[:] = [int(x) for x in next((a.split("=", 1)[1] for a in sys.argv if a.startswith("--iterations=")),
                                          "4,8,12").split(",")]
    CELL[:] = next((a.split("=", 1)[1].split(",") for a in sys.argv if a.startswith("--cell=")), [])
    if "--table" not in sys.argv:
        root.mkdir(parents=True, exist_ok=True)
        for part in parts:
            {"3": table3, "4": table4, "5": table5}[part](seed002, root)
    text, missing = tables(root, parts)
    print(text)
    if missing:  # a partial table is printed, but a rebuild of the results page keeps the published one
        sys.exit(f"{len(missing)} cells have no result yet, e.g. {missing[0]}")
