"""Drive videos: frames per second of a whole video, against drawing the frames alone.

    python benchmarks/bench_video.py [--frames 1000] [--suite seed003]

First the encoder alone: frames already drawn, written to MP4. Then the workload
``eval --out`` runs: re-drive an episode (the programmed expert on circuit 3,
``intervene``), draw each 240 x 560 frame (camera view, top-down map, the text band) and
stream it to the encoder. Its floor is the same drive drawing the same frames into a
list, in the same process: the ratio says what the encoder adds to drawing (it runs in
ffmpeg's own process, beside the drawing). Then the same on a walled track (ninety 3),
one track picture, and a whole
``drivelab eval --out`` of a random driver with videos against one without.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def eval_seconds(suite: str, out: Path, videos: bool) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "drivelab.cli", "eval", "random", "--suite", suite, "--out", str(out),
                    *([] if videos else ["--no-videos"])], check=True, capture_output=True)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=1000)
    ap.add_argument("--suite", default="seed003", help="the suite of the eval --out row ('' skips it)")
    args = ap.parse_args()
    from drivelab.drivers import builtin_driver
    from drivelab.eval.drive import drive
    from drivelab.eval.track_picture import plot_track
    from drivelab.eval.video import VideoWriter
    from drivelab.sim.bank import TrackBank

    driver = builtin_driver("expert")
    drive(driver, "circuit", 3, 20, record=True, on_frame=lambda f: None)  # compile and warm the kernels
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        t0 = time.perf_counter()
        _, frames, _ = drive(driver, "circuit", 3, args.frames - 1, record=True)
        draw = args.frames / (time.perf_counter() - t0)
        t0 = time.perf_counter()
        with VideoWriter(tmp / "e.mp4") as video:
            for frame in frames:
                video.write(frame)
        encode = args.frames / (time.perf_counter() - t0)
        del frames
        print(f"writing {args.frames:,} drawn frames (240x560) to MP4: {encode:,.0f} frames/s")
        t0 = time.perf_counter()
        with VideoWriter(tmp / "v.mp4") as video:
            _, _, traj = drive(driver, "circuit", 3, args.frames - 1, record=True, on_frame=video.write)
        whole = args.frames / (time.perf_counter() - t0)
        size = video.path.stat().st_size
        print(f"video of {args.frames:,} frames (240x560): {whole:,.0f} frames/s written, drawing alone "
              f"{draw:,.0f} frames/s, ratio {whole / draw:.0%} ({size / 1024:,.0f} KB, {video.path.suffix})")
        # a walled track: the camera view's walls come from the traced wall fan
        drive(driver, "ninety", 3, 20, record=True, on_frame=lambda f: None)
        t0 = time.perf_counter()
        with VideoWriter(tmp / "w.mp4") as video:
            drive(driver, "ninety", 3, args.frames - 1, record=True, on_frame=video.write)
        print(f"video of a walled track (ninety 3), {args.frames:,} frames: "
              f"{args.frames / (time.perf_counter() - t0):,.0f} frames/s written")
        bank = TrackBank(capacity=1)
        t0 = time.perf_counter()
        plot_track(bank, bank.slot("circuit", 3, None), tmp / "t0.png", trajectory=traj[:, :2], title="circuit 3")
        first = time.perf_counter() - t0  # matplotlib's import and font cache included
        t0 = time.perf_counter()
        plot_track(bank, bank.slot("circuit", 3, None), tmp / "t.png", trajectory=traj[:, :2], title="circuit 3")
        print(f"track picture: {(time.perf_counter() - t0) * 1000:,.0f} ms ({first * 1000:,.0f} ms for the "
              f"process's first)")
        if args.suite:
            without = eval_seconds(args.suite, tmp / "a", videos=False)
            with_videos = eval_seconds(args.suite, tmp / "b", videos=True)
            print(f"drivelab eval random --suite {args.suite} --out: {with_videos:.1f} s with its two videos, "
                  f"{without:.1f} s without, ratio {with_videos / without:.2f}x")


if __name__ == "__main__":
    main()
