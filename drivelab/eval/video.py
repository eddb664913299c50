"""Videos of drives: MP4 streamed to ffmpeg (the imageio-ffmpeg wheel ships it), GIF when
ffmpeg cannot run.

Frames go to ffmpeg as they are drawn, so its encoder works on the other core while the
next frame renders, and a long drive never sits in memory whole.
"""

from __future__ import annotations

import functools
import os
from pathlib import Path

import numpy as np

from ..files import temp_beside

VIDEO_SUFFIXES = (".mp4", ".gif")
PRESET = "veryfast"  # libx264: ~2x the speed of its default for a few % more bytes on these frames


class VideoWriter:
    """``with VideoWriter(path) as video: video.write(frame)``, frames H x W x 3 uint8.

    The file appears only when complete (temp + rename); an exception inside the block
    leaves nothing. :attr:`path` is the file written: ``.gif`` beside a requested
    ``.mp4`` when ffmpeg cannot be started.
    """

    def __init__(self, path: str | Path, fps: int = 20):
        path = Path(path)
        if path.suffix.lower() not in VIDEO_SUFFIXES:
            raise ValueError(f"{path}: a video is written as {' or '.join(VIDEO_SUFFIXES)}, not {path.suffix or 'no suffix'!r}")
        self.path, self.fps = path, fps
        self._gif: list[np.ndarray] | None = [] if path.suffix.lower() == ".gif" else None
        self._encoder = None
        self._size: tuple[int, int] | None = None

    def __enter__(self) -> "VideoWriter":
        if self._gif is None:
            try:
                import imageio_ffmpeg
                imageio_ffmpeg.get_ffmpeg_exe()
            except Exception:  # noqa: BLE001 - no ffmpeg binary: a GIF instead
                self.path, self._gif = self.path.with_suffix(".gif"), []
        self._tmp = temp_beside(self.path)
        return self

    def write(self, frame: np.ndarray) -> None:
        frame = np.asarray(frame, dtype=np.uint8)
        if self._gif is not None:
            self._gif.append(frame)
            return
        h, w = frame.shape[:2]
        if self._encoder is None:
            import imageio_ffmpeg

            self._size = (w - w % 2, h - h % 2)  # even sizes keep yuv420p encoders happy
            self._encoder = imageio_ffmpeg.write_frames(
                str(self._tmp), self._size, fps=self.fps, codec="libx264", macro_block_size=1,
                output_params=["-preset", PRESET], ffmpeg_log_level="error")
            self._encoder.send(None)
        self._encoder.send(np.ascontiguousarray(frame[: self._size[1], : self._size[0]]))

    def __exit__(self, exc_type, exc, tb) -> None:
        try:
            if self._encoder is not None:
                self._encoder.close()  # waits for ffmpeg to finish the file
            if exc_type is None:
                if self._gif is not None and self._gif:
                    import imageio.v3 as iio

                    iio.imwrite(self._tmp, np.stack(self._gif), extension=".gif",
                                duration=1000.0 / self.fps, loop=0)
                elif self._encoder is None:
                    raise ValueError(f"{self.path}: no frames to write")
                os.replace(self._tmp, self.path)
        finally:
            self._tmp.unlink(missing_ok=True)  # still there only when the video is not whole


def write_video(frames, path: str | Path, fps: int = 20) -> Path:
    """Write frames (an iterable of H x W x 3 uint8) to `path`; returns the path written
    (``.gif`` beside a requested ``.mp4`` when ffmpeg cannot be started)."""
    with VideoWriter(path, fps) as video:
        for frame in frames:
            video.write(frame)
    return video.path


@functools.lru_cache(maxsize=256)
def _glyph(ch: str) -> tuple[np.ndarray, np.ndarray | None]:
    """One character of Pillow's default font as alpha masks: the columns of its advance,
    and the few it spills into the next character's (None when it spills nothing)."""
    from PIL import Image, ImageDraw, ImageFont

    font = ImageFont.load_default()
    advance = int(round(font.getlength(ch)))
    img = Image.new("L", (advance + 4, _LINE_H), 0)
    ImageDraw.Draw(img).text((0, 0), ch, fill=255, font=font)
    mask = np.asarray(img)
    spill = mask[:, advance:]
    return mask[:, :advance], (spill if spill.any() else None)


_LINE_H = 15  # the default font's ascent + descent (10 + 3) and a little room
_PAD_X, _PAD_Y = 4, 3


def overlay(frame: np.ndarray, text: str) -> np.ndarray:
    """The frame with ``text`` in white on a dark band at its top-left (step, speed, ...).

    Characters are drawn once each and then copied: Pillow lays out the default font with
    integer advances and no kerning, so the line is the one it would draw, at a small part
    of the cost of drawing it anew on every frame."""
    glyphs = [_glyph(c) for c in text]
    mask = np.concatenate([g for g, _ in glyphs] + [np.zeros((_LINE_H, 4), np.uint8)], axis=1)
    x = 0
    for g, spill in glyphs:
        x += g.shape[1]
        if spill is not None:
            part = mask[:, x:x + spill.shape[1]]
            np.maximum(part, spill[:, :part.shape[1]], out=part)
    out = np.array(frame, dtype=np.uint8, copy=True)
    band_h = min(out.shape[0], _LINE_H + 2 * _PAD_Y)
    band_w = min(out.shape[1], mask.shape[1] + 2 * _PAD_X)
    out[:band_h, :band_w] = 0
    m = mask[: band_h - _PAD_Y, : band_w - _PAD_X]
    out[_PAD_Y:_PAD_Y + m.shape[0], _PAD_X:_PAD_X + m.shape[1]] = m[..., None]
    return out
