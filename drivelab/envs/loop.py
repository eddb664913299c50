"""The one loop that drives cars until they are done.

Every place that drives batched cars - evaluation, a single drive, recording, DAgger's
collection, population rollouts, NEAT, DDQN's selection episodes, the server client -
steps a :class:`~drivelab.envs.drive.DriveCore` through :func:`drive_until_done`:

    live <- every car (or the cars given)
    until no car is live (or max_steps):
        obs <- the cars' observations (only the live ones' rows when observe_live_only)
        actions <- act(obs, live)          # may clear cars of live (a diverged network);
                                           # raising StopDriving ends the drive (a human quit)
        step every car; a car ends when its episode terminates or truncates, or ``until``
        on_step(Step)                      # metrics, frames, progress; True ends the drive
        finished cars are frozen in place while the others drive on

A hook reads the cars through the World's named views (``core.world.car.cte``,
``core.world.event.lap``), never raw state rows.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from .drive import DriveCore


class StopDriving(Exception):
    """A driver ends the drive (a human closed the window); a recording keeps its rows."""


@dataclass
class Step:
    """One step as a hook sees it (after the cars moved, before the ended ones freeze)."""

    k: int  # steps taken so far, this one included
    obs: Any  # what the cars saw before this step (the frame the actions answer)
    actions: np.ndarray
    rewards: np.ndarray
    terminated: np.ndarray
    live: np.ndarray  # the cars that drove this step
    ended: np.ndarray  # the cars whose episode ended with this step


def drive_until_done(core: DriveCore, act: Callable[[Any, np.ndarray], np.ndarray], *,
                     until: Callable[[], np.ndarray] | None = None, on_step: Callable[[Step], Any] | None = None,
                     live: np.ndarray | None = None, max_steps: int | None = None,
                     observe_live_only: bool = False) -> tuple[int, np.ndarray]:
    """Step ``core``'s cars with ``act``'s actions until every car is done (see the module
    docstring). ``until()`` gives the cars whose episode ends for the caller's own reason
    (a lap goal, a step cap). Returns (steps taken, the cars still live)."""
    live = np.ones(core.n, dtype=bool) if live is None else np.array(live, dtype=bool)
    core.world.freeze(~live)
    k = 0
    while live.any() and (max_steps is None or k < max_steps):
        obs = _observe_live(core, live) if observe_live_only else core.observe()
        try:
            actions = act(obs, live)
        except StopDriving:
            break
        core.world.freeze(~live)  # cars act() stopped do not move
        rewards, terminated, truncated, _ = core.step(actions)
        k += 1
        ended = live & (terminated | truncated)
        if until is not None:
            ended |= live & until()
        stop = on_step(Step(k, obs, actions, rewards, terminated, live.copy(), ended)) if on_step else False
        core.world.freeze(ended)
        live &= ~ended
        if stop:
            break
    return k, live


def driver_actions(driver, core: DriveCore) -> Callable[[Any, np.ndarray], np.ndarray]:
    """``act`` for :func:`drive_until_done` from a driver: its actions for the observations,
    given the privileged state when it reads it (an expert)."""
    privileged = getattr(driver, "uses_privileged", False)
    return lambda obs, live: driver.act(obs, core.privileged() if privileged else None)


def _observe_live(core: DriveCore, live: np.ndarray):
    """Observations with zeros in the rows of cars that are not live (never used)."""
    if live.all():
        return core.observe()
    cars = np.flatnonzero(live)
    part = core.observe(cars)

    def scatter(a):
        full = np.zeros((core.n,) + a.shape[1:], dtype=a.dtype)
        full[cars] = a
        return full

    return {k: scatter(v) for k, v in part.items()} if isinstance(part, dict) else scatter(part)
