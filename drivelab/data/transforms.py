"""Image transforms and augmentations of the AGBC paper's §4.2 and the RC-car thesis's §3.1.8.

Deterministic preprocessing (part of a driver, applied to live frames too):
:func:`crop` (rows off the top and bottom, given for a 160-row frame and scaled to the
frame's height), :func:`resize` (H x W; PilotNet takes 66 x 200) and :func:`normalize`
to [-1, 1].

Augmentations (training only), each returning the image and its corrected steering:
:func:`flip` (mirror, steering negated), :func:`brightness`, :func:`shift` (horizontal
translation with a steering correction per pixel), :func:`shadow` (a darkened
quadrilateral from the left or right border), :func:`horizon_shift` (the horizon moved
up or down by up to 1/8 of the height, rows below it fixed). Side cameras get
``steering +- side_correction`` (:data:`SIDE_CORRECTION`).

Steering +1 is a full right turn. If the picture moves right (the road appears to the
right), the car is left of where it was and must steer more to the right: ``shift``
adds ``dx * steer_per_px``. A left camera sees what a car 0.8 m left of the centre
would: its label steers right (``+ correction``).

Images are (H, W, 3) uint8 unless a function says otherwise.
"""

from __future__ import annotations

import numpy as np

from ..drivers.preprocess import REFERENCE_HEIGHT, SIDE_CORRECTION, crop, crop_rows, normalize, resize  # noqa: F401


def flip(img: np.ndarray, steering: float):
    return img[:, ::-1].copy(), -steering


def brightness(img: np.ndarray, steering: float, factor: float):
    """Scale brightness (all channels) by ``factor``; the steering is unchanged."""
    return np.clip(img.astype(np.float32) * factor, 0, 255).astype(np.uint8), steering


def shift(img: np.ndarray, steering: float, dx: int, steer_per_px: float = 0.004):
    """Translate by ``dx`` pixels (+ = right), edge pixels repeated; steering + dx * k."""
    w = img.shape[1]
    cols = np.clip(np.arange(w) - int(dx), 0, w - 1)
    return img[:, cols].copy(), steering + dx * steer_per_px


def shadow(img: np.ndarray, steering: float, rng: np.random.Generator, darkness=(0.4, 0.8)):
    """A random quadrilateral from the left or right border, darkened."""
    h, w = img.shape[:2]
    x_top, x_bottom = rng.uniform(0.15, 0.85, size=2) * w
    yy, xx = np.mgrid[0:h, 0:w]
    boundary = x_top + (x_bottom - x_top) * yy / max(h - 1, 1)
    mask = xx < boundary if rng.random() < 0.5 else xx >= boundary
    out = img.astype(np.float32)
    out[mask] *= rng.uniform(*darkness)
    return out.astype(np.uint8), steering


def horizon_shift(img: np.ndarray, steering: float, dy: float, horizon: float = 0.4):
    """Move the horizon row (at ``horizon`` of the height) by ``dy`` pixels, rows below
    it fixed, rows above stretched: a perspective change as on a hill."""
    h = img.shape[0]
    hz = horizon * (h - 1)
    y = np.arange(h, dtype=np.float64)
    new_hz = np.clip(hz + dy, 1.0, h - 2.0)
    src = np.where(y <= new_hz, y * hz / new_hz, hz + (y - new_hz) * (h - 1 - hz) / (h - 1 - new_hz))
    rows = np.clip(np.round(src).astype(np.int64), 0, h - 1)
    return img[rows].copy(), steering


class Augment:
    """A random mix of the augmentations, drawn per sample from a given generator.

    Probabilities and ranges follow the AGBC paper (flip 0.5, brightness 0.5-1.2, shift up
    to 10 % of the width, shadow, horizon up to 1/8 of the height) and the RC-car thesis
    (brightness, flip).
    """

    def __init__(self, flip: float = 0.5, brightness=(0.5, 1.2), shift_frac: float = 0.1,
                 steer_per_px: float | None = None, shadow: float = 0.3, horizon: float = 0.3):
        self.p_flip, self.brightness, self.shift_frac = flip, brightness, shift_frac
        self.steer_per_px, self.p_shadow, self.p_horizon = steer_per_px, shadow, horizon

    def __call__(self, img: np.ndarray, steering: float, rng: np.random.Generator):
        if rng.random() < self.p_flip:
            img, steering = flip(img, steering)
        if self.brightness is not None:
            img, steering = brightness(img, steering, rng.uniform(*self.brightness))
        if self.shift_frac > 0:
            w = img.shape[1]
            max_dx = max(1, int(self.shift_frac * w))
            # 0.004 per pixel of a 200-wide PilotNet input; scaled to other widths
            k = self.steer_per_px if self.steer_per_px is not None else 0.004 * 200 / w
            img, steering = shift(img, steering, int(rng.integers(-max_dx, max_dx + 1)), k)
        if rng.random() < self.p_shadow:
            img, steering = shadow(img, steering, rng)
        if rng.random() < self.p_horizon:
            img, steering = horizon_shift(img, steering, rng.uniform(-1, 1) * img.shape[0] / 8)
        return img, float(np.clip(steering, -1.0, 1.0))

    def to_dict(self) -> dict:
        return {"flip": self.p_flip, "brightness": list(self.brightness) if self.brightness else None,
                "shift_frac": self.shift_frac, "steer_per_px": self.steer_per_px, "shadow": self.p_shadow,
                "horizon": self.p_horizon}
