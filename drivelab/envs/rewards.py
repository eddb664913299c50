"""Reward functions, a registry of small batched functions.

Each takes a :class:`RewardInputs` (arrays over cars, measured this step) and returns
float32 rewards of shape (N,). ``cte`` is the cross-track error to the lane centre
*before* any intervention this step, so a safety driver's reset is never rewarded.

- ``cte`` (the neuroevolution study's Eq. 1): ``max(0, 1 - |cte| / max_cte)``.
- ``cte_delta`` (the neuroevolution study's Eq. 2): ``|cte_prev| - |cte|``.
- ``donkey`` (gym-donkeycar): ``(1 - |cte| / max_cte) * forward speed``; -1 on leaving
  the road, -2 on a collision.
- ``checkpoints`` (the NEAT driving paper): progress towards the next checkpoint in checkpoint units
  (``delta progress / 10 m``), +1 on reaching a checkpoint, -1 on hitting a wall or
  leaving the road.
- ``safe`` (the NEAT driving paper's future work): ``checkpoints`` plus ``0.05 * clip(edge_dist /
  half_width, 0, 1)`` (stay clear of the walls) minus ``0.05 * |delta steer|``
  (no oscillation).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..sim.tracks import CHECKPOINT_SPACING


@dataclass
class RewardInputs:
    cte: np.ndarray
    prev_cte: np.ndarray
    max_cte: float
    speed: np.ndarray
    heading_error: np.ndarray
    progress_delta: np.ndarray
    checkpoints: np.ndarray  # checkpoints reached this step
    off_road: np.ndarray  # bool
    collision: np.ndarray  # bool
    edge_dist: np.ndarray
    half_width: np.ndarray
    steer_delta: np.ndarray  # change of the normalised steering angle


def eq1(cte, max_cte) -> np.ndarray:
    """The neuroevolution study's Eq. 1, ``max(0, 1 - |cte| / max_cte)``: the cte reward and the MLHP summand."""
    return np.maximum(0.0, 1.0 - np.abs(cte) / max_cte)


def cte_reward(r: RewardInputs) -> np.ndarray:
    return eq1(r.cte, r.max_cte)


def cte_delta_reward(r: RewardInputs) -> np.ndarray:
    return np.abs(r.prev_cte) - np.abs(r.cte)


def donkey_reward(r: RewardInputs) -> np.ndarray:
    forward = r.speed * np.cos(r.heading_error)
    out = (1.0 - np.abs(r.cte) / r.max_cte) * forward
    out = np.where(r.off_road, -1.0, out)
    return np.where(r.collision, -2.0, out)


def checkpoints_reward(r: RewardInputs) -> np.ndarray:
    crash = r.off_road | r.collision
    return r.progress_delta / CHECKPOINT_SPACING + r.checkpoints - 1.0 * crash


def safe_reward(r: RewardInputs) -> np.ndarray:
    safeness = np.clip(r.edge_dist / r.half_width, 0.0, 1.0)
    return checkpoints_reward(r) + 0.05 * safeness - 0.05 * np.abs(r.steer_delta)


REWARDS = {
    "cte": cte_reward,
    "cte_delta": cte_delta_reward,
    "donkey": donkey_reward,
    "checkpoints": checkpoints_reward,
    "safe": safe_reward,
}


def get_reward(name: str):
    if name not in REWARDS:
        raise ValueError(f"unknown reward {name!r}; expected one of {', '.join(REWARDS)}")
    return REWARDS[name]
