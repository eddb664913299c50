"""``drivelab tracks`` and ``drivelab drive``: look at a track, drive one."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

import drivelab

from .common import DEFAULT_TRACK_SEED, check_output_file, emit_json, err, fail, print_table

DRIVER_HELP = "a driver file, a run directory, an SB3 model.zip, or expert | stanley | random"
OBS_MODE_HELP = "what an SB3 model.zip observes where its space's bounds do not say: rays | proprio | state"


def register(app: typer.Typer) -> None:
    app.command()(tracks)
    app.command()(drive)


def tracks(style: str = typer.Option("road", help="road | circuit | ninety | waypoints"),
           track_seed: int = typer.Option(DEFAULT_TRACK_SEED, min=0, help="which track of the style"),
           waypoints: Optional[Path] = typer.Option(None, help="CSV of x,y (metres) for --style waypoints"),
           out: Path = typer.Option(Path("track.png"), help="PNG to write")):
    """Draw a track with its lanes, checkpoints, start and finish."""
    from ..eval.track_picture import PICTURE_FORMATS, plot_track
    from ..sim.bank import TrackBank
    from ..sim.tracks import TrackError

    check_output_file(out, "--out", PICTURE_FORMATS)
    bank = TrackBank(capacity=1)
    try:
        slot = bank.slot(style, track_seed, {"path": str(waypoints)} if waypoints else None)
    except TrackError as exc:
        fail(str(exc))
    tr = bank.track(slot)
    plot_track(bank, slot, out)
    err.print(f"{tr.style} seed {tr.seed}: {tr.length:.0f} m, min radius "
              f"{1 / max(abs(tr.curvature).max(), 1e-9):.1f} m -> {out}")


def drive(driver: str = typer.Argument("expert", help=DRIVER_HELP),
          style: str = typer.Option("road", help="road | circuit | ninety | waypoints"),
          track_seed: int = typer.Option(DEFAULT_TRACK_SEED, min=0, help="which track (2000-2019 are the test tracks)"),
          steps: int = typer.Option(1200, min=1, max=10_000_000, help="steps of 0.05 s"),
          waypoints: Optional[Path] = typer.Option(None, help="CSV of x,y (metres) for --style waypoints"),
          termination: str = typer.Option("intervene", help="terminate | intervene"),
          seed: int = typer.Option(0, min=0, max=2**32 - 1, help="the run's random seed"),
          realism: str = typer.Option("none", help="none | rc (the RC-car world: latency, noise, a narrow track)"),
          device: str = typer.Option("cpu", help="where a torch driver runs: cpu | cuda | auto"),
          obs_mode: Optional[str] = typer.Option(None, help=OBS_MODE_HELP),
          video: Optional[Path] = typer.Option(None, help="write an MP4 (GIF fallback) of the drive"),
          plot: Optional[Path] = typer.Option(None, help="write a PNG of the track and the trajectory"),
          json_out: bool = typer.Option(False, "--json", help="print one JSON object on stdout")):
    """Drive a track and report distance, |cte|, laps, interventions."""
    from rich.progress import Progress

    from ..drivers.saved import load_driver
    from ..eval.drive import drive as run_drive
    from ..eval.track_picture import PICTURE_FORMATS
    from ..eval.video import VIDEO_SUFFIXES

    check_output_file(video, "--video", VIDEO_SUFFIXES)
    check_output_file(plot, "--plot", PICTURE_FORMATS)
    try:
        drv = load_driver(driver, seed=seed, device=device, obs_mode=obs_mode)
    except ValueError as exc:
        fail(str(exc))
    from ..envs.realism import get_profile, track_params
    from ..sim.vehicle import VehicleParams

    try:  # the track as the env builds it (a realism profile may narrow it), for the plot
        params = {"path": str(waypoints)} if waypoints else (
            track_params(get_profile(realism), style, VehicleParams().half_width) or None)
    except ValueError as exc:
        fail(str(exc))
    import contextlib

    from ..eval.video import VideoWriter

    with Progress(console=err, transient=True) as bar, \
            (VideoWriter(video) if video is not None else contextlib.nullcontext()) as writer:
        task = bar.add_task(f"{driver} on {style} {track_seed}", total=steps)
        try:  # frames stream to the video as they are drawn
            metrics, _, traj = run_drive(drv, style, track_seed, steps, termination, seed,
                                         record=video is not None, realism=realism,
                                         on_frame=writer.write if writer else None,
                                         track_params={"path": str(waypoints)} if waypoints else None,
                                         progress=lambda k: bar.advance(task, k))
        except ValueError as exc:
            fail(str(exc))
    metrics = {"driver": driver, **metrics, "drivelab_version": drivelab.__version__}
    if video is not None:
        metrics["video"] = str(writer.path)
    if plot is not None:
        from ..eval.track_picture import plot_track
        from ..sim.bank import TrackBank

        bank = TrackBank(capacity=1)
        plot_track(bank, bank.slot(style, track_seed, params), plot, trajectory=traj,
                   title=f"{driver} on {style} {track_seed}: {metrics['distance']:.0f} m, "
                         f"{metrics['interventions']} interventions")
        metrics["plot"] = str(plot)
    if json_out:
        emit_json(metrics)
        return

    def show(value) -> str:
        return "-" if value is None else f"{value:.2f}" if isinstance(value, float) else str(value)

    keys = ("steps", "distance", "mean_abs_cte", "laps", "interventions", "off_track", "finished")
    print_table(f"{driver} on {style} track {track_seed} ({termination})", [(k, show(metrics[k])) for k in keys])
    for key in ("video", "plot"):
        if key in metrics:
            err.print(f"{key}: {metrics[key]}")
