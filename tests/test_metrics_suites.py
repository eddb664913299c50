"""Metrics against hand-built traces with closed-form answers; suite invariants."""


import numpy as np
import pytest

from drivelab.eval import metrics as M
from drivelab.eval.suites import SUITES, TRACK_SETS, check_tracks, get_suite


def test_mlhp_closed_forms():
    assert M.mlhp([0.0] * 10, 1.75) == 1.0
    assert M.mlhp([0.875] * 4, 1.75) == pytest.approx(0.5)
    assert M.mlhp([5.0, -5.0], 1.75) == 0.0  # clipped at 0, sign does not matter
    # a linear drift from 0 to 2 * max_cte: mean of max(0, 1 - x) over [0, 2] is 1/4
    x = np.linspace(0, 3.5, 100001)
    assert M.mlhp(x, 1.75) == pytest.approx(0.25, abs=1e-4)
    assert M.mlhp([], 1.75) is None
    with pytest.raises(ValueError, match="max_cte"):
        M.mlhp([0.0], 0.0)


def test_eval_is_distance_times_mlhp():
    assert M.eval_score(500.0, 0.9) == pytest.approx(450.0)
    assert M.eval_score(500.0, None) is None


def test_intervention_rates_and_lap_time():
    # 1,200 steps of 0.05 s = 60 s
    assert M.interventions_per_lap(3, 2) == 1.5
    assert M.interventions_per_lap(3, 0) is None
    assert M.lap_time(1200, 2) == pytest.approx(30.0)
    assert M.interventions_per_km(4, 2000.0) == pytest.approx(2.0)
    assert M.interventions_per_5min(2, 1200) == pytest.approx(10.0)
    assert M.interventions_per_5min(0, 0) is None


def test_autonomy_is_pilotnets():
    assert M.autonomy(0, 1200) == 1.0
    assert M.autonomy(1, 1200) == pytest.approx(1 - 6 / 60)
    assert M.autonomy(20, 1200) == 0.0  # never below zero


def test_crash_rate_progress_and_summary():
    assert M.crash_rate([True, False, False, True]) == 0.5
    assert M.relative_progress(450.0, 900.0) == 0.5
    assert M.relative_progress(1.0, 0.0) is None
    s = M.summarize([1.0, None, 3.0])
    assert s == {"mean": 2.0, "std": 1.0, "best": 3.0, "worst": 1.0}
    assert M.summarize([None])["mean"] is None


def test_suites_follow_the_contract():
    assert get_suite("seed001").n_episodes == 20
    s1 = get_suite("seed001").episodes[0]
    assert (s1.style, s1.termination, s1.max_steps, s1.cte_limit, s1.max_cte) == ("road", "terminate", 1200, 1.75, 1.75)
    laps = get_suite("seed002-laps")
    assert laps.n_episodes == 25 and sum(e.laps for e in laps.episodes) == 25
    assert len(set(laps.track_seeds)) == 5
    endurance = get_suite("seed002-endurance")
    assert [e.max_steps for e in endurance.episodes] == [24000, 24000]  # 20 simulated minutes
    assert all(e.termination == "terminate" and e.laps == 1 for e in get_suite("seed003").episodes)
    for style, max_cte in (("road", 1.75), ("circuit", 3.5), ("ninety", 4.0)):
        val, test = get_suite(f"{style}/val"), get_suite(f"{style}/test")
        assert val.n_episodes == 20 and all(e.termination == "terminate" and e.max_steps == 1200 for e in val.episodes)
        assert test.n_episodes == 20 and all(e.termination == "intervene" for e in test.episodes)
        assert all(e.max_cte == max_cte for e in val.episodes + test.episodes)
    with pytest.raises(ValueError, match="unknown suite 'seed999'"):
        get_suite("seed999")


def test_test_tracks_never_appear_in_train_or_val():
    train, val = set(TRACK_SETS["train"]), set(TRACK_SETS["val"])
    for suite in SUITES.values():
        if "val" in suite.name:
            assert set(suite.track_seeds) <= val
            continue
        assert not set(suite.track_seeds) & (train | val), suite.name


def test_every_suite_track_builds():
    for suite in SUITES.values():
        check_tracks(suite)


def test_mlhp_from_infos_equals_the_mean_eq1_reward():
    from drivelab.drivers import Stanley
    from drivelab.envs.drive import DriveVectorEnv

    env = DriveVectorEnv(1, style="road", obs_mode="state", reward="cte", tracks=[2000])
    obs, _ = env.reset(seed=0)
    drv = Stanley()
    ctes, rewards = [], []
    for _ in range(600):
        obs, r, te, tr, info = env.step(drv.act(obs, env.privileged()))
        ctes.append(info["cte"][0])
        rewards.append(r[0])
    assert M.mlhp(ctes, 1.75) == pytest.approx(np.mean(rewards), rel=1e-5)
    assert 0.5 < M.mlhp(ctes, 1.75) <= 1.0
