"""Ray sensors: K distances to the road edge (or wall), by sphere tracing the distance field.

Inside the road the distance to the nearest edge is ``half_width - |offset|``, an exact
signed distance wherever the road's curvature radius exceeds its half width, so each
sphere-tracing step can safely advance by it. Angles are relative to the car's heading,
positive to the right; results are normalised to [0, 1] by the range.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from . import parallel_kernel
from . import raster as R
from .world import X, Y, YAW

DEFAULT_N_RAYS = 12
DEFAULT_RANGE = 50.0


def default_angles(n: int = DEFAULT_N_RAYS) -> np.ndarray:
    """n angles from -90 deg (left) to +90 deg (right), inclusive."""
    return np.radians(np.linspace(-90.0, 90.0, n))


@njit(cache=True, inline="always")
def trace(tiles, maps, mf, mi, slot, x, y, dx, dy, max_range):
    """Distance from (x, y) along unit (dx, dy) to the road boundary, capped at max_range.

    When the whole ray lies inside the raster's bounding box (nearly always) the grid
    lookups skip the clamps and reuse the tile while the ray stays in it.
    """
    half = mf[slot, R.F_HALF]
    ntx = mi[slot, R.I_NTX]
    gx0 = (x - mf[slot, R.F_OX]) * (1.0 / R.CELL) - 0.5
    gy0 = (y - mf[slot, R.F_OY]) * (1.0 / R.CELL) - 0.5
    gdx = dx * (1.0 / R.CELL)
    gdy = dy * (1.0 / R.CELL)
    gx1 = gx0 + max_range * gdx
    gy1 = gy0 + max_range * gdy
    inside = (min(gx0, gx1) >= 0.0 and max(gx0, gx1) <= ntx * R.TILE - 1.01
              and min(gy0, gy1) >= 0.0 and max(gy0, gy1) <= mi[slot, R.I_NTY] * R.TILE - 1.01)
    tile0 = mi[slot, R.I_TILE0]
    map0 = mi[slot, R.I_MAP0]
    last_key = -1
    b = 0
    t = 0.0
    for _ in range(96):
        if inside:
            gx = gx0 + t * gdx
            gy = gy0 + t * gdy
            ix = int(gx)
            iy = int(gy)
            key = (iy >> R.TILE_SHIFT) * ntx + (ix >> R.TILE_SHIFT)
            if key != last_key:
                b = tile0 + maps[map0 + key]
                last_key = key
            d = half - abs(R.tile_offset(tiles, b, ix & (R.TILE - 1), iy & (R.TILE - 1), gx - ix, gy - iy))
        else:
            d = half - abs(R.sample_offset(tiles, maps, mf, mi, slot, x + t * dx, y + t * dy))
        if not (d >= 1e-3):  # at the edge, or outside the band (NaN)
            return t if t < max_range else max_range
        t += d
        if t >= max_range:
            return max_range
    return t if t < max_range else max_range


@parallel_kernel
def rays_kernel(out, st, slots, angles, max_range, tiles, maps, mf, mi):
    for i in prange(st.shape[1]):
        slot = slots[i]
        for k in range(angles.shape[0]):
            a = st[YAW, i] - angles[k]
            out[i, k] = trace(tiles, maps, mf, mi, slot, st[X, i], st[Y, i],
                              math.cos(a), math.sin(a), max_range) / max_range


def cast(world, angles=None, max_range: float = DEFAULT_RANGE, out=None) -> np.ndarray:
    """(N, K) float32 ray readings in [0, 1]."""
    ang = default_angles() if angles is None else np.ascontiguousarray(angles, dtype=np.float64)
    if out is None:
        out = np.empty((world.n, len(ang)), dtype=np.float32)
    tiles, maps, mf, mi, _ = world.bank.arrays()
    rays_kernel(out, world.state, world.slots, ang, float(max_range), tiles, maps, mf, mi)
    return out
