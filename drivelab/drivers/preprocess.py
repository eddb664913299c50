"""Deterministic image preprocessing a camera driver applies to live frames and a dataset
to recorded ones, so that training and driving see the same pixels.

:func:`crop` (rows off the top and bottom, given for a 160-row frame and scaled to the
frame's height; the AGBC paper crops 70 and 25), :func:`resize` (H x W; PilotNet takes
66 x 200), :func:`normalize` to [-1, 1] (the AGBC paper), and optionally a JPEG round trip at
the quality the training data was recorded with.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import torch
import torch.nn.functional as F

# 0.2 of full steering = 5 degrees of wheel angle (max 25). On drivelab's cameras (0.8 m
# either side of the centre one) that is the heading that brings the car back over
# about 0.8 m / tan(5 deg) = 9 m: a gentle correction at the 8 m/s target speed.
SIDE_CORRECTION = 0.2
REFERENCE_HEIGHT = 160  # the Udacity frame height the crop rows are given for


def crop_rows(height: int, top: int = 70, bottom: int = 25) -> tuple[int, int]:
    """Rows kept for a frame of ``height``: (first, end) with the crop scaled from 160 rows."""
    k = height / REFERENCE_HEIGHT
    first, end = round(top * k), height - round(bottom * k)
    if end - first < 2:
        raise ValueError(f"crop {top}/{bottom} (of 160 rows) leaves nothing of a {height}-row frame")
    return first, end


def crop(img: np.ndarray, top: int = 70, bottom: int = 25) -> np.ndarray:
    first, end = crop_rows(img.shape[-3], top, bottom)
    return img[..., first:end, :, :]


def resize(img: np.ndarray, shape=(66, 200)) -> np.ndarray:
    """(..., H, W, 3) uint8 -> (..., h, w, 3) uint8, bilinear with antialiasing."""
    lead = img.shape[:-3]
    x = torch.from_numpy(np.array(img, copy=True).reshape(-1, *img.shape[-3:])).permute(0, 3, 1, 2).float()
    y = F.interpolate(x, size=tuple(shape), mode="bilinear", antialias=True, align_corners=False)
    out = y.round_().clamp_(0, 255).to(torch.uint8).permute(0, 2, 3, 1).numpy()
    return out.reshape(*lead, *shape, 3)


def normalize(img) -> np.ndarray:
    """uint8 [0, 255] -> float32 [-1, 1] (the AGBC paper's min-max scaling, centred)."""
    return np.asarray(img, dtype=np.float32) / 127.5 - 1.0



@dataclass(frozen=True)
class Preprocess:
    """Crop, resize and (for live frames) the recording's JPEG quality, as one value."""

    crop_top: int = 70  # rows of a 160-row frame (scaled to the frame's height)
    crop_bottom: int = 25
    shape: tuple[int, int] = (66, 200)  # H x W after the crop
    jpeg_quality: int | None = None  # live frames go through JPEG at this quality (as recorded)

    def __call__(self, frames: np.ndarray) -> np.ndarray:
        """(..., H, W, 3) uint8 -> (..., h, w, 3) uint8."""
        return resize(crop(frames, self.crop_top, self.crop_bottom), self.shape)

    def live(self, frames: np.ndarray) -> np.ndarray:
        """Live camera frames (N, H, W, 3): through JPEG first if the training data was."""
        if self.jpeg_quality:
            frames = jpeg_round_trip(frames, self.jpeg_quality)
        return self(frames)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["shape"] = list(self.shape)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "Preprocess":
        return cls(int(d.get("crop_top", 70)), int(d.get("crop_bottom", 25)), tuple(d.get("shape", (66, 200))),
                   d.get("jpeg_quality"))




def jpeg_round_trip(frames: np.ndarray, quality: int) -> np.ndarray:
    """(N, H, W, 3) frames through JPEG at ``quality`` and back: the artefacts training saw."""
    import io

    from PIL import Image

    out = np.empty_like(frames)
    for i, f in enumerate(frames):
        buf = io.BytesIO()
        Image.fromarray(np.ascontiguousarray(f)).save(buf, "JPEG", quality=int(quality))
        with Image.open(io.BytesIO(buf.getvalue())) as im:
            out[i] = np.asarray(im.convert("RGB"))
    return out


def grey(frames: np.ndarray) -> np.ndarray:
    """(..., 3) uint8 RGB -> (..., 1) uint8 luma (ITU-R 601, OpenCV's and Felix Yu's grey)."""
    luma = frames.astype(np.float32) @ np.array([0.299, 0.587, 0.114], np.float32)
    return luma.round().astype(np.uint8)[..., None]
