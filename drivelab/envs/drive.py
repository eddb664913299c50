"""Gymnasium environments over the batched World.

``DriveEnv`` is the N = 1 case of the same code that runs ``DriveVectorEnv``: both wrap
a :class:`DriveCore`, which owns a :class:`~drivelab.sim.world.World` and turns its
arrays into observations, rewards and infos.
"""

from __future__ import annotations

from typing import Any, Sequence

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..sim import camera as cam
from ..sim import rays as rays_mod
from ..sim import world as W
from ..sim.bank import TrackBank
from ..sim.tracks import CHECKPOINT_SPACING, STYLES, TrackError, check_seed, track_set
from ..sim.vehicle import VehicleParams
from . import actions as A
from . import realism as RL
from .rewards import RewardInputs, get_reward

OBS_MODES = ("camera", "rays", "proprio", "state")
PROPRIO_FIELDS = ("speed", "steering_angle", "yaw_rate", "longitudinal_accel")
STATE_FIELDS = ("cte", "heading_error", "curvature_5m", "curvature_10m", "curvature_20m", "speed")
LANE_DISTS = np.arange(0.0, 41.0, 1.0)  # metres ahead at which experts see the lane centre


def _obs_modes(obs_mode) -> list[str]:
    modes = [obs_mode] if isinstance(obs_mode, str) else list(obs_mode)
    if not modes:
        raise ValueError("obs_mode: give at least one of " + ", ".join(OBS_MODES))
    for m in modes:
        if m not in OBS_MODES:
            raise ValueError(f"unknown obs_mode {m!r}; expected one of {', '.join(OBS_MODES)} or a list of them")
    return modes


