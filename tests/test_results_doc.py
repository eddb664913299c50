"""docs/build_results.py: generated tables rebuilt from their commands, the rest kept."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
BUILD = ROOT / "docs" / "build_results.py"


def dagger_tables():
    """docs/dagger_tables.py as a module (it is a script, not part of the package)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("dagger_tables", ROOT / "docs" / "dagger_tables.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def build(path: Path, *flags: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(BUILD), "--file", str(path), *flags], capture_output=True, text=True)


def test_blocks_rebuilt_from_their_commands_and_failures_kept(tmp_path):
    doc = tmp_path / "results.md"
    doc.write_text("# Results\n\nprose stays\n"
                   "<!-- generated: python -c \"print('| a |'); print('| 1 |')\" -->\n| old |\n<!-- end generated -->\n"
                   "between\n"
                   "<!-- generated: python -c \"import sys; sys.exit('outputs missing')\" -->\n| published |\n"
                   "<!-- end generated -->\ntail\n")
    check = build(doc, "--check")
    assert check.returncode == 1 and "stale" in check.stdout and "outputs missing" in check.stderr
    assert "| old |" in doc.read_text()  # --check writes nothing
    done = build(doc)
    assert done.returncode == 0, done.stderr
    assert "results.md:8" in done.stderr  # the failing block named by its line
    assert doc.read_text() == ("# Results\n\nprose stays\n"
                               "<!-- generated: python -c \"print('| a |'); print('| 1 |')\" -->\n| a |\n| 1 |\n"
                               "<!-- end generated -->\nbetween\n"
                               "<!-- generated: python -c \"import sys; sys.exit('outputs missing')\" -->\n"
                               "| published |\n<!-- end generated -->\ntail\n")
    assert "stale" not in build(doc, "--check").stdout  # rebuilt: only the kept block is reported


def test_a_block_left_open_is_an_error_naming_its_line(tmp_path):
    doc = tmp_path / "results.md"
    text = "# R\n\n<!-- generated: python -c \"print(1)\" -->\n| x |\n"
    doc.write_text(text)
    p = build(doc)
    assert p.returncode == 2 and "results.md:3" in p.stderr and "never closed" in p.stderr
    assert doc.read_text() == text
    doc.write_text("a\n<!-- end generated -->\n")
    assert "results.md:2" in build(doc).stderr


def test_report_section_prints_one_section_without_images(tmp_path):
    report = tmp_path / "report.md"
    report.write_text("# Study\n\n## circuit/val\n\n| l | m |\n|---|---|\n| es | 1 |\n\nIQM:\n\n| l | i |\n|---|---|\n"
                      "| es | 2 |\n\n![intervals](x.png)\n\n## road/test\n\n| other |\n")
    p = subprocess.run([sys.executable, str(ROOT / "docs" / "report_section.py"), str(report), "circuit/val"],
                       capture_output=True, text=True)
    assert p.returncode == 0 and "x.png" not in p.stdout and "| es | 2 |" in p.stdout and "other" not in p.stdout
    p = subprocess.run([sys.executable, str(ROOT / "docs" / "report_section.py"), str(report), "circuit/val",
                        "--first-table"], capture_output=True, text=True)
    assert p.stdout == "| l | m |\n|---|---|\n| es | 1 |\n"
    p = subprocess.run([sys.executable, str(ROOT / "docs" / "report_section.py"), str(report), "nowhere"],
                       capture_output=True, text=True)
    assert p.returncode != 0 and "nowhere" in p.stderr


def test_the_table_scripts_name_what_is_missing_and_keep_a_chosen_cell(tmp_path):
    def script(name, *args):
        return subprocess.run([sys.executable, str(ROOT / "docs" / name), *map(str, args)], capture_output=True,
                              text=True)

    missing = script("experts_table.py", tmp_path / "none", "--table")
    assert missing.returncode != 0 and "no evaluations yet" in missing.stderr
    assert "no rays_*.json" in script("collect_results.py", tmp_path, "rays").stderr
    for name in ("neat_table.py", "seed002_tables.py"):  # a partial table must not replace a published one
        partial = script(name, tmp_path / "none", "--table")
        assert partial.returncode == 1 and "have no result yet" in partial.stderr
    # three runs: the sample std (ddof 1), as the study reports print it; one run: its value alone
    for seed, ipl in enumerate((0.2, 0.4, 0.9)):
        d = tmp_path / "bc" / f"pilotnet_s{seed}"
        d.mkdir(parents=True)
        (d / "result.json").write_text(json.dumps({
            "epochs": 6, "train_s": 100, "offline": None, "selection_offline": {"mae": 0.1, "acc_0.1": 0.5},
            "eval": {"seed002-laps": {"summary": {"interventions": 5, "interventions_per_lap": ipl, "mlhp_mean": 0.8,
                                                   "lap_time_mean": 86.0, "autonomy": 0.99}}}}))
    bc = script("seed002_tables.py", tmp_path / "bc", "--table")
    assert "| 0.50 +- 0.36 (15 in 75 laps) |" in bc.stdout and bc.returncode == 1  # the other models are missing
    first = script("dagger_tables.py", tmp_path / "seed002", tmp_path / "dagger", "--table", "--cell=4,-0.02")
    assert "Table 4: interventions per lap by iteration length (N = 4, decay -0.02)" in first.stdout \
        and "| 400 | - | - |" in first.stdout
    # empty cells are printed as '-', and the exit status says so: a rebuild keeps the published table
    assert first.returncode == 1 and "cells have no result yet" in first.stderr
    only4 = script("dagger_tables.py", tmp_path / "seed002", tmp_path / "dagger", "--table", "--tables=4")
    assert "Table 4" in only4.stdout and "Table 3" not in only4.stdout and "Table 5" not in only4.stdout
    again = script("dagger_tables.py", tmp_path / "seed002", tmp_path / "dagger", "--table")  # cell.json kept it
    assert "(N = 4, decay -0.02)" in again.stdout and "no Table 3 grid is complete yet" in again.stdout
    for m in (400, 800, 1600):  # every cell of Table 4 present: printed and exit 0
        for arm in ("baseline", "decay=-0.02"):
            d = tmp_path / "dagger" / "seed=0" / ("table3" if m == 800 else f"table4/length={m}") / arm
            d.mkdir(parents=True, exist_ok=True)
            summary = {"interventions_per_lap": m / 1000, "interventions": m // 100}
            (d / "N=4.json").write_text(json.dumps({"eval": {"seed002-laps": {"summary": summary}}}))
    full = script("dagger_tables.py", tmp_path / "seed002", tmp_path / "dagger", "--table", "--tables=4")
    assert full.returncode == 0 and "| 1600 | 1.60 (16) | 1.60 (16) |" in full.stdout

    # Tables 4 and 5 take Table 3's cell by its validation, never by the suite the tables report
    t3 = tmp_path / "dagger3" / "seed=0" / "table3"
    for c, val, laps in ((-0.02, 0.4, 0.1), (-0.05, 0.2, 0.9), (-0.08, 0.5, 0.3)):  # -0.05 validates best, reports worst
        (t3 / f"decay={c}").mkdir(parents=True)
        (t3 / f"decay={c}" / "N=4.json").write_text(json.dumps({
            "best_val_interventions_per_lap": val, "best_iteration": 3, "betas": [0.98, 0.96, 0.94, 0.92],
            "eval": {"seed002-laps": {"summary": {"interventions_per_lap": laps, "interventions": 2}}}}))
    (t3 / "baseline").mkdir()  # no iteration beat the start model on seed002-val: it is what was kept
    (t3 / "baseline" / "N=4.json").write_text(json.dumps({
        "best_val_interventions_per_lap": 0.0, "best_iteration": 0, "betas": None,
        "eval": {"seed002-laps": {"summary": {"interventions_per_lap": 1.2, "interventions": 30}}}}))
    chosen = script("dagger_tables.py", tmp_path / "seed002", tmp_path / "dagger3", "--table", "--tables=3,5",
                    "--iterations=4")
    assert "| incremental baseline | 1.20 (30), kept 0 (the start model) |" in chosen.stdout
    assert "N = 4, decay -0.05 (Table 3's cell with the fewest interventions per lap on seed002-val, seed 0)" \
        in chosen.stdout
    assert "0.90 (2), kept 3 (beta 0.94)" in chosen.stdout  # the kept iteration and its beta
    assert not (tmp_path / "dagger3" / "best_cell.json").exists()  # a print chooses nothing for good

    # three seeds: each cell is mean +- std, and DAgger's claim gets a verdict per cell and pooled
    for seed in (0, 1, 2):
        for arm, ipl in (("baseline", 1.0 + seed / 10), *((f"decay={c}", 0.2 + seed / 10) for c in (-0.02, -0.05, -0.08))):
            d = tmp_path / "dagger9" / f"seed={seed}" / "table3" / arm
            d.mkdir(parents=True)
            (d / "N=4.json").write_text(json.dumps({
                "best_val_interventions_per_lap": ipl, "last_driver": arm != "baseline", "eval": {
                    "seed002-laps": {"summary": {"interventions_per_lap": ipl, "interventions": 5}}}}))
            if arm != "baseline":  # DAgger kept an earlier iteration: its last policy has its own evaluation
                (d / "last_N=4").mkdir()
                (d / "last_N=4" / "results.json").write_text(json.dumps({"summary": {
                    "interventions_per_lap": 1.5 + seed / 10, "interventions": 9}}))
    seeded = script("dagger_tables.py", tmp_path / "seed002", tmp_path / "dagger9", "--table", "--tables=3",
                    "--iterations=4", "--seeds=0,1,2", f"--plot={tmp_path / 't3.png'}")
    assert seeded.returncode == 0, seeded.stderr
    assert (tmp_path / "t3.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"  # and Table 3 as a picture
    assert "| incremental baseline | 1.10 +- 0.10 |" in seeded.stdout and "3 seeds (0, 1, 2)" in seeded.stdout
    assert "| decay -0.05 | supported, difference -0.80 [" in seeded.stdout
    kept, thesis = seeded.stdout.split("Table 3, the RC-car thesis's protocol")
    assert "Pooled over the grid (each seed's mean of every DAgger cell minus the baseline at its iteration count, " \
           "a t interval over the seeds): supported, difference -0.80" in kept
    # the same runs by the thesis's protocol: the policy after the N-th iteration (the baseline's is its kept one)
    assert "| incremental baseline | 1.10 +- 0.10 |" in thesis and "| DAgger, decay -0.02 | 1.60 +- 0.10 |" in thesis
    assert "| decay -0.05 | contradicted, difference +0.50 [" in thesis
    for seed in (0, 1, 2):  # Table 5 at 3 seeds: DAgger against each other arm, with its interval
        t5 = tmp_path / "dagger9" / f"seed={seed}" / "table5"
        for rel, rate in (("static/results.json", 6.0), ("incremental/N=4.json", 3.0 + seed),
                          ("decay=-0.02/N=4.json", 1.0 + seed / 10)):
            (t5 / rel).parent.mkdir(parents=True, exist_ok=True)
            summary = {"summary": {"interventions_per_5min": rate + seed / 10, "interventions": 9, "mlhp_mean": 0.8}}
            (t5 / rel).write_text(json.dumps(summary if rel.startswith("static") else
                                             {"eval": {"seed002-endurance": summary}}))
    five = script("dagger_tables.py", tmp_path / "seed002", tmp_path / "dagger9", "--table", "--tables=5",
                  "--iterations=4", "--seeds=0,1,2")
    assert five.returncode == 0, five.stderr
    assert "N = 4, decay -0.02 (Table 3's cell with the fewest interventions per lap on seed002-val, the mean " \
           "over seeds 0, 1, 2)" in five.stdout
    assert "below the statically trained model (Welch's interval): supported, difference -4.90 [" in five.stdout
    assert "below the incrementally tuned model (Welch's interval): supported, difference -2.90 [" in five.stdout
    (tmp_path / "dagger9" / "seed=2" / "table3" / "decay=-0.08" / "last_N=4" / "results.json").unlink()
    cut = script("dagger_tables.py", tmp_path / "seed002", tmp_path / "dagger9", "--table", "--tables=3",
                 "--iterations=4", "--seeds=0,1,2")
    assert cut.returncode == 1 and "last_N=4" in cut.stderr  # a missing evaluation is named, not filled in


def test_committed_runs_name_their_folders_relative_to_the_repository():
    """A run folder under results/ names itself and its inputs as a clone has them, never by
    the absolute path of the machine that ran it."""
    results = sorted((ROOT / "results").rglob("result.json"))
    assert results, "no committed runs found"
    absolute = []
    for path in results:
        data = json.loads(path.read_text())
        absolute += [f"{path.relative_to(ROOT)}: {k} {data[k]}" for k in ("out", "init")
                     if isinstance(data.get(k), str) and data[k].startswith("/")]
    assert not absolute, absolute[:5]


def test_the_claims_table_recomputes_every_claim_of_a_study_from_its_runs(tmp_path):
    import yaml

    config = tmp_path / "tiny.yaml"
    config.write_text(yaml.safe_dump({
        "name": "tiny", "seeds": [0, 1, 2], "suites": ["circuit/val"], "budget": {"steps": 2000},
        "learners": [{"name": "a", "method": "rs", "preset": "rays"}, {"name": "b", "method": "es", "preset": "rays"},
                     {"name": "c", "method": "ga", "preset": "rays"}],
        "claims": [{"text": "a beats b and c", "key": "score", "better": ["a"], "worse": ["b", "c"]}]}))
    for learner, scores in (("a", (5, 6, 7)), ("b", (1, 2, 3)), ("c", (9,))):
        for seed, score in enumerate(scores):
            d = tmp_path / "out" / "runs" / learner / f"seed={seed}"
            d.mkdir(parents=True)
            (d / "result.json").write_text(json.dumps({"score": score, "train_s": 1800.0}))

    def table(*args):
        return subprocess.run([sys.executable, str(ROOT / "docs" / "claims_table.py"), *map(str, args)],
                              capture_output=True, text=True)

    p = table(f"{config}={tmp_path / 'out'}")
    assert p.returncode == 0, p.stderr
    rows = [line.split(" | ") for line in p.stdout.splitlines()[2:]]
    assert len(rows) == 2 and "a beats b and c" in rows[0][1] and rows[1][1] == ""  # the claim named once
    assert rows[0][3:] == ["3 vs 3", "3.0", rows[0][5], "**supported** |"] and rows[0][5].startswith("4.00 [")
    assert rows[1][3:5] == ["3 vs 1", "2.0"] and rows[1][6] == "not resolved |"  # one run of c: no interval, no verdict
    assert "no finished run" in table(f"{config}={tmp_path / 'none'}").stderr
    assert "expected NAME=DIR" in table(str(tmp_path / "out")).stderr


def test_the_dagger_grid_records_static_laps_enough_for_its_longest_stages(tmp_path, monkeypatch):
    """Table 4's baseline at N = 12 and m = 1,600 needs 19,200 static rows and the study's 10-lap
    recording has 9,627: the grid follows it with more laps of its demonstrator, recorded once
    with its settings; Table 5's unseen laps get more on the same tracks where they fall short."""
    from drivelab.data import read_udacity
    from drivelab.data.images import decode
    from drivelab.data.record import record
    from drivelab.drivers import PurePursuit
    from drivelab.drivers.experts import HumanLike

    tables = dagger_tables()
    seed002, grid = tmp_path / "seed002", tmp_path / "grid"
    human = seed002 / "data" / "human10"  # a one-lap stand-in for the study's 10 laps
    record(HumanLike(PurePursuit("continuous"), seed=0), human, style="circuit", laps=1, every=2, realism="rc",
           camera_shape=(40, 80))
    rows = tables.rows_of(human)
    assert rows == len(read_udacity(human)) > 500
    monkeypatch.setattr(tables, "ITERATIONS", [2])
    monkeypatch.setattr(tables, "LENGTHS", [10])
    monkeypatch.setattr(tables, "STATIC_ROWS", rows)
    assert tables.static_laps(seed002, grid) == [human]  # long enough: nothing recorded
    monkeypatch.setattr(tables, "STATIC_ROWS", rows + 500)
    first, more = tables.static_laps(seed002, grid)
    assert first == human and more == grid / "static" / "human10_more" and tables.rows_of(more) >= 500
    assert not list(more.parent.glob("human10_more.partial*"))
    short, long = (json.loads((d / "drivelab.json").read_text()) for d in (human, more))
    same = ("style", "every", "realism", "driver")
    assert [short[k] for k in same] == [long[k] for k in same] and long["seed"] == short["seed"] + 300
    assert decode(read_udacity(more).paths["center"][0]).shape == (40, 80, 3)  # the recording's frame size
    mtime = (more / "driving_log.csv").stat().st_mtime
    assert tables.static_laps(seed002, grid)[1] == more and (more / "driving_log.csv").stat().st_mtime == mtime
    race = grid / "static" / "raced"  # two seeds side by side: the one that finishes second drops its copy
    record_first = tables.sh

    def other_process_first(args):
        record_first(args)
        shutil.copytree(Path(args[args.index("--out") + 1]), race)
    monkeypatch.setattr(tables, "sh", other_process_first)
    assert tables.record_like(human, race, 1, 7) == race and (race / "driving_log.csv").exists()
    assert not list(race.parent.glob("raced.partial*"))
    monkeypatch.setattr(tables, "sh", record_first)
    unseen = tables.unseen_laps(seed002, grid)  # one lap falls short of N = 2 x 800 rows: more on its track
    assert [u.name for u in unseen] == ["human10_unseen", "human10_unseen_more"]
    assert sum(tables.rows_of(u) for u in unseen) >= 1600
    for u, seed in zip(unseen, (100, 200)):
        meta = json.loads((u / "drivelab.json").read_text())
        assert set(meta["track_seeds"]) == set(short["track_seeds"]) and meta["seed"] == short["seed"] + seed


def test_the_dagger_grid_runs_only_the_table3_runs_named(tmp_path, monkeypatch):
    """--runs=baseline,-0.05 runs those runs through every N and no other; a name that is not
    a run is refused with the runs it has."""
    tables = dagger_tables()
    calls = []
    monkeypatch.setattr(tables, "staged", lambda out, flags, stages, last=False: calls.append((out.name, stages)))
    monkeypatch.setattr(tables, "static_laps", lambda seed002, root: [])
    monkeypatch.setattr(tables, "RUNS", ["baseline", "-0.05"])
    tables.table3(tmp_path / "seed002", tmp_path / "grid")
    assert calls == [("baseline", [4, 8, 12]), ("decay=-0.05", [4]), ("decay=-0.05", [4, 8]),
                     ("decay=-0.05", [4, 8, 12])]
    bad = subprocess.run([sys.executable, str(ROOT / "docs" / "dagger_tables.py"), tmp_path / "seed002",
                          tmp_path / "grid", "--tables=3", "--runs=baseline,-0.5"], capture_output=True, text=True)
    assert bad.returncode != 0 and "-0.5 is not a Table 3 run" in bad.stderr and "-0.08" in bad.stderr
    assert not (tmp_path / "grid").exists()  # refused before anything ran


def test_tables_4_and_5_run_at_one_cell_chosen_on_every_seeds_grid(tmp_path, monkeypatch):
    """The cell is the mean validation over every seed whose Table 3 is complete, refused while a
    seed's grid is unfinished, and kept with its seeds by the first run: a seed run later (one
    per core) or added later does not move it."""
    tables = dagger_tables()
    monkeypatch.setattr(tables, "ITERATIONS", [4])
    grid = tmp_path / "grid"

    def table3(seed, vals):
        for c, val in zip(tables.DECAYS, vals):
            d = grid / f"seed={seed}" / "table3" / f"decay={c}"
            d.mkdir(parents=True, exist_ok=True)
            (d / "N=4.json").write_text(json.dumps({"best_val_interventions_per_lap": val}))

    table3(0, [0.2, 0.6, 0.9])  # seed 0 alone would choose -0.02
    table3(1, [1.0, 0.4, 0.9])  # over both: -0.05 (0.5 against 0.6), printed as the cell so far
    table3(2, [0.1])  # unfinished
    with pytest.raises(SystemExit, match="Table 3 of seed 2 .* is not complete yet"):
        tables.best_cell(grid, run=True)
    assert tables.best_cell(grid) == ((4, -0.05), [0, 1]) and not (grid / "best_cell.json").exists()
    table3(2, [0.1, 2.0, 2.0])  # every grid: -0.02 (0.43 against 1.0)
    assert tables.best_cell(grid, run=True) == ((4, -0.02), [0, 1, 2])
    kept = json.loads((grid / "best_cell.json").read_text())
    assert kept["seeds"] == [0, 1, 2] and kept["val_interventions_per_lap"]["N=4 decay=-0.05"] == 1.0
    table3(3, [3.0, 0.0, 0.0])  # a seed added later: the kept cell stands
    assert tables.best_cell(grid, run=True) == tables.best_cell(grid) == ((4, -0.02), [0, 1, 2])
    with pytest.raises(SystemExit, match="no seed's Table 3"):
        tables.best_cell(tmp_path / "empty", run=True)


def test_table5_evaluates_the_static_model_with_the_seed_its_tuned_arms_use(tmp_path, monkeypatch):
    """The endurance drive's noise follows the evaluation's seed: seed S's static model drives it
    with seed S, as the runs fine-tuned from it do, so a start model kept unchanged scores the same."""
    tables = dagger_tables()
    calls, staged = [], []
    monkeypatch.setattr(tables, "sh", calls.append)
    monkeypatch.setattr(tables, "staged", lambda out, flags, stages, suites="seed002-laps", last=False:
                        staged.append((out.name, flags[flags.index("--seed") + 1], suites)))
    monkeypatch.setattr(tables, "unseen_laps", lambda seed002, root: [])
    monkeypatch.setattr(tables, "best_cell", lambda root, run=False: ((4, -0.02), [0, 1, 2]))
    monkeypatch.setattr(tables, "SEEDS", [1, 2])
    tables.table5(tmp_path / "seed002", tmp_path / "grid")
    evals = [c[c.index("--seed") + 1] for c in calls if "eval" in c]
    assert evals == ["1", "2"]
    assert staged == [("incremental", "1", "seed002-endurance"), ("decay=-0.02", "1", "seed002-endurance"),
                      ("incremental", "2", "seed002-endurance"), ("decay=-0.02", "2", "seed002-endurance")]


@pytest.mark.parametrize("doc", ["README.md", "docs/results.md"])
def test_every_picture_a_document_shows_is_in_the_repository(doc):
    """A clean clone shows every picture: each one linked is a committed file, not one a run
    left in the working tree (results/ ignores most of what a run writes)."""
    import re

    text = (ROOT / doc).read_text()
    links = re.findall(r"!\[[^\]]*\]\(([^)\s]+)\)", text)
    assert links
    listed = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True)
    if listed.returncode != 0:
        pytest.skip("not a git checkout: the committed files cannot be listed")
    committed = set(listed.stdout.splitlines())
    for link in links:
        path = (ROOT / doc).parent / link
        assert path.resolve().relative_to(ROOT).as_posix() in committed, f"{doc} shows {link}, which is not committed"
