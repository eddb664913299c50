"""Track rasters: a distance field of signed lateral offset and arc length.

Each track gets a sparse grid of ``CELL``-metre cells, stored in ``TILE`` x ``TILE``
tiles that exist only in a band around the road. Each stored tile carries a one-cell
apron (its right and bottom neighbours' first column and row), so the four corners of
a bilinear lookup always sit in one tile and :func:`sample` has no branches. A cell holds two float32 channels:

- channel 0: signed lateral offset from the centreline (metres, + right of travel);
  NaN where the cell is outside the band;
- channel 1: arc length of the nearest centreline point (metres).

Camera, rays and projection all read this one field through :func:`sample`, with
bilinear interpolation, so the offset is exact for straight and gently curved roads
and markings drawn from it stay crisp at any resolution.

Bank layout (what every kernel receives):

- ``tiles`` (P, APRON, APRON, 2) float32: the tile pool of all tracks in the bank;
- ``maps`` (Q,) int32: per track a ``nty * ntx`` grid of tile numbers (local to the
  track's first tile; 0 = the track's shared 'outside' tile, all offsets NaN);
- ``line`` (R, 4) float64: per track the centreline samples (x, y, heading, curvature);
- ``mf`` (C, NF) float64 and ``mi`` (C, NI) int64: per-slot metadata, columns below.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

RASTER_VERSION = 1  # bump when the field's layout or values change (names the on-disk cache)
CELL = 0.5
TILE = 16  # cells per tile (a power of two: index math is shifts and masks)
TILE_SHIFT = 4
APRON = TILE + 1  # stored cells per tile side: one extra row/column copied from the neighbours

# mf columns
F_OX, F_OY, F_LENGTH, F_HALF, F_LANE_CENTER, F_START, F_FINISH, F_DS, F_LANE_WIDTH = range(9)
NF = 9
# mi columns
I_TILE0, I_MAP0, I_NTX, I_NTY, I_LINE0, I_NLINE, I_CLOSED, I_WALLS, I_LANES = range(9)
NI = 9


@njit(cache=True, nogil=True)
def _layout(points, band):
    """Raster origin and size, and which tiles the band touches (tile 0: 'outside')."""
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
    # Tile 0 is an 'outside' tile (offset NaN): missing tiles point at it, so lookups never branch.
    tile_map = np.zeros(nty * ntx, dtype=np.int32)
    k = 1
    for ty in range(nty):
        for tx in range(ntx):
            if used[ty, tx]:
                tile_map[ty * ntx + tx] = k
                k += 1
    tiles = np.zeros((k, APRON, APRON, 2), dtype=np.float32)
    tiles[:, :, :, 0] = np.nan
    return ox, oy, ntx, nty, tile_map, tiles


@njit(cache=True, nogil=True)
def _scan_row(tiles, best, tile_map, ntx, ox, oy, band2, ds, i, ax, ay, dx, dy, l2, seglen, iy, ix0, ix1):
    """Offer the cells ix0..ix1 of row iy segment i's nearest point; the nearest segment
    so far wins each cell (strictly nearer: ties keep the earlier segment)."""
    cy = oy + (iy + 0.5) * CELL
    ty = iy // TILE
    ly = iy - ty * TILE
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
        if tid == 0:
            continue
        lx = ix - tx * TILE
        if d2 < best[tid, ly, lx]:
            best[tid, ly, lx] = d2
            dist = math.sqrt(d2)
            tiles[tid, ly, lx, 0] = -dist if dx * (cy - ay) - dy * (cx - ax) > 0.0 else dist  # + right of travel
            tiles[tid, ly, lx, 1] = i * ds + t * seglen


@njit(cache=True, nogil=True)
def _fill_aprons(tiles, tile_map, ntx, nty):
    """Copy the neighbours' first column / row / corner cell into each tile's apron."""
    for ty in range(nty):
        for tx in range(ntx):
            tid = tile_map[ty * ntx + tx]
            if tid == 0:
                continue
            right = tile_map[ty * ntx + tx + 1] if tx + 1 < ntx else 0
            below = tile_map[(ty + 1) * ntx + tx] if ty + 1 < nty else 0
            diag = tile_map[(ty + 1) * ntx + tx + 1] if (tx + 1 < ntx and ty + 1 < nty) else 0
            for j in range(TILE):
                for ch in range(2):
                    tiles[tid, j, TILE, ch] = tiles[right, j, 0, ch]
                    tiles[tid, TILE, j, ch] = tiles[below, 0, j, ch]
            for ch in range(2):
                tiles[tid, TILE, TILE, ch] = tiles[diag, 0, 0, ch]


@njit(cache=True, nogil=True, inline="always")
def _end_reach(points, v, w, ux, uy, band, joined):
    """How far past vertex v (toward travel ``(ux, uy)`` leaving it backwards) the cells
    nearest to v reach, with w the neighbouring vertex: ``band`` at an open end or a turn
    of 90 degrees or more, else ``band * sin(turn)`` (the wedge between the normals)."""
    if not joined:
        return band
    ex, ey = points[w, 0] - points[v, 0], points[w, 1] - points[v, 1]
    el = math.sqrt(ex * ex + ey * ey)
    if el == 0.0:
        return band
    cos_turn = -(ex * ux + ey * uy) / el
    if cos_turn <= 0.0:
        return band
    return band * math.sqrt(max(0.0, 1.0 - cos_turn * cos_turn))


@njit(cache=True, nogil=True, inline="always")
def _cross(xa, ya, xb, yb, cy, lo, hi):
    """Widen [lo, hi] by where the edge (a, b) crosses the row y = cy, if it does."""
    if (ya - cy) * (yb - cy) <= 0.0 and ya != yb:
        xc = xa + (cy - ya) * (xb - xa) / (yb - ya)
        return min(lo, xc), max(hi, xc)
    return lo, hi


@njit(cache=True, nogil=True)
def build_raster(points, ds, closed, band):
    """Distance field of one centreline. Returns (origin_x, origin_y, ntx, nty, tile_map, tiles).

    Each segment visits only the cells of its strip: along the segment, extended at each
    end by what the bend there needs (the cells nearest to a vertex on the outside of a
    bend lie in the wedge between the two normals: ``band * sin(turn)`` along), and
    ``band`` to either side. That is every cell the segment can be nearest to, so the
    field equals :func:`build_raster_reference`'s (tested), at a fraction of the visits.
    """
    n = points.shape[0]
    ox, oy, ntx, nty, tile_map, tiles = _layout(points, band)
    best = np.full((tiles.shape[0], TILE, TILE), np.inf)
    band2 = band * band
    nseg = n if closed else n - 1
    nxc, nyc = ntx * TILE, nty * TILE
    for i in range(nseg):
        ax, ay = points[i, 0], points[i, 1]
        j = (i + 1) % n
        dx, dy = points[j, 0] - ax, points[j, 1] - ay
        l2 = dx * dx + dy * dy
        if l2 == 0.0:
            continue
        seglen = math.sqrt(l2)
        ux, uy = dx / seglen, dy / seglen
        # how far past each end this segment's nearest cells reach: the turn at that vertex
        ext0 = _end_reach(points, i, (i - 1) % n, ux, uy, band, closed or i > 0)
        ext1 = _end_reach(points, j, (j + 1) % n, -ux, -uy, band, closed or j < n - 1)
        margin = 0.5 * CELL  # cell centres vs the exact region, and rounding
        s0, s1 = -ext0 - margin, seglen + ext1 + margin
        w = band + margin
        # the strip's four corners; scan its rows, and in each row the x-range inside it
        x0, y0 = ax + s0 * ux - w * uy, ay + s0 * uy + w * ux
        x1, y1 = ax + s1 * ux - w * uy, ay + s1 * uy + w * ux
        x2, y2 = ax + s1 * ux + w * uy, ay + s1 * uy - w * ux
        x3, y3 = ax + s0 * ux + w * uy, ay + s0 * uy - w * ux
        iy0 = max(int((min(min(y0, y1), min(y2, y3)) - oy) / CELL), 0)
        iy1 = min(int((max(max(y0, y1), max(y2, y3)) - oy) / CELL) + 1, nyc - 1)
        for iy in range(iy0, iy1 + 1):
            cy = oy + (iy + 0.5) * CELL
            lo, hi = _cross(x0, y0, x1, y1, cy, 1e30, -1e30)
            lo, hi = _cross(x1, y1, x2, y2, cy, lo, hi)
            lo, hi = _cross(x2, y2, x3, y3, cy, lo, hi)
            lo, hi = _cross(x3, y3, x0, y0, cy, lo, hi)
            if lo > hi:
                continue
            ix0 = max(int((lo - ox) / CELL) - 1, 0)
            ix1 = min(int((hi - ox) / CELL) + 1, nxc - 1)
            _scan_row(tiles, best, tile_map, ntx, ox, oy, band2, ds, i, ax, ay, dx, dy, l2, seglen, iy, ix0, ix1)
    _fill_aprons(tiles, tile_map, ntx, nty)
    return ox, oy, ntx, nty, tile_map, tiles


@njit(cache=True, nogil=True)
def build_raster_reference(points, ds, closed, band):
    """The brute-force distance field (every segment visits every cell of its bounding
    box plus the band): the oracle :func:`build_raster` is tested against."""
    n = points.shape[0]
    ox, oy, ntx, nty, tile_map, tiles = _layout(points, band)
    best = np.full((tiles.shape[0], TILE, TILE), np.inf)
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
            _scan_row(tiles, best, tile_map, ntx, ox, oy, band2, ds, i, ax, ay, dx, dy, l2, seglen, iy, ix0, ix1)
    _fill_aprons(tiles, tile_map, ntx, nty)
    return ox, oy, ntx, nty, tile_map, tiles


@njit(cache=True, inline="always")
def _unwrap(v, ref, length):
    half = 0.5 * length
    if v - ref > half:
        return v - length
    if ref - v > half:
        return v + length
    return v


@njit(cache=True, inline="always")
def _cell(maps, mf, mi, slot, x, y):
    """Tile, cell within it and bilinear weights of world point (x, y)."""
    ntx = mi[slot, I_NTX]
    gx = min(max((x - mf[slot, F_OX]) * (1.0 / CELL) - 0.5, 0.0), ntx * TILE - 1.001)
    gy = min(max((y - mf[slot, F_OY]) * (1.0 / CELL) - 0.5, 0.0), mi[slot, I_NTY] * TILE - 1.001)
    ix = int(gx)
    iy = int(gy)
    b = mi[slot, I_TILE0] + maps[mi[slot, I_MAP0] + (iy >> TILE_SHIFT) * ntx + (ix >> TILE_SHIFT)]
    return b, ix & (TILE - 1), iy & (TILE - 1), gx - ix, gy - iy


@njit(cache=True, inline="always")
def tile_offset(tiles, b, lx, ly, fx, fy):
    """Bilinear offset inside tile b at cell (lx, ly) with weights (fx, fy)."""
    a = tiles[b, ly, lx, 0] + (tiles[b, ly, lx + 1, 0] - tiles[b, ly, lx, 0]) * fx
    c = tiles[b, ly + 1, lx, 0] + (tiles[b, ly + 1, lx + 1, 0] - tiles[b, ly + 1, lx, 0]) * fx
    return a + (c - a) * fy


@njit(cache=True, inline="always")
def sample_offset(tiles, maps, mf, mi, slot, x, y):
    """Only the bilinear offset at (x, y) (NaN outside the band): half the loads of
    :func:`sample`, for the camera's ground and the rays, which rarely need s."""
    b, lx, ly, fx, fy = _cell(maps, mf, mi, slot, x, y)
    return tile_offset(tiles, b, lx, ly, fx, fy)


