"""ES, GA, random search and CMA-ES: learning, determinism, resume, presets and the CLI."""

import json

import numpy as np
import pytest

from drivelab import learn
from drivelab.drivers.saved import load_driver
from drivelab.learn import ConfigError, RunDir, RunDirError
from drivelab.learn.es import Adam
from drivelab.learn.evolution import ranks_centered
from tests.conftest import cli, without_timings

FAST = dict(pop=16, episode_steps=300, selection={"steps": 300, "episodes": 2}, eval_suites=[],
            eval_pictures=False)  # the track pictures have their own tests (test_evaluate)


def fast_config(method, budget=60_000, **kw):
    return learn.make_config(method, preset="rays", budget_steps=budget, **{**FAST, **kw})


def run(config, out, resume=False):
    return learn.run(config, out, resume=resume)


def rows_of(result):
    return RunDir(result.out).metrics()


def best_theta(result):
    return np.concatenate([v.detach().numpy().ravel() for v in result.driver.model.parameters()])


# random search by default only in the shorter tests: its loop and resume are the others' (its
# strategy keeps no state), and its 120,000-step learning check is the longest of the four
SLOW_RS = pytest.param("rs", marks=pytest.mark.slow)


@pytest.mark.parametrize("method", ["es", "ga", SLOW_RS, "cmaes"])
def test_each_method_improves_on_its_first_generation(method, tmp_path):
    result = run(fast_config(method, budget=120_000), tmp_path / method)
    rows, r = rows_of(result), result.result
    assert len(rows) == r["generations"] >= 3
    assert r["steps"] >= 120_000 and rows[-1]["steps"] == r["steps"]
    assert rows[-1]["val_best"] > rows[0]["val"], [r["val"] for r in rows]
    assert r["best_val"] == max(row["val"] for row in rows)


def test_same_seed_same_run_other_seed_other_run(tmp_path):
    a = run(fast_config("ga", budget=15_000, eval_suites=["seed001"]), tmp_path / "a")
    b = run(fast_config("ga", budget=15_000, eval_suites=["seed001"]), tmp_path / "b")
    c = run(fast_config("ga", budget=15_000, seed=1), tmp_path / "c")
    assert without_timings(rows_of(a)) == without_timings(rows_of(b))
    assert np.array_equal(best_theta(a), best_theta(b))
    assert without_timings(rows_of(a)) != without_timings(rows_of(c))
    assert a.result["eval"] == b.result["eval"]


@pytest.mark.parametrize("method", ["es", "ga", SLOW_RS, "cmaes"])
def test_resume_ends_like_the_uninterrupted_run(method, tmp_path):
    whole = run(fast_config(method, budget=40_000), tmp_path / "whole")
    run(fast_config(method, budget=15_000), tmp_path / "split")
    # killed after the checkpoint: a stray metrics row and a torn last line the resume must drop
    RunDir(tmp_path / "split").log({"generation": 999, "steps": 0})
    with (tmp_path / "split" / "metrics.jsonl").open("a") as f:
        f.write('{"generation": 1000, "ste')
    resumed = run(fast_config(method, budget=40_000), tmp_path / "split", resume=True)
    for key in ("generations", "steps", "best_val", "eval"):
        assert resumed.result[key] == whole.result[key], key
    assert np.array_equal(best_theta(resumed), best_theta(whole))
    gens = [r["generation"] for r in rows_of(resumed)]
    assert gens == list(range(1, whole.result["generations"] + 1))


@pytest.mark.parametrize("method,change,named", [
    ("es", {"es": {"lr": 0.5}}, "es.lr"), ("ga", {"ga": {"truncation": 4}}, "ga.truncation"),
    ("rs", {"pop": 8}, "pop"), ("cmaes", {"sigma": 0.3}, "sigma"), ("es", {"reward": "cte_delta"}, "reward")])
def test_resume_refuses_a_changed_setting_by_name(method, change, named, tmp_path):
    quick = dict(pop=12, episode_steps=150, selection={"steps": 150})
    run(fast_config(method, budget=4_000, **quick), tmp_path / "run")
    with pytest.raises(ConfigError, match=f"{named} was .* now"):
        run(fast_config(method, budget=8_000, **{**quick, **change}), tmp_path / "run", resume=True)
    # the budget, the suites and the compute settings may change
    more = run(fast_config(method, budget=8_000, eval_suites=[], threads=1, **quick), tmp_path / "run", resume=True)
    assert more.result["steps"] >= 8_000 and more.result["eval"] == {}


