"""Reports of an evaluation: CSV, JSON, a seed-001-style markdown table, pictures, videos."""

from __future__ import annotations

import csv
import io
import json
from contextlib import ExitStack
from pathlib import Path

import numpy as np

from .evaluate import EvaluationResult
from ..files import atomic_write

# a drive video's frames after the first: 30 s at 20 fps; a longer episode is time-lapsed
VIDEO_FRAMES = 600




def pct(x) -> str:
    return "-" if x is None else f"{100 * x:.1f} %"


def num(x, fmt="{:.1f}") -> str:
    return "-" if x is None else fmt.format(x)


def markdown_table(results: list[dict]) -> str:
    """The neuroevolution study's Table 1's shape: one row per driver, MLHP as percentages."""
    lines = ["| Driver | Suite | Avg. MLHP | Best MLHP | Avg. Eval | Best Eval | Laps | Interv./lap | Autonomy |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    for r in results:
        s = r["summary"]
        lines.append(f"| {r['driver']} | {r['suite']} v{r['suite_version']} | {pct(s['mlhp_mean'])} | "
                     f"{pct(s['mlhp_best'])} | {num(s['eval_mean'])} | {num(s['eval_best'])} | "
                     f"{num(s['laps_mean'], '{:.2f}')} | {num(s['interventions_per_lap'], '{:.2f}')} | "
                     f"{pct(s['autonomy'])} |")
    return "\n".join(lines) + "\n"


def write_report(result: EvaluationResult, out: str | Path, driver=None, videos: bool = True) -> dict[str, Path]:
    """results.csv, table.md, a PNG per track, videos of the best and worst episode (by
    Eval) and, last, results.json into `out`: a folder with results.json holds the whole
    report. Returns what was written."""
    from ..sim.bank import TrackBank
    from .track_picture import plot_track

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").unlink(missing_ok=True)  # until the new one is written last, the folder holds no report
    for stale in [*out.glob("track_*.png"), *out.glob("best_episode.*"), *out.glob("worst_episode.*")]:
        stale.unlink()  # an earlier report's pictures and videos: this one writes its own
    written: dict[str, Path] = {}
    data = result.to_json()
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(result.episodes[0]))
    writer.writeheader()
    writer.writerows(result.episodes)
    for name, text in (("results.csv", buf.getvalue()), ("table.md", markdown_table([data]))):
        atomic_write(out / name, text)
        written[name] = out / name
    from ..envs.realism import get_profile, track_params
    from ..sim.vehicle import VehicleParams

    bank = TrackBank(capacity=4)
    style = result.suite.episodes[0].style
    params = track_params(get_profile(result.suite.episodes[0].realism), style, VehicleParams().half_width) or None
    by_track: dict[int, list[int]] = {}
    for i, e in enumerate(result.suite.episodes):
        by_track.setdefault(e.track_seed, []).append(i)
    for seed, idx in by_track.items():
        if not result.trajectories:
            break
        xyc = np.concatenate([result.trajectories[i]["xy_cte"] for i in idx])
        marks = np.concatenate([result.trajectories[i]["interventions"] for i in idx])
        rows = [result.episodes[i] for i in idx]
        title = (f"{result.driver} on {style} {seed}: {np.mean([r['distance'] for r in rows]):.0f} m, "
                 f"MLHP {pct(np.mean([r['mlhp'] or 0 for r in rows]))}, "
                 f"{sum(r['interventions'] for r in rows)} interventions")
        name = f"track_{style}_{seed}.png"
        ends = [(*result.trajectories[i]["xy_cte"][-1, :2], result.episodes[i].get("end", "?"))
                for i in idx if len(result.trajectories[i]["xy_cte"])]
        written[name] = plot_track(bank, bank.slot(style, seed, params), out / name, trajectory=xyc[:, :2],
                                   cte=xyc[:, 2], marks=marks, title=title, ends=ends)
    if videos and driver is not None:
        written.update(write_videos(driver, result, out))
    atomic_write(out / "results.json", json.dumps(data, indent=2) + "\n")
    written["results.json"] = out / "results.json"
    return written


