"""Top-down map of a track with the driven trajectory (for render(), videos and plots)."""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from . import parallel_kernel
from . import raster as R

MAP_ROAD = (92, 92, 96)
MAP_GRASS = (62, 122, 52)
MAP_WALL = (150, 50, 40)
MAP_LINE = (235, 235, 235)
TRAIL = (255, 140, 0)


@parallel_kernel
def _map_kernel(out, slot, x0, y1, m, tiles, maps, mf, mi):
    h, w = out.shape[0], out.shape[1]
    half = mf[slot, R.F_HALF]
    walls = mi[slot, R.I_WALLS] != 0
    for r in prange(h):
        for c in range(w):
            x = x0 + (c + 0.5) * m
            y = y1 - (r + 0.5) * m
            off, s = R.sample(tiles, maps, mf, mi, slot, x, y)
            a = abs(off)
            if not (a <= half):
                if walls and a < half + 1.0:
                    col = MAP_WALL
                else:
                    col = MAP_GRASS
            elif a > half - max(m, 0.3):
                col = MAP_LINE
            elif mi[slot, R.I_CLOSED] != 0 and (s < max(m, 0.6) or s > mf[slot, R.F_LENGTH] - max(m, 0.6)):
                col = MAP_LINE
            else:
                col = MAP_ROAD
            out[r, c, 0] = col[0]
            out[r, c, 1] = col[1]
            out[r, c, 2] = col[2]


def map_image(bank, slot: int, x0: float, y1: float, m: float, shape: tuple[int, int]) -> np.ndarray:
    """(rows, cols, 3) uint8 top-down picture of a track: its top-left corner at (x0, y1)
    metres, ``m`` metres a pixel."""
    out = np.empty((*shape, 3), dtype=np.uint8)
    tiles, maps, mf, mi, _ = bank.arrays()
    _map_kernel(out, slot, float(x0), float(y1), float(m), tiles, maps, mf, mi)
    return out


class TrackMap:
    """A square top-down picture of one track and the transform world -> pixel."""

    def __init__(self, bank, slot: int, size: int = 240, margin: float = 10.0, window=None):
        """The whole track, or with ``window=(x, y, span)`` a square of ``span`` metres
        centred on (x, y) (a zoom)."""
        track = bank.track(slot)
        if window is None:
            lo = track.points.min(axis=0) - margin
            hi = track.points.max(axis=0) + margin
            span = float(max(hi - lo))
            centre = 0.5 * (lo + hi)
        else:
            centre, span = np.array(window[:2], dtype=np.float64), float(window[2])
        self.m = span / size  # metres per pixel
        self.x0 = centre[0] - 0.5 * span
        self.y1 = centre[1] + 0.5 * span
        self.size = size
        self.image = map_image(bank, slot, self.x0, self.y1, self.m, (size, size))

    def to_pixels(self, xy: np.ndarray) -> np.ndarray:
        """(..., 2) world metres -> (..., 2) integer (row, col)."""
        xy = np.asarray(xy, dtype=np.float64)
        col = np.floor((xy[..., 0] - self.x0) / self.m).astype(np.int64)
        row = np.floor((self.y1 - xy[..., 1]) / self.m).astype(np.int64)
        return np.stack([row, col], axis=-1)

    def draw(self, trajectory: np.ndarray, car_xy=None, car_yaw: float | None = None,
             marks: np.ndarray | None = None) -> np.ndarray:
        """The map with a trajectory (2 px dots), marks and the car."""
        img = self.image.copy()
        if len(trajectory):
            rc = self.to_pixels(trajectory)
            ok = (rc[:, 0] >= 0) & (rc[:, 0] < self.size) & (rc[:, 1] >= 0) & (rc[:, 1] < self.size)
            col = np.array(TRAIL, dtype=np.uint8)
            r, c = rc[ok, 0], rc[ok, 1]
            for dr, dc in ((0, 0), (1, 0), (0, 1), (1, 1)):  # 2 px wide, visible on a thin road
                img[np.minimum(r + dr, self.size - 1), np.minimum(c + dc, self.size - 1)] = col
        if marks is not None and len(marks):
            for r, c in self.to_pixels(marks):
                img[max(r - 2, 0):r + 3, max(c - 2, 0):c + 3] = (255, 0, 255)
        if car_xy is not None:
            r, c = self.to_pixels(np.asarray(car_xy))
            img[max(r - 2, 0):r + 3, max(c - 2, 0):c + 3] = (220, 20, 20)
            if car_yaw is not None:
                for k in range(3, 8):
                    rr = int(r - k * math.sin(car_yaw))
                    cc = int(c + k * math.cos(car_yaw))
                    if 0 <= rr < self.size and 0 <= cc < self.size:
                        img[rr, cc] = (220, 20, 20)
        return img
