"""Recording driving data from any driver (the expert, a human) into the Udacity layout.

``record(driver, out, ...)`` puts one car on each of K tracks (K = ``laps``), lets the
driver do one lap (or drive a road to its end) with all cars stepping together, and
writes every ``every``-th step of every car: one image per camera, the driver's
steering and throttle, brake, speed in m/s. The safety driver (``intervene``) keeps a
bad driver on the track; the step counter is the clock of the file names.

Recovery data (``recovery=True``, the AGBC paper asks for it, the RC-car thesis's §3.1.7 samples it):
now and then a car drifts towards a lane edge under a steering bias; those drift
frames are not written. Then the driver corrects, and the correction is written with
``recovery = 1`` in ``drivelab_meta.csv`` until the car is back near the centre.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..drivers.base import driver_env_kwargs
from ..envs.drive import DriveCore
from ..envs.loop import Step, driver_actions, drive_until_done
from ..sim.tracks import track_set
from .udacity import UdacityWriter

NORMAL, DRIFT, CORRECT = 0, 1, 2
EPISODE_CLOCK = 100_000  # steps between episode clocks in file names (5,000 simulated seconds)


@dataclass
class RecoveryPlan:
    """When and how hard a car drifts: per step probability, bias, how far, and when the
    correction counts as done (metres of |cte|)."""

    p_start: float = 0.005
    bias: float = 0.35
    drift_cte: float = 1.5
    max_drift_steps: int = 60
    done_cte: float = 0.3


def record(driver, out: str | Path, style: str = "circuit", tracks="circuit/train", laps: int = 1,
           cameras=("center",), every: int = 1, fmt: str = "jpg", quality: int = 90, camera_shape=(160, 320),
           recovery: bool = False, seed: int = 0, max_steps: int = 20_000, target_speed: float | None = None,
           plan: RecoveryPlan | None = None, progress=None, frame_hook=None, realism: str = "none") -> dict:
    """Record ``laps`` drives (one per track, tracks drawn from ``tracks`` by ``seed``).

    ``realism`` (an env realism profile, e.g. ``"rc"``) records in that world: the
    frames written are the ones the driver saw (latency and camera noise included),
    labelled with the commands it gave.

    ``frame_hook(obs, info)`` is called with each frame before the driver answers it (the human
    driver's window). Returns a summary: rows written, per-drive track seeds, interventions,
    recovery rows.
    """
    if laps < 1 or every < 1:
        raise ValueError(f"laps and every must be at least 1 (got {laps}, {every})")
    if driver.action_mode not in ("continuous", "steer"):
        raise ValueError(f"recording needs a continuous or steer driver, not {driver.action_mode!r}")
    pool = track_set(style, tracks)
    rng = np.random.default_rng(seed)
    chosen = [int(pool[i]) for i in (rng.permutation(len(pool))[:laps] if laps <= len(pool)
                                     else rng.integers(0, len(pool), size=laps))]
    n = len(chosen)
    sees = driver_env_kwargs(driver)
    modes = [sees["obs_mode"]] if isinstance(sees["obs_mode"], str) else list(sees["obs_mode"])
    if "camera" in modes and (tuple(sees.get("camera_shape", camera_shape)) != tuple(camera_shape)
                              or tuple(sees.get("cameras", cameras)) != tuple(cameras)):
        raise ValueError(f"the driver sees {'x'.join(map(str, sees['camera_shape']))} frames of cameras "
                         f"{','.join(sees['cameras'])}: record with the same size and cameras "
                         "(--height, --width, --cameras)")
    # the recorded cameras, and whatever else the driver observes (rays, proprio...)
    obs_mode = ["camera"] + [m for m in modes if m != "camera"]
    core = DriveCore(n, style, obs_mode=obs_mode if len(obs_mode) > 1 else "camera",
                     action_mode=driver.action_mode, termination="intervene",
                     camera_shape=camera_shape, cameras=cameras, tracks=sorted(set(chosen)),
                     target_speed=target_speed, realism=realism)
    core.reset_cars(np.arange(n), [seed + i for i in range(n)], {"track_seed": chosen})
    driver.reset(n)
    plan = plan or RecoveryPlan()
    phase = np.zeros(n, dtype=np.int64)
    drift_dir = np.zeros(n)
    drift_steps = np.zeros(n, dtype=np.int64)
    car = core.world.car
    cam_keys = ["camera"] if len(cameras) == 1 else [f"camera_{c}" for c in cameras]
    written = recovery_rows = 0
    info = {"style": style, "track_seeds": chosen, "driver": getattr(driver, "builtin_name", type(driver).__name__),
            "seed": seed, "recovery": recovery, "every": every, "realism": realism,
            "demonstrator": driver.settings() if hasattr(driver, "settings") else None}
    driver_act = driver_actions(driver, core)
    step = 0

    def act(obs, live):
        """The driver's commands are the labels; the executed ones carry a drift's bias. The
        frame the driver answers is written before the car moves."""
        nonlocal phase, drift_steps, written, recovery_rows
        if frame_hook is not None:
            frame_hook(obs, core.info_arrays())
        actions = np.asarray(driver_act(obs, live), dtype=np.float32)
        steer_cmd, throttle_cmd = _controls(driver.action_mode, actions, n)
        executed = actions.copy()
        if recovery:
            phase, drift_steps = _advance(phase, drift_dir, drift_steps, car.cte, rng, plan, live)
            executed = _with_bias(executed, drift_dir * plan.bias * (phase == DRIFT))
        frames = obs if isinstance(obs, dict) else {cam_keys[0]: obs}
        if step % every == 0:
            for i in np.flatnonzero(live & (phase != DRIFT)):
                images = {c: frames[k][i] for c, k in zip(cameras, cam_keys)}
                writer.write(i * EPISODE_CLOCK + step, images, float(steer_cmd[i]), float(max(throttle_cmd[i], 0.0)),
                             float(max(-throttle_cmd[i], 0.0)), float(car.speed[i]),
                             recovery=bool(phase[i] == CORRECT), episode=i, track_seed=chosen[i])
                written += 1
                recovery_rows += int(phase[i] == CORRECT)
        return executed

    def on_step(s: Step):
        nonlocal step
        step = s.k
        if progress is not None:
            progress(1)

    with UdacityWriter(out, cameras, fmt, quality, info=info) as writer:
        _, live = drive_until_done(core, act, on_step=on_step, max_steps=max_steps,
                                   until=lambda: (car.laps >= 1) | (car.finished != 0))
    return {"rows": written, "recovery_rows": recovery_rows, "drives": n, "track_seeds": chosen,
            "interventions": int(car.interventions.sum()), "steps": int(car.steps.max()),
            "completed": int((~live).sum())}


def _controls(mode: str, actions: np.ndarray, n: int):
    """The driver's (steering, throttle) commands as recorded labels."""
    if mode == "continuous":
        a = actions.reshape(n, 2)
        return a[:, 0], a[:, 1]
    return actions.reshape(n), np.zeros(n)  # steer: the speed controller gives no throttle label


def _with_bias(actions: np.ndarray, bias: np.ndarray) -> np.ndarray:
    """Steering (column 0 in both the continuous and the steer mode) pushed by ``bias``."""
    out = actions.reshape(len(bias), -1).copy()
    out[:, 0] = np.clip(out[:, 0] + bias, -1, 1)
    return out


def _advance(phase, drift_dir, drift_steps, cte, rng, plan: RecoveryPlan, live):
    """One step of each car's normal -> drift -> correct -> normal cycle."""
    phase = phase.copy()
    start = live & (phase == NORMAL) & (rng.random(len(phase)) < plan.p_start)
    drift_dir[start] = rng.choice([-1.0, 1.0], size=int(start.sum()))
    drift_steps[start] = 0
    phase[start] = DRIFT
    drift_steps[phase == DRIFT] += 1
    to_correct = (phase == DRIFT) & ((np.abs(cte) >= plan.drift_cte) | (drift_steps >= plan.max_drift_steps))
    phase[to_correct] = CORRECT
    back = (phase == CORRECT) & ~to_correct & (np.abs(cte) <= plan.done_cte)
    phase[back] = NORMAL
    return phase, drift_steps
