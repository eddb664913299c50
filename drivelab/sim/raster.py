"""Track rasters: a distance field of signed lateral offset and arc length.

Each track gets a sparse grid of ``CELL``-metre cells, stored in ``TILE`` x ``TILE``
tiles that exist only in a band around the road. A cell holds two float32 channels:

- channel 0: signed lateral offset from the centreline (metres, + right of travel);
  ``BIG`` where the cell is outside the band;
- channel 1: arc length of the nearest centreline point (metres).

Camera, rays and projection all read this one field through :func:`sample`, with
bilinear interpolation, so the offset is exact for straight and gently curved roads
and markings drawn from it stay crisp at any resolution.

Bank layout (what every kernel receives):

- ``tiles`` (P, TILE, TILE, 2) float32: the tile pool of all tracks in the bank;
- ``maps`` (Q,) int32: per track a ``nty * ntx`` grid of tile numbers (local to the
  track's first tile; -1 = no tile);
- ``line`` (R, 4) float64: per track the centreline samples (x, y, heading, curvature);
- ``mf`` (C, NF) float64 and ``mi`` (C, NI) int64: per-slot metadata, columns below.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

CELL = 0.5
TILE = 16
BIG = 1.0e4

# mf columns
F_OX, F_OY, F_LENGTH, F_HALF, F_LANE_CENTER, F_START, F_FINISH, F_DS, F_LANE_WIDTH = range(9)
NF = 9
# mi columns
I_TILE0, I_MAP0, I_NTX, I_NTY, I_LINE0, I_NLINE, I_CLOSED, I_WALLS, I_LANES = range(9)
NI = 9


@njit(cache=True)
def build_raster(points, ds, closed, band):
    """Distance field of one centreline. Returns (origin_x, origin_y, ntx, nty, tile_map, tiles)."""
    n = points.shape[0]
    tsz = CELL * TILE
    ox = points[:, 0].min() - band - CELL
    oy = points[:, 1].min() - band - CELL
    ntx = int((points[:, 0].max() + band + CELL - ox) / tsz) + 1
    nty = int((points[:, 1].max() + band + CELL - oy) / tsz) + 1
    used = np.zeros((nty, ntx), dtype=np.bool_)
    for i in range(n):
        tx0 = max(int((points[i, 0] - band - ox) / tsz), 0)
        tx1 = min(int((points[i, 0] + band - ox) / tsz), ntx - 1)
        ty0 = max(int((points[i, 1] - band - oy) / tsz), 0)
        ty1 = min(int((points[i, 1] + band - oy) / tsz), nty - 1)
        for ty in range(ty0, ty1 + 1):
            for tx in range(tx0, tx1 + 1):
                used[ty, tx] = True
    tile_map = np.full(nty * ntx, -1, dtype=np.int32)
    k = 0
    for ty in range(nty):
        for tx in range(ntx):
            if used[ty, tx]:
                tile_map[ty * ntx + tx] = k
                k += 1
    tiles = np.zeros((k, TILE, TILE, 2), dtype=np.float32)
    tiles[:, :, :, 0] = BIG
    best = np.full((k, TILE, TILE), np.inf)
    band2 = band * band
    nseg = n if closed else n - 1
    for i in range(nseg):
        ax, ay = points[i, 0], points[i, 1]
        j = (i + 1) % n
        dx, dy = points[j, 0] - ax, points[j, 1] - ay
        l2 = dx * dx + dy * dy
        seglen = math.sqrt(l2)
        ix0 = max(int((min(ax, ax + dx) - band - ox) / CELL), 0)
        ix1 = min(int((max(ax, ax + dx) + band - ox) / CELL), ntx * TILE - 1)
        iy0 = max(int((min(ay, ay + dy) - band - oy) / CELL), 0)
        iy1 = min(int((max(ay, ay + dy) + band - oy) / CELL), nty * TILE - 1)
        for iy in range(iy0, iy1 + 1):
            cy = oy + (iy + 0.5) * CELL
            ty = iy // TILE
            for ix in range(ix0, ix1 + 1):
                cx = ox + (ix + 0.5) * CELL
                t = ((cx - ax) * dx + (cy - ay) * dy) / l2
                if t < 0.0:
                    t = 0.0
                elif t > 1.0:
                    t = 1.0
                ex, ey = cx - (ax + t * dx), cy - (ay + t * dy)
                d2 = ex * ex + ey * ey
                if d2 > band2:
                    continue
                tx = ix // TILE
                tid = tile_map[ty * ntx + tx]
                if tid < 0:
                    continue
                ly, lx = iy - ty * TILE, ix - tx * TILE
                if d2 < best[tid, ly, lx]:
                    best[tid, ly, lx] = d2
                    cross = dx * (cy - ay) - dy * (cx - ax)  # > 0: left of travel
                    dist = math.sqrt(d2)
                    tiles[tid, ly, lx, 0] = -dist if cross > 0.0 else dist
                    tiles[tid, ly, lx, 1] = i * ds + t * seglen
    return ox, oy, ntx, nty, tile_map, tiles


@njit(cache=True, inline="always")
def _fetch(tiles, maps, mi, slot, ix, iy, ch):
    ntx = mi[slot, I_NTX]
    if ix < 0 or iy < 0:
        return BIG
    tx = ix // TILE
    ty = iy // TILE
    if tx >= ntx or ty >= mi[slot, I_NTY]:
        return BIG
    t = maps[mi[slot, I_MAP0] + ty * ntx + tx]
    if t < 0:
        return BIG
    return tiles[mi[slot, I_TILE0] + t, iy - ty * TILE, ix - tx * TILE, ch]


@njit(cache=True)
def sample(tiles, maps, mf, mi, slot, x, y):
    """Bilinear (offset, s) at world point (x, y); offset is BIG outside the band."""
    gx = (x - mf[slot, F_OX]) / CELL - 0.5
    gy = (y - mf[slot, F_OY]) / CELL - 0.5
    fx0 = math.floor(gx)
    fy0 = math.floor(gy)
    ix = int(fx0)
    iy = int(fy0)
    fx = gx - fx0
    fy = gy - fy0
    o00 = _fetch(tiles, maps, mi, slot, ix, iy, 0)
    o10 = _fetch(tiles, maps, mi, slot, ix + 1, iy, 0)
    o01 = _fetch(tiles, maps, mi, slot, ix, iy + 1, 0)
    o11 = _fetch(tiles, maps, mi, slot, ix + 1, iy + 1, 0)
    if o00 >= BIG or o10 >= BIG or o01 >= BIG or o11 >= BIG:
        return BIG, 0.0
    off = (o00 * (1 - fx) + o10 * fx) * (1 - fy) + (o01 * (1 - fx) + o11 * fx) * fy
    s00 = _fetch(tiles, maps, mi, slot, ix, iy, 1)
    s10 = _fetch(tiles, maps, mi, slot, ix + 1, iy, 1)
    s01 = _fetch(tiles, maps, mi, slot, ix, iy + 1, 1)
    s11 = _fetch(tiles, maps, mi, slot, ix + 1, iy + 1, 1)
    if mi[slot, I_CLOSED]:
        # Unwrap across the start line so interpolation never averages 0 and L.
        length = mf[slot, F_LENGTH]
        half = 0.5 * length
        if s10 - s00 > half:
            s10 -= length
        elif s00 - s10 > half:
            s10 += length
        if s01 - s00 > half:
            s01 -= length
        elif s00 - s01 > half:
            s01 += length
        if s11 - s00 > half:
            s11 -= length
        elif s00 - s11 > half:
            s11 += length
    s = (s00 * (1 - fx) + s10 * fx) * (1 - fy) + (s01 * (1 - fx) + s11 * fx) * fy
    if mi[slot, I_CLOSED]:
        length = mf[slot, F_LENGTH]
        if s < 0.0:
            s += length
        elif s >= length:
            s -= length
    return off, s


@njit(cache=True)
def line_at(line, mf, mi, slot, s):
    """Centreline (x, y, heading, curvature) at arc length s, linearly interpolated."""
    n = mi[slot, I_NLINE]
    ds = mf[slot, F_DS]
    closed = mi[slot, I_CLOSED]
    if closed:
        length = mf[slot, F_LENGTH]
        s = s - math.floor(s / length) * length
    u = s / ds
    i = int(math.floor(u))
    f = u - i
    if closed:
        i = i % n
        j = (i + 1) % n
    else:
        if i < 0:
            i, f = 0, u
        if i >= n - 1:
            i, f = n - 2, u - (n - 2)
        j = i + 1
    base = mi[slot, I_LINE0]
    a = line[base + i]
    b = line[base + j]
    dh = b[2] - a[2]
    if dh > math.pi:
        dh -= 2 * math.pi
    elif dh < -math.pi:
        dh += 2 * math.pi
    x = a[0] + f * (b[0] - a[0])
    y = a[1] + f * (b[1] - a[1])
    return x, y, a[2] + f * dh, a[3] + f * (b[3] - a[3])