def test_run_directory_layout_and_refusals(tmp_path):
    out = tmp_path / "run"
    result = run(fast_config("rs", budget=10_000, eval_suites=["seed001"]), out)
    for name in ("config.yaml", "metrics.jsonl", "checkpoints/last.pkl", "driver.pt", "learning_curve.png",
                 "result.json", "eval/seed001/results.json"):
        assert (out / name).is_file(), name
    assert json.loads((out / "result.json").read_text()) == result.result
    assert not list((out / "eval" / "seed001").glob("track_*.png"))  # eval_pictures off: the numbers only
    entry = result.result["eval"]["seed001"]
    assert entry["suite_version"] == 1 and entry["n_episodes"] == 20 and len(entry["track_seeds"]) == 20
    saved = RunDir(out).read_config()
    assert saved["method"] == "rs" and "norm" not in saved["policy"]["model"]  # config.yaml holds the settings
    assert len(load_driver(out).model_spec["norm"][0]) == 16  # the driver holds the measured input norm
    with pytest.raises(RunDirError, match="already holds a run"):
        run(fast_config("rs", budget=10_000), out)
    with pytest.raises(RunDirError, match="nothing to resume"):
        run(fast_config("rs", budget=10_000), tmp_path / "empty", resume=True)
    with pytest.raises(RunDirError, match="not es"):
        run(fast_config("es", budget=20_000), out, resume=True)
    # a run that fails before its first checkpoint leaves nothing, so it can be started again
    with pytest.raises(ValueError, match="unknown model 'nope'"):  # a model name is checked with the config
        fast_config("rs", budget=10_000, policy={"model": {"name": "nope"}})
    with pytest.raises(ValueError, match="model 'mlp': bad arguments"):  # its arguments when it is built
        run(fast_config("rs", budget=10_000, policy={"model": {"name": "mlp", "nope": 1}}), tmp_path / "never")
    assert not (tmp_path / "never").exists()
    (tmp_path / "file").write_text("x")
    with pytest.raises(RunDirError, match="is a file"):
        run(fast_config("rs", budget=10_000), tmp_path / "file")


def test_config_errors_name_the_field():
    from drivelab.learn.ga import Config as GAConfig

    with pytest.raises(ConfigError, match="pop must be even"):
        fast_config("es", pop=15)
    with pytest.raises(ValueError, match="give a budget"):
        GAConfig(preset="rays", policy={"model": {"name": "mlp", "sizes": [16, 1]}})
    with pytest.raises(ConfigError, match="sigmaa: Extra inputs"):
        fast_config("ga", sigmaa=0.1)
    with pytest.raises(ConfigError, match="es.lrr: Extra inputs"):
        fast_config("es", es={"lrr": 0.1})
    with pytest.raises(ConfigError, match="ga: Extra inputs"):  # another method's section
        fast_config("es", ga={"truncation": 3})
    with pytest.raises(ConfigError, match="unknown preset 'atari'"):
        learn.make_config("es", preset="atari", budget_steps=1)
    with pytest.raises(ConfigError, match="unknown method 'neet'"):
        learn.make_config("neet")
    assert len(learn.METHODS["ga"].default_sweep("seed001", "sigma")) == 3


def test_every_experiment_file_in_configs_validates():
    import pathlib

    files = sorted(pathlib.Path(__file__).resolve().parents[1].glob("configs/*.yaml"))
    assert len(files) >= 4
    for path in files:
        method = learn.rundir.read_config_file(path).get("method", "bc")
        config = learn.make_config(method, file=path)
        assert config.method == method


def test_ga_carries_its_elite_unmodified(tmp_path):
    from drivelab.learn.ga import GA
    from drivelab.parallel import FlatParams

    result = run(fast_config("ga", budget=30_000), tmp_path / "ga")
    checkpoint = RunDir(tmp_path / "ga").load_checkpoint()
    config = result.config
    ga = GA(config, FlatParams(config.policy.spec(checkpoint["norm"]).model))
    state = checkpoint["strategy"]
    ga.load_state(state)
    genomes, _ = ga.ask(result.result["generations"] + 1)
    assert genomes[-1] == ga.elite and len(genomes) == config.pop
    from drivelab.parallel import Genome

    parents = set(ga.parents)
    for child in genomes[:-1]:  # each child: one parent, one more mutation of scale sigma
        assert Genome(child.init_seed, child.base, child.mutations[:-1]) in parents
        assert child.mutations[-1][1] == config.sigma


def test_cmaes_goes_diagonal_for_the_seed001_cnn():
    from drivelab.learn.cmaes import CMAES
    from drivelab.parallel import FlatParams

    config = learn.make_config("cmaes", preset="seed001", budget_steps=1, pop=4)
    strategy = CMAES(config, FlatParams(config.policy.model))
    genomes, vectors = strategy.ask(1)
    assert vectors.shape == (4, 1_263_791) and strategy.es.opts["CMA_diagonal"] is True


def test_cmaes_logs_the_step_size_it_adapts(tmp_path):
    rows = rows_of(run(fast_config("cmaes", budget=20_000), tmp_path / "cmaes"))
    assert rows[0]["sigma"] > 0 and rows[0]["std_mean"] > 0
    assert len({r["sigma"] for r in rows}) > 1  # adapted generation by generation, not the setting echoed
    es_rows = rows_of(run(fast_config("es", budget=5_000), tmp_path / "es"))
    assert "sigma" not in es_rows[0]  # ES's noise is fixed: the config says it


