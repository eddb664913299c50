"""Studies: the statistics, the plan, a tiny study end to end, resume, and the report in a browser."""

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from drivelab import study
from drivelab.learn import ConfigError
from drivelab.study import stats

from chromium import find_chromium, open_page
from conftest import cli

ROOT = Path(__file__).resolve().parents[1]
# selection on training circuits: the report suite (circuit/val) holds the first validation circuits
TINY_ES = {"style": "circuit", "pop": 8, "episode_steps": 100,
           "selection": {"steps": 100, "episodes": 2, "tracks": "circuit/train"}}


def tiny_study(tmp_path, **extra) -> Path:
    data = {"name": "tiny", "description": "two methods, tiny budgets", "seeds": [0, 1], "suites": ["circuit/val"],
            "budget": {"steps": 2000}, "videos": True,
            "learners": [{"name": "rs", "method": "rs", "preset": "rays", "set": TINY_ES},
                         {"name": "es", "method": "es", "preset": "rays",  # no track pictures: rs has them
                          "set": {**TINY_ES, "eval_pictures": False}}], **extra}
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


# -- statistics ------------------------------------------------------------------------
def test_iqm_trims_a_quarter_from_each_end():
    assert stats.iqm(np.arange(1, 9)) == pytest.approx(4.5)  # mean of 3, 4, 5, 6
    assert stats.iqm([1, 2, 3]) == pytest.approx(2.0)  # a quarter of 3 rounds down to nothing trimmed
    assert stats.iqm([[0, 100], [1, 2], [3, -50]]) == pytest.approx(np.mean([1, 2]))  # all scores, flattened


def test_a_learners_interval_is_the_t_interval_of_its_runs_statistics():
    scores = np.random.default_rng(0).normal(size=(3, 20))
    from scipy import stats as sps

    per_run = [stats.iqm(r) for r in scores]
    ci = sps.ttest_1samp(per_run, 0.0).confidence_interval(0.95)
    assert stats.run_interval(scores) == pytest.approx((np.mean(per_run), ci.low, ci.high))
    assert stats.run_interval(np.full((3, 5), 0.7), statistic=np.mean) == pytest.approx((0.7, 0.7, 0.7))


def test_a_learners_95_percent_interval_covers_its_mean_95_percent_of_the_time_when_runs_differ():
    """Every run drives every episode, so a run's luck is shared by its episodes. 1,000 learners
    of 3 runs x 20 episodes, run effect and episode noise both N(0, 1): the interval over runs
    covers the true mean about 95 % of the time (rliable's stratified bootstrap, which the
    reports used before, about 32 %)."""
    rng = np.random.default_rng(0)
    covered = 0
    for _ in range(1000):
        s = rng.normal(0, 1, (3, 1)) + rng.normal(0, 1, (3, 20))
        _, lo, hi = stats.run_interval(s, statistic=np.mean)
        covered += lo <= 0.0 <= hi
    assert 0.93 <= covered / 1000 <= 0.97


def test_probability_of_improvement_counts_pairs_per_task():
    x, y = np.array([[2.0, 1.0]]), np.array([[1.0, 1.0], [3.0, 0.0]])
    # task 0: 2 > 1 (1), 2 < 3 (0) -> 0.5; task 1: 1 = 1 (0.5), 1 > 0 (1) -> 0.75
    assert stats.probability_of_improvement(x, y) == pytest.approx(0.625)
    assert stats.probability_of_improvement(y + 10, y) == 1.0
    with pytest.raises(ValueError, match="same tasks"):
        stats.probability_of_improvement(x, np.ones((1, 3)))


def test_a_cell_shows_its_runs_below_three_and_mean_std_from_three():
    assert stats.runs_text([0.911], "{:.1%}") == "91.1% (n = 1)"
    assert stats.runs_text([0.5, None, 0.25], "{:.2f}") == "0.50, 0.25 (n = 2)"
    assert stats.runs_text([1.0, 2.0, 4.0], "{:.2f}") == f"2.33 +- {np.std([1, 2, 4], ddof=1):.2f}"  # sample std


