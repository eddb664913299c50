"""Closed-loop evaluation: every episode of a suite runs batched in one World.

``evaluate(driver, suite)`` puts one car per episode on its track, steps them together
until each episode ends (terminated, its laps done, the road's end, or its step cap),
and turns what happened into per-episode rows and a summary with the metrics of
:mod:`drivelab.eval.metrics`. The same driver and suite always give the same numbers.

A long evaluation (a large network on a suite of 25 laps runs for an hour on one core)
can keep a checkpoint: every few minutes the whole drive in flight - the World, the
driver with its per-car state, the metrics so far - is pickled, and an evaluation cut off
and started again with the same checkpoint goes on from there to the numbers of an
uninterrupted one.
"""

from __future__ import annotations

import hashlib
import pickle
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import drivelab

from ..drivers.base import driver_env_kwargs
from ..envs.drive import DriveCore
from ..envs.loop import Step, driver_actions, drive_until_done
from ..envs.render import FrameRenderer
from ..files import atomic_write
from ..sim import world as W
from . import metrics as M
from .drive import frame_text
from .video import overlay
from .suites import Suite


# What a drive video draws at each step: the pose the camera and the map need, the text
# band's numbers, and whether the safety driver stepped in (the map's marks).
POSE_ROWS = (W.X, W.Y, W.YAW, W.SPEED, W.STEER, W.STEP_CTE, W.INTERVENTIONS)


@dataclass
class EvaluationResult:
    suite: Suite
    driver: str
    seed: int
    episodes: list[dict]
    summary: dict
    trajectories: list[dict] = field(default_factory=list, repr=False)  # x, y, |cte|, intervention points
    driver_fingerprint: str | None = None  # drivers.saved.driver_fingerprint of the driver, when known
    poses: list[np.ndarray] = field(default_factory=list, repr=False)  # per episode (steps + 1, 8): POSE_ROWS, intervened

    def to_json(self) -> dict:
        return {
            "suite": self.suite.name, "suite_version": self.suite.version, "driver": self.driver,
            **({"driver_fingerprint": self.driver_fingerprint} if self.driver_fingerprint else {}),
            "drivelab_version": drivelab.__version__, "seed": self.seed,
            "n_episodes": self.suite.n_episodes, "track_seeds": self.suite.track_seeds,
            "episodes": self.episodes, "summary": self.summary,
        }


def end_reason(episode, steps: int, laps: int | None, finished: bool, crashed: bool) -> str:
    """Why an episode ended: its goal reached, a wall, the road left, or the step limit."""
    if finished:
        return "finished"
    if episode.laps and laps is not None and laps >= episode.laps:
        return "laps done"
    if crashed:
        return "crash"
    if steps >= episode.max_steps or episode.termination == "intervene":
        return "time limit"
    return "off track"


