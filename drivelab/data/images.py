"""Image files: decode to (H, W, 3) uint8 RGB, encode JPEG/PNG - one place, with PIL."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from PIL import Image, UnidentifiedImageError

FORMATS = {"jpg": "JPEG", "png": "PNG"}
DEFAULT_JPEG_QUALITY = 90


class DataError(ValueError):
    """A dataset file, row or image that cannot be used; the message names it."""


def decode(path: str | Path) -> np.ndarray:
    try:
        with Image.open(path) as im:
            return np.asarray(im.convert("RGB"), dtype=np.uint8)
    except FileNotFoundError:
        raise DataError(f"{path}: image not found") from None
    except (UnidentifiedImageError, OSError) as exc:
        raise DataError(f"{path}: not a readable image ({exc})") from None


def encode(img: np.ndarray, fmt: str = "jpg", quality: int = DEFAULT_JPEG_QUALITY) -> bytes:
    if fmt not in FORMATS:
        raise ValueError(f"unknown image format {fmt!r}; expected one of {', '.join(FORMATS)}")
    buf = io.BytesIO()
    kw = {"quality": int(quality)} if fmt == "jpg" else {}
    Image.fromarray(np.ascontiguousarray(img)).save(buf, FORMATS[fmt], **kw)
    return buf.getvalue()