def test_verdicts_need_three_runs_a_side_and_an_interval_clear_of_zero():
    assert stats.verdict([5.0], [1.0])["verdict"] == "not resolved at n = 1 vs 1"
    assert stats.verdict([5.0], [1.0])["low"] is None  # no interval from one run
    assert stats.verdict([5, 6, 7], [1, 2, 3])["verdict"] == "supported"
    assert stats.verdict([1, 2, 3], [5, 6, 7])["verdict"] == "contradicted"
    assert stats.verdict([1, 2, 3], [5, 6, 7], higher_is_better=False)["verdict"] == "supported"  # e.g. MAE
    assert stats.verdict([1, 5, 9], [4, 5, 6])["verdict"] == "not resolved at n = 3 vs 3"
    x, y = [0.9, 0.7, 0.8, 0.95], [0.6, 0.65, 0.7]
    v = stats.verdict(x, y)
    from scipy import stats as sps  # the interval, computed by scipy's Welch test

    ci = sps.ttest_ind(x, y, equal_var=False).confidence_interval(0.95)
    assert (v["diff"], v["low"], v["high"]) == pytest.approx((np.mean(x) - np.mean(y), ci.low, ci.high))
    assert stats.verdict([0.0, 0.0, 0.0], [1.0, 1.0, 1.0], higher_is_better=False)["verdict"] == "supported"  # no spread
    assert stats.verdict([1.0, 1.0, 1.0], [1.0, 1.0, 1.0])["verdict"] == "not resolved at n = 3 vs 3"


def test_a_paired_verdict_tests_the_differences_within_pairs():
    x, y = [1.0, 2.0, 3.0], [1.1, 2.2, 3.15]  # each pair from one seed: x lower by 0.1-0.2 in every pair
    assert stats.verdict(x, y, higher_is_better=False)["verdict"] == "not resolved at n = 3 vs 3"  # seeds' spread
    v = stats.paired_verdict(x, y, higher_is_better=False)
    assert v["verdict"] == "supported" and v["diff"] == pytest.approx(-0.15)
    assert v["low"] == pytest.approx(-0.15 - 4.302653 * np.std([-0.1, -0.2, -0.15], ddof=1) / np.sqrt(3))
    assert stats.paired_verdict([1.0, None, 3.0], y)["verdict"] == "not resolved at n = 2 pairs"  # incomplete pair left out


@pytest.mark.parametrize("n", [(3, 3), (5, 3)])
def test_a_claims_95_percent_interval_covers_the_true_difference_95_percent_of_the_time(n):
    """With no effect, a verdict other than "not resolved" is a false one. Over 3,000 simulated
    comparisons of normal runs (spreads 1 and 2) the percentile bootstrap the verdicts used
    before gave 22 % (3 vs 3) and 21 % (5 vs 3) of them; Welch's interval gives 4.4 % and 6.4 %."""
    rng = np.random.default_rng(0)
    verdicts = [stats.verdict(rng.normal(0, 1, n[0]), rng.normal(0, 2, n[1]))["verdict"] for _ in range(3000)]
    false = sum(v in ("supported", "contradicted") for v in verdicts) / len(verdicts)
    assert 0.02 <= false <= 0.075


def _entries(runs: dict[str, int], suite: str = "seed001") -> list:
    """Learners with ``runs[name]`` runs of 20 episodes each on ``suite``."""
    from drivelab.study.report import Entry

    rng = np.random.default_rng(0)
    out = []
    for name, n in runs.items():
        e = Entry(name, "es", name)
        for seed in range(n):
            eps = [{"mlhp": float(m), "distance": float(d)} for m, d in zip(rng.uniform(0.5, 1, 20), rng.uniform(100, 400, 20))]
            e.episodes.setdefault(suite, {})[seed] = eps
            e.results[seed] = {"steps": 10, "wall_s": 1.0, "eval": {suite: {"summary": {
                "mlhp_mean": float(np.mean([x["mlhp"] for x in eps])), "distance_mean": 1.0}}}}
        out.append(e)
    return out


