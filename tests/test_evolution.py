"""ES, GA, random search and CMA-ES: learning, determinism, resume, presets and the CLI."""

import json
import pickle

import numpy as np
import pytest

from drivelab.drivers.saved import load_driver
from drivelab.learn.es import Adam
from drivelab.learn.evolution import EvolutionConfig, preset_config, ranks_centered, run, sweep_values
from drivelab.learn.rundir import RunDir, RunDirError
from tests.conftest import cli

FAST = dict(pop=16, episode_steps=300, val_steps=300, val_episodes=2)


def fast_config(method, budget=60_000, **kw):
    return preset_config("rays", method, budget_steps=budget, **{**FAST, **kw})


@pytest.mark.parametrize("method", ["es", "ga", "rs", "cmaes"])
def test_each_method_improves_on_its_first_generation(method, tmp_path):
    result = run(fast_config(method, budget=120_000), tmp_path / method)
    rows = result.run_dir.metrics()
    assert len(rows) == result.generations >= 3
    assert result.steps >= 120_000 and rows[-1]["steps"] == result.steps
    assert rows[-1]["val_best"] > rows[0]["val"], [r["val"] for r in rows]
    assert result.best_val == max(r["val"] for r in rows)


def test_same_seed_same_run_other_seed_other_run(tmp_path):
    a = run(fast_config("ga"), tmp_path / "a")
    b = run(fast_config("ga"), tmp_path / "b")
    c = run(fast_config("ga", seed=1), tmp_path / "c")
    strip = lambda rows: [{k: v for k, v in r.items() if k not in ("elapsed_s", "steps_per_s")} for r in rows]  # noqa: E731
    assert strip(a.run_dir.metrics()) == strip(b.run_dir.metrics())
    assert np.array_equal(a.best_theta, b.best_theta)
    assert strip(a.run_dir.metrics()) != strip(c.run_dir.metrics())


@pytest.mark.parametrize("method", ["es", "ga", "cmaes"])
def test_resume_ends_like_the_uninterrupted_run(method, tmp_path):
    whole = run(fast_config(method, budget=80_000), tmp_path / "whole")
    run(fast_config(method, budget=30_000), tmp_path / "split")
    # kill after the checkpoint: a stray metrics row the resume must drop
    RunDir(tmp_path / "split").log({"generation": 999, "steps": 0})
    resumed = run(fast_config(method, budget=80_000), tmp_path / "split", resume=True)
    assert resumed.generations == whole.generations and resumed.steps == whole.steps
    assert resumed.best_val == whole.best_val
    assert np.array_equal(resumed.best_theta, whole.best_theta)
    gens = [r["generation"] for r in resumed.run_dir.metrics()]
    assert gens == list(range(1, whole.generations + 1))


def test_run_directory_layout_and_refusals(tmp_path):
    out = tmp_path / "run"
    run(fast_config("rs", budget=10_000), out)
    assert (out / "config.yaml").is_file() and (out / "checkpoints" / "last.pkl").is_file()
    saved = RunDir(out).read_config()
    assert saved["method"] == "rs" and len(saved["policy"]["model"]["norm"][0]) == 16  # measured input norm
    with pytest.raises(RunDirError, match="already holds a run"):
        run(fast_config("rs", budget=10_000), out)
    with pytest.raises(RunDirError, match="nothing to resume"):
        run(fast_config("rs", budget=10_000), tmp_path / "empty", resume=True)
    with pytest.raises(RunDirError, match="not es"):
        run(fast_config("es", budget=20_000), out, resume=True)


def test_config_errors_name_the_field():
    with pytest.raises(ValueError, match="pop must be even"):
        fast_config("es", pop=15)
    with pytest.raises(ValueError, match="budget"):
        EvolutionConfig(method="ga", preset="rays", policy={"model": {"name": "mlp", "sizes": [16, 1]}})
    with pytest.raises(ValueError, match="extra_forbidden|Extra inputs"):
        fast_config("ga", sigmaa=0.1)
    with pytest.raises(ValueError, match="unknown preset 'atari'"):
        preset_config("atari", "es", budget_steps=1)
    assert sweep_values("sigma=0.1,0.2", "rays", "es") == [0.1, 0.2]
    assert len(sweep_values("sigma", "seed001", "ga")) == 3
    with pytest.raises(ValueError, match="only sigma"):
        sweep_values("lr=1", "rays", "es")


