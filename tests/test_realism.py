"""The rc realism profile, the human-like demonstrator and the seed 002 suites v2."""

import json

import numpy as np
import pytest

from drivelab.drivers.experts import HumanLike, PurePursuit
from drivelab.envs.drive import DriveCore, DriveEnv, DriveVectorEnv
from drivelab.envs.realism import PROFILES, get_profile
from drivelab.eval.evaluate import evaluate
from drivelab.eval.suites import LEGACY, SUITES, get_suite
from drivelab.sim import world as W

from tests.conftest import cli


def _rollout(steps=80, seed=3, **kw):
    env = DriveEnv(style="circuit", obs_mode=["camera", "state"], camera_shape=(32, 48), **kw)
    obs, _ = env.reset(seed=seed)
    frames, infos = [obs["camera"]], []
    for t in range(steps):
        obs, _, _, _, info = env.step(np.array([0.15 * np.sin(t / 9), 0.6], dtype=np.float32))
        frames.append(obs["camera"])
        infos.append(info)
    return np.stack(frames), infos


def test_none_is_the_default_and_rc_changes_what_the_car_sees_and_does():
    plain, plain_info = _rollout()
    none, none_info = _rollout(realism="none")
    assert np.array_equal(plain, none) and plain_info == none_info
    rc, rc_info = _rollout(realism="rc")
    assert not np.array_equal(plain[-1], rc[-1])
    assert rc_info[-1]["cte"] != plain_info[-1]["cte"]  # actuator noise moved the car
    with pytest.raises(ValueError, match="unknown realism 'toy'.*none, rc"):
        DriveEnv(style="circuit", realism="toy")


def test_rc_is_deterministic_per_seed_and_differs_between_seeds():
    a, ia = _rollout(realism="rc", seed=5)
    b, ib = _rollout(realism="rc", seed=5)
    c, ic = _rollout(realism="rc", seed=6)
    assert np.array_equal(a, b) and ia == ib
    assert not np.array_equal(a, c)


def test_rc_cars_of_a_vector_env_match_single_envs_seeded_seed_plus_i():
    kw = dict(style="circuit", obs_mode=["camera", "state"], camera_shape=(24, 32), realism="rc")
    n, seed, steps = 3, 11, 60
    venv = DriveVectorEnv(n, **kw)
    vobs, _ = venv.reset(seed=seed)
    acts = np.random.default_rng(0).uniform(-0.3, 1.0, size=(steps, n, 2)).astype(np.float32)
    hist = [vobs["camera"].copy()]
    for t in range(steps):
        vobs, *_ = venv.step(acts[t])
        hist.append(vobs["camera"].copy())
    for i in range(n):
        env = DriveEnv(**kw)
        obs, _ = env.reset(seed=seed + i)
        assert np.array_equal(obs["camera"], hist[0][i])
        for t in range(steps):
            obs, *_ = env.step(acts[t, i])
            assert np.array_equal(obs["camera"], hist[t + 1][i]), (i, t)


def test_latency_shows_the_observation_of_k_steps_ago():
    core = DriveCore(4, "circuit", obs_mode="state", action_mode="continuous", realism="rc")
    core.reset_cars(np.arange(4), [0, 1, 2, 3])
    lag = core.real.latency.copy()
    lo, hi = get_profile("rc").latency_steps
    assert ((lag >= lo) & (lag <= hi)).all()
    truth = [core._fresh()["state"]]
    seen = [core.observe()]
    for t in range(30):
        core.step(np.tile([0.1, 0.7], (4, 1)))
        truth.append(core._fresh()["state"])
        seen.append(core.observe())
    for i in range(4):
        for t in range(len(seen)):
            assert np.array_equal(seen[t][i], truth[max(0, t - lag[i])][i]), (i, t)


def test_rc_track_is_three_car_widths_and_a_stall_is_an_intervention():
    core = DriveCore(1, "circuit", obs_mode="state", action_mode="continuous", termination="intervene",
                     realism="rc")
    core.reset_cars(np.arange(1), [0])
    assert core.half_width[0] == pytest.approx(3 * core.vehicle.half_width)
    stall = get_profile("rc").stall_steps
    for _ in range(stall):  # no throttle: the car stays where it was put
        core.step(np.array([[0.0, 0.0]]))
    assert core.world.state[W.INTERVENTIONS, 0] == 1
    plain = DriveCore(1, "circuit", obs_mode="state", action_mode="continuous", termination="intervene")
    plain.reset_cars(np.arange(1), [0])
    for _ in range(stall):
        plain.step(np.array([[0.0, 0.0]]))
    assert plain.world.state[W.INTERVENTIONS, 0] == 0  # "none" has no stall rule