def write_videos(driver, result: EvaluationResult, out: Path, missing_only: bool = False) -> dict[str, Path]:
    """best_episode.mp4 and worst_episode.mp4 (by Eval) into `out`, each the drive its
    numbers come from: drawn from the evaluation's poses when it kept them, else driven
    again by `driver`, alone when the drive retraces the evaluated one, else within the
    whole evaluation driven again; with ``missing_only`` those already there (as .mp4 or
    .gif) are kept."""
    from .drive import DriveDiverged
    from .evaluate import evaluate
    from .video import VideoWriter

    written, batch = {}, []  # batch: the episodes drawn from the evaluation driven again
    alone = bool(result.trajectories)  # re-driving an episode alone needs its positions to retrace
    evals = [r["eval"] if r["eval"] is not None else -1.0 for r in result.episodes]
    for label, i in (("best", int(np.argmax(evals))), ("worst", int(np.argmin(evals)))):
        path = out / f"{label}_episode.mp4"
        if missing_only and (path.exists() or path.with_suffix(".gif").exists()):
            continue
        if result.poses:  # the evaluated drive itself, step by step: no driving at all
            with VideoWriter(path) as video:
                draw_episode(result, i, video.write)
            written[f"{label}.mp4"] = video.path
            continue
        if alone:
            try:  # the episode alone, retracing the evaluated drive: exact for most drivers
                with VideoWriter(path) as video:
                    record_episode(driver, result, i, video.write)
                written[f"{label}.mp4"] = video.path
                continue
            except DriveDiverged:  # its actions depend on its company: so will the next episode's
                alone = False
        batch.append((label, i, path))
    if batch:  # the whole evaluation again, these episodes drawn: the very drives evaluated
        with ExitStack() as stack:
            videos = {label: stack.enter_context(VideoWriter(path)) for label, _, path in batch}
            writers: dict[int, list] = {}  # best and worst may be one episode
            for label, i, _ in batch:
                writers.setdefault(i, []).append(videos[label].write)
            draw = {i: (lambda frame, ws=ws: [w(frame) for w in ws], frame_every(result.episodes[i]["steps"]))
                    for i, ws in writers.items()}
            evaluate(driver, result.suite, seed=result.seed, keep_trajectories=False, videos=draw)
        written.update({f"{label}.mp4": video.path for label, video in videos.items()})
    return written


def draw_episode(result: EvaluationResult, i: int, on_frame, max_frames: int = VIDEO_FRAMES) -> None:
    """Draw episode i of an evaluation kept with ``keep_poses`` from its poses, each frame to
    ``on_frame``: the frames :func:`record_episode` draws (the same time-lapse), without the
    driver and without stepping the simulator, so for any driver they show the drive evaluated."""
    from ..envs.drive import DriveCore
    from ..envs.render import FrameRenderer
    from ..sim import world as W
    from .drive import frame_text
    from .evaluate import POSE_ROWS, episode_options, suite_env_kwargs
    from .video import overlay

    e, poses = result.suite.episodes[i], result.poses[i]
    steps = len(poses) - 1
    every = frame_every(steps, max_frames)
    core = DriveCore(1, e.style, **suite_env_kwargs(result.suite))
    core.reset_cars(np.arange(1), [result.seed + i], episode_options([e]))  # its track and palette
    st, ev, car = core.world.state, core.world.events, core.world.car
    renderer = FrameRenderer(core, car=0)
    for k, row in enumerate(poses):
        st[list(POSE_ROWS), 0] = row[:-1]
        ev[W.E_INTERVENED, 0] = int(row[-1])
        if k == 0:
            renderer.reset()
            on_frame(renderer.frame())
            continue
        renderer.record()
        if k % every == 0 or k == steps:
            on_frame(overlay(renderer.frame(), frame_text(core.info_arrays(), car, 0, k, every)))


def frame_every(steps: int, max_frames: int = VIDEO_FRAMES) -> int:
    """The time-lapse that shows ``steps`` steps in at most ``max_frames`` frames after the first."""
    return max(1, -(-steps // max_frames))


def record_episode(driver, result: EvaluationResult, i: int, on_frame, max_frames: int = VIDEO_FRAMES) -> None:
    """Re-drive episode i of an evaluation (same seed, same track), each frame to ``on_frame``:
    the whole episode in at most ``max_frames`` frames after the first (a longer one
    time-lapsed: every k-th step, and its last). With the evaluation's trajectories the
    drive must retrace them (:class:`.drive.DriveDiverged` when it does not)."""
    from .drive import drive
    from .evaluate import episode_options, suite_env_kwargs

    e = result.suite.episodes[i]
    steps = result.episodes[i]["steps"]
    follow = result.trajectories[i]["xy_cte"][:, :2] if result.trajectories else None
    drive(driver, e.style, e.track_seed, steps, seed=result.seed + i, record=True, options=episode_options([e]),
          on_frame=on_frame, frame_every=frame_every(steps, max_frames), follow=follow,
          **suite_env_kwargs(result.suite))
