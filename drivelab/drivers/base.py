"""Drivers: anything that maps a batch of observations to a batch of actions.

A driver has ``act(obs, state) -> actions`` where ``obs`` is a batch of observations
(as a vector env returns them) and ``state`` the privileged per-car projection
(``env.privileged()``), which only experts may read. ``reset(n)`` is called at the start
of a run of n cars. Actions are in the driver's ``action_mode`` (see
:mod:`drivelab.envs.actions`).
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from ..envs import actions as A
from ..envs.loop import StopDriving  # noqa: F401  (drivers raise it; the loop catches it)


def driver_env_kwargs(driver) -> dict:
    """What the driver observes and does: its obs mode, cameras, rays and action mode (the
    env kwargs that give it its observations)."""
    kw = {"obs_mode": getattr(driver, "obs_mode", "state"), "action_mode": driver.action_mode}
    for key in ("camera_shape", "cameras", "n_rays"):
        if hasattr(driver, key):
            kw[key] = getattr(driver, key)
    return kw


class Driver(Protocol):
    action_mode: str
    uses_privileged: bool

    def reset(self, n: int) -> None: ...

    def act(self, obs: Any, state: dict[str, np.ndarray] | None) -> np.ndarray: ...


class RandomDriver:
    """Uniformly random actions of a mode, from its own seeded generator."""

    uses_privileged = False

    def __init__(self, action_mode: str = "continuous", seed: int = 0):
        A.action_space(action_mode)  # validates the mode
        self.action_mode = action_mode
        self.seed = seed
        self.rng = np.random.default_rng(seed)

    def reset(self, n: int) -> None:
        self.rng = np.random.default_rng(self.seed)

    def act(self, obs, state) -> np.ndarray:
        n = _batch_size(obs, state)
        if self.action_mode == "discrete":
            return self.rng.integers(0, A.N_STEER_BINS, size=n)
        if self.action_mode == "neat":
            return self.rng.random((n, 4)).astype(np.float32)
        width = 2 if self.action_mode == "continuous" else 1
        return self.rng.uniform(-1.0, 1.0, size=(n, width)).astype(np.float32)


def _batch_size(obs, state) -> int:
    if state is not None:
        return len(state["speed"])
    if isinstance(obs, dict):
        return len(next(iter(obs.values())))
    return len(obs)
