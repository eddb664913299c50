"""DAgger: schedules, control modes, the collection loop, aggregation, the baseline, resume."""

import json
import math

import numpy as np
import pytest
import torch

from drivelab import learn
from drivelab.data import read_udacity
from drivelab.learn import dagger
from drivelab.learn.rundir import RunDir, RunDirError

from conftest import cli, without_timings

TINY = dict(iteration_length=30, cars=2, keep_best=False, eval_suites=[], every=1,
            threads=1)  # one torch thread: fine-tuning sums that do not depend on the load


@pytest.fixture(scope="module")
def init_run(tmp_path_factory):
    """A small behavior-cloning run on two short drives of the expert (80x160 frames)."""
    from drivelab.data.record import record
    from drivelab.drivers import PurePursuit

    root = tmp_path_factory.mktemp("dagger_init")
    record(PurePursuit("continuous"), root / "rec", style="circuit", laps=2, camera_shape=(80, 160), max_steps=60,
           seed=2)
    learn.run(learn.make_config("bc", data=[str(root / "rec")], epochs=1, cameras=["center"], eval_suites=[]),
              root / "bc")
    return root


def test_schedules_start_with_the_expert_and_follow_their_formula():
    exp = dagger.betas(learn.make_config("dagger", init="x", iterations=12, decay=-0.08))
    assert exp[0] == 1.0 and exp[11] == pytest.approx(math.exp(-0.88))
    lin = dagger.betas(learn.make_config("dagger", init="x", iterations=4, schedule="linear"))
    assert lin == [1.0, 0.75, 0.5, 0.25]
    assert dagger.betas(learn.make_config("dagger", init="x", iterations=3, schedule="constant", beta=0.3)) == [0.3] * 3
    assert learn.METHODS["dagger"].default_sweep(None, "decay") == [-0.02, -0.05, -0.08]
    with pytest.raises(ValueError, match="no default values for lr .it has iterations, decay, iteration_length"):
        learn.METHODS["dagger"].default_sweep(None, "lr")


def test_control_modes_mix_learner_and_expert_as_seed_002_describes():
    mine, theirs = (np.array([0.5]), np.array([0.2])), (np.array([-0.5]), np.array([0.8]))
    assert dagger.executed_controls("model_drives", 0.5, mine, theirs) == mine
    assert dagger.executed_controls("model_steers", 0.5, mine, theirs) == (mine[0], theirs[1])
    assert dagger.executed_controls("expert", 0.5, mine, theirs) == theirs
    s, t = dagger.executed_controls("shared", 0.25, mine, theirs)
    assert s[0] == pytest.approx(0.25 * 0.5 - 0.75 * 0.5) and t[0] == pytest.approx(0.25 * 0.2 + 0.75 * 0.8)


def test_bad_settings_and_inits_are_named(tmp_path):
    with pytest.raises(learn.ConfigError, match="give data"):
        learn.make_config("dagger", init="x", baseline="incremental")
    with pytest.raises(learn.ConfigError, match="decay"):
        learn.make_config("dagger", init="x", decay=0.1)
    with pytest.raises(RunDirError, match="not a finished behavior-cloning run"):
        learn.run(learn.make_config("dagger", init=str(tmp_path / "nothing"), **TINY), tmp_path / "out")
    assert not (tmp_path / "out").exists()  # nothing was started


def test_collection_labels_every_state_with_the_expert_and_mixes_by_beta(init_run, tmp_path):
    from drivelab.drivers.saved import load_driver

    config = learn.make_config("dagger", init=str(init_run / "bc"), expert="pure-pursuit", realism="none", **TINY)
    runs = {}
    for beta in (1.0, 0.5):
        for name in ("a", "b"):  # two learners: the init and one with other weights
            drv = load_driver(init_run / "bc")
            if name == "b":
                torch.manual_seed(5)
                for p in drv.model.parameters():
                    p.data.normal_(0, 0.3)
            out = tmp_path / f"{beta}_{name}"
            numbers = dagger.collect(config, drv, iteration=1, beta=beta, out=out)
            runs[beta, name] = (numbers, read_udacity(out))
    for key, (numbers, log) in runs.items():
        assert numbers["states"] == len(log) == 30
        assert json.loads((tmp_path / f"{key[0]}_{key[1]}" / "drivelab.json").read_text())["beta"] == key[0]
    assert runs[1.0, "a"][0]["expert_share"] == 1.0
    # with beta 1 the learner never acts: the same states, the same labels, whatever its weights
    np.testing.assert_array_equal(runs[1.0, "a"][1].steering, runs[1.0, "b"][1].steering)
    assert 0.3 < runs[0.5, "a"][0]["expert_share"] < 0.7
    # with beta 0.5 the learner's actions move the car, so the states (and the expert's labels) differ
    assert not np.array_equal(runs[0.5, "a"][1].steering, runs[0.5, "b"][1].steering)