def test_no_interval_from_fewer_than_three_runs_and_three_runs_give_the_direct_one():
    from drivelab.study.report import suite_tables

    tables = suite_tables(_entries({"one": 1, "two": 2, "three": 3, "four": 4}), "seed001")
    mlhp = tables["intervals"]["mlhp"]
    assert [r[0] for r in mlhp["rows"]] == ["three", "four"]
    assert [(t, len(v)) for t, v in mlhp["few"]] == [("one", 1), ("two", 2)]
    assert tables["poi_header"] == ["", "three", "four"] and len(tables["poi"]) == 2
    summary = {r[0]: r for r in tables["summary"]}
    assert summary["one"][2] == "n = 1" and "+-" not in summary["one"][3] and "+-" in summary["three"][3]
    # the three-run cell's IQM interval, computed directly: each run's IQM, a t interval over the 3
    scores = next(e for e in _entries({"one": 1, "two": 2, "three": 3}) if e.name == "three").scores("seed001", "mlhp")
    per_run = [stats.iqm(r) for r in scores]
    half = 4.302653 * np.std(per_run, ddof=1) / np.sqrt(3)  # t(0.975, 2 degrees of freedom)
    row = mlhp["rows"][0]
    assert row[1:4] == pytest.approx((np.mean(per_run), np.mean(per_run) - half, np.mean(per_run) + half))


# -- the plan --------------------------------------------------------------------------
def test_the_plan_resolves_references_and_orders_jobs(tmp_path):
    path = tiny_study(tmp_path, recordings={"demo": {"laps": 2}}, suites=["seed002-laps"], learners=[
        {"name": "dagger", "method": "dagger", "set": {"init": "{run:bc}"}},
        {"name": "bc", "method": "bc", "set": {"data": ["{recording:demo}"]}}])
    jobs = study.plan(study.read_study(path), tmp_path / "out")
    keys = [j.key for j in jobs]
    assert keys.index("recording/demo") < keys.index("run/bc/seed=0") < keys.index("run/dagger/seed=0")
    dagger = next(j for j in jobs if j.key == "run/dagger/seed=1")
    assert dagger.settings["init"] == str(tmp_path / "out" / "runs" / "bc" / "seed=1")
    assert dagger.settings["eval_suites"] == ["seed002-laps"] and dagger.needs == ["run/bc/seed=1"]
    es_job = study.plan(study.read_study(tiny_study(tmp_path)), tmp_path / "o2")[0]
    assert es_job.settings["budget_steps"] == 2000 and es_job.settings["eval_videos"] is True


