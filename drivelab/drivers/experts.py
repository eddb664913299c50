"""Programmed experts that read the privileged projection: pure pursuit and Stanley.

Both are batched over cars, hold the target speed and slow for the curvature ahead
(lateral acceleration at most ``a_lat`` m/s^2), and speak every action mode through
:func:`drivelab.envs.actions.from_controls`. In the modes where the environment holds
the speed (``steer``, ``discrete``) only their steering is used.
"""

from __future__ import annotations

import numpy as np

from ..envs import actions as A
from ..sim.vehicle import VehicleParams


class _Expert:
    uses_privileged = True

    def __init__(self, action_mode: str = "continuous", vehicle: VehicleParams | None = None,
                 a_lat: float = 3.0, speed_gain: float = 0.5, target_speed: float | None = None):
        A.action_space(action_mode)
        self.action_mode = action_mode
        self.vehicle = vehicle or VehicleParams()
        self.a_lat = a_lat
        self.speed_gain = speed_gain
        self.target_speed = target_speed

    def reset(self, n: int) -> None:
        pass

    def act(self, obs, state) -> np.ndarray:
        if state is None:
            raise ValueError(f"{type(self).__name__} reads the privileged state: pass env.privileged()")
        steer = np.clip(self.steer(state) / self.vehicle.max_steer, -1.0, 1.0)
        return A.from_controls(self.action_mode, steer, self.throttle(state))

    def desired_speed(self, state) -> np.ndarray:
        """Target speed, lowered so the lateral acceleration on the bend ahead stays below a_lat."""
        v_t = state["target_speed"] if self.target_speed is None else np.full(len(state["speed"]), self.target_speed)
        d = state["lane_dists"]
        horizon = np.maximum(state["speed"], 1.0)[:, None] * 2.0 + 8.0  # look 2 s + 8 m ahead
        k = np.where(d[None, :] <= horizon, np.abs(state["lane_curvature"]), 0.0).max(axis=1)
        return np.minimum(v_t, np.sqrt(self.a_lat / np.maximum(k, 1e-6)))

    def throttle(self, state) -> np.ndarray:
        return np.clip(self.speed_gain * (self.desired_speed(state) - state["speed"]), -1.0, 1.0)


class PurePursuit(_Expert):
    """Pure pursuit from the rear axle: aim at the lane-centre point at distance
    ``Ld = k * v + L0`` and steer ``delta = atan(2 L sin(alpha) / Ld)``."""

    def __init__(self, action_mode: str = "continuous", k: float = 0.35, l0: float = 3.0, **kw):
        super().__init__(action_mode, **kw)
        self.k, self.l0 = k, l0

    def steer(self, state) -> np.ndarray:
        veh = self.vehicle
        xy = state["lane_xy"].copy()
        xy[..., 0] += veh.lr  # into the rear-axle frame
        ld = self.k * np.abs(state["speed"]) + self.l0
        dist = np.hypot(xy[..., 0], xy[..., 1])
        ahead = (dist >= ld[:, None]) & (xy[..., 0] > 0)
        j = np.where(ahead.any(axis=1), ahead.argmax(axis=1), xy.shape[1] - 1)
        target = xy[np.arange(len(j)), j]
        alpha = np.arctan2(target[:, 1], target[:, 0])
        ld_eff = np.maximum(np.hypot(target[:, 0], target[:, 1]), 1e-3)
        return np.arctan(2.0 * veh.wheelbase * np.sin(alpha) / ld_eff)


class Stanley(_Expert):
    """Stanley at the front axle with curvature feed-forward:
    ``delta = atan(L * kappa) - heading_error - atan(k * cte / (v + v0))``."""

    def __init__(self, action_mode: str = "continuous", k: float = 1.5, v0: float = 1.0, **kw):
        super().__init__(action_mode, **kw)
        self.k, self.v0 = k, v0

    def steer(self, state) -> np.ndarray:
        kappa = state["lane_curvature"][:, 1]  # the lane 1 m ahead, about at the front axle
        ff = np.arctan(self.vehicle.wheelbase * kappa)
        return ff - state["front_heading_error"] - np.arctan(self.k * state["front_cte"] / (np.abs(state["speed"]) + self.v0))