class DriveCore:
    """Everything the single and the vector env share: spaces, resets, step, observations."""

    def __init__(self, num_cars: int = 1, style: str = "road", obs_mode="camera", action_mode: str = "continuous",
                 reward: str = "cte", termination: str = "terminate", camera_shape=(80, 80),
                 cameras: Sequence[str] = ("center",), tracks=None, track_params: dict | None = None,
                 max_episode_steps: int | None = None, target_speed: float | None = None,
                 max_cte: float | None = None, cte_limit: float | None = None, n_rays: int = 12,
                 ray_range: float = 50.0, antialias: bool = True, domain_randomization: bool = False,
                 random_start: bool = False, vehicle: VehicleParams | None = None, bank: TrackBank | None = None,
                 realism: str = "none"):
        if style not in STYLES:
            raise ValueError(f"unknown style {style!r}; expected one of {', '.join(STYLES)}")
        _check_arguments(num_cars=num_cars, camera_shape=camera_shape, n_rays=n_rays, ray_range=ray_range,
                         target_speed=target_speed, max_cte=max_cte, cte_limit=cte_limit)
        if style == "waypoints" and not (track_params or {}).get("path"):
            raise ValueError("style 'waypoints' needs track_params={'path': 'track.csv'}")
        self.n = int(num_cars)
        self.style = style
        self.obs_modes = _obs_modes(obs_mode)
        self.action_mode = action_mode
        self.single_action_space = A.action_space(action_mode)
        self.reward_name = reward
        self.reward_fn = get_reward(reward)
        self.cameras = tuple([cameras] if isinstance(cameras, str) else cameras)
        for c in self.cameras:
            if c not in cam.CAMERA_OFFSETS:
                raise ValueError(f"unknown camera {c!r}; expected some of {', '.join(cam.CAMERA_OFFSETS)}")
        self.camera_spec = cam.CameraSpec(shape=(int(camera_shape[0]), int(camera_shape[1])),
                                          aa_cell=cam.R.CELL if antialias else 0.0)
        self.track_seeds_pool = [0] if style == "waypoints" else track_set(style, tracks)
        self.vehicle = vehicle or VehicleParams()
        self.realism = RL.get_profile(realism)
        self.track_params = dict(track_params or RL.track_params(self.realism, style, self.vehicle.half_width))
        if max_episode_steps is not None and max_episode_steps < 1:
            raise ValueError(f"max_episode_steps must be positive, got {max_episode_steps}")
        self.max_episode_steps = max_episode_steps
        self.target_speed = float(target_speed if target_speed is not None else self.vehicle.target_speed)
        if target_speed is not None:
            self.vehicle = VehicleParams(**{**self.vehicle.to_dict(), "target_speed": self.target_speed})
        self.max_cte_override = max_cte
        self.domain_randomization = domain_randomization
        self.random_start = random_start
        self.ray_angles = rays_mod.default_angles(n_rays)
        self.ray_range = float(ray_range)
        if bank is None:  # room for the whole track set up to 4N tracks, so resets stop reading or building
            bank = TrackBank(capacity=max(64, 2 * self.n, min(len(self.track_seeds_pool), 4 * self.n)))
        self.world = W.World(self.n, bank, self.vehicle, termination=termination, cte_limit=cte_limit)
        self.termination = termination
        self.single_observation_space = self._make_obs_space()
        self.rngs: list[np.random.Generator | None] = [None] * self.n
        self.track_seeds = np.zeros(self.n, dtype=np.int64)
        self.max_cte = np.ones(self.n)
        self.half_width = np.ones(self.n)
        self.lane_half = np.ones(self.n)
        self.closed = np.zeros(self.n, dtype=bool)
        self.clipped = np.zeros(self.n, dtype=np.int64)
        self.palette = np.repeat(cam.DEFAULT_PALETTE[None], self.n, axis=0)
        self.real = RL.RealismState(self.realism, self.n) if self.realism.active else None
        self.latency = RL.Latency(self.realism.max_latency + 1) if self.realism.max_latency > 0 else None

    # -- spaces ---------------------------------------------------------------------
    def _camera_keys(self) -> list[str]:
        return ["camera"] if len(self.cameras) == 1 else [f"camera_{c}" for c in self.cameras]

    def _make_obs_space(self) -> spaces.Space:
        h, w = self.camera_spec.shape
        parts: dict[str, spaces.Space] = {}
        for m in self.obs_modes:
            if m == "camera":
                for key in self._camera_keys():
                    parts[key] = spaces.Box(0, 255, (h, w, 3), dtype=np.uint8)
            elif m == "rays":
                parts["rays"] = spaces.Box(0.0, 1.0, (len(self.ray_angles),), dtype=np.float32)
            elif m == "proprio":
                v = self.vehicle
                yaw_max = v.max_speed * np.tan(v.max_steer) / v.wheelbase
                acc_max = v.max_accel + v.max_brake + v.drag * v.max_speed
                parts["proprio"] = spaces.Box(
                    np.array([-v.max_reverse, -v.max_steer, -yaw_max, -acc_max], dtype=np.float32),
                    np.array([v.max_speed, v.max_steer, yaw_max, acc_max], dtype=np.float32), dtype=np.float32)
            elif m == "state":
                v = self.vehicle
                # cte is W.OUTSIDE for a car that left its track's raster (only seen as it ends)
                parts["state"] = spaces.Box(
                    np.array([-W.OUTSIDE, -np.pi, -10.0, -10.0, -10.0, -v.max_reverse], dtype=np.float32),
                    np.array([W.OUTSIDE, np.pi, 10.0, 10.0, 10.0, v.max_speed], dtype=np.float32), dtype=np.float32)
        if len(parts) == 1:
            return next(iter(parts.values()))
        return spaces.Dict(parts)

    # -- episodes -------------------------------------------------------------------
    def reset_cars(self, idx: np.ndarray, seeds: Sequence[int | None] | None = None, options: dict | None = None):
        idx = np.asarray(idx, dtype=np.int64)
        options = options or {}
        if not isinstance(options, dict):
            raise ValueError(f"reset options must be a dict, got {type(options).__name__}")
        unknown = sorted(set(options) - set(RESET_OPTIONS))
        if unknown:
            raise ValueError(f"unknown reset option {unknown[0]!r}; expected some of {', '.join(RESET_OPTIONS)}")
        pinned = options.get("track_seed")
        if pinned is not None:
            try:  # one seed for every car, or one per car
                pinned = [check_seed(t, "options['track_seed']") for t in
                          ([pinned] * len(idx) if np.ndim(pinned) == 0 else list(pinned))]
            except TypeError:
                raise ValueError(f"options['track_seed'] {pinned!r}: expected a whole number >= 0 "
                                 "or one per car") from None
            except TrackError as exc:
                raise ValueError(str(exc)) from None
            if len(pinned) != len(idx):
                raise ValueError(f"options['track_seed']: {len(pinned)} seeds for {len(idx)} cars")
        lateral, heading = (_per_car(options, key, len(idx)) for key in ("start_offset", "start_heading"))
        tracks, starts = [], []
        for j, i in enumerate(idx):
            if seeds is not None and seeds[j] is not None:
                self.rngs[i] = np.random.default_rng(int(seeds[j]))
            elif self.rngs[i] is None:
                self.rngs[i] = np.random.default_rng()
            rng = self.rngs[i]
            pick = int(rng.integers(len(self.track_seeds_pool)))
            if pinned is None:
                seed = self.track_seeds_pool[pick]
            else:
                seed = pinned[j]
            start_u = rng.random()
            if self.domain_randomization:
                self.palette[i] = cam.random_palette(rng)
            if self.real is not None:  # draws only where a profile is on: "none" keeps every result
                if self.realism.palette > 0:
                    self.palette[i] = cam.random_palette(rng, self.realism.palette)
                self.real.reset(i, rng)
            self.track_seeds[i] = seed
            tracks.append((self.style, seed, self.track_params or None))
            starts.append(start_u)
        try:
            self.world.reset(idx, tracks, start_lateral=lateral, start_heading=heading)
        except TrackError as exc:
            raise ValueError(str(exc)) from None
        if self.random_start:
            mf = self.world.bank.mf[self.world.slots[idx]]
            mi = self.world.bank.mi[self.world.slots[idx]]
            closed = mi[:, cam.R.I_CLOSED] != 0
            lo = np.where(closed, 0.0, mf[:, cam.R.F_START])
            hi = np.where(closed, mf[:, cam.R.F_LENGTH], np.maximum(mf[:, cam.R.F_FINISH] - 100.0, lo))
            self.world.reset(idx, self.world.slots[idx], start_s=lo + np.asarray(starts) * (hi - lo),
                             start_lateral=lateral, start_heading=heading)
        for j, i in enumerate(idx):
            tr = self.world.track(i)
            self.max_cte[i] = self.max_cte_override if self.max_cte_override is not None else tr.default_max_cte
            self.half_width[i] = tr.half_width
            self.lane_half[i] = 0.5 * tr.lane_width
            self.closed[i] = tr.closed
            if lateral is not None and self.world.state[W.OFFSET, i] >= W.OUTSIDE:
                raise ValueError(f"options['start_offset'] = {lateral[j]:g} m puts car {i} off its track "
                                 f"({self.track_seeds[i]}: the road is {tr.half_width:.2f} m either side of its "
                                 "centreline); reset it with an offset on the road")
        self.clipped[idx] = 0
        if self.latency is not None:
            self.latency.fill(self._fresh(idx), idx, self.n)

    # -- step -----------------------------------------------------------------------
    def step(self, actions):
        """Advance all cars. Returns (rewards, terminated, truncated, events)."""
        steer, throttle, hold, clipped = A.to_controls(self.action_mode, actions, self.n, self.target_speed)
        st = self.world.state
        prev_progress = st[W.PROGRESS].copy()
        prev_steer = st[W.STEER].copy()
        if self.real is not None:
            steer, throttle = self.real.actuate(steer, throttle)
        ev = self.world.step(steer, throttle, hold)
        if self.real is not None:
            stalled = self.real.advance(st[W.SPEED], st[W.DONE] == 0.0)
            if len(stalled):  # the RC-car thesis: a car that stops is an event, like leaving the track
                ev[W.E_OFF_ROAD, stalled] = 1
                if self.termination == "intervene":
                    self.world.intervene(stalled)
                else:
                    self.world.freeze(stalled)
        self.clipped += clipped
        half = self.half_width
        limit = half + 4.0
        inputs = RewardInputs(
            cte=np.clip(st[W.STEP_CTE], -limit, limit),
            prev_cte=np.clip(st[W.PREV_CTE], -limit, limit),
            max_cte=self.max_cte,
            speed=st[W.SPEED], heading_error=st[W.HEADING_ERROR],
            progress_delta=st[W.PROGRESS] - prev_progress,
            checkpoints=ev[W.E_CHECKPOINT].astype(np.float64),
            off_road=(ev[W.E_OFF_ROAD] | ev[W.E_CTE_LIMIT]).astype(bool),
            collision=ev[W.E_COLLISION].astype(bool),
            edge_dist=st[W.EDGE_DIST], half_width=half,
            steer_delta=(st[W.STEER] - prev_steer) / self.vehicle.max_steer,
        )
        rewards = self.reward_fn(inputs).astype(np.float32)
        terminated = st[W.DONE] != 0.0
        truncated = np.zeros(self.n, dtype=bool)
        if self.max_episode_steps is not None:
            truncated = (st[W.STEPS] >= self.max_episode_steps) & ~terminated
        if self.latency is not None:
            self.latency.push(self._fresh(None))
        return rewards, terminated, truncated, ev

    # -- observations and info ------------------------------------------------------
    def observe(self, cars=None):
        """Fresh observation arrays for all cars (or the given ones), batched; under a
        realism profile with latency, each car's observation of k steps ago."""
        parts = self._fresh(cars) if self.latency is None else self.latency.read(self.real.latency, cars)
        if len(parts) == 1:
            return next(iter(parts.values()))
        return parts

    def _fresh(self, cars=None) -> dict[str, np.ndarray]:
        st = self.world.state
        sel = slice(None) if cars is None else np.asarray(cars, dtype=np.int64)
        parts: dict[str, np.ndarray] = {}
        for m in self.obs_modes:
            if m == "camera":
                ids = None if cars is None else np.asarray(cars, dtype=np.int64)
                imgs = cam.render(self.world, self.camera_spec, self.cameras, self.palette, cars=ids)
                for k, key in enumerate(self._camera_keys()):
                    parts[key] = imgs[:, k]
                    if self.real is not None:
                        parts[key] = np.ascontiguousarray(parts[key])
                        self.real.camera(parts[key], np.arange(self.n) if ids is None else ids, k)
            elif m == "rays":
                r = rays_mod.cast(self.world, self.ray_angles, self.ray_range)
                parts["rays"] = r[sel]
            elif m == "proprio":
                parts["proprio"] = np.stack([st[W.SPEED], st[W.STEER], st[W.YAW_RATE], st[W.ACCEL]],
                                            axis=1).astype(np.float32)[sel]
            elif m == "state":
                parts["state"] = np.stack([st[W.CTE], st[W.HEADING_ERROR], st[W.CURV5], st[W.CURV10],
                                           st[W.CURV20], st[W.SPEED]], axis=1).astype(np.float32)[sel]
        return parts

    def info_arrays(self, ev=None) -> dict[str, np.ndarray]:
        st = self.world.state
        closed = self.closed
        off = np.zeros(self.n, dtype=bool) if ev is None else \
            (ev[W.E_OFF_ROAD] | ev[W.E_COLLISION] | ev[W.E_CTE_LIMIT]).astype(bool)
        return {
            "cte": st[W.STEP_CTE].copy(),
            "heading_error": st[W.HEADING_ERROR].copy(),
            "progress": st[W.PROGRESS].copy(),
            "distance": st[W.DISTANCE].copy(),
            "speed": st[W.SPEED].copy(),
            "laps": np.where(closed, st[W.LAPS], 0).astype(np.int64),
            "checkpoints": st[W.CHECKPOINTS].astype(np.int64),
            "interventions": st[W.INTERVENTIONS].astype(np.int64),
            "off_track": off,
            "collision": np.zeros(self.n, dtype=bool) if ev is None else ev[W.E_COLLISION].astype(bool),
            "finished": st[W.FINISHED] != 0.0,
            "track_seed": self.track_seeds.copy(),
            "clipped": self.clipped.copy(),
        }

    def privileged(self) -> dict[str, np.ndarray]:
        """The per-car projection only experts may read (lane geometry ahead included)."""
        st = self.world.state
        xy, k = self.world.lane_points(LANE_DISTS)
        front_cte, front_he = self.world.errors_at(self.vehicle.wheelbase - self.vehicle.lr)
        return {
            "cte": st[W.CTE].copy(), "heading_error": st[W.HEADING_ERROR].copy(),
            "speed": st[W.SPEED].copy(), "steering_angle": st[W.STEER].copy(),
            "curvature": st[[W.CURV5, W.CURV10, W.CURV20]].T.copy(),
            "lane_dists": LANE_DISTS, "lane_xy": xy, "lane_curvature": k,
            "front_cte": front_cte, "front_heading_error": front_he,
            "edge_dist": st[W.EDGE_DIST].copy(), "lane_half_width": self.lane_half.copy(),
            "next_checkpoint": st[W.CHECKPOINTS] + 1.0,  # index; one checkpoint every 10 m of progress
            "to_next_checkpoint": (st[W.CHECKPOINTS] + 1.0) * CHECKPOINT_SPACING - st[W.PROGRESS],
            "target_speed": np.full(self.n, self.target_speed),
        }


