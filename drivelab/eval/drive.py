"""One drive of one driver on one track: metrics, and optionally the video frames."""

from __future__ import annotations

import numpy as np

from ..drivers.base import driver_env_kwargs
from ..envs.drive import DriveCore
from ..envs.loop import Step, driver_actions, drive_until_done
from ..envs.render import FrameRenderer
from .video import overlay


class DriveDiverged(RuntimeError):
    """A re-drive left the positions it was to retrace: the driver's actions depend on the
    cars it drives beside (random draws shared across a batch, batch-dependent arithmetic)."""


def frame_text(info: dict, car, i: int, steps: int, frame_every: int) -> str:
    """The text band of car ``i``'s video frame after ``steps`` steps (``info``: the
    core's ``info_arrays`` of this step; ``car``: the world's car view)."""
    speedup = f" (x{frame_every})" if frame_every > 1 else ""
    return (f"step {steps}{speedup} | {float(info['speed'][i]):4.1f} m/s | steer {float(car.steer[i]):+.2f} rad | "
            f"cte {float(info['cte'][i]):+.2f} m | interventions: {int(info['interventions'][i])}")


def drive(driver, style: str, track_seed: int, steps: int, termination: str = "intervene",
          seed: int = 0, record: bool = False, progress=None, track_params: dict | None = None,
          tracks=None, options: dict | None = None, on_frame=None, frame_every: int = 1,
          follow: np.ndarray | None = None, **env_kwargs) -> tuple[dict, list[np.ndarray], np.ndarray]:
    """Drive up to `steps` steps (until the episode ends in ``terminate`` mode or the road's end).

    ``tracks`` is the env's track pool (default: just ``track_seed``; a car's seeded
    draws depend on the pool, so re-driving an evaluation episode passes the suite's);
    ``options`` are extra reset options (a start pose). With ``record``, each frame goes
    to ``on_frame`` as it is drawn (a video writer) when given, else into the returned list;
    ``frame_every`` k > 1 draws the first frame, every k-th step's and the last (a time-lapse,
    the text band saying "x k"). ``follow`` (T, 2): the positions the drive must retrace (an
    evaluated episode's, step by step); leaving them raises :class:`DriveDiverged`.

    Returns (metrics, frames, trajectory). Metrics: ``distance`` (m), ``mean_abs_cte``
    (m), ``laps`` (None on open roads), ``interventions``, ``off_track`` (events),
    ``finished``, ``steps``.
    """
    if steps < 1:
        raise ValueError(f"steps must be at least 1, got {steps}")
    if frame_every < 1:
        raise ValueError(f"frame_every must be at least 1, got {frame_every}")
    core = DriveCore(1, style, termination=termination, tracks=tracks or [track_seed], track_params=track_params,
                     **{**driver_env_kwargs(driver), **env_kwargs})
    core.reset_cars(np.arange(1), [seed], {**(options or {}), "track_seed": track_seed})
    driver.reset(1)
    car = core.world.car
    frames = []
    keep = on_frame or frames.append
    renderer = FrameRenderer(core, car=0) if record else None
    if record:
        renderer.reset()
        keep(renderer.frame())
    traj = [np.array([car.x[0], car.y[0]])]
    abs_cte, off_events = [], 0

    def on_step(s: Step):
        nonlocal off_events
        info = core.info_arrays(core.world.events)
        abs_cte.append(abs(float(info["cte"][0])))
        off_events += int(info["off_track"][0])
        traj.append(np.array([car.x[0], car.y[0]]))
        if follow is not None and (s.k > len(follow) or np.abs(traj[-1] - follow[s.k - 1]).max() > 1e-6):
            raise DriveDiverged(f"the drive left the one it retraces at step {s.k}")
        if record:
            renderer.record()
        if record and (s.k % frame_every == 0 or s.ended[0] or s.k == steps):
            keep(overlay(renderer.frame(), frame_text(info, car, 0, s.k, frame_every)))
        if progress is not None:
            progress(1)

    done_steps, _ = drive_until_done(core, driver_actions(driver, core), on_step=on_step, max_steps=steps)
    info = core.info_arrays()
    metrics = {
        "style": style, "track_seed": int(track_seed), "termination": termination, "seed": seed,
        "steps": done_steps,
        "distance": float(info["distance"][0]),
        "mean_abs_cte": float(np.mean(abs_cte)),
        "laps": int(info["laps"][0]) if core.closed[0] else None,
        "interventions": int(info["interventions"][0]),
        "off_track": off_events,
        "finished": bool(info["finished"][0]),
    }
    return metrics, frames, np.array(traj)