def test_gated_takeover_labels_only_the_experts_turns(init_run, tmp_path):
    from drivelab.drivers.saved import load_driver

    drv = load_driver(init_run / "bc")
    torch.manual_seed(1)
    for p in drv.model.parameters():  # a learner that steers hard: it leaves the lane, the expert takes over
        p.data.normal_(0, 0.5)
    config = learn.make_config("dagger", init=str(init_run / "bc"), expert="pure-pursuit", takeover="gated",
                               gate_cte=0.5, realism="none", **TINY)
    numbers = dagger.collect(config, drv, iteration=0, beta=1.0, out=tmp_path / "gated")
    assert numbers["takeovers"] >= 1 and numbers["states"] == 30
    assert numbers["expert_share"] < 1.0  # the learner drove between takeovers, and those steps are not stored
    assert numbers["steps"] * config.cars > numbers["states"]


def test_dagger_run_aggregates_fine_tunes_and_resumes_as_if_never_stopped(init_run, tmp_path):
    kw = dict(init=str(init_run / "bc"), expert="pure-pursuit", decay=-0.5, seed=4, **TINY)
    whole = learn.run(learn.make_config("dagger", iterations=2, **kw), tmp_path / "whole")
    learn.run(learn.make_config("dagger", iterations=1, **kw), tmp_path / "parts")
    (tmp_path / "parts" / "data" / "iter_01").mkdir(parents=True)  # debris of an interrupted iteration
    (tmp_path / "parts" / "data" / "iter_01" / "junk").write_text("x")
    parts = learn.run(learn.make_config("dagger", resume_from=tmp_path / "parts", iterations=2), tmp_path / "parts",
                      resume=True)
    for run in (whole, parts):
        assert [len(read_udacity(run.out / "data" / f"iter_{i:02d}")) for i in range(2)] == [30, 30]
        assert run.result["betas"] == [1.0, round(math.exp(-0.5), 4)]
    a, b = RunDir(tmp_path / "whole").metrics(), RunDir(tmp_path / "parts").metrics()
    assert without_timings(a) == without_timings(b) and [r["iteration"] for r in a] == [0, 1, 2]
    init_rows = len(read_udacity(init_run / "rec"))
    assert a[1]["aggregate_rows"] == init_rows + 30 and a[2]["aggregate_rows"] == init_rows + 60
    wa, wb = whole.driver.state(), parts.driver.state()
    assert all(torch.equal(wa[k], wb[k]) for k in wa)
    # the weights moved: the policy was fine-tuned on the aggregate
    from drivelab.drivers.saved import load_driver
    w0 = load_driver(init_run / "bc").state()
    assert any(not torch.equal(w0[k], wa[k]) for k in wa)
    assert (tmp_path / "whole" / "learning_curve.png").stat().st_size > 0


def test_incremental_baseline_draws_static_frames_in_order_and_says_when_they_run_out(init_run, tmp_path):
    rec = str(init_run / "rec")  # the static recording: 2 drives of 60 steps
    config = learn.make_config("dagger", init=str(init_run / "bc"), baseline="incremental", data=rec,
                               iterations=2, **{**TINY, "iteration_length": 25})
    result = learn.run(config, tmp_path / "base").result
    rows = RunDir(tmp_path / "base").metrics()
    init_rows = len(read_udacity(rec))
    assert [r["aggregate_rows"] for r in rows[1:]] == [init_rows + 25, init_rows + 50]
    assert not (tmp_path / "base" / "data").exists() and result["collection_interventions"] == [None, None]
    assert result["betas"] is None and result["decay"] is None  # no beta applies to the baseline
    assert all(r["beta"] is None for r in rows)  # nor to its rows
    too_long = learn.make_config("dagger", init=str(init_run / "bc"), baseline="incremental", data=rec,
                                 iterations=1, **{**TINY, "iteration_length": 500})
    with pytest.raises(ValueError, match=r"rec: the incremental baseline needs 500 rows"):
        learn.run(too_long, tmp_path / "short")
    short_later = learn.make_config("dagger", init=str(init_run / "bc"), baseline="incremental", data=rec,
                                    iterations=5, **{**TINY, "iteration_length": 30})  # 150 rows of 120
    with pytest.raises(ValueError, match=r"needs 150 rows \(5 iterations of 30\)"):
        learn.run(short_later, tmp_path / "short_later")
    assert not (tmp_path / "short_later").exists()  # refused before the first iteration, nothing written


