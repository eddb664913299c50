"""Action modes: how an agent's action becomes (steer, throttle) for the World.

=============  ==========================  ============================================
mode           space                       meaning
=============  ==========================  ============================================
continuous     Box(-1, 1, (2,))            (steer, throttle); throttle < 0 brakes, and
                                           reverses once stopped (Donkey's convention)
steer          Box(-1, 1, (1,))            steer only; a PI controller holds the target
                                           speed (the seeds' "constant throttle")
discrete       Discrete(15)                15 steering bins over [-1, 1], speed held
                                           (the neuroevolution study, Felix Yu's DDQN)
neat           Box(0, 1, (4,))             (gas, reverse, left, right), each on above
                                           0.5; steer = right - left (the NEAT driving paper)
=============  ==========================  ============================================

Steering +1 is a full right turn. Out-of-range values are clipped and counted; NaN
raises an error that names the car.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

ACTION_MODES = ("continuous", "steer", "discrete", "neat")
N_STEER_BINS = 15
STEER_BINS = np.linspace(-1.0, 1.0, N_STEER_BINS)


def action_space(mode: str) -> spaces.Space:
    if mode == "continuous":
        return spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
    if mode == "steer":
        return spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)
    if mode == "discrete":
        return spaces.Discrete(N_STEER_BINS)
    if mode == "neat":
        return spaces.Box(0.0, 1.0, (4,), dtype=np.float32)
    raise ValueError(f"unknown action_mode {mode!r}; expected one of {', '.join(ACTION_MODES)}")


def to_controls(mode: str, actions, n: int, target_speed: float):
    """Batched actions -> (steer, throttle, hold_speed, n_clipped) for :meth:`World.step`.

    ``throttle`` is None where the speed is held, ``hold_speed`` None where the
    throttle drives; ``n_clipped`` counts clipped components per car.
    """
    a = np.asarray(actions)
    width = {"continuous": 2, "steer": 1, "neat": 4, "discrete": 1}[mode]
    if a.size != n * width:
        space = f"Discrete({N_STEER_BINS})" if mode == "discrete" else f"Box(shape=({width},))"
        raise ValueError(f"action of shape {a.shape} for {n} car(s): action_mode {mode!r} takes {space} per car "
                         f"({'(N,)' if mode == 'discrete' else f'(N, {width})'} for N cars)")
    if mode == "discrete":
        a = a.reshape(n)
        if not np.issubdtype(a.dtype, np.integer):
            bad = np.flatnonzero(~np.isfinite(a.astype(np.float64)))
            if len(bad):
                raise ValueError(f"action for car {int(bad[0])} is NaN")
            if np.any(a != np.round(a)):
                car = int(np.flatnonzero(a != np.round(a))[0])
                raise ValueError(f"action for car {car} is {a[car]!r}, not a bin index in 0..{N_STEER_BINS - 1}")
            a = a.astype(np.int64)
        out = (a < 0) | (a >= N_STEER_BINS)
        if out.any():
            car = int(np.flatnonzero(out)[0])
            raise ValueError(f"action for car {car} is {int(a[car])}, not a bin index in 0..{N_STEER_BINS - 1}")
        return STEER_BINS[a], None, target_speed, 0
    a = a.astype(np.float64, copy=False).reshape(n, width)
    if np.isnan(a.sum()):
        car = int(np.flatnonzero(np.isnan(a).any(axis=1))[0])
        raise ValueError(f"action for car {car} is NaN: {a[car].tolist()}")
    lo, hi = (0.0, 1.0) if mode == "neat" else (-1.0, 1.0)
    clipped = ((a < lo) | (a > hi)).sum(axis=1)
    a = np.clip(a, lo, hi)
    if mode == "continuous":
        return a[:, 0], a[:, 1], None, clipped
    if mode == "steer":
        return a[:, 0], None, target_speed, clipped
    gas = (a[:, 0] > 0.5).astype(np.float64)
    rev = (a[:, 1] > 0.5).astype(np.float64)
    return a[:, 3] - a[:, 2], gas - rev, None, clipped


def from_controls(mode: str, steer, throttle):
    """(steer, throttle) -> the nearest action of a mode (how experts speak every mode)."""
    steer = np.clip(np.asarray(steer, dtype=np.float64), -1.0, 1.0)
    throttle = np.clip(np.asarray(throttle, dtype=np.float64), -1.0, 1.0)
    if mode == "continuous":
        return np.stack([steer, throttle], axis=-1).astype(np.float32)
    if mode == "steer":
        return steer[..., None].astype(np.float32)
    if mode == "discrete":
        return np.abs(steer[..., None] - STEER_BINS).argmin(axis=-1).astype(np.int64)
    if mode == "neat":
        return np.stack([(throttle > 0.05) * 1.0, (throttle < -0.05) * 1.0,
                         np.maximum(-steer, 0.0), np.maximum(steer, 0.0)], axis=-1).astype(np.float32)
    raise ValueError(f"unknown action_mode {mode!r}; expected one of {', '.join(ACTION_MODES)}")