@pytest.mark.parametrize("change, message", [
    ({"learners": [{"name": "a", "method": "nope"}]}, "unknown method 'nope'"),
    ({"learners": [{"name": "a", "method": "bc", "set": {"data": ["{recording:x}"]}}]}, "no recording named 'x'"),
    ({"learners": [{"name": "a", "method": "dagger", "set": {"init": "{run:a}"}}], "suites": ["seed002-laps"]},
     "in a cycle"),
    ({"learners": [{"name": "a", "method": "rs", "preset": "rays"}, {"name": "a", "method": "es", "preset": "rays"}]},
     "two learners are named 'a'"),
    ({"suites": ["no/such"]}, "unknown suite"),
    ({"tables": [{"title": "T", "learners": ["zz"], "columns": [{"key": "steps"}]}]}, "no learner named 'zz'"),
    ({"claims": [{"text": "C", "key": "steps", "better": ["es"], "worse": ["zz"]}]}, "no learner named 'zz'"),
    ({"tables": [{"title": "T", "learners": ["es"], "columns": [{"key": "steps"}], "paper": {"rs": [1.0]}}]},
     "paper: 'rs' is not a learner of this table"),
    ({"tables": [{"title": "T", "columns": [{"key": "steps"}], "paper": {"es": [1.0, 2.0]}}]},
     "paper.es: 2 values for 1 columns"),
    ({"seeds": [-1]}, "seed: Input should be greater than or equal to 0"),
    # reported on tracks a run selects on (the study's selection: the first 3 validation circuits)
    ({"selection": {"tracks": "circuit/val", "episodes": 3},
      "learners": [{"name": "es", "method": "es", "preset": "rays", "set": {"style": "circuit", "pop": 8}}]},
     "drives circuit tracks the run uses for selection: seeds 1000, 1001, 1002"),
    ({"learners": [{"name": "bc", "method": "bc", "set": {"data": ["{recording:demo}"]}}],
      "recordings": {"demo": {"tracks": "circuit/val"}}}, "tracks the run uses for train: seeds 1000"),
    ({"learners": [{"name": "a", "method": "rs", "preset": "rays", "set": {"pop": -1}}]}, "pop"),
    # offline.* is the test drives' metrics: without test_data every cell would be empty
    ({"learners": [{"name": "bc", "method": "bc", "set": {"data": ["{recording:demo}"]}}],
      "recordings": {"demo": {}}, "tables": [{"title": "T", "columns": [{"key": "offline.mae"}]}]},
     "offline.mae reads the test drives, and learner 'bc' has no test_data"),
])
def test_bad_study_files_are_named(tmp_path, change, message):
    path = tiny_study(tmp_path, **change)
    with pytest.raises(ConfigError, match=message):
        study.plan(study.read_study(path), tmp_path / "out")
    bad = cli("study", str(path), "--out", str(tmp_path / "out"), "--dry-run", check=False)
    assert bad.returncode == 2 and message.split("'")[0] in bad.stderr


def test_only_some_learners_run_with_the_recordings_they_need(tmp_path):
    path = tiny_study(tmp_path, recordings={"demo": {"tracks": "circuit/train"}},
                      learners=[{"name": "rs", "method": "rs", "preset": "rays", "set": TINY_ES},
                                {"name": "bc", "method": "bc", "set": {"data": ["{recording:demo}"]}}])
    jobs = study.plan(study.read_study(path), tmp_path / "out")
    assert [j.key for j in study.only(jobs, ["bc"])] == ["recording/demo", "run/bc/seed=0", "run/bc/seed=1"]
    assert [j.key for j in study.only(jobs, ["rs"])] == ["run/rs/seed=0", "run/rs/seed=1"]
    assert study.only(jobs, None) == jobs
    dry = json.loads(cli("study", str(path), "--out", str(tmp_path / "out"), "--dry-run", "--json",
                         "--only", "rs").stdout)
    assert [j["key"] for j in dry["jobs"]] == ["run/rs/seed=0", "run/rs/seed=1"]
    bad = cli("study", str(path), "--out", str(tmp_path / "out"), "--dry-run", "--only", "rs,ddqn", check=False)
    assert bad.returncode == 2 and "--only ddqn: not a learner of this study; it has: rs, bc" in bad.stderr
    empty = cli("study", str(path), "--out", str(tmp_path / "out"), "--only", ",", check=False)
    assert empty.returncode == 2 and "--only names no learner" in empty.stderr
    config = study.read_study(path).model_copy(update={"seeds": [0]})
    ran = study.run_study(config, tmp_path / "run", learners=["rs"])
    assert [j.key for j in ran if j.done] == ["run/rs/seed=0"]  # neither bc nor its recording


def test_the_report_says_how_far_an_unfinished_run_has_come(tmp_path):
    from drivelab.study.report import unfinished

    jobs = study.plan(study.read_study(tiny_study(tmp_path)), tmp_path / "out")
    started = jobs[1].out
    started.mkdir(parents=True)
    (started / "metrics.jsonl").write_text(json.dumps({"generation": 3, "steps": 1200}) + "\n")
    assert unfinished(jobs) == ["run/rs/seed=0", "run/rs/seed=1 (under way: 1,200 of 2,000 steps)",
                                "run/es/seed=0", "run/es/seed=1"]