def evaluate(driver, suite: Suite, name: str | None = None, seed: int = 0, progress=None,
             keep_trajectories: bool = True, expert: EvaluationResult | None = None,
             videos: dict | None = None, keep_poses: bool = False, checkpoint: str | Path | None = None,
             checkpoint_every_s: float = 300.0) -> EvaluationResult:
    """Run every episode of `suite` with `driver`; `progress(k)` is called per step.

    With ``expert`` (an evaluation of the expert on the same suite) each episode also
    reports its progress relative to the expert's on the same episode. ``videos``
    ({episode index: (on_frame, k)}) draws those episodes as they are driven, the first
    frame, every k-th step's and the last (the frames of :func:`.drive.drive`). With
    ``keep_poses`` the result holds every episode's poses step by step, from which
    :func:`.report.draw_episode` draws the very drive evaluated without driving it again.

    With ``checkpoint`` (a file) the drive in flight is saved there every
    ``checkpoint_every_s`` seconds, and a checkpoint already there for this driver, suite,
    seed and options is resumed from; the file is removed when the drive ends. (Not with
    ``videos``, whose frames go to the caller as they are drawn, nor for a driver that
    cannot be pickled: those drive from the start.)
    """
    eps = suite.episodes
    first = eps[0]
    for e in eps:
        if (e.termination, e.cte_limit, e.target_speed, e.style, e.realism) != \
                (first.termination, first.cte_limit, first.target_speed, first.style, first.realism):
            raise ValueError(f"suite {suite.name}: episodes differ in termination, cte_limit, speed, style "
                             "or realism")
    n = len(eps)
    saved = _Checkpoint(checkpoint, driver, suite, seed, keep_trajectories, keep_poses, checkpoint_every_s) \
        if checkpoint is not None and not videos else None
    state = saved.load() if saved is not None else None
    if state is None:
        core = DriveCore(n, first.style, **suite_env_kwargs(suite), **driver_env_kwargs(driver))
        core.reset_cars(np.arange(n), [seed + i for i in range(n)], episode_options(eps))
        driver.reset(n)
        state = {"core": core, "driver": driver, "live": np.ones(n, dtype=bool), "steps": 0,
                 "crashed": np.zeros(n, dtype=bool), "eq1_sum": np.zeros(n),
                 # steps up to each episode's last completed lap (lap time excludes a partial lap)
                 "lap_steps": np.zeros(n),
                 "steps_log": [],  # per step: live, (x, y, |cte|), intervened
                 "poses_log": []}  # per step (N, 8), the start's first
    elif progress is not None:
        progress(state["steps"])
    core, driver = state["core"], state["driver"]  # a resumed drive's own, with the cars' state
    crashed, eq1_sum, lap_steps = state["crashed"], state["eq1_sum"], state["lap_steps"]
    steps_log: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = state["steps_log"]
    poses_log: list[np.ndarray] = state["poses_log"]
    car, happened = core.world.car, core.world.event  # the state and this step's events, by name
    max_cte = np.array([e.max_cte for e in eps])
    max_steps = np.array([e.max_steps for e in eps])
    laps_goal = np.array([e.laps if e.laps is not None else np.inf for e in eps], dtype=np.float64)

    def pose() -> np.ndarray:
        return np.concatenate([core.world.state[list(POSE_ROWS)], core.world.events[W.E_INTERVENED][None]]).T

    if keep_poses and not poses_log:
        poses_log.append(pose())
    drawn = {}  # episode index: (its renderer, on_frame, k)
    for i, (on_frame, every) in (videos or {}).items():
        drawn[i] = (FrameRenderer(core, car=i), on_frame, every)
        drawn[i][0].reset()
        on_frame(drawn[i][0].frame())

    def on_step(s: Step):
        cte = np.abs(car.step_cte)
        eq1_sum[s.live] += M.eq1(cte[s.live], max_cte[s.live])
        if keep_trajectories:
            steps_log.append((s.live, np.stack([car.x, car.y, np.minimum(cte, 99.0)], axis=1),
                              happened.intervened != 0))
        if keep_poses:
            poses_log.append(np.where(s.live[:, None], pose(), np.nan))
        lap_steps[:] = np.where(s.live & (happened.lap != 0), car.steps, lap_steps)
        crashed[:] |= s.live & s.terminated & (car.finished == 0)
        info = None
        for i, (renderer, on_frame, every) in drawn.items():
            if s.live[i]:
                renderer.record()
                if car.steps[i] % every == 0 or s.ended[i]:
                    info = core.info_arrays(core.world.events) if info is None else info
                    on_frame(overlay(renderer.frame(), frame_text(info, car, i, int(car.steps[i]), every)))
        if progress is not None:
            progress(1)
        state["steps"] += 1
        if saved is not None and saved.due():
            saved.save({**state, "live": s.live & ~s.ended})  # drive_until_done freezes the ended on resume

    drive_until_done(core, driver_actions(driver, core), on_step=on_step, live=state["live"],
                     until=lambda: (car.laps >= laps_goal) | (car.steps >= max_steps))
    if saved is not None:
        saved.remove()
    rows = []
    for i, e in enumerate(eps):
        steps = int(car.steps[i])
        closed = bool(core.closed[i])
        laps = int(car.laps[i]) if closed else None
        m = eq1_sum[i] / steps if steps else None
        rows.append({
            "track_seed": e.track_seed, "steps": steps, "distance": float(car.distance[i]),
            "progress": float(car.progress[i]), "mlhp": m, "eval": M.eval_score(car.distance[i], m),
            "laps": laps, "lap_time": M.lap_time(int(lap_steps[i]), laps) if closed else None,
            "lap_steps": int(lap_steps[i]),
            "interventions": int(car.interventions[i]), "finished": bool(car.finished[i]),
            "crashed": bool(crashed[i]), "checkpoints": int(car.checkpoints[i]),
            "end": end_reason(e, steps, laps, bool(car.finished[i]), bool(crashed[i])),
            "progress_vs_expert": None if expert is None else
            M.relative_progress(car.progress[i], expert.episodes[i]["progress"]),
        })
    result = EvaluationResult(suite, name or type(driver).__name__, seed, rows, _summary(rows, suite))
    if keep_trajectories and steps_log:
        alive = np.stack([a for a, _, _ in steps_log])  # (T, N)
        xyc = np.stack([x for _, x, _ in steps_log])  # (T, N, 3)
        hit = np.stack([h for _, _, h in steps_log]) & alive
        result.trajectories = [{"xy_cte": xyc[alive[:, i], i], "interventions": xyc[hit[:, i], i, :2]}
                               for i in range(n)]
    if keep_poses:
        log = np.stack(poses_log)  # (T + 1, N, 8): an ended car's steps are NaN
        result.poses = [log[: 1 + int(car.steps[i]), i] for i in range(n)]
    return result


