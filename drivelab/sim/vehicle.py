"""Vehicle parameters: a kinematic bicycle about the centre of gravity.

The model (integrated in :mod:`drivelab.sim.world` at ``dt``):

    delta  -> target steer * max_steer, at most steer_rate * dt per step
    beta    = atan(l_r / L * tan(delta))             slip angle at the CG
    yaw'    = -v * cos(beta) * tan(delta) / L        (+ delta steers right, yaw is CCW)
    x', y'  = v * (cos(yaw - beta), sin(yaw - beta))

Throttle in [-1, 1]: positive accelerates at up to ``max_accel``; negative brakes at up
to ``max_brake`` while moving forward and, once stopped, reverses (Donkey's convention),
down to ``-max_reverse``. A little rolling drag keeps coasting realistic. Modes that hold
a target speed use the PI controller (``kp``, ``ki``) instead of the throttle command.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

DT = 0.05  # seconds per step (20 Hz, as Donkey and the seed-001 DDQN use)

# Index of each field in the packed parameter vector the kernels read.
(P_WHEELBASE, P_LR, P_MAX_STEER, P_STEER_RATE, P_MAX_SPEED, P_MAX_ACCEL, P_MAX_BRAKE,
 P_MAX_REVERSE, P_DRAG, P_KP, P_KI, P_HALF_WIDTH, P_DT, P_CTE_LIMIT, P_INTERVENE,
 P_RESET_SPEED) = range(16)
NP_ = 16


@dataclass(frozen=True)
class VehicleParams:
    """Car geometry and limits; defaults are the full-size car of docs/contracts.md."""

    wheelbase: float = 2.6
    lr: float = 1.3  # rear axle to CG
    max_steer_deg: float = 25.0
    steer_rate_deg: float = 60.0
    max_speed: float = 20.0
    max_accel: float = 4.0
    max_brake: float = 8.0
    max_reverse: float = 3.0
    drag: float = 0.05  # 1/s, rolling and air drag folded into one linear term
    kp: float = 0.5  # PI speed controller, throttle per m/s of error
    ki: float = 0.3  # throttle per m of integrated error
    half_width: float = 0.9  # car body half width, for wall contact
    target_speed: float = 8.0  # what the speed controller holds ("constant throttle")

    @property
    def max_steer(self) -> float:
        return math.radians(self.max_steer_deg)

    def packed(self, cte_limit: float | None, intervene: bool) -> np.ndarray:
        p = np.zeros(NP_, dtype=np.float64)
        p[P_WHEELBASE], p[P_LR] = self.wheelbase, self.lr
        p[P_MAX_STEER] = self.max_steer
        p[P_STEER_RATE] = math.radians(self.steer_rate_deg)
        p[P_MAX_SPEED], p[P_MAX_ACCEL], p[P_MAX_BRAKE] = self.max_speed, self.max_accel, self.max_brake
        p[P_MAX_REVERSE], p[P_DRAG] = self.max_reverse, self.drag
        p[P_KP], p[P_KI], p[P_HALF_WIDTH] = self.kp, self.ki, self.half_width
        p[P_DT] = DT
        p[P_CTE_LIMIT] = -1.0 if cte_limit is None else float(cte_limit)
        p[P_INTERVENE] = 1.0 if intervene else 0.0
        p[P_RESET_SPEED] = self.target_speed
        return p

    def to_dict(self) -> dict:
        return asdict(self)