def test_start_offset_and_heading_options_perturb_the_start_pose():
    env = DriveEnv(style="circuit", obs_mode="state")
    _, info = env.reset(seed=0, options={"track_seed": 2000, "start_offset": 0.6, "start_heading": 0.05})
    assert info["cte"] == pytest.approx(0.6, abs=1e-3)  # the raster interpolates
    assert env.privileged()["heading_error"][0] == pytest.approx(0.05, abs=1e-3)  # + points right of the lane
    with pytest.raises(ValueError, match="start_offset"):
        env.reset(seed=0, options={"start_offset": [0.1, 0.2]})


def test_no_suite_repeats_an_episode():
    for suite in SUITES.values():
        keys = [tuple(sorted(e.to_dict().items())) for e in suite.episodes]
        assert len(set(keys)) == len(keys), suite.name


def test_seed002_suites_are_version_2_with_rc_and_version_1_stays_loadable():
    for name in ("seed002-laps", "seed002-endurance"):
        v2 = get_suite(name)
        assert v2.version == 2 and all(e.realism == "rc" and e.termination == "intervene" for e in v2.episodes)
        assert get_suite(f"{name}@2") is v2
        v1 = get_suite(f"{name}@1")
        assert v1.version == 1 and all(e.realism == "none" for e in v1.episodes)
    laps = get_suite("seed002-laps")
    assert laps.n_episodes == 25 and len(set(laps.track_seeds)) == 5
    assert len(LEGACY["seed002-laps@1"].episodes) == 25
    with pytest.raises(ValueError, match=r"older versions: seed002-laps@1"):
        get_suite("seed002-laps@7")


def test_a_deterministic_driver_gets_distinct_results_on_every_episode():
    result = evaluate(PurePursuit(), get_suite("seed002-laps"))
    rows = {(r["steps"], round(r["distance"], 9), round(r["mlhp"], 12)) for r in result.episodes}
    assert len(rows) == 25
    assert result.summary["interventions_per_lap"] <= 0.1  # the calibration's expert bound
    again = evaluate(PurePursuit(), get_suite("seed002-laps"))
    assert again.episodes == result.episodes


def test_human_like_demonstrator_is_late_noisy_and_visits_both_sides():
    core = DriveCore(2, "circuit", obs_mode="state", action_mode="continuous", termination="intervene")
    core.reset_cars(np.arange(2), [0, 1])
    demo = HumanLike(seed=4, drift_rate=1 / 100)
    demo.reset(2)
    first = [demo.act(None, core.privileged()) for _ in range(demo.reaction_steps)]
    assert all(np.all(a == 0) for a in first)  # nothing reaches the car before the reaction delay
    ctes = []
    for _ in range(2000):
        core.step(demo.act(None, core.privileged()))
        ctes.append(core.world.state[W.CTE].copy())
    ctes = np.array(ctes)
    half = core.lane_half
    assert (ctes.max(axis=0) > 0.25 * half).all() and (ctes.min(axis=0) < -0.25 * half).all()
    assert core.world.state[W.LAPS].min() >= 1
    # the same seed drives the same way
    again = HumanLike(seed=4, drift_rate=1 / 100)
    again.reset(2)
    core2 = DriveCore(2, "circuit", obs_mode="state", action_mode="continuous", termination="intervene")
    core2.reset_cars(np.arange(2), [0, 1])
    for _ in range(2000 + demo.reaction_steps):
        core2.step(again.act(None, core2.privileged())) if _ >= demo.reaction_steps else again.act(None, core2.privileged())
    assert np.array_equal(core2.world.state[W.CTE], ctes[-1])


def test_record_keeps_the_demonstrator_and_realism_in_its_metadata(tmp_path):
    out = tmp_path / "demo"
    proc = cli("record", "expert", "--demonstrator", "human-like", "--realism", "rc", "--style", "circuit",
               "--track-seed", "3", "--max-steps", "60", "--height", "40", "--width", "80", "--out", str(out),
               "--json")
    assert json.loads(proc.stdout)["rows"] == 60
    meta = json.loads(next(out.glob("*.json")).read_text())
    assert meta["realism"] == "rc" and meta["demonstrator"]["demonstrator"] == "human-like"
    bad = cli("record", "random", "--demonstrator", "human-like", "--out", str(tmp_path / "x"), check=False)
    assert bad.returncode != 0 and "wraps a programmed expert" in bad.stderr
    bad = cli("record", "expert", "--realism", "toy", "--out", str(tmp_path / "y"), check=False)
    assert bad.returncode != 0 and "unknown realism 'toy'" in bad.stderr


def test_profiles_are_documented_in_their_module():
    import drivelab.envs.realism as realism

    for name in PROFILES:
        assert f'realism="{name}"' in realism.__doc__