# -- end to end ------------------------------------------------------------------------
PAPER_TABLE = {"title": "A paper's table", "suite": "circuit/val", "learners": ["es", "rs"],
               "columns": [{"key": "summary.mlhp_mean", "label": "MLHP", "format": "{:.1%}"},
                           {"key": "steps", "format": "{:,.0f}"}],
               "paper": {"rs": [0.5, None]}, "paper_source": "its Table 9"}


def test_a_study_runs_resumes_after_a_kill_and_reports(tmp_path):
    claim = {"text": "ES above random search", "suite": "circuit/val", "key": "summary.mlhp_mean",
             "better": ["es"], "worse": ["rs"], "format": "{:.1%}"}
    path, out = tiny_study(tmp_path, tables=[PAPER_TABLE], claims=[claim]), tmp_path / "study"
    plan = json.loads(cli("study", str(path), "--out", str(out), "--dry-run", "--json").stdout)
    assert [j["key"] for j in plan["jobs"]] == ["run/rs/seed=0", "run/rs/seed=1", "run/es/seed=0", "run/es/seed=1"]
    assert plan["estimate_s"] > 0
    # interrupt the study once its first run has finished
    proc = subprocess.Popen([sys.executable, "-m", "drivelab.cli", "study", str(path), "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, cwd=ROOT, start_new_session=True)
    first = out / "runs" / "rs" / "seed=0" / "result.json"
    deadline = time.time() + 300
    while not first.is_file() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert first.is_file(), proc.stderr.read().decode()[-2000:]
    stamp = first.stat().st_mtime_ns
    done = cli("study", str(path), "--out", str(out), "--json")
    assert first.stat().st_mtime_ns == stamp  # a finished run is never run again
    assert "1 of 4 jobs already done" in done.stderr or "2 of 4 jobs already done" in done.stderr
    report = json.loads(done.stdout)
    assert Path(report["report"]).is_file() and Path(report["markdown"]).is_file()
    md = Path(report["markdown"]).read_text()
    assert "| rs (rays) |" in md and "| es (rays) |" in md and "IQM and mean of MLHP" in md
    # the same numbers as the runs' own results
    means = [json.loads((out / "runs" / "rs" / f"seed={s}" / "result.json").read_text())
             ["eval"]["circuit/val"]["summary"]["mlhp_mean"] for s in (0, 1)]
    runs = f"{means[0]:.1%}, {means[1]:.1%}"  # two runs: their values, no spread, no interval
    assert runs in md and not re.search(r"\[[-\d.]+%?, [-\d.]+%?\]", md)
    assert "n = 2: no interval" in md and "Probability that" not in md
    assert "Selection: every learner: 2 episode(s) of 100 steps on circuit/train, reward cte, each generation." in md
    paper = md.split("## A paper's table")[1].split("##")[0]
    assert paper.index("es (rays)") < paper.index("rs (rays)")  # the table's row order
    assert f"| rs (rays) | {runs} |" in paper and "| n = 2 |" in paper
    assert "Against the paper (its Table 9)" in paper and f"| rs (rays) | MLHP | 50.0% | {runs} (n = 2) |" in paper
    claims = md.split("## Claims")[1].split("##")[0]
    assert "| es (rays) vs rs (rays) |" in claims and "not resolved at n = 2 vs 2" in claims
    assert list((out / "runs" / "rs" / "seed=0" / "eval" / "circuit_val").glob("track_*.png"))  # eval_pictures' default
    html = Path(report["report"]).read_text()
    assert "<video" in html and "data:image/png;base64" in html
    assert "Against the paper (its Table 9)" in html and "<td>50.0%</td>" in html
    assert not re.search(r'(src|href)="https?://', html)  # nothing to fetch: it opens offline
    # the report opens in a browser: every image and video loads, no console error
    if find_chromium() is None:
        pytest.skip("Chromium is not installed (apt-get install chromium): the browser check of report.html "
                    "did not run")
    page = open_page(Path(report["report"]))
    assert page["images"] and all(i["ok"] for i in page["images"]), page["images"]
    assert len(page["videos"]) == 4 and all(v["ok"] for v in page["videos"]), page["videos"]
    assert page["errors"] == []


@pytest.mark.parametrize("path", sorted((ROOT / "configs" / "studies").glob("*.yaml")), ids=lambda p: p.name)
def test_every_shipped_study_file_makes_a_plan(path, tmp_path):
    jobs = study.plan(study.read_study(path), tmp_path / "out")
    assert jobs and all(j.estimate_s > 0 for j in jobs)


def test_shipped_files_are_found_by_name_and_an_unknown_name_lists_them(tmp_path, monkeypatch):
    from drivelab import learn

    assert study.read_study("quick") == study.read_study(ROOT / "configs" / "studies" / "quick.yaml")
    monkeypatch.chdir(tmp_path)  # away from the checkout, as an installed wheel is
    assert study.read_study("configs/studies/seed003.yaml").name == "seed003"
    assert learn.make_config("es", file="seed001_es").pop == 32
    with pytest.raises(learn.ConfigError, match=r"qiuck: no such study file.*shipped: quick, seed000"):
        study.read_study("qiuck")
    with pytest.raises(learn.ConfigError, match="no such experiment file"):
        learn.make_config("es", file="nope.yaml")


def test_estimates_grow_with_the_data_and_the_model(tmp_path):
    def estimate(laps: int, model: str) -> float:
        path = tiny_study(tmp_path, recordings={"demo": {"laps": laps}},
                          learners=[{"name": "bc", "method": "bc", "set": {"data": ["{recording:demo}"],
                                                                           "model": model}}])
        return next(j.estimate_s for j in study.plan(study.read_study(path), tmp_path / "out") if j.kind == "run")

    assert estimate(2, "pilotnet") < estimate(8, "pilotnet") < estimate(8, "densenet_bc")


def test_paper_tables_count_the_runs_that_have_a_value(tmp_path):
    from drivelab.study.report import Entry, paper_tables

    path = tiny_study(tmp_path, tables=[{"title": "laps", "columns": [{"key": "first_lap", "format": "{:.1f}"}]}])
    s = study.read_study(path)

    def rows(es_results):
        entries = [Entry("rs", "rs", "RS", results={0: {"first_lap": 3}, 1: {"first_lap": 5}}),
                   Entry("es", "es", "ES", results=es_results)]
        return {r[0]: r[1] for r in paper_tables(s, entries)[0]["rows"]}

    assert rows({0: {"first_lap": 4}, 1: {"first_lap": None}}) == {"RS": "3.0, 5.0", "ES": "4.0 (1 of 2)"}
    assert rows({0: {}, 1: {}})["ES"] == "- (0 of 2)"  # no run has it (never lapped): still counted


def test_a_table_sets_the_papers_values_beside_the_runs_with_the_interval_of_their_mean(tmp_path):
    from scipy import stats as sps

    from drivelab.study.report import Entry, markdown, paper_tables

    columns = [{"key": "summary.mlhp_mean", "label": "Avg MLHP", "format": "{:.1%}"},
               {"key": "summary.eval_mean", "label": "Avg Eval", "format": "{:.1f}"}]
    path = tiny_study(tmp_path, tables=[{"title": "T1", "suite": "circuit/val", "columns": columns,
                                         "paper_source": "the paper's Table 1",
                                         "paper": {"es": [0.99, 100.0], "rs": [0.80, None]}}])
    s = study.read_study(path)

    def runs(pairs):
        return {k: {"eval": {"circuit/val": {"summary": {"mlhp_mean": m, "eval_mean": e}}}}
                for k, (m, e) in enumerate(pairs)}

    es = [(0.80, 90.0), (0.85, 120.0), (0.90, 150.0)]
    entries = [Entry("es", "es", "ES", results=runs(es)), Entry("rs", "rs", "RS", results=runs([(0.7, 5.0)]))]
    table = paper_tables(s, entries)[0]
    rows = {(r[0], r[1]): r[2:] for r in table["against"]}
    assert set(rows) == {("ES", "Avg MLHP"), ("ES", "Avg Eval"), ("RS", "Avg MLHP")}  # no paper value, no row
    low, high = sps.ttest_1samp([90.0, 120.0, 150.0], 0.0).confidence_interval(0.95)
    assert rows["ES", "Avg Eval"] == ["100.0", "120.0 +- 30.0", f"20.0 [{low - 100:.1f}, {high - 100:.1f}]",
                                      "inside the interval"]
    assert rows["ES", "Avg MLHP"][0] == "99.0%" and rows["ES", "Avg MLHP"][3] == "above the interval"
    assert rows["RS", "Avg MLHP"] == ["80.0%", "70.0% (n = 1)", "-10.0%", "n = 1: no interval"]
    higher = paper_tables(s.model_copy(update={"tables": [s.tables[0].model_copy(update={"paper": {"es": [0.5, None]}})]}),
                          entries)[0]["against"]
    assert higher[0][5] == "below the interval"
    context = {"study": s, "machine": {"drivelab": "x", "python": "3", "torch": "2", "cpus": 2, "gpu": "none",
                                       "generated": "now"},
               "selection": "none", "paper_tables": [table], "claims": [], "suites": [], "missing": []}
    assert "Against the paper (the paper's Table 1), point by point" in markdown(context)


def test_a_column_key_may_hold_dots_of_its_own():
    from drivelab.study.report import lookup

    result = {"offline": {"mae": 0.09, "acc_0.1": 0.64, "acc_0.05": 0.32},
              "eval": {"seed002-laps": {"summary": {"interventions_per_lap": 1.9}}}}
    assert lookup(result, "offline.acc_0.1", None) == 0.64 and lookup(result, "offline.acc_0.05", None) == 0.32
    assert lookup(result, "offline.mae", None) == 0.09 and lookup(result, "offline.acc_0.2", None) is None
    assert lookup(result, "summary.interventions_per_lap", "seed002-laps") == 1.9


def test_a_neat_runs_estimate_counts_its_training_tracks_and_held_out_drives():
    from drivelab import learn
    from drivelab.study.plan import StudyConfig, estimate_run

    plan = StudyConfig(name="n", suites=["seed003"], learners=[{"name": "neat", "method": "neat"}])
    one = estimate_run(learn.make_config("neat", generations=10), plan)
    four = estimate_run(learn.make_config("neat", generations=10, episodes=4), plan)
    thirty = estimate_run(learn.make_config("neat", generations=30, episodes=4), plan)
    # the population's episodes: 10 x 50 x 1,500 steps a track at 40,000 a second; each
    # generation's best also drives the 20 seed003 tracks (up to 3,000 steps each)
    assert four - one == pytest.approx(10 * 50 * 3 * 1_500 / 40_000)
    assert thirty - four == pytest.approx(20 * (50 * 4 * 1_500 + 20 * 3_000) / 40_000)


def test_a_bc_runs_estimate_counts_its_network_and_its_predicted_rows(tmp_path):
    from drivelab import learn
    from drivelab.study.plan import INFERENCE_PER_TRAINING, START_S, StudyConfig, _images_per_s, estimate_run

    plan = StudyConfig(name="b", suites=["circuit/val"], learners=[{"name": "bc", "method": "bc"}])
    rec = tmp_path / "rec"
    rec.mkdir()
    (rec / "driving_log.csv").write_text("header\n" + "row\n" * 1000)  # counted by its lines: 1,001
    common = dict(data=[str(rec)], cameras=["center"], epochs=1, eval_suites=[], eval_videos=False)
    plain = estimate_run(learn.make_config("bc", **common), plan)
    tested = estimate_run(learn.make_config("bc", **common, test_data=[str(rec)]), plan)
    # the kept epoch's test rows are predicted once, at the network's driving rate
    rate = min(600, INFERENCE_PER_TRAINING.get("pilotnet", 2.0) * _images_per_s("pilotnet", (66, 200)))
    assert tested - plain == pytest.approx(1001 / rate)
    vgg = estimate_run(learn.make_config("bc", **common, model="vgg"), plan)
    assert vgg - START_S > 4 * (plain - START_S)  # VGG trains at a fifth of PilotNet's rate (the seed000 runs)