RESET_OPTIONS = ("track_seed", "start_offset", "start_heading")
MAX_CAMERA_SIDE = 4096


def _check_arguments(num_cars, camera_shape, n_rays, ray_range, target_speed, max_cte, cte_limit) -> None:
    """The constructor's numeric arguments, each checked against its range; the error names it."""
    def whole(name, v, lo, hi=None):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo or (hi is not None and v > hi):
            raise ValueError(f"{name} must be a whole number {f'in [{lo}, {hi}]' if hi else f'>= {lo}'}, got {v!r}")

    def positive(name, v, allow_zero=False, optional=True):
        if v is None and optional:
            return
        ok = isinstance(v, (int, float, np.floating, np.integer)) and not isinstance(v, bool) and np.isfinite(v)
        if not ok or v < 0 or (v == 0 and not allow_zero):
            raise ValueError(f"{name} must be a finite number {'>= 0' if allow_zero else '> 0'}, got {v!r}")

    whole("num_envs (cars)", num_cars, 1)
    try:
        h, w = camera_shape
    except (TypeError, ValueError):
        raise ValueError(f"camera_shape must be (H, W), got {camera_shape!r}") from None
    whole("camera_shape[0] (H)", h, 8, MAX_CAMERA_SIDE)
    whole("camera_shape[1] (W)", w, 8, MAX_CAMERA_SIDE)
    whole("n_rays", n_rays, 1)
    positive("ray_range", ray_range, optional=False)
    positive("target_speed", target_speed, allow_zero=True)
    positive("max_cte", max_cte)
    positive("cte_limit", cte_limit)