def test_the_baseline_takes_the_static_recording_drive_by_drive(init_run, tmp_path):
    """A recording of two cars side by side interleaves their rows; the baseline's first
    iteration is the first drive's first m rows in time order, as a sequential recording's
    would be ("recorded": the file's first m rows, both drives' first seconds)."""
    rec = str(init_run / "rec")
    log = read_udacity(rec)
    assert set(log.episode[:4]) == {0, 1}  # interleaved in the file
    taken = {}
    for order in ("drive", "recorded"):
        config = learn.make_config("dagger", init=str(init_run / "bc"), baseline="incremental", data=rec,
                                   static_order=order, include_init_data=False, **{**TINY, "iteration_length": 25})
        _, dirs, rows = dagger.aggregate(config, [], RunDir(tmp_path / order), 1)
        assert dirs == [rec] and len(rows) == 50
        taken[order] = rows
    drive = taken["drive"]
    first = log.episode[drive[0]]
    assert (log.episode[drive] == first).all() and (np.diff(log.frame[drive]) == 1).all()
    assert log.frame[drive[0]] == log.frame[log.episode == first].min()
    assert list(taken["recorded"]) == list(range(50))
    # several static recordings are taken one after another, each drive by drive
    config = learn.make_config("dagger", init=str(init_run / "bc"), baseline="incremental", data=[rec, rec],
                               include_init_data=False, **{**TINY, "iteration_length": 25})
    logs, dirs, rows = dagger.aggregate(config, [], RunDir(tmp_path / "two"), 4)  # 125 rows: 5 of the second
    n = len(logs[0])
    assert dirs == [rec, rec] and n == 120 and len(rows) == 125
    assert sorted(rows[:n]) == list(range(n)) and (log.episode[rows[n:] - n] == first).all()
    with pytest.raises(ValueError, match=r"the incremental baseline needs 250 rows .* recordings have 240"):
        dagger.aggregate(config, [], RunDir(tmp_path / "two"), 9)


def test_the_last_iterations_policy_is_kept_beside_the_best_where_they_differ(init_run, tmp_path):
    from drivelab.drivers.saved import load_driver

    learner = load_driver(init_run / "bc")
    run_dir = RunDir(tmp_path / "run")
    run_dir.path.mkdir()
    dagger.keep_last(run_dir, learner, best_iteration=1, last_iteration=4)  # the thesis's model: the 4th
    saved = load_driver(tmp_path / "run" / "last_driver.pt").state()
    assert all(torch.equal(saved[k], v) for k, v in learner.state().items())
    dagger.keep_last(run_dir, learner, best_iteration=8, last_iteration=8)  # resumed to 8: the last is the kept
    assert not (tmp_path / "run" / "last_driver.pt").exists()
    # a run without validation keeps its last iteration: no second driver file
    run = learn.run(learn.make_config("dagger", init=str(init_run / "bc"), expert="pure-pursuit", iterations=1,
                                      seed=1, **TINY), tmp_path / "plain")
    assert run.result["last_driver"] is False and not (tmp_path / "plain" / "last_driver.pt").exists()


def test_cli_grid_sweeps_make_nested_runs(init_run, tmp_path):
    proc = cli("train", "dagger", "--init", str(init_run / "bc"), "--expert", "pure-pursuit", "--realism", "none",
               "--iterations", "1", "--sweep", "decay=-0.1,-0.2", "--sweep", "iteration_length=10",
               "--set", "keep_best=false", "--set", "cars=1", "--set", "every=1", "--eval-suite", "",
               "--out", str(tmp_path / "grid"), "--json")
    runs = json.loads(proc.stdout)["sweep"]
    assert [r["out"] for r in runs] == [str(tmp_path / "grid" / "decay=-0.1" / "iteration_length=10"),
                                        str(tmp_path / "grid" / "decay=-0.2" / "iteration_length=10")]
    assert all(r["states"] == 10 for r in runs)


def test_human_takeover_key(monkeypatch):
    pygame = pytest.importorskip("pygame")
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    monkeypatch.setenv("SDL_AUDIODRIVER", "dummy")
    from drivelab.drivers.human import HumanDriver

    human = HumanDriver(joystick=False, realtime=False)
    human.reset(1)
    human.act(None)
    assert not human.takeover
    pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_SPACE))
    human.act(None)
    assert human.takeover
    pygame.event.post(pygame.event.Event(pygame.KEYUP, key=pygame.K_SPACE))
    human.act(None)
    assert not human.takeover
