"""Videos of drives: MP4 through imageio-ffmpeg, GIF when MP4 cannot be written."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np


def write_video(frames, path: str | Path, fps: int = 20) -> Path:
    """Write frames (each H x W x 3 uint8) to `path`; returns the path written.

    ``.mp4`` uses ffmpeg (the imageio-ffmpeg wheel ships it); if that fails the video is
    written as a GIF next to it. The file appears only when complete (temp + rename).
    """
    import imageio.v3 as iio

    path = Path(path)
    frames = [np.asarray(f, dtype=np.uint8) for f in frames]
    if not frames:
        raise ValueError(f"{path}: no frames to write")
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix.lower() == ".mp4":
        tmp = path.with_name(f".{path.stem}.tmp.mp4")
        try:
            # Even sizes keep yuv420p encoders happy.
            h, w = frames[0].shape[:2]
            frames_even = [f[: h - h % 2, : w - w % 2] for f in frames]
            iio.imwrite(tmp, np.stack(frames_even), plugin="pyav" if _has_pyav() else "FFMPEG", fps=fps,
                        **({} if _has_pyav() else {"macro_block_size": 1}))
            os.replace(tmp, path)
            return path
        except Exception:  # noqa: BLE001 - any ffmpeg failure falls back to GIF
            if tmp.exists():
                tmp.unlink()
            path = path.with_suffix(".gif")
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    iio.imwrite(tmp, np.stack(frames), extension=path.suffix, duration=1000.0 / fps, loop=0)
    os.replace(tmp, path)
    return path


def _has_pyav() -> bool:
    try:
        import av  # noqa: F401
    except ImportError:
        return False
    return True