def _per_car(options: dict, key: str, n: int) -> np.ndarray | None:
    """An option given once for every car or once per car, as floats (None: not given)."""
    value = options.get(key)
    if value is None:
        return None
    try:
        arr = np.asarray(value, dtype=np.float64).ravel()
    except (TypeError, ValueError):
        raise ValueError(f"options[{key!r}]: expected one finite number or {n} of them, got {value!r}") from None
    if arr.size not in (1, n) or not np.isfinite(arr).all():
        raise ValueError(f"options[{key!r}]: expected one finite number or {n} of them, got {value!r}")
    return np.broadcast_to(arr, (n,)).copy()


def _info_at(info: dict[str, np.ndarray], i: int, closed: bool) -> dict[str, Any]:
    out = {k: v[i].item() for k, v in info.items()}
    if not closed:
        out["laps"] = None
    return out


class _Shared:
    """What the single and the vector env do alike: frames of car 0, the expert's view."""

    core: DriveCore
    render_mode: str | None
    _frames = None

    _closed = False

    def close(self, **kwargs):
        self._closed = True
        super().close(**kwargs)

    def _check_open(self, what: str) -> None:
        if self._closed:
            raise RuntimeError(f"{what} on a closed {type(self).__name__}: make a new env")

    def render(self):
        """Car 0's camera view beside a top-down map with its trajectory, (240, 560, 3) uint8."""
        if self.render_mode != "rgb_array":
            return None
        return self._frames.frame()

    def _make_frames(self) -> None:
        # Record car 0's trajectory from the first reset on, so frames show the whole drive.
        if self.render_mode == "rgb_array":
            from .render import FrameRenderer
            self._frames = FrameRenderer(self.core, car=0)

    def privileged(self) -> dict[str, np.ndarray]:
        """The privileged per-car projection (for experts): see :meth:`DriveCore.privileged`."""
        return self.core.privileged()