def test_ga_carries_its_elite_unmodified(tmp_path):
    from drivelab.learn.ga import GA
    from drivelab.parallel import FlatParams

    result = run(fast_config("ga", budget=30_000), tmp_path / "ga")
    state = pickle.loads((tmp_path / "ga" / "checkpoints" / "last.pkl").read_bytes())["strategy"]
    config = result.config
    ga = GA(config, FlatParams(config.policy.model))
    ga.load_state(state)
    genomes, _ = ga.ask(result.generations + 1)
    assert genomes[-1] == ga.elite and len(genomes) == config.pop
    from drivelab.parallel import Genome

    parents = set(ga.parents)
    for child in genomes[:-1]:  # each child: one parent, one more mutation of scale sigma
        assert Genome(child.init_seed, child.base, child.mutations[:-1]) in parents
        assert child.mutations[-1][1] == config.sigma


def test_cmaes_goes_diagonal_for_the_seed001_cnn():
    from drivelab.learn.cmaes import CMAES
    from drivelab.parallel import FlatParams

    config = preset_config("seed001", "cmaes", budget_steps=1, pop=4)
    strategy = CMAES(config, FlatParams(config.policy.model))
    genomes, vectors = strategy.ask(1)
    assert vectors.shape == (4, 1_263_791) and strategy.es.opts["CMA_diagonal"] is True


def test_centered_ranks_and_adam():
    r = ranks_centered(np.array([3.0, -np.inf, 10.0, 0.0]))
    assert np.allclose(r, [1 / 6, -0.5, 0.5, -1 / 6])
    adam = Adam(3, lr=0.1)
    step = adam.step(np.array([1.0, -2.0, 0.0], np.float32))
    assert np.allclose(step, [-0.1, 0.1, 0.0], atol=1e-6)  # the first Adam step is lr * sign


def test_cli_trains_saves_and_evaluates(tmp_path):
    out = tmp_path / "es"
    proc = cli("train", "es", "--preset", "rays", "--budget-steps", "40000", "--pop", "16", "--out", str(out),
               "--eval-suite", "road/val,seed001", "--json")
    data = json.loads(proc.stdout)
    assert data["method"] == "es" and data["steps"] >= 40_000 and set(data["eval"]) == {"road/val", "seed001"}
    assert data["eval"]["seed001"]["mlhp_mean"] is not None
    assert (out / "learning_curve.png").stat().st_size > 0
    assert (out / "eval" / "road_val" / "results.json").is_file()
    drv = load_driver(out)  # the saved driver rebuilds its network, input norm included
    obs = {"rays": np.full((2, 12), 0.1, np.float32), "proprio": np.zeros((2, 4), np.float32)}
    assert drv.act(obs).shape == (2, 1)
    ev = cli("eval", str(out / "driver.pt"), "--suite", "road/val", "--json")
    assert json.loads(ev.stdout)["n_episodes"] == 20
    again = cli("train", "es", "--preset", "rays", "--budget-steps", "40000", "--out", str(out), check=False)
    assert again.returncode == 2 and "already holds a run" in again.stderr
    more = cli("train", "es", "--out", str(out), "--resume", "--budget-steps", "60000", "--eval-suite", "road/val",
               "--json")
    assert json.loads(more.stdout)["steps"] >= 60_000
    wrong = cli("train", "es", "--preset", "rays", "--budget-steps", "10", "--eval-suite", "road/tset",
                "--out", str(tmp_path / "y"), check=False)
    assert wrong.returncode == 2 and "unknown suite 'road/tset'" in wrong.stderr
    bad = cli("train", "es", "--preset", "rays", "--pop", "15", "--budget-steps", "10", "--out", str(tmp_path / "x"),
              check=False)
    assert bad.returncode == 2 and "pop must be even" in bad.stderr


def test_cli_sweep_runs_one_directory_per_sigma(tmp_path):
    proc = cli("train", "rs", "--preset", "rays", "--sweep", "sigma=0,0.5", "--budget-steps", "4000", "--pop", "8",
               "--eval-suite", "road/val", "--out", str(tmp_path / "sweep"), "--json")
    runs = json.loads(proc.stdout)["sweep"]
    assert [r["sigma"] for r in runs] == [0.0, 0.5]
    for name in ("sigma=0", "sigma=0.5"):
        assert (tmp_path / "sweep" / name / "driver.pt").is_file()
    assert RunDir(tmp_path / "sweep" / "sigma=0.5").read_config()["sigma"] == 0.5


def test_plain_es_of_seed001_learns_too(tmp_path):
    result = run(fast_config("es", budget=100_000, es_variant="plain", lr=0.05, pop=15), tmp_path / "plain")
    rows = result.run_dir.metrics()
    assert rows[-1]["val_best"] > rows[0]["val"], [r["val"] for r in rows]