def test_centered_ranks_and_adam():
    r = ranks_centered(np.array([3.0, -np.inf, 10.0, 0.0]))
    assert np.allclose(r, [1 / 6, -0.5, 0.5, -1 / 6])
    assert np.allclose(ranks_centered(np.array([2.0, 1.0, 2.0, 2.0])), [1 / 6, -0.5, 1 / 6, 1 / 6])
    assert not ranks_centered(np.full(8, 29.0)).any()  # identical episodes: no direction to step in
    adam = Adam(3, lr=0.1)
    step = adam.step(np.array([1.0, -2.0, 0.0], np.float32))
    assert np.allclose(step, [-0.1, 0.1, 0.0], atol=1e-6)  # the first Adam step is lr * sign


@pytest.mark.slow  # about 2 min: the whole CLI path on two suites; test_learn_api runs the CLI by default
def test_cli_trains_saves_and_evaluates(tmp_path):
    out = tmp_path / "es"
    proc = cli("train", "es", "--preset", "rays", "--budget-steps", "20000", "--pop", "16", "--out", str(out),
               "--eval-suite", "seed001,circuit/val", "--json")
    data = json.loads(proc.stdout)
    assert data["method"] == "es" and data["steps"] >= 20_000 and set(data["eval"]) == {"seed001", "circuit/val"}
    assert data["eval"]["seed001"]["summary"]["mlhp_mean"] is not None
    assert json.loads((out / "result.json").read_text()) == data  # --json prints exactly result.json
    assert (out / "learning_curve.png").stat().st_size > 0
    assert (out / "eval" / "seed001" / "results.json").is_file()
    drv = load_driver(out)  # the saved driver rebuilds its network, input norm included
    obs = {"rays": np.full((2, 12), 0.1, np.float32), "proprio": np.zeros((2, 4), np.float32)}
    assert drv.act(obs).shape == (2, 1)
    ev = cli("eval", str(out / "driver.pt"), "--suite", "road/val", "--json")
    assert json.loads(ev.stdout)["n_episodes"] == 20
    drove = json.loads(cli("drive", str(out), "--steps", "200", "--json").stdout)  # a run directory as DRIVER
    assert drove["steps"] == 200 and drove["distance"] > 50
    rec = json.loads(cli("record", str(out / "driver.pt"), "--style", "road", "--track-seed", "2000", "--max-steps", "30",
                         "--height", "40", "--width", "80", "--out", str(tmp_path / "rec"), "--json").stdout)
    assert rec["rows"] == 30  # a trained driver's drive recorded as data
    again = cli("train", "es", "--preset", "rays", "--budget-steps", "40000", "--out", str(out), check=False)
    assert again.returncode == 2 and "already holds a run" in again.stderr
    more = cli("train", "es", "--out", str(out), "--resume", "--budget-steps", "30000", "--eval-suite", "",
               "--json")
    assert json.loads(more.stdout)["steps"] >= 30_000
    changed = cli("train", "es", "--out", str(out), "--resume", "--budget-steps", "70000", "--lr", "0.5", check=False)
    assert changed.returncode == 2 and "es.lr was 0.03, now 0.5" in changed.stderr
    other = cli("train", "ga", "--out", str(out), "--resume", "--budget-steps", "70000", check=False)
    assert other.returncode == 2 and "holds a es run, not ga" in other.stderr
    bc = cli("train", "bc", "--out", str(out), "--resume", "--epochs", "3", check=False)
    assert bc.returncode == 2 and "holds a es run, not bc" in bc.stderr and len(bc.stderr.splitlines()) == 1
    wrong = cli("train", "es", "--preset", "rays", "--budget-steps", "10", "--eval-suite", "road/tset",
                "--out", str(tmp_path / "y"), check=False)
    assert wrong.returncode == 2 and "unknown suite 'road/tset'" in wrong.stderr
    bad = cli("train", "es", "--preset", "rays", "--pop", "15", "--budget-steps", "10", "--out", str(tmp_path / "x"),
              check=False)
    assert bad.returncode == 2 and "pop must be even" in bad.stderr


@pytest.mark.slow  # a minute; sweeps are refused and planned by default in test_cli
def test_cli_sweep_runs_one_directory_per_sigma(tmp_path):
    proc = cli("train", "rs", "--preset", "rays", "--sweep", "sigma=0,0.5", "--budget-steps", "4000", "--pop", "8",
               "--eval-suite", "seed001", "--out", str(tmp_path / "sweep"), "--json")
    runs = json.loads(proc.stdout)["sweep"]
    assert [r["sigma"] for r in runs] == [0.0, 0.5]
    for name in ("sigma=0", "sigma=0.5"):
        assert (tmp_path / "sweep" / name / "driver.pt").is_file()
    assert RunDir(tmp_path / "sweep" / "sigma=0.5").read_config()["sigma"] == 0.5


def test_plain_es_of_seed001_learns_too(tmp_path):
    result = run(fast_config("es", budget=100_000, es={"variant": "plain", "lr": 0.05}, pop=15), tmp_path / "plain")
    rows = rows_of(result)
    assert rows[-1]["val_best"] > rows[0]["val"], [r["val"] for r in rows]