class DriveEnv(_Shared, gym.Env):
    """A car on a procedurally generated track, seen through a camera or ray sensors.

    ## Description
    A kinematic-bicycle car (2.6 m wheelbase, 25 degree steering, 20 Hz) drives on a
    track drawn from a named set: an open two-lane road (``drivelab/Road-v0``), a closed
    one-lane circuit (``drivelab/Circuit-v0``) or a walled loop of 90-degree turns
    (``drivelab/Ninety-v0``). Every track is a pure function of its seed.

    ## Action Space
    ``action_mode="continuous"``: ``Box(-1, 1, (2,))`` = (steer, throttle), +steer is right,
    negative throttle brakes and reverses once stopped. ``"steer"``: ``Box(-1, 1, (1,))``,
    speed held at ``target_speed`` (8 m/s). ``"discrete"``: ``Discrete(15)`` steering bins
    over [-1, 1], speed held. ``"neat"``: ``Box(0, 1, (4,))`` = (gas, reverse, left, right).

    ## Observation Space
    ``"camera"``: ``Box(0, 255, (H, W, 3), uint8)``, an 80-degree pinhole 1.3 m up, pitched
    8 degrees down; with several ``cameras`` a Dict with keys ``camera_left``,
    ``camera_center``, ``camera_right``. ``"rays"``: ``Box(0, 1, (12,), float32)``, distances
    to the road edge from -90 to +90 degrees over a 50 m range. ``"proprio"``: (speed,
    steering angle, yaw rate, longitudinal acceleration). ``"state"`` (privileged): (cte,
    heading error, curvature at 5, 10 and 20 m ahead, speed). A list of modes gives a Dict.

    ## Rewards
    ``"cte"`` (default) ``max(0, 1 - |cte| / max_cte)`` (the neuroevolution study's Eq. 1); ``"cte_delta"``
    ``|cte_prev| - |cte|`` (Eq. 2); ``"donkey"`` (gym-donkeycar); ``"checkpoints"`` and
    ``"safe"`` (the NEAT driving paper). See :mod:`drivelab.envs.rewards`.

    ## Starting State
    At rest on the lane centre of the start line (``random_start=True``: anywhere along the
    track), heading along the lane. The track is drawn from ``tracks`` with the episode's
    seed, or pinned with ``reset(options={"track_seed": N})``.

    ## Episode End
    Termination (``termination="terminate"``): the car's centre leaves the road, the car
    touches a wall, ``|cte| > cte_limit`` where set, or the car reaches the end of an open
    road (``info["finished"] = True``). With ``termination="intervene"`` the first three
    instead put the car back on the lane centre and count an intervention.
    Truncation: ``max_episode_steps`` (1,200 through ``gym.make``).

    ## Arguments
    ``obs_mode``, ``action_mode``, ``reward``, ``termination``, ``camera_shape=(80, 80)``,
    ``cameras=("center",)``, ``tracks="<style>/train"`` (a set name or a list of seeds),
    ``max_episode_steps``, ``render_mode="rgb_array"``, ``target_speed``, ``max_cte``
    (the Eq. 1 normaliser; default half the lane width), ``cte_limit``, ``n_rays``,
    ``ray_range``, ``antialias``, ``domain_randomization``, ``random_start``,
    ``track_params`` (e.g. ``{"path": "track.csv"}`` for ``style="waypoints"``).

    ## Info
    ``cte``, ``heading_error``, ``progress``, ``distance``, ``speed``, ``laps`` (None on
    open roads), ``checkpoints``, ``interventions``, ``off_track``, ``collision``,
    ``finished``, ``track_seed``, ``clipped`` (action components clipped this episode).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(self, style: str = "road", render_mode: str | None = None, **kwargs):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"unknown render_mode {render_mode!r}; expected 'rgb_array' or None")
        self.core = DriveCore(1, style, **kwargs)
        self.render_mode = render_mode
        self.observation_space = self.core.single_observation_space
        self.action_space = self.core.single_action_space
        self._make_frames()

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self._check_open("reset")
        super().reset(seed=seed)
        car_seed = seed if seed is not None else (None if self.core.rngs[0] is not None
                                                   else int(self.np_random.integers(2**63 - 1)))
        self.core.reset_cars(np.array([0]), [car_seed], options)
        if self._frames is not None:
            self._frames.reset()
        return self._unbatch(self.core.observe()), self._info(None)

    def step(self, action):
        self._check_open("step")
        rewards, term, trunc, ev = self.core.step(np.asarray(action)[None])
        if self._frames is not None:
            self._frames.record()
        return self._unbatch(self.core.observe()), float(rewards[0]), bool(term[0]), bool(trunc[0]), self._info(ev)


    def _unbatch(self, obs):
        if isinstance(obs, dict):
            return {k: v[0] for k, v in obs.items()}
        return obs[0]

    def _info(self, ev):
        closed = bool(self.core.world.track(0).closed)
        return _info_at(self.core.info_arrays(ev), 0, closed)


class DriveVectorEnv(_Shared, VectorEnv):
    """``num_envs`` cars in one World: car i behaves exactly like ``DriveEnv`` reset with
    ``seed + i``. Next-step autoreset: the step after an episode ends resets that car
    (its action is ignored, reward 0). Arguments and spaces as :class:`DriveEnv`."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, style: str = "road", render_mode: str | None = None, **kwargs):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"unknown render_mode {render_mode!r}; expected 'rgb_array' or None")
        self.core = DriveCore(num_envs, style, **kwargs)
        self.num_envs = num_envs
        self.render_mode = render_mode
        self.single_observation_space = self.core.single_observation_space
        self.single_action_space = self.core.single_action_space
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._autoreset = np.zeros(num_envs, dtype=bool)
        self._make_frames()

    def reset(self, *, seed: int | Sequence[int] | None = None, options: dict | None = None):
        self._check_open("reset")
        super().reset(seed=seed)
        n = self.num_envs
        if seed is None:
            seeds = [None if self.core.rngs[i] is not None else int(self.np_random.integers(2**63 - 1))
                     for i in range(n)]
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"reset: {len(seeds)} seeds for {n} envs")
        self.core.reset_cars(np.arange(n), seeds, options)
        self._autoreset[:] = False
        if self._frames is not None:
            self._frames.reset()
        return self.core.observe(), self._infos(None)

    def step(self, actions):
        self._check_open("step")
        rewards, term, trunc, ev = self.core.step(actions)
        redo = np.flatnonzero(self._autoreset)
        if len(redo):
            self.core.reset_cars(redo)
            rewards[redo] = 0.0
            term[redo] = False
            trunc[redo] = False
            ev[:, redo] = 0
            if self._frames is not None and self._autoreset[0]:
                self._frames.reset()
        self._autoreset = term | trunc
        if self._frames is not None:
            self._frames.record()
        return self.core.observe(), rewards, term, trunc, self._infos(ev)


    def _infos(self, ev) -> dict[str, np.ndarray]:
        info = self.core.info_arrays(ev)
        masks = {f"_{k}": np.ones(self.num_envs, dtype=bool) for k in info}
        return {**info, **masks}