@njit(cache=True, inline="always")
def sample(tiles, maps, mf, mi, slot, x, y):
    """Bilinear (offset, s) at world point (x, y).

    The offset is NaN wherever any corner lies outside the band (NaN spreads through
    the blend, so no branch is needed), and every caller tests "inside" in a form that
    NaN fails, e.g. ``not (abs(off) <= half)``. Points beyond the raster's bounding box
    are clamped onto its border, which is outside the band.
    """
    b, lx, ly, fx, fy = _cell(maps, mf, mi, slot, x, y)
    o00 = tiles[b, ly, lx, 0]
    o10 = tiles[b, ly, lx + 1, 0]
    o01 = tiles[b, ly + 1, lx, 0]
    o11 = tiles[b, ly + 1, lx + 1, 0]
    s00 = tiles[b, ly, lx, 1]
    s10 = tiles[b, ly, lx + 1, 1]
    s01 = tiles[b, ly + 1, lx, 1]
    s11 = tiles[b, ly + 1, lx + 1, 1]
    a = o00 + (o10 - o00) * fx
    off = a + (o01 + (o11 - o01) * fx - a) * fy
    if mi[slot, I_CLOSED]:
        # Unwrap across the start line so interpolation never averages 0 and L.
        length = mf[slot, F_LENGTH]
        s10 = _unwrap(s10, s00, length)
        s01 = _unwrap(s01, s00, length)
        s11 = _unwrap(s11, s00, length)
        a = s00 + (s10 - s00) * fx
        s = a + (s01 + (s11 - s01) * fx - a) * fy
        if s < 0.0:
            s += length
        elif s >= length:
            s -= length
        return off, s
    a = s00 + (s10 - s00) * fx
    return off, a + (s01 + (s11 - s01) * fx - a) * fy


@njit(cache=True, inline="always")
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
