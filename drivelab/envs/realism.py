"""Realism profiles: what a real RC car adds to the simulator (the RC-car thesis's §3.1).

``realism="none"`` (the default) is the clean simulator. ``realism="rc"`` gives every
episode what the RC-car thesis's camera-only RC car has:

- **observation latency**: the policy sees the observation of ``k`` steps ago, ``k``
  drawn per episode from ``latency_steps`` (the RC-car thesis: 100-150 ms from camera to model,
  2-3 steps at 20 Hz). Privileged state (experts) is not delayed.
- **actuator noise**: white steering noise plus a steering bias that drifts slowly
  (an Ornstein-Uhlenbeck process, a servo that is never quite centred), and throttle
  noise; on every action the car executes, whoever gives it.
- **camera noise**: a colour and brightness palette drawn per episode (the
  ``domain_randomization`` jitter at ``palette`` strength), an exposure that drifts
  over the episode, and per-pixel sensor noise.
- **a narrow track**: the drivable surface is ``track_width`` car widths wide (3 for
  ``rc``: 5.4 m for the 1.8 m car, against 7 m on the default circuit). The simulator
  is kinematic, so a 1:10 car on a 1:10 track at a tenth of the speed drives exactly
  like this full-size-equivalent world; distances and speeds stay in its metres.
- **stalls count**: a car slower than 0.3 m/s for ``stall_steps`` steps (a model that
  chose too little throttle, or one stuck against the edge) is an event, handled like
  leaving the track (the RC-car thesis: "the car leaves the track or stops").

The model's throttle drives the car wherever its action mode has one (``continuous``);
the ``steer`` and ``discrete`` modes hold the suite's target speed, as on the real car
when the expert gives throttle. Everything is deterministic per (seed, episode): the
episode's draws come from the car's seeded generator at reset, and the per-step noise
is a counter-based hash of (episode key, step), so it does not depend on how many cars
share the World.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from numba import njit, prange

from ..sim import parallel_kernel
from ..sim.vehicle import DT


@dataclass(frozen=True)
class Realism:
    name: str
    latency_steps: tuple[int, int] = (0, 0)  # inclusive range, drawn per episode
    steer_noise: float = 0.0  # std of white steering noise (fraction of full lock)
    steer_bias: float = 0.0  # stationary std of the drifting steering bias
    bias_tau: float = 5.0  # seconds: how slowly the bias drifts
    throttle_noise: float = 0.0
    palette: float = 0.0  # domain-randomisation strength of the per-episode palette
    exposure: float = 0.0  # +- fraction of brightness: per episode and drifting
    pixel_noise: float = 0.0  # std of sensor noise in grey levels
    track_width: float | None = None  # drivable width in car widths; None: the style's own
    stall_steps: int | None = None  # this long below STALL_SPEED is an event

    @property
    def active(self) -> bool:
        return self.name != "none"

    @property
    def max_latency(self) -> int:
        return int(self.latency_steps[1])

    def to_dict(self) -> dict:
        return asdict(self)


STALL_SPEED = 0.3  # m/s
PROFILES = {
    "none": Realism("none"),
    "rc": Realism("rc", latency_steps=(2, 3), steer_noise=0.05, steer_bias=0.04, bias_tau=4.0,
                  throttle_noise=0.03, palette=0.5, exposure=0.25, pixel_noise=6.0, track_width=3.0,
                  stall_steps=60),
}


def get_profile(name: str) -> Realism:
    if name not in PROFILES:
        raise ValueError(f"unknown realism {name!r}; expected one of {', '.join(PROFILES)}")
    return PROFILES[name]


def track_params(profile: Realism, style: str, car_half_width: float) -> dict:
    """The track parameters that give the profile's width (empty: the style's own)."""
    if profile.track_width is None or style == "waypoints":
        return {}
    width = profile.track_width * 2.0 * car_half_width
    return {"lane_width": width / 2.0} if style == "road" else {"width": width}


# -- counter-based noise: the same (key, step, index) always gives the same number ---------

@njit(cache=True, inline="always")
def _mix(z):
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@njit(cache=True, inline="always")
def _gauss(key, counter):
    """A standard normal from a splitmix64 hash of (key, counter), by Box-Muller."""
    h = _mix(key + counter * np.uint64(0x9E3779B97F4A7C15))
    u1 = ((h >> np.uint64(40)) + np.uint64(1)) * (1.0 / 16777217.0)  # (0, 1]
    u2 = (h & np.uint64(0xFFFFFF)) * (1.0 / 16777216.0)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


@njit(cache=True)
def gauss_kernel(out, keys, counters, stream):
    for i in range(out.shape[0]):
        out[i] = _gauss(keys[i] ^ stream, counters[i])


@parallel_kernel
def camera_kernel(imgs, cars, keys, steps, gain, sigma, stream):
    """In place: pixel = clip(pixel * gain + sigma * noise), the noise keyed by (car key,
    camera, step). Sensor noise needs no exact Gaussian: each 64-bit hash gives four
    values, each the sum of two uniform bytes (triangular, scaled to unit std)."""
    n, h, w, c = imgs.shape
    size = h * w * c
    scale = sigma / 104.5  # std of the sum of two uniform bytes
    for j in prange(n):
        key = keys[cars[j]] ^ stream
        base = np.uint64(steps[cars[j]]) * np.uint64((size + 3) // 4)
        g = gain[cars[j]]
        flat = imgs[j].reshape(size)
        for q in range((size + 3) // 4):
            hsh = _mix(key + (base + np.uint64(q)) * np.uint64(0x9E3779B97F4A7C15))
            for r in range(4):
                k = 4 * q + r
                if k < size:
                    b = (hsh >> np.uint64(16 * r)) & np.uint64(0xFFFF)
                    tri = float((b & np.uint64(0xFF)) + (b >> np.uint64(8))) - 255.0
                    v = flat[k] * g + scale * tri
                    flat[k] = min(max(round(v), 0.0), 255.0)


class RealismState:
    """Per-car episode draws and the per-step processes of a profile (DriveCore owns one)."""

    def __init__(self, profile: Realism, n: int):
        self.p = profile
        self.n = n
        self.keys = np.zeros(n, dtype=np.uint64)
        self.latency = np.zeros(n, dtype=np.int64)
        self.bias = np.zeros(n)
        self.exposure0 = np.zeros(n)
        self.exposure_period = np.full(n, 20.0)
        self.exposure_phase = np.zeros(n)
        self.steps = np.zeros(n, dtype=np.int64)
        self.stalled = np.zeros(n, dtype=np.int64)
        self._buf = np.empty(n)

    def reset(self, i: int, rng: np.random.Generator) -> None:
        p = self.p
        self.keys[i] = np.uint64(int(rng.integers(0, 2**63 - 1)))
        self.latency[i] = int(rng.integers(p.latency_steps[0], p.latency_steps[1] + 1))
        self.bias[i] = p.steer_bias * rng.standard_normal()
        self.exposure0[i] = rng.uniform(-1.0, 1.0)
        self.exposure_period[i] = rng.uniform(10.0, 40.0)  # seconds
        self.exposure_phase[i] = rng.uniform(0.0, 2.0 * np.pi)
        self.steps[i] = 0
        self.stalled[i] = 0

    def _gauss(self, stream: int) -> np.ndarray:
        gauss_kernel(self._buf, self.keys, self.steps.astype(np.uint64), np.uint64(stream))
        return self._buf.copy()

    def actuate(self, steer: np.ndarray, throttle: np.ndarray | None):
        """The commands the car executes: noise and the drifting bias added."""
        p = self.p
        a = math.exp(-DT / p.bias_tau)
        self.bias = a * self.bias + math.sqrt(1.0 - a * a) * p.steer_bias * self._gauss(1)
        steer = np.clip(steer + self.bias + p.steer_noise * self._gauss(2), -1.0, 1.0)
        if throttle is not None:
            throttle = np.clip(throttle + p.throttle_noise * self._gauss(3), -1.0, 1.0)
        return steer, throttle

    def advance(self, speed: np.ndarray, live: np.ndarray) -> np.ndarray:
        """One step passed; returns the cars whose stall just became an event."""
        self.steps += 1
        if self.p.stall_steps is None:
            return np.zeros(0, dtype=np.int64)
        slow = live & (np.abs(speed) < STALL_SPEED)
        self.stalled = np.where(slow, self.stalled + 1, 0)
        hit = np.flatnonzero(self.stalled >= self.p.stall_steps)
        self.stalled[hit] = 0
        return hit

    def camera(self, imgs: np.ndarray, cars: np.ndarray, camera: int = 0) -> None:
        """In place on a (len(cars), H, W, 3) uint8 batch: exposure and sensor noise."""
        p = self.p
        t = self.steps * DT
        gain = 1.0 + p.exposure * (0.6 * self.exposure0 +
                                   0.4 * np.sin(2.0 * np.pi * t / self.exposure_period + self.exposure_phase))
        camera_kernel(imgs, np.asarray(cars, dtype=np.int64), self.keys, self.steps, gain, float(p.pixel_noise),
                      np.uint64(0xC2B2AE3D27D4EB4F + camera))


class Latency:
    """A ring of the last ``max_latency + 1`` observations per car; car i reads lag k_i."""

    def __init__(self, size: int):
        self.size = size
        self.rings: dict[str, np.ndarray] = {}
        self.pos = 0

    def fill(self, parts: dict[str, np.ndarray], cars: np.ndarray, n: int) -> None:
        """Every slot of these cars holds their fresh observation (an episode start)."""
        for key, arr in parts.items():
            if key not in self.rings:
                self.rings[key] = np.zeros((self.size, n) + arr.shape[1:], dtype=arr.dtype)
            self.rings[key][:, cars] = arr[None]

    def push(self, parts: dict[str, np.ndarray]) -> None:
        self.pos = (self.pos + 1) % self.size
        for key, arr in parts.items():
            self.rings[key][self.pos] = arr

    def read(self, lag: np.ndarray, cars) -> dict[str, np.ndarray]:
        idx = np.arange(len(lag)) if cars is None else np.asarray(cars, dtype=np.int64)
        rows = (self.pos - lag[idx]) % self.size
        return {key: ring[rows, idx].copy() for key, ring in self.rings.items()}
