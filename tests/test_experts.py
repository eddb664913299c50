"""The experts drive the contract's tracks: 3 laps (the whole road) with no intervention."""

import numpy as np
import pytest

from drivelab.drivers import PurePursuit, Stanley
from drivelab.envs.drive import DriveVectorEnv

SEEDS = list(range(0, 20)) + list(range(2000, 2020))


def drive_all(expert, style, seeds, max_steps=12000):
    env = DriveVectorEnv(len(seeds), style=style, obs_mode="state", termination="intervene")
    obs, info = env.reset(seed=0, options={"track_seed": seeds})
    lengths = np.array([env.core.world.track(i).length for i in range(len(seeds))])
    done = np.zeros(len(seeds), dtype=bool)
    interventions = np.zeros(len(seeds), dtype=np.int64)
    for _ in range(max_steps):
        obs, r, term, trunc, info = env.step(expert.act(obs, env.privileged()))
        live = ~done
        interventions[live] = info["interventions"][live]
        if style == "road":
            done |= info["finished"]
        else:
            done |= info["laps"] >= 3
        if done.all():
            break
    return done, interventions, lengths


@pytest.mark.parametrize("style", ["road", "circuit", "ninety"])
def test_pure_pursuit_drives_every_track_without_intervention(style):
    done, interventions, _ = drive_all(PurePursuit(), style, SEEDS)
    assert done.all(), f"did not finish: seeds {np.array(SEEDS)[~done].tolist()}"
    assert interventions.sum() == 0, dict(zip(SEEDS, interventions.tolist()))


@pytest.mark.parametrize("style", ["road", "circuit", "ninety"])
def test_stanley_drives_every_track_without_intervention(style):
    done, interventions, _ = drive_all(Stanley(), style, SEEDS)
    assert done.all()
    assert interventions.sum() == 0, dict(zip(SEEDS, interventions.tolist()))


def test_experts_speak_every_action_mode():
    for mode in ("continuous", "steer", "discrete", "neat"):
        env = DriveVectorEnv(4, style="circuit", obs_mode="state", action_mode=mode, termination="intervene")
        obs, _ = env.reset(seed=0)
        expert = PurePursuit(mode)
        for _ in range(600):
            obs, r, te, tr, info = env.step(expert.act(obs, env.privileged()))
        assert info["progress"].min() > 200, mode
        assert info["interventions"].sum() == 0, mode


def test_experts_need_the_privileged_state():
    with pytest.raises(ValueError, match="privileged"):
        PurePursuit().act(np.zeros((1, 6)), None)


@pytest.mark.slow
@pytest.mark.parametrize("style", ["road", "circuit", "ninety"])
def test_pure_pursuit_on_200_training_tracks(style):
    seeds = list(range(20, 220))
    done, interventions, _ = drive_all(PurePursuit(), style, seeds)
    assert done.all() and interventions.sum() == 0, dict(zip(seeds, interventions.tolist()))
