"""The one driving loop (envs/loop.py): ends, freezes, hooks and stops."""

import numpy as np
import pytest

from drivelab.envs.drive import DriveCore
from drivelab.envs.loop import StopDriving, drive_until_done


def _core(n=3, **kwargs):
    core = DriveCore(n, "circuit", obs_mode="state", action_mode="steer", tracks=[1000], **kwargs)
    core.reset_cars(np.arange(n), list(range(n)), {"track_seed": [1000] * n})
    return core


def test_each_car_drives_until_its_own_end_then_waits_in_place():
    core = _core(3, max_episode_steps=40)
    car = core.world.car
    seen = []

    def on_step(s):
        seen.append((s.k, s.live.copy(), s.ended.copy(), car.x.copy()))

    # car 1 ends at 10 steps for the caller's reason, car 2 steers hard off the road and terminates
    steer = np.array([0.0, 0.0, 1.0], dtype=np.float32)
    steps, live = drive_until_done(core, lambda obs, live: steer, on_step=on_step,
                                   until=lambda: np.array([False, car.steps[1] >= 10, False]))
    assert not live.any() and steps == 40 == seen[-1][0]  # car 0 truncates at its cap
    assert int(car.steps[0]) == 40 and int(car.steps[1]) == 10 and int(car.steps[2]) < 40
    end_of_1 = next(k for k, _, ended, _ in seen if ended[1])
    assert end_of_1 == 10
    x_at_end = seen[end_of_1 - 1][3][1]
    assert all(x[1] == x_at_end for _, _, _, x in seen[end_of_1:])  # frozen: it never moves again
    assert all(not lv[1] for _, lv, _, _ in seen[end_of_1:])


def test_act_may_stop_cars_a_hook_or_stop_driving_ends_the_drive():
    core = _core(2)
    car = core.world.car

    def act(obs, live):
        if car.steps[1] == 5:
            live[1] = False  # a diverged network: its car stops before this step
        return np.zeros(2, dtype=np.float32)

    steps, live = drive_until_done(core, act, on_step=lambda s: s.k == 12)
    assert steps == 12 and live.tolist() == [True, False]
    assert int(car.steps[0]) == 12 and int(car.steps[1]) == 5

    def quit_at_3(obs, live):
        if car.steps[0] == 3:
            raise StopDriving
        return np.zeros(2, dtype=np.float32)

    core = _core(2)
    car = core.world.car
    assert drive_until_done(core, quit_at_3, max_steps=100)[0] == 3


@pytest.mark.parametrize("observe_live_only", [False, True])
def test_only_the_given_cars_drive(observe_live_only):
    core = _core(3)
    rows = []
    steps, _ = drive_until_done(core, lambda obs, live: (rows.append(obs.copy()), np.zeros(3, np.float32))[1],
                                live=np.array([True, False, True]), max_steps=5, observe_live_only=observe_live_only)
    assert steps == 5 and core.world.car.steps.tolist() == [5, 0, 5]
    if observe_live_only:  # a car that does not drive is not observed
        assert all((r[1] == 0).all() for r in rows)