class _Checkpoint:
    """evaluate()'s drive in flight on disk, for this driver, suite, seed and options only."""

    def __init__(self, path, driver, suite: Suite, seed: int, keep_trajectories: bool, keep_poses: bool,
                 every_s: float):
        from ..drivers.saved import driver_fingerprint

        self.path, self.every_s, self.last = Path(path), every_s, time.monotonic()
        try:
            fingerprint = driver_fingerprint(driver)
        except TypeError:  # a driver kind with no file format (a seeded random driver): its pickle
            try:
                fingerprint = hashlib.sha256(pickle.dumps(driver)).hexdigest()
            except (pickle.PicklingError, TypeError, AttributeError):
                fingerprint = None
        self.key = (fingerprint, suite.name, suite.version, seed, keep_trajectories, keep_poses)
        self.enabled = fingerprint is not None

    def load(self) -> dict | None:
        if not self.enabled or not self.path.is_file():
            return None
        try:
            data = pickle.loads(self.path.read_bytes())
        except Exception:  # a file from another version or cut mid-write: drive from the start
            return None
        return data["state"] if isinstance(data, dict) and data.get("key") == self.key else None

    def due(self) -> bool:
        return self.enabled and time.monotonic() - self.last >= self.every_s

    def save(self, state: dict) -> None:
        try:
            blob = pickle.dumps({"key": self.key, "state": state}, protocol=pickle.HIGHEST_PROTOCOL)
        except (pickle.PicklingError, TypeError, AttributeError):  # e.g. a driver holding a process
            self.enabled = False
            return
        atomic_write(self.path, blob)
        self.last = time.monotonic()

    def remove(self) -> None:
        self.path.unlink(missing_ok=True)


def suite_env_kwargs(suite: Suite) -> dict:
    """The env settings a suite fixes (its episodes share them): termination, limits,
    speed, realism, and the pool of its tracks (which a car's seeded draws depend on)."""
    e = suite.episodes[0]
    return {"termination": e.termination, "cte_limit": e.cte_limit, "target_speed": e.target_speed,
            "realism": e.realism, "tracks": sorted({x.track_seed for x in suite.episodes})}


def episode_options(episodes) -> dict:
    """The reset options that put each car at its episode's track and start pose."""
    return {"track_seed": [e.track_seed for e in episodes], "start_offset": [e.start_offset for e in episodes],
            "start_heading": [e.start_heading for e in episodes]}


def _summary(rows: list[dict], suite: Suite) -> dict:
    first = suite.episodes[0]
    intervene = first.termination == "intervene"
    open_road = rows[0]["laps"] is None
    steps = sum(r["steps"] for r in rows)
    interventions = sum(r["interventions"] for r in rows)
    distance = sum(r["distance"] for r in rows)
    laps = None if open_road else sum(r["laps"] for r in rows)
    ml = M.summarize([r["mlhp"] for r in rows])
    ev = M.summarize([r["eval"] for r in rows])
    return {
        "mlhp_mean": ml["mean"], "mlhp_std": ml["std"], "mlhp_best": ml["best"], "mlhp_worst": ml["worst"],
        "eval_mean": ev["mean"], "eval_std": ev["std"], "eval_best": ev["best"], "eval_worst": ev["worst"],
        "distance_mean": float(np.mean([r["distance"] for r in rows])),
        "laps_mean": None if open_road else float(np.mean([r["laps"] for r in rows])),
        "finished_fraction": float(np.mean([r["finished"] for r in rows])) if open_road else None,
        "interventions": interventions if intervene else None,
        "interventions_per_lap": M.interventions_per_lap(interventions, laps) if intervene and not open_road else None,
        "lap_time_mean": M.lap_time(sum(r["lap_steps"] for r in rows), laps) if not open_road else None,
        "interventions_per_km": M.interventions_per_km(interventions, distance) if intervene and open_road else None,
        "interventions_per_5min": M.interventions_per_5min(interventions, steps) if intervene else None,
        "autonomy": M.autonomy(interventions, steps) if intervene else None,
        "crash_rate": None if intervene else M.crash_rate([r["crashed"] for r in rows]),
        "checkpoints_mean": float(np.mean([r["checkpoints"] for r in rows])),
        "progress_vs_expert": M.summarize([r["progress_vs_expert"] for r in rows])["mean"],
    }
