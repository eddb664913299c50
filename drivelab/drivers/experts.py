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


class HumanLike:
    """An imperfect demonstrator: a programmed expert with a human's reaction delay,
    steering noise, and now and then a drift to one side of the lane and a correction
    back (the RC-car thesis's human was asked to traverse both sides of the track).

    ``reaction_steps``: the expert's action reaches the car this many steps late (on top
    of any camera latency the env adds). ``steer_noise``: std of a slowly wandering
    steering error (an Ornstein-Uhlenbeck process with time constant ``noise_tau``
    seconds). A drift starts with probability ``drift_rate`` per step: the aimed-at line
    moves to a side, ``drift_depth`` of the lane's half width off centre, over
    ``drift_steps`` steps, stays there as long again, then comes back. Deterministic
    per ``seed``.
    """

    uses_privileged = True
    name = "human-like"

    def __init__(self, expert: _Expert | None = None, seed: int = 0, reaction_steps: int = 4,
                 steer_noise: float = 0.06, noise_tau: float = 0.4, drift_rate: float = 1 / 300,
                 drift_depth: tuple[float, float] = (0.35, 0.7), drift_steps: int = 40):
        self.expert = expert or PurePursuit("continuous")
        self.action_mode = self.expert.action_mode
        self.vehicle = self.expert.vehicle
        self.seed = seed
        self.reaction_steps, self.steer_noise, self.noise_tau = int(reaction_steps), steer_noise, noise_tau
        self.drift_rate, self.drift_depth, self.drift_steps = drift_rate, drift_depth, int(drift_steps)
        self.reset(1)

    def settings(self) -> dict:
        """What a recording's metadata keeps about this demonstrator."""
        return {"demonstrator": self.name, "expert": type(self.expert).__name__, "seed": self.seed,
                "reaction_steps": self.reaction_steps, "steer_noise": self.steer_noise,
                "noise_tau": self.noise_tau, "drift_rate": self.drift_rate,
                "drift_depth": list(self.drift_depth), "drift_steps": self.drift_steps}

    def reset(self, n: int) -> None:
        self.rng = np.random.default_rng(self.seed)
        self.noise = np.zeros(n)
        self.drift_t = np.full(n, -1, dtype=np.int64)  # steps into the current drift; -1: none
        self.drift_to = np.zeros(n)  # the drift's target, as a fraction of the lane's half width
        self.queue: list[tuple[np.ndarray, np.ndarray]] = [(np.zeros(n), np.zeros(n))] * self.reaction_steps

    def lateral_aim(self) -> np.ndarray:
        """The aimed-at offset from the lane centre this step, as a fraction of the half width:
        up over drift_steps, held as long, back down as long."""
        t, d = self.drift_t, self.drift_steps
        ramp = np.clip(np.minimum(t, 3 * d - t) / d, 0.0, 1.0)
        return np.where(t >= 0, ramp * self.drift_to, 0.0)

    def act(self, obs, state) -> np.ndarray:
        if state is None:
            raise ValueError("the human-like demonstrator reads the privileged state: pass env.privileged()")
        n = len(state["speed"])
        start = (self.drift_t < 0) & (self.rng.random(n) < self.drift_rate)
        sides = self.rng.choice([-1.0, 1.0], size=n) * self.rng.uniform(*self.drift_depth, size=n)
        self.drift_to = np.where(start, sides, self.drift_to)
        self.drift_t = np.where(start, 0, np.where(self.drift_t >= 0, self.drift_t + 1, -1))
        self.drift_t[self.drift_t >= 3 * self.drift_steps] = -1
        aimed = _shifted(state, self.lateral_aim() * state["lane_half_width"])
        a = np.exp(-0.05 / self.noise_tau)
        self.noise = a * self.noise + np.sqrt(1 - a * a) * self.steer_noise * self.rng.standard_normal(n)
        steer = np.clip(self.expert.steer(aimed) / self.vehicle.max_steer + self.noise, -1.0, 1.0)
        self.queue.append((steer, self.expert.throttle(state)))
        steer, throttle = self.queue.pop(0)
        return A.from_controls(self.action_mode, steer, throttle)


def _shifted(state: dict, offset: np.ndarray) -> dict:
    """The privileged state as if the lane centre were ``offset`` metres to the right."""
    xy = state["lane_xy"]
    d = np.gradient(xy, axis=1)  # the lane's direction at each point, in the car frame (x fwd, y right)
    d /= np.maximum(np.linalg.norm(d, axis=2, keepdims=True), 1e-9)
    normal = np.stack([-d[..., 1], d[..., 0]], axis=2)  # its right-hand normal
    return {**state, "lane_xy": xy + offset[:, None, None] * normal, "front_cte": state["front_cte"] - offset,
            "cte": state["cte"] - offset}
