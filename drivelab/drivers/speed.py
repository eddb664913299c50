"""The speed controller a steering-only driver drives with: the target speed held by a
PI loop, as the simulator's own ``steer`` mode does, the bridges to real cars and external
simulators do, and DAgger's learner turn does."""

from __future__ import annotations

import numpy as np


class SpeedController:
    """A PI controller on speed, for drivers that only steer: the simulator's gains and
    its integral clamp by default (drivelab.sim.vehicle), drive.py's for Udacity."""

    def __init__(self, target: float, kp: float = 0.5, ki: float = 0.3, dt: float = 0.05, clamp: float | None = 2.0):
        self.target, self.kp, self.ki, self.dt, self.clamp = target, kp, ki, dt, clamp
        self.integral = 0.0

    def update(self, speed):
        """The throttle for this step: a float for one car, an array for an array of speeds."""
        err = self.target - np.asarray(speed, dtype=np.float64)
        self.integral = self.integral + err * self.dt
        if self.clamp is not None:
            self.integral = np.clip(self.integral, -self.clamp, self.clamp)
        out = np.clip(self.kp * err + self.ki * self.integral, -1.0, 1.0)
        return float(out) if out.ndim == 0 else out
