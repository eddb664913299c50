"""``drivelab record`` and ``drivelab data stats``: make driving data, look at it."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from .common import check_output_file, emit_json, err, fail, print_table, split_csv
from .world import DRIVER_HELP

data_app = typer.Typer(help="Driving datasets: statistics and histograms.", no_args_is_help=True)


def register(app: typer.Typer) -> None:
    app.command()(record)
    app.add_typer(data_app, name="data")


def record(driver: str = typer.Argument("expert", help=f"{DRIVER_HELP} | human (keyboard / joystick window)"),
           out: Path = typer.Option(..., help="dataset folder to create (IMG/ and driving_log.csv)"),
           style: str = typer.Option("circuit", help="road | circuit | ninety"),
           tracks: Optional[str] = typer.Option(None, help="track set, e.g. circuit/train, or a comma list of track "
                                                         "seeds (default: <style>/train)"),
           track_seed: Optional[int] = typer.Option(None, min=0, help="one track instead of a set"),
           laps: int = typer.Option(1, min=1, help="drives to record: one lap (a road: to its end) on each of this many tracks"),
           cameras: str = typer.Option("center", help="comma list of left,center,right"),
           every: int = typer.Option(1, min=1, help="write every k-th step"),
           image_format: str = typer.Option("jpg", "--format", help="jpg | png"),
           quality: int = typer.Option(90, min=1, max=100, help="JPEG quality (1-100)"),
           recovery: bool = typer.Option(False, help="drift off-centre now and then; keep only the corrections"),
           height: int = typer.Option(160, min=8, max=2048, help="frame height (Udacity: 160)"),
           width: int = typer.Option(320, min=8, max=4096, help="frame width (Udacity: 320)"),
           seed: int = typer.Option(0, min=0, max=2**32 - 1, help="the run's random seed (tracks, starts, drifts)"),
           demonstrator: str = typer.Option("exact", help="exact | human-like (the expert with a reaction delay, "
                                            "steering noise and drifts to either side, corrected)"),
           realism: str = typer.Option("none", help="none | rc (the RC-car world: latency, noise, a narrow track)"),
           max_steps: int = typer.Option(20_000, min=1, max=10_000_000, help="stop every drive after this many steps"),
           json_out: bool = typer.Option(False, "--json", help="print one JSON object on stdout")):
    """Record driving as a Udacity-layout dataset (images per camera, steering, throttle, speed)."""
    from rich.progress import Progress

    from ..data.images import DataError
    from ..data.record import record as record_data
    from ..drivers.saved import load_driver

    cams = tuple(split_csv(cameras))
    try:
        if driver == "human":
            from ..drivers.human import HumanDriver

            drv = HumanDriver()
            if laps != 1:
                fail("a human records one drive at a time (--laps 1)")
        else:
            drv = load_driver(driver, seed=seed)
        if demonstrator == "human-like":
            from ..drivers.experts import HumanLike, _Expert

            if not isinstance(drv, _Expert):
                fail(f"--demonstrator human-like wraps a programmed expert (expert, stanley), not {driver!r}")
            drv = HumanLike(drv, seed=seed)
        elif demonstrator != "exact":
            fail(f"--demonstrator {demonstrator!r}: expected exact or human-like")
        track_set = [track_seed] if track_seed is not None else (tracks or f"{style}/train")
        if isinstance(track_set, str) and "/" not in track_set:  # a list of seeds: "459,206,222"
            if not all(t.strip().isdigit() for t in track_set.split(",")):
                raise ValueError(f"--tracks {tracks!r}: expected a track set such as {style}/train or a comma list "
                                 "of seeds")
            track_set = [int(t) for t in track_set.split(",")]
        hook = drv.show if driver == "human" else None
        with Progress(console=err, transient=True) as bar:
            task = bar.add_task(f"recording {driver} on {style}", total=max_steps)
            summary = record_data(drv, out, style=style, tracks=track_set, laps=laps, cameras=cams, every=every,
                                  fmt=image_format, quality=quality, camera_shape=(height, width),
                                  recovery=recovery, seed=seed, max_steps=max_steps, frame_hook=hook, realism=realism,
                                  progress=lambda k: bar.advance(task, k))
    except (ValueError, DataError, RuntimeError) as exc:
        fail(str(exc))
    summary["out"] = str(out)
    if json_out:
        emit_json(summary)
        return
    print_table(f"recorded {out}", [("rows", f"{summary['rows']:,}"), ("recovery rows", f"{summary['recovery_rows']:,}"),
                                    ("drives", str(summary["drives"])), ("interventions", str(summary["interventions"]))])


@data_app.command("stats")
def data_stats(data: list[Path] = typer.Argument(..., help="Udacity-layout folders or Donkey tubs"),
               out: Optional[Path] = typer.Option(None, help="PNG of the steering and throttle histograms"),
               balance: str = typer.Option("upsample", help="flatten (the AGBC paper) | upsample (the RC-car thesis) | none"),
               skip_bad: bool = typer.Option(False, help="skip malformed rows and missing images, and count them"),
               seed: int = typer.Option(0, min=0, max=2**32 - 1, help="seed of the balancing draw"),
               json_out: bool = typer.Option(False, "--json", help="print one JSON object on stdout")):
    """Counts (rows, images, bad rows) and steering histograms before and after balancing."""
    import numpy as np

    from ..data import DataError, read_datasets
    from ..data.balance import flatten, upsample

    check_output_file(out, "--out")
    try:
        log = read_datasets(data, skip_bad=skip_bad)
    except (DataError, ValueError) as exc:
        fail(str(exc))
    if balance not in ("flatten", "upsample", "none"):
        fail(f"--balance {balance!r}: expected flatten, upsample or none")
    rng = np.random.default_rng(seed)
    idx = {"flatten": lambda: flatten(log.steering, rng), "upsample": lambda: upsample(log.steering, rng),
           "none": lambda: np.arange(len(log))}[balance]()
    images = {c: int((log.paths[c] != "").sum()) for c in log.cameras}
    stats = {"rows": len(log), "bad_rows": log.skipped, "images": images, "drives": int(len(np.unique(log.drives))),
             "recovery_rows": int(log.recovery.sum()), "balance": balance, "rows_after_balance": int(len(idx)),
             "steering_mean": float(log.steering.mean()), "steering_std": float(log.steering.std()),
             "sources": [str(d) for d in data]}
    if out is not None:
        from ..eval.plots import plot_histograms

        stats["plot"] = str(plot_histograms(log, idx, balance, out))
    if json_out:
        emit_json(stats)
        return
    print_table("dataset", [("rows", f"{stats['rows']:,}"), ("bad rows skipped", str(stats["bad_rows"])),
                            *[(f"{c} images", f"{n:,}") for c, n in images.items()],
                            ("drives", str(stats["drives"])), ("recovery rows", f"{stats['recovery_rows']:,}"),
                            (f"rows after {balance}", f"{stats['rows_after_balance']:,}")])
    if out is not None:
        err.print(f"wrote {out}")
