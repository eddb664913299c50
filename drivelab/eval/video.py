"""Videos of drives: MP4 through imageio-ffmpeg, GIF when MP4 cannot be written."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..files import atomic_path

VIDEO_SUFFIXES = (".mp4", ".gif")


def write_video(frames, path: str | Path, fps: int = 20) -> Path:
    """Write frames (each H x W x 3 uint8) to `path`; returns the path written.

    ``.mp4`` uses ffmpeg (the imageio-ffmpeg wheel ships it); if that fails the video is
    written as a GIF next to it. The file appears only when complete (temp + rename).
    """
    import imageio.v3 as iio

    path = Path(path)
    if path.suffix.lower() not in VIDEO_SUFFIXES:
        raise ValueError(f"{path}: a video is written as {' or '.join(VIDEO_SUFFIXES)}, not {path.suffix or 'no suffix'!r}")
    frames = [np.asarray(f, dtype=np.uint8) for f in frames]
    if not frames:
        raise ValueError(f"{path}: no frames to write")
    if path.suffix.lower() == ".mp4":
        try:
            with atomic_path(path) as tmp:
                h, w = frames[0].shape[:2]  # even sizes keep yuv420p encoders happy
                frames_even = [f[: h - h % 2, : w - w % 2] for f in frames]
                iio.imwrite(tmp, np.stack(frames_even), plugin="pyav" if _has_pyav() else "FFMPEG", fps=fps,
                            **({} if _has_pyav() else {"macro_block_size": 1}))
            return path
        except Exception:  # noqa: BLE001 - any ffmpeg failure falls back to GIF
            path = path.with_suffix(".gif")
    with atomic_path(path) as tmp:
        iio.imwrite(tmp, np.stack(frames), extension=".gif", duration=1000.0 / fps, loop=0)
    return path


def overlay(frame: np.ndarray, text: str) -> np.ndarray:
    """The frame with ``text`` on a dark band at its top-left (step, speed, steering...)."""
    from PIL import Image, ImageDraw

    img = Image.fromarray(np.ascontiguousarray(frame, dtype=np.uint8))
    draw = ImageDraw.Draw(img)
    box = draw.textbbox((4, 3), text)
    draw.rectangle((0, 0, box[2] + 4, box[3] + 3), fill=(0, 0, 0))
    draw.text((4, 3), text, fill=(255, 255, 255))
    return np.asarray(img)


def _has_pyav() -> bool:
    try:
        import av  # noqa: F401
    except ImportError:
        return False
    return True
