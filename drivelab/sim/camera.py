"""Front cameras: a pinhole on a flat ground plane, rendered straight at observation size.

Geometry (docs/contracts.md): horizontal FOV 80 degrees, 1.3 m above the ground, pitched
8 degrees down, ``left``/``right`` cameras 0.8 m to the side of ``center``. The focal
length is ``f = (W / 2) / tan(fov / 2)`` with square pixels and the principal point
at the image centre, so a ground point at lateral offset X and forward distance Z seen
by a level camera lands at column ``W/2 + f X / Z`` and row ``H/2 + f h / Z``.

Because the camera is rigid and the ground flat, each pixel's ground point in the car
frame is fixed and computed once per camera shape (:class:`CameraRig`). Better still,
the samples of one image row lie on a straight line on the ground, evenly spaced: the
render kernel walks that line across the track's distance field in fixed point and
reads one bilinear offset per sample. Rows whose ground footprint is larger than
``aa_cell`` are supersampled (up to 4 across by 4 along, each axis by its own
footprint) so distant lane markings do not alias.

On tracks with walls the walls are vertical, so where a ray meets one depends only on
its horizontal direction: each car's camera first sphere-traces a fan of directions
(``WALL_FAN`` per image column, spanning every sample's direction) through the distance
field to the first wall, and each sample reads the hit of its nearest direction in the
fan, then decides wall, ground or sky from its own slope, as a raycaster does. The
ray-by-ray path (``scanline=False``: every sample traced on its own, ground read sample by
sample) is the reference both the scanline walk and the fan are tested against.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numba import njit, prange

from . import parallel_kernel
from . import raster as R
from .world import X, Y, YAW

CAMERA_OFFSETS = {"left": -0.8, "center": 0.0, "right": 0.8}
WALL_HEIGHT = 1.5
MAX_SS = 4
WALL_FAN = 8  # traced wall directions per image column (a sample is at most 1/16 column from its own)
WALL_RANGE = 80.0  # metres: rays above the horizon look this far for a wall

# palette rows
ASPHALT, GRASS, WHITE, YELLOW, SKY_HIGH, SKY_LOW, WALL_A, WALL_B = range(8)
NPALETTE = 8
DEFAULT_PALETTE = np.array([
    [92, 92, 96],     # asphalt
    [62, 122, 52],    # grass
    [235, 235, 235],  # white markings
    [230, 190, 40],   # yellow centre line
    [120, 170, 225],  # sky at the top
    [200, 220, 240],  # sky at the horizon
    [170, 60, 50],    # wall stripe A
    [225, 225, 225],  # wall stripe B
], dtype=np.float32)


@dataclass(frozen=True)
class CameraSpec:
    shape: tuple[int, int] = (80, 80)  # H x W
    fov_deg: float = 80.0
    height: float = 1.3
    pitch_deg: float = 8.0
    forward: float = 1.0  # metres ahead of the CG (on the hood)
    aa_cell: float = R.CELL  # supersample rows whose footprint exceeds this (metres); 0 = off


class CameraRig:
    """Per-sample ray table of one camera shape, packed: ``samples`` (S, 4) float32.

    Row v's samples start at ``row_start[v]``, ``counts[v]`` per pixel, pixel after
    pixel (a compact table stays in cache while every car reads it). A sample holds the
    unit horizontal direction in the car frame (forward, right), the slope of the ray
    (rise per metre of horizontal travel) and the horizontal distance at which it meets
    the ground (-1 for rays above the horizon). ``fan`` (K, 2) holds the wall fan's unit
    directions (forward, right) and ``sample_fan`` each sample's nearest one.
    """

    def __init__(self, spec: CameraSpec):
        h, w = spec.shape
        if h < 8 or w < 8:
            raise ValueError(f"camera shape {spec.shape} is too small (at least 8x8)")
        self.spec = spec
        self.f = (w / 2.0) / math.tan(math.radians(spec.fov_deg) / 2.0)
        p = math.radians(spec.pitch_deg)
        ss = np.ones((h, 2), dtype=np.int64)  # per row: sub-samples across (u) and along (v)
        if spec.aa_cell > 0:
            for v in range(h):
                ss[v] = self._row_ss(v, p, spec)
        self.rows_ss = ss
        self.counts = (ss[:, 0] * ss[:, 1]).astype(np.int64)
        rows = []
        for v in range(h):
            nu, nv = ss[v]
            uu = (np.arange(w)[:, None] + ((np.arange(nu) + 0.5) / nu)[None, :]).ravel()  # (w*nu,)
            vv = v + (np.arange(nv) + 0.5) / nv
            xc = (uu[:, None] - w / 2.0) / self.f  # (w*nu, 1)
            yc = (vv[None, :] - h / 2.0) / self.f  # (1, nv)
            dF = math.cos(p) - yc * math.sin(p)
            dU = -math.sin(p) - yc * math.cos(p)
            dR = xc + 0 * yc
            horiz = np.sqrt(dF ** 2 + dR ** 2)
            slope = dU / horiz
            rg = np.where(dU < -1e-9, spec.height / np.maximum(-slope, 1e-12), -1.0)
            rec = np.stack(np.broadcast_arrays(dF / horiz, dR / horiz, slope, rg), axis=-1)  # (w*nu, nv, 4)
            rows.append(rec.reshape(w * nu * nv, 4))
        self.samples = np.ascontiguousarray(np.concatenate(rows), dtype=np.float32)
        # the wall fan: evenly spaced horizontal angles over the samples' span; each sample
        # keeps the index of its nearest
        angle = np.arctan2(self.samples[:, 1].astype(np.float64), self.samples[:, 0])
        lo, hi = float(angle.min()), float(angle.max())
        n_fan = WALL_FAN * w
        fan = np.linspace(lo, hi, n_fan)
        self.fan = np.ascontiguousarray(np.stack([np.cos(fan), np.sin(fan)], axis=1), dtype=np.float32)
        scale = (n_fan - 1) / (hi - lo) if hi > lo else 0.0
        self.sample_fan = np.clip(np.rint((angle - lo) * scale), 0, n_fan - 1).astype(np.int32)
        self.row_start = np.concatenate([[0], np.cumsum(self.counts * w)[:-1]]).astype(np.int64)
        # Scanlines for tracks without walls: on a flat ground a sub-row of samples is a
        # straight line of evenly spaced points in the car frame, at forward distance F,
        # lateral R0 + m * dR for the m-th of its w * nu samples (F < 0: above the horizon,
        # with the ray's slope for the sky's colour).
        lines = np.zeros((h, MAX_SS, 4))
        for v in range(h):
            nu, nv = ss[v]
            for j in range(nv):
                yc = (v + (j + 0.5) / nv - h / 2.0) / self.f
                denom = math.sin(p) + yc * math.cos(p)
                d_f = math.cos(p) - yc * math.sin(p)
                sky_slope = (-math.sin(p) - yc * math.cos(p)) / d_f  # the sky's shade depends on the row only
                if denom > 1e-9:
                    t = spec.height / denom
                    lines[v, j] = (t * d_f, t / self.f * (0.5 / nu - w / 2.0), t / (self.f * nu), sky_slope)
                else:
                    lines[v, j] = (-1.0, 0.0, 0.0, sky_slope)
        self.lines = lines

    def _row_ss(self, v, p, spec) -> int:
        h, w = spec.shape

        def ground(vv):
            yc = (vv - h / 2.0) / self.f
            denom = math.sin(p) + yc * math.cos(p)
            if denom <= 1e-9:
                return math.inf
            t = spec.height / denom
            return t * (math.cos(p) - yc * math.sin(p))

        z0, z1 = ground(v), ground(v + 1.0)
        if math.isinf(z0) and math.isinf(z1):
            return 1, 1  # all sky
        if math.isinf(z0):
            return 2, MAX_SS  # the horizon runs through this row
        depth = z0 - z1
        lateral = z0 / self.f
        n_u = int(min(MAX_SS, max(1, math.ceil(lateral / spec.aa_cell))))
        n_v = int(min(MAX_SS, max(1, math.ceil(depth / spec.aa_cell))))
        return n_u, n_v


@lru_cache(maxsize=32)
def rig(spec: CameraSpec) -> CameraRig:
    return CameraRig(spec)


@njit(cache=True, inline="always")
def _ground_colour(a, half, lanes, tiles, maps, mf, mi, slot, x, y):
    """Palette row of the ground at world point (x, y), |offset| a from the centreline.

    Written as selects with one return (branchy early returns cost more than the
    lookup itself in this hot loop); the arc length, needed only for the dashes of the
    lane divider, is looked up only near it.
    """
    c = ASPHALT
    if half - 0.35 < a < half - 0.2:  # solid edge lines
        c = WHITE
    if not (a <= half):  # off the road, or outside the band (NaN)
        c = GRASS
    if lanes == 2 and a < 0.075:  # dashed lane divider: 3 m dash, 3 m gap
        _, s = R.sample(tiles, maps, mf, mi, slot, x, y)
        if s - 6.0 * math.floor(s * (1.0 / 6.0)) < 3.0:
            c = YELLOW
    return c


@njit(cache=True, inline="always")
def _ground(tiles, maps, mf, mi, slot, x, y, half, lanes):
    a = abs(R.sample_offset(tiles, maps, mf, mi, slot, x, y))
    return _ground_colour(a, half, lanes, tiles, maps, mf, mi, slot, x, y)


@njit(cache=True, inline="always")
def _sky(slope, pal, i):
    t = min(max(slope * 3.0, 0.0), 1.0)
    return (pal[i, SKY_LOW, 0] * (1 - t) + pal[i, SKY_HIGH, 0] * t,
            pal[i, SKY_LOW, 1] * (1 - t) + pal[i, SKY_HIGH, 1] * t,
            pal[i, SKY_LOW, 2] * (1 - t) + pal[i, SKY_HIGH, 2] * t)


@njit(cache=True, inline="always")
def _trace_wall(px, py, dx, dy, tmax, half, slot, tiles, maps, mf, mi):
    """Sphere-trace from (px, py) along the unit direction (dx, dy) to the first wall:
    (distance, arc position there), or (inf, 0) when none is met within ``tmax``."""
    t = 0.0
    for _ in range(64):
        off, s_hit = R.sample(tiles, maps, mf, mi, slot, px + t * dx, py + t * dy)
        d = half - abs(off)
        if not (d >= 0.02):  # at a wall, or outside the band (NaN)
            return t, s_hit
        t += d
        if t >= tmax:
            break
    return math.inf, 0.0


@njit(cache=True, inline="always")
def _shade_wall_hit(t, s_hit, px, py, dx, dy, slope, sky_slope, rg, cam_h, half, slot, pal, i, tiles, maps, mf, mi):
    """Colour of one sample on a walled track whose direction meets a wall at ``t`` (inf: none)."""
    if t < (rg if rg > 0.0 else WALL_RANGE):
        if cam_h + slope * t <= WALL_HEIGHT:
            stripe = WALL_A if s_hit - 4.0 * math.floor(s_hit * 0.25) < 2.0 else WALL_B
            shade = 1.0 / (1.0 + 0.01 * t)
            return pal[i, stripe, 0] * shade, pal[i, stripe, 1] * shade, pal[i, stripe, 2] * shade
        return _sky(sky_slope, pal, i)
    if rg > 0.0:
        col = _ground(tiles, maps, mf, mi, slot, px + rg * dx, py + rg * dy, half, mi[slot, R.I_LANES])
        return pal[i, col, 0], pal[i, col, 1], pal[i, col, 2]
    return _sky(sky_slope, pal, i)


@njit(cache=True, inline="always")
def _camera_pose(st, i, cam_fwd, cam_lat):
    """Car ``i``'s camera position (px, py) and the heading's cosine and sine."""
    cy, sy = math.cos(st[YAW, i]), math.sin(st[YAW, i])
    return st[X, i] + cam_fwd * cy + cam_lat * sy, st[Y, i] + cam_fwd * sy - cam_lat * cy, cy, sy


@parallel_kernel
def wall_fan_kernel(hits, st, slots, cars, cam_lat, cam_fwd, fan, tiles, maps, mf, mi):
    """hits: (len(cars), n_cams, K, 2) float32, the fan's (distance, arc position) of the
    first wall per direction (inf where none); cars on tracks without walls are skipped."""
    nc = cars.shape[0]
    ncam = cam_lat.shape[0]
    n_fan = fan.shape[0]
    for job in prange(nc * ncam * n_fan):
        j = job // (ncam * n_fan)
        c = (job // n_fan) % ncam
        k = job % n_fan
        i = cars[j]
        slot = slots[i]
        if mi[slot, R.I_WALLS] == 0:
            continue
        px, py, cy, sy = _camera_pose(st, i, cam_fwd, cam_lat[c])
        hf, hr = fan[k, 0], fan[k, 1]
        t, s_hit = _trace_wall(px, py, hf * cy + hr * sy, hf * sy - hr * cy, WALL_RANGE, mf[slot, R.F_HALF], slot,
                               tiles, maps, mf, mi)
        hits[j, c, k, 0] = t
        hits[j, c, k, 1] = s_hit


@parallel_kernel
def render_kernel(out, st, slots, cars, cam_lat, cam_fwd, cam_h, samples, row_start, counts, rows_ss, lines,
                  pal, tiles, maps, mf, mi, scanline, sample_fan, hits):
    """out: (len(cars), n_cams, H, W, 3) uint8. One parallel job per image row.

    Tracks without walls are drawn by scanlines (fast), tracks with walls sample by
    sample with the wall fan's ``hits`` (:func:`wall_fan_kernel`); with ``scanline=False``
    (the reference the tests compare against) every sample is traced on its own.
    """
    nc = cars.shape[0]
    ncam = cam_lat.shape[0]
    h = out.shape[2]
    w = out.shape[3]
    for job in prange(nc * ncam * h):
        j = job // (ncam * h)
        c = (job // h) % ncam
        v = job % h
        i = cars[j]
        slot = slots[i]
        walls = mi[slot, R.I_WALLS] != 0
        half = mf[slot, R.F_HALF]
        lanes = mi[slot, R.I_LANES]
        px, py, cy, sy = _camera_pose(st, i, cam_fwd, cam_lat[c])
        ns = counts[v]
        inv = 1.0 / ns
        if scanline and not walls:
            _scan_row(out, j, c, v, i, slot, px, py, cy, sy, lines, rows_ss[v, 0], rows_ss[v, 1], w, pal,
                      tiles, maps, mf, mi, half, lanes)
            continue
        for u in range(w):
            r = 0.0
            g = 0.0
            b = 0.0
            base = row_start[v] + u * ns
            for k in range(base, base + ns):
                hf = samples[k, 0]
                hr = samples[k, 1]
                slope = samples[k, 2]
                rg = samples[k, 3]
                dx = hf * cy + hr * sy
                dy = hf * sy - hr * cy
                sky_slope = lines[v, (k - base) % rows_ss[v, 1], 3]
                if walls:
                    if scanline:
                        t = hits[j, c, sample_fan[k], 0]
                        s_hit = hits[j, c, sample_fan[k], 1]
                    else:
                        t, s_hit = _trace_wall(px, py, dx, dy, rg if rg > 0.0 else WALL_RANGE, half, slot,
                                               tiles, maps, mf, mi)
                    cr, cg, cb = _shade_wall_hit(t, s_hit, px, py, dx, dy, slope, sky_slope, rg, cam_h, half, slot,
                                                 pal, i, tiles, maps, mf, mi)
                elif rg > 0.0:
                    col = _ground(tiles, maps, mf, mi, slot, px + rg * dx, py + rg * dy, half, lanes)
                    cr, cg, cb = pal[i, col, 0], pal[i, col, 1], pal[i, col, 2]
                else:
                    cr, cg, cb = _sky(sky_slope, pal, i)
                r += cr
                g += cg
                b += cb
            out[j, c, v, u, 0] = np.uint8(min(r * inv + 0.5, 255.0))
            out[j, c, v, u, 1] = np.uint8(min(g * inv + 0.5, 255.0))
            out[j, c, v, u, 2] = np.uint8(min(b * inv + 0.5, 255.0))


FIX = 1 << 20  # fixed-point scale of grid coordinates along a scanline


@njit(cache=True, inline="always")
def _scan_row(out, j, c, v, i, slot, px, py, cy, sy, lines, nu, nv, w, pal, tiles, maps, mf, mi, half, lanes):
    """One image row of a track without walls, walked as nv scanlines of w * nu samples.

    Along a scanline the grid coordinates advance by a constant step, so they are
    carried in fixed point (no float-to-int conversion per sample) and the tile is
    looked up again only when the line crosses into the next one.
    """
    m_total = w * nu
    acc = np.zeros((w, 3)) if nu * nv > 1 else np.zeros((1, 3))
    ntx = mi[slot, R.I_NTX]
    nty = mi[slot, R.I_NTY]
    tile0 = mi[slot, R.I_TILE0]
    map0 = mi[slot, R.I_MAP0]
    ox = mf[slot, R.F_OX]
    oy = mf[slot, R.F_OY]
    gmax_x = ntx * R.TILE - 1.01
    gmax_y = nty * R.TILE - 1.01
    for jj in range(nv):
        fwd = lines[v, jj, 0]
        if fwd < 0.0:  # sky
            cr, cg, cb = _sky(lines[v, jj, 3], pal, i)
            if nu * nv == 1:
                for u in range(w):
                    out[j, c, v, u, 0] = np.uint8(min(cr + 0.5, 255.0))
                    out[j, c, v, u, 1] = np.uint8(min(cg + 0.5, 255.0))
                    out[j, c, v, u, 2] = np.uint8(min(cb + 0.5, 255.0))
            else:
                for u in range(w):
                    acc[u, 0] += cr * nu
                    acc[u, 1] += cg * nu
                    acc[u, 2] += cb * nu
            continue
        r0 = lines[v, jj, 1]
        dr = lines[v, jj, 2]
        x0 = px + fwd * cy + r0 * sy
        y0 = py + fwd * sy - r0 * cy
        sx = dr * sy
        sy_ = -dr * cy
        gx0 = (x0 - ox) * (1.0 / R.CELL) - 0.5
        gy0 = (y0 - oy) * (1.0 / R.CELL) - 0.5
        dgx = sx * (1.0 / R.CELL)
        dgy = sy_ * (1.0 / R.CELL)
        gx1 = gx0 + (m_total - 1) * dgx
        gy1 = gy0 + (m_total - 1) * dgy
        inside = (min(gx0, gx1) >= 0.01 and max(gx0, gx1) <= gmax_x
                  and min(gy0, gy1) >= 0.01 and max(gy0, gy1) <= gmax_y)
        fx_i = np.int64(gx0 * FIX + 0.5)
        fy_i = np.int64(gy0 * FIX + 0.5)
        dfx = np.int64(round(dgx * FIX))
        dfy = np.int64(round(dgy * FIX))
        last_key = -1
        b = 0
        for m in range(m_total):
            if inside:
                ix = fx_i >> 20
                iy = fy_i >> 20
                fx = (fx_i & (FIX - 1)) * (1.0 / FIX)
                fy = (fy_i & (FIX - 1)) * (1.0 / FIX)
                key = (iy >> R.TILE_SHIFT) * ntx + (ix >> R.TILE_SHIFT)
                if key != last_key:
                    b = tile0 + maps[map0 + key]
                    last_key = key
                a = abs(R.tile_offset(tiles, b, ix & (R.TILE - 1), iy & (R.TILE - 1), fx, fy))
                fx_i += dfx
                fy_i += dfy
            else:
                a = abs(R.sample_offset(tiles, maps, mf, mi, slot, x0 + m * sx, y0 + m * sy_))
            col = _ground_colour(a, half, lanes, tiles, maps, mf, mi, slot, x0 + m * sx, y0 + m * sy_)
            if nu * nv == 1:
                out[j, c, v, m, 0] = np.uint8(pal[i, col, 0] + 0.5)
                out[j, c, v, m, 1] = np.uint8(pal[i, col, 1] + 0.5)
                out[j, c, v, m, 2] = np.uint8(pal[i, col, 2] + 0.5)
            else:
                u = m // nu
                acc[u, 0] += pal[i, col, 0]
                acc[u, 1] += pal[i, col, 1]
                acc[u, 2] += pal[i, col, 2]
    if nu * nv > 1:
        inv = 1.0 / (nu * nv)
        for u in range(w):
            out[j, c, v, u, 0] = np.uint8(min(acc[u, 0] * inv + 0.5, 255.0))
            out[j, c, v, u, 1] = np.uint8(min(acc[u, 1] * inv + 0.5, 255.0))
            out[j, c, v, u, 2] = np.uint8(min(acc[u, 2] * inv + 0.5, 255.0))


def random_palette(rng: np.random.Generator, strength: float = 1.0) -> np.ndarray:
    """Domain randomisation: jitter every colour and the overall brightness."""
    jitter = rng.uniform(-40.0, 40.0, size=DEFAULT_PALETTE.shape) * strength
    bright = 1.0 + rng.uniform(-0.35, 0.35) * strength
    return np.clip((DEFAULT_PALETTE + jitter) * bright, 0, 255).astype(np.float32)


def render(world, spec: CameraSpec, cameras=("center",), palette=None, cars=None, out=None,
           scanline: bool = True) -> np.ndarray:
    """Render cameras of the given cars: (n_cars, n_cams, H, W, 3) uint8."""
    rg = rig(spec)
    for name in cameras:
        if name not in CAMERA_OFFSETS:
            raise ValueError(f"unknown camera {name!r}; expected one of {', '.join(CAMERA_OFFSETS)}")
    lat = np.array([CAMERA_OFFSETS[c] for c in cameras], dtype=np.float64)
    cars = np.arange(world.n, dtype=np.int64) if cars is None else np.asarray(cars, dtype=np.int64)
    if palette is None:
        palette = np.broadcast_to(DEFAULT_PALETTE, (world.n,) + DEFAULT_PALETTE.shape)
    palette = np.ascontiguousarray(palette, dtype=np.float32)
    h, w = spec.shape
    if out is None:
        out = np.empty((len(cars), len(cameras), h, w, 3), dtype=np.uint8)
    tiles, maps, mf, mi, _ = world.bank.arrays()
    walled = scanline and len(cars) and bool(mi[world.slots[cars], R.I_WALLS].any())
    hits = np.empty((len(cars), len(cameras), len(rg.fan) if walled else 0, 2), dtype=np.float32)
    if walled:
        wall_fan_kernel(hits, world.state, world.slots, cars, lat, spec.forward, rg.fan, tiles, maps, mf, mi)
    render_kernel(out, world.state, world.slots, cars, lat, spec.forward, spec.height, rg.samples,
                  rg.row_start, rg.counts, rg.rows_ss, rg.lines, palette, tiles, maps, mf, mi, scanline,
                  rg.sample_fan, hits)
    return out
