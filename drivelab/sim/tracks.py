"""Procedural tracks: every track is a pure function of (style, seed, params).

A :class:`Track` is a centreline polyline sampled every ``ds`` metres of arc length, with
the road's width, lane layout and edge type. Coordinates are metres in a right-handed
world frame (x east, y north, yaw counter-clockwise from +x). Lateral offsets and
cross-track errors are positive to the *right* of the direction of travel, and
``curvature`` here is the plain geometric one (positive = turning left); the sensors
and the projection flip it where the public convention (+ = right) is needed.

Styles (defaults: docs/contracts.md):

- ``road``: an open road of 1,000 m with random straights and arcs (radius down to
  15 m, at least 30 % of the length curved), two lanes of 3.5 m, driving in the right
  one, grass at the edges.
- ``circuit``: a closed loop of 400-900 m built from a smooth polar radius function
  (the CarRacing recipe of random polar checkpoints, smoothed), one lane 7 m wide,
  curves down to 12 m radius.
- ``ninety``: a closed loop of straights and 90-degree turns (the outline of a random
  polyomino), an 8 m corridor with walls.
- ``waypoints``: a user CSV of ``x,y`` rows in metres, smoothed by a Catmull-Rom spline.
"""

from __future__ import annotations

import csv
import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numba import njit

STYLES = ("road", "circuit", "ninety", "waypoints")
GENERATED_STYLES = ("road", "circuit", "ninety")

#: Seed ranges of the named track sets. Learners train on ``train``, select on ``val``,
#: and are reported on ``test``; the three never overlap.
TRACK_SETS = {
    "train": range(0, 1000),
    "val": range(1000, 1020),
    "test": range(2000, 2020),
}

CENTRELINE_DS = 0.5  # metres between centreline samples
MAX_TRACK_SPAN = 20_000.0  # metres: a user track's bounding box (bounds its raster's memory)
GENERATOR_VERSION = 1  # bump when any style's tracks change: it names the on-disk raster cache
CHECKPOINT_SPACING = 10.0  # metres of centreline between checkpoints (the NEAT driving paper's sub-goals)


class TrackError(ValueError):
    """A track could not be made from the given style, seed, params or file."""


@dataclass(frozen=True)
class Track:
    """A road: centreline samples plus width, lanes and edge type.

    ``points[k]`` lies at arc length ``k * ds``. On a closed track the last sample
    joins back to the first, so ``length = len(points) * ds``; on an open one
    ``length = (len(points) - 1) * ds``.
    """

    style: str
    seed: int
    points: np.ndarray  # (M, 2) float64
    ds: float
    closed: bool
    lanes: int
    lane_width: float
    walls: bool
    start_s: float  # where cars start (and where laps are counted from)
    finish_s: float | None  # open roads end here (a success); None on closed tracks
    params: tuple = ()
    heading: np.ndarray = field(init=False, repr=False)
    curvature: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        heading, curvature = _heading_and_curvature(self.points, self.ds, self.closed)
        object.__setattr__(self, "heading", heading)
        object.__setattr__(self, "curvature", curvature)

    @classmethod
    def restore(cls, key: tuple, points, heading, curvature, *fields) -> "Track":
        """A track as saved (the raster cache): its heading and curvature are not recomputed."""
        track = object.__new__(cls)
        for name, value in zip(("style", "seed", "points", "ds", "closed", "lanes", "lane_width", "walls", "start_s",
                                "finish_s", "params", "heading", "curvature"),
                               (key[0], int(key[1]), points, *fields, key[2], heading, curvature)):
            object.__setattr__(track, name, value)
        return track

    @property
    def half_width(self) -> float:
        """Half the width of the drivable surface (all lanes)."""
        return 0.5 * self.lanes * self.lane_width

    @property
    def lane_center(self) -> float:
        """Lateral offset of the driving lane's centre from the centreline (+ right).

        Two-lane roads are driven in the right lane, as on the Donkey generated road.
        """
        return 0.5 * self.lane_width if self.lanes == 2 else 0.0

    @property
    def default_max_cte(self) -> float:
        """The Eq. 1 normaliser: half the lane width, or half the corridor with walls."""
        return self.half_width if self.walls else 0.5 * self.lane_width

    @property
    def length(self) -> float:
        n = len(self.points)
        return (n if self.closed else n - 1) * self.ds

    @property
    def key(self) -> tuple:
        return (self.style, self.seed, self.params)

    def lane_centre_points(self) -> np.ndarray:
        right = np.stack([np.sin(self.heading), -np.cos(self.heading)], axis=1)
        return self.points + self.lane_center * right


def _heading_and_curvature(points: np.ndarray, ds: float, closed: bool):
    if closed:
        nxt, prv = np.roll(points, -1, axis=0), np.roll(points, 1, axis=0)
    else:
        nxt = np.vstack([points[1:], 2 * points[-1] - points[-2]])
        prv = np.vstack([2 * points[0] - points[1], points[:-1]])
    d = nxt - prv
    heading = np.arctan2(d[:, 1], d[:, 0])
    if closed:
        dh = np.angle(np.exp(1j * (np.roll(heading, -1) - np.roll(heading, 1))))
        curvature = dh / (2 * ds)
    else:
        unwrapped = np.unwrap(heading)
        curvature = np.gradient(unwrapped, ds)
    return heading, curvature


def resample(points: np.ndarray, closed: bool, ds: float = CENTRELINE_DS) -> tuple[np.ndarray, float]:
    """Resample a polyline uniformly by arc length. Returns (points, actual ds)."""
    pts = np.asarray(points, dtype=np.float64)
    if closed:
        pts = np.vstack([pts, pts[:1]])
    seg = np.hypot(*np.diff(pts, axis=0).T)
    keep = np.concatenate([[True], seg > 1e-9])
    pts = pts[keep]
    s = np.concatenate([[0.0], np.cumsum(seg[seg > 1e-9])])
    total = s[-1]
    n = max(int(round(total / ds)), 2)
    step = total / n
    if closed:
        t = np.arange(n) * step
    else:
        t = np.arange(n + 1) * step
    out = np.stack([np.interp(t, s, pts[:, 0]), np.interp(t, s, pts[:, 1])], axis=1)
    return out, step


def catmull_rom(ctrl: np.ndarray, closed: bool, samples_per_segment: int = 40) -> np.ndarray:
    """Centripetal Catmull-Rom spline through the control points (dense polyline)."""
    p = np.asarray(ctrl, dtype=np.float64)
    if closed:
        ext = np.vstack([p[-1:], p, p[:2]])
        nseg = len(p)
    else:
        ext = np.vstack([2 * p[0] - p[1], p, 2 * p[-1] - p[-2]])
        nseg = len(p) - 1
    out = []
    u = np.linspace(0.0, 1.0, samples_per_segment, endpoint=False)[:, None]
    for i in range(nseg):
        p0, p1, p2, p3 = ext[i], ext[i + 1], ext[i + 2], ext[i + 3]
        t0 = 0.0
        t1 = t0 + max(np.linalg.norm(p1 - p0), 1e-6) ** 0.5
        t2 = t1 + max(np.linalg.norm(p2 - p1), 1e-6) ** 0.5
        t3 = t2 + max(np.linalg.norm(p3 - p2), 1e-6) ** 0.5
        t = t1 + u * (t2 - t1)
        a1 = (t1 - t) / (t1 - t0) * p0 + (t - t0) / (t1 - t0) * p1
        a2 = (t2 - t) / (t2 - t1) * p1 + (t - t1) / (t2 - t1) * p2
        a3 = (t3 - t) / (t3 - t2) * p2 + (t - t2) / (t3 - t2) * p3
        b1 = (t2 - t) / (t2 - t0) * a1 + (t - t0) / (t2 - t0) * a2
        b2 = (t3 - t) / (t3 - t1) * a2 + (t - t1) / (t3 - t1) * a3
        out.append((t2 - t) / (t2 - t1) * b1 + (t - t1) / (t2 - t1) * b2)
    if not closed:
        out.append(p[-1:])
    return np.vstack(out)


def self_clearance_ok(points: np.ndarray, ds: float, closed: bool, clearance: float) -> bool:
    """True if no two parts of the track far apart in arc length come within ``clearance``.

    Keeps neighbouring stretches of road from touching, so each point of the plane
    belongs to one stretch and the distance field is well defined.
    """
    stride = max(int(2.0 / ds), 1)
    p = np.ascontiguousarray(points[::stride], dtype=np.float64)
    length = len(points) * ds if closed else -1.0
    return bool(_clearance_kernel(p, ds * stride, length, max(4.0 * clearance, 30.0), clearance))


@njit(cache=True, nogil=True)
def _clearance_kernel(p, step, length, far, clearance):
    """Pairs (i, j) more than ``far`` apart along the line (around it when closed,
    ``length`` > 0) must be more than ``clearance`` apart in the plane. Points go in
    runs of 16 with bounding boxes; only runs whose boxes come within ``clearance`` are
    compared point by point (the same pairs decide, far fewer are looked at)."""
    n = p.shape[0]
    run = 16
    m = (n + run - 1) // run
    box = np.empty((m, 4))
    for a in range(m):
        seg = p[a * run:min(n, (a + 1) * run)]
        box[a, 0], box[a, 1] = seg[:, 0].min(), seg[:, 0].max()
        box[a, 2], box[a, 3] = seg[:, 1].min(), seg[:, 1].max()
    c2 = clearance * clearance
    for a in range(m):
        for b in range(a, m):
            gx = max(0.0, max(box[a, 0], box[b, 0]) - min(box[a, 1], box[b, 1]))
            gy = max(0.0, max(box[a, 2], box[b, 2]) - min(box[a, 3], box[b, 3]))
            if gx * gx + gy * gy > c2:
                continue
            for i in range(a * run, min(n, (a + 1) * run)):
                for j in range(max(i + 1, b * run), min(n, (b + 1) * run)):
                    dsij = (j - i) * step
                    if length > 0.0:
                        dsij = min(dsij, length - dsij)
                    if dsij > far and math.hypot(p[i, 0] - p[j, 0], p[i, 1] - p[j, 1]) <= clearance:
                        return False
    return True


@njit(cache=True, nogil=True)
def _integrate_arcs(lengths, kappas, step_len):
    """Points along straights (kappa 0) and circular arcs, every ``step_len`` metres or
    less, from (0, 0) heading along +x; each piece is cut into whole steps."""
    total = 1
    for k in range(lengths.shape[0]):
        total += max(int(lengths[k] / step_len), 1)
    out = np.empty((total, 2))
    x, y, h = 0.0, 0.0, 0.0
    out[0, 0], out[0, 1] = x, y
    m = 1
    for k in range(lengths.shape[0]):
        n = max(int(lengths[k] / step_len), 1)
        step = lengths[k] / n
        kappa = kappas[k]
        for _ in range(n):
            if kappa == 0.0:
                x += step * math.cos(h)
                y += step * math.sin(h)
            else:
                dh = kappa * step
                r = 1.0 / kappa
                x += r * (math.sin(h + dh) - math.sin(h))
                y += -r * (math.cos(h + dh) - math.cos(h))
                h += dh
            out[m, 0], out[m, 1] = x, y
            m += 1
    return out


# ----------------------------------------------------------------------------- styles

def _rng(style: str, seed: int) -> np.random.Generator:
    tag = int.from_bytes(hashlib.sha256(style.encode()).digest()[:4], "little")
    return np.random.default_rng([tag, int(seed)])


def _road(seed: int, length: float = 1000.0, lane_width: float = 3.5, min_radius: float = 15.0,
          min_curved_fraction: float = 0.3, lead_in: float = 20.0, lead_out: float = 60.0) -> Track:
    rng = _rng("road", seed)
    half = lane_width
    for _ in range(500):
        lengths, kappas, h = [], [], 0.0  # the road as pieces: straights and arcs
        total, curved = 0.0, 0.0
        target = lead_in + length + lead_out
        first = True
        while total < target:
            if first or rng.random() < 0.4:
                seg_len = lead_in + 10.0 if first else rng.uniform(10.0, 60.0)
                kappa = 0.0
                first = False
            else:
                radius = min_radius + 45.0 * rng.random() ** 2
                angle = math.radians(rng.uniform(30.0, 120.0))
                side = 1.0 if rng.random() < 0.5 else -1.0
                if abs(h + side * angle) > math.radians(150.0):
                    side = -side
                kappa = side / radius
                seg_len = angle * radius
                curved += seg_len
                n = max(int(seg_len / 0.25), 1)
                dh = kappa * (seg_len / n)
                for _ in range(n):  # the heading summed step by step, exactly as the points are
                    h += dh
            lengths.append(seg_len)
            kappas.append(kappa)
            total += seg_len
        pts = _integrate_arcs(np.array(lengths), np.array(kappas), 0.25)
        if curved / total < min_curved_fraction:
            continue
        points, ds = resample(np.array(pts), closed=False)
        if not self_clearance_ok(points, ds, False, 2 * (half + 6.0)):
            continue
        return Track("road", seed, points, ds, closed=False, lanes=2, lane_width=lane_width,
                     walls=False, start_s=lead_in, finish_s=lead_in + length)
    raise TrackError(f"road seed {seed}: no self-clearing road found")


def _circuit(seed: int, width: float = 7.0, min_radius: float = 12.0,
             min_length: float = 400.0, max_length: float = 900.0) -> Track:
    rng = _rng("circuit", seed)
    phi = np.linspace(0.0, 2 * np.pi, 720, endpoint=False)
    for attempt in range(500):
        # Random polar checkpoints, smoothed: a radius function with a few random harmonics.
        amp = 0.9 * (0.98 ** attempt)
        r = np.ones_like(phi)
        for k in range(2, 7):
            r += amp * rng.uniform(0.0, 1.0) / k * np.cos(k * phi + rng.uniform(0, 2 * np.pi))
        if r.min() < 0.25:
            continue
        dense = np.stack([r * np.cos(phi), r * np.sin(phi)], axis=1)
        seg = np.hypot(*np.diff(np.vstack([dense, dense[:1]]), axis=0).T).sum()
        scale = rng.uniform(min_length, max_length) / seg
        points, ds = resample(dense * scale, closed=True)
        _, kappa = _heading_and_curvature(points, ds, True)
        if np.max(np.abs(kappa)) > 1.0 / min_radius:
            continue
        if not self_clearance_ok(points, ds, True, 2 * (0.5 * width + 6.0)):
            continue
        # Start on the sample with the straightest stretch ahead, rotated to index 0.
        points = np.roll(points, -int(np.argmin(np.abs(kappa))), axis=0)
        return Track("circuit", seed, points, ds, closed=True, lanes=1, lane_width=width,
                     walls=False, start_s=0.0, finish_s=None)
    raise TrackError(f"circuit seed {seed}: no circuit within the curvature limit found")


def _polyomino(rng: np.random.Generator, grid: int = 6, cells: tuple[int, int] = (7, 13)) -> np.ndarray:
    """A random simply connected set of grid cells with no corner-only contacts."""
    occ = np.zeros((grid, grid), dtype=bool)
    occ[grid // 2 - 1: grid // 2 + 1, grid // 2 - 1: grid // 2 + 1] = True
    target = int(rng.integers(cells[0], cells[1] + 1))
    tries = 0
    while occ.sum() < target and tries < 2000:
        tries += 1
        ys, xs = np.nonzero(occ)
        k = int(rng.integers(len(ys)))
        dy, dx = [(0, 1), (0, -1), (1, 0), (-1, 0)][int(rng.integers(4))]
        ny, nx = ys[k] + dy, xs[k] + dx
        if not (0 <= ny < grid and 0 <= nx < grid) or occ[ny, nx]:
            continue
        occ[ny, nx] = True
        if not _polyomino_ok(occ):
            occ[ny, nx] = False
    return occ


def _polyomino_ok(occ: np.ndarray) -> bool:
    p = np.pad(occ, 1)
    # No two cells touching only at a corner (the outline would pinch).
    a, b, c, d = p[:-1, :-1], p[:-1, 1:], p[1:, :-1], p[1:, 1:]
    if np.any((a & d & ~b & ~c) | (b & c & ~a & ~d)):
        return False
    # No holes: every empty cell is reachable from the outside.
    seen = np.zeros_like(p)
    stack = [(0, 0)]
    while stack:
        y, x = stack.pop()
        if y < 0 or x < 0 or y >= p.shape[0] or x >= p.shape[1] or seen[y, x] or p[y, x]:
            continue
        seen[y, x] = True
        stack += [(y + 1, x), (y - 1, x), (y, x + 1), (y, x - 1)]
    return bool(np.all(seen | p))


def _outline(occ: np.ndarray) -> np.ndarray:
    """Corner vertices of a polyomino's outline, counter-clockwise, in cell units."""
    nxt = {}
    h, w = occ.shape
    for y in range(h):
        for x in range(w):
            if not occ[y, x]:
                continue
            # Counter-clockwise around each filled cell; keep edges with an empty neighbour.
            if y == 0 or not occ[y - 1, x]:
                nxt[(x, y)] = (x + 1, y)
            if x == w - 1 or not occ[y, x + 1]:
                nxt[(x + 1, y)] = (x + 1, y + 1)
            if y == h - 1 or not occ[y + 1, x]:
                nxt[(x + 1, y + 1)] = (x, y + 1)
            if x == 0 or not occ[y, x - 1]:
                nxt[(x, y + 1)] = (x, y)
    start = min(nxt)
    loop = [start]
    while True:
        v = nxt[loop[-1]]
        if v == start:
            break
        loop.append(v)
    pts = np.array(loop, dtype=np.float64)
    # Keep only the corners (drop collinear vertices).
    prv, nx_ = np.roll(pts, 1, axis=0), np.roll(pts, -1, axis=0)
    cross = (pts - prv)[:, 0] * (nx_ - pts)[:, 1] - (pts - prv)[:, 1] * (nx_ - pts)[:, 0]
    return pts[np.abs(cross) > 1e-9]


def round_corners(corners: np.ndarray, radius: float, closed: bool = True, step: float = 0.25) -> np.ndarray:
    """Replace each corner of a polygon by a tangent arc of the given radius."""
    n = len(corners)
    out = []
    for i in range(n):
        p0, p1, p2 = corners[i - 1], corners[i], corners[(i + 1) % n]
        a = (p0 - p1) / np.linalg.norm(p0 - p1)
        b = (p2 - p1) / np.linalg.norm(p2 - p1)
        half = 0.5 * math.acos(float(np.clip(a @ b, -1.0, 1.0)))
        t = radius / math.tan(half)
        q0, q1 = p1 + a * t, p1 + b * t
        bis = (a + b) / np.linalg.norm(a + b)
        centre = p1 + bis * (radius / math.sin(half))
        ang0 = math.atan2(*(q0 - centre)[::-1])
        ang1 = math.atan2(*(q1 - centre)[::-1])
        sweep = (ang1 - ang0 + math.pi) % (2 * math.pi) - math.pi
        m = max(int(abs(sweep) * radius / step), 2)
        ang = ang0 + sweep * np.linspace(0.0, 1.0, m)
        out.append(centre + radius * np.stack([np.cos(ang), np.sin(ang)], axis=1))
    return np.vstack(out)


def _ninety(seed: int, cell: float = 25.0, width: float = 8.0, corner_radius: float = 8.0) -> Track:
    rng = _rng("ninety", seed)
    occ = _polyomino(rng)
    corners = _outline(occ) * cell
    dense = round_corners(corners, corner_radius)
    points, ds = resample(dense, closed=True)
    # Start in the middle of the longest straight.
    _, kappa = _heading_and_curvature(points, ds, True)
    straight = np.abs(kappa) < 1e-6
    run, best, best_end = 0, 0, 0
    for i, flag in enumerate(np.concatenate([straight, straight])):
        run = run + 1 if flag else 0
        if run > best:
            best, best_end = run, i
    start = (best_end - best // 2) % len(points)
    points = np.roll(points, -start, axis=0)
    return Track("ninety", seed, points, ds, closed=True, lanes=1, lane_width=width,
                 walls=True, start_s=0.0, finish_s=None)


def read_waypoints(path: str | Path) -> np.ndarray:
    """Read an ``x,y`` CSV (metres; an optional header row). Errors name the line."""
    path = Path(path)
    if not path.is_file():
        raise TrackError(f"{path}: waypoint file not found")
    rows = []
    with path.open(newline="") as fh:
        for lineno, row in enumerate(csv.reader(fh), start=1):
            if not row or all(not c.strip() for c in row) or row[0].lstrip().startswith("#"):
                continue
            try:
                if len(row) < 2:
                    raise ValueError("expected two columns x,y")
                x, y = float(row[0]), float(row[1])
                if not (math.isfinite(x) and math.isfinite(y)):
                    raise ValueError("not a finite number")
            except ValueError as exc:
                if lineno == 1 and not rows:
                    continue  # a header row
                raise TrackError(f"{path}, line {lineno}: {','.join(row)!r} is not 'x,y' in metres ({exc})") from None
            rows.append((x, y))
    pts = np.array(rows, dtype=np.float64)
    if len(pts):
        keep = np.concatenate([[True], np.hypot(*np.diff(pts, axis=0).T) > 1e-6])  # repeated points say nothing
        pts = pts[keep]
    if len(pts) < 3:
        raise TrackError(f"{path}: need at least 3 distinct waypoints, found {len(pts)}")
    span = float(np.ptp(pts, axis=0).max())
    if span < 10.0:
        raise TrackError(f"{path}: the waypoints span {span:.2f} m; a track needs at least 10 m")
    if span > MAX_TRACK_SPAN:
        raise TrackError(f"{path}: the waypoints span {span:,.0f} m; a track must fit in {MAX_TRACK_SPAN:,.0f} m "
                         "(its distance-field raster covers the bounding box)")
    return pts


def _waypoints(seed: int, path: str, closed: bool = True, width: float = 7.0, lanes: int = 1) -> Track:
    ctrl = read_waypoints(path)
    if closed and np.hypot(*(ctrl[0] - ctrl[-1])) < 1e-6:
        ctrl = ctrl[:-1]
    dense = catmull_rom(ctrl, closed)
    points, ds = resample(dense, closed)
    _, kappa = _heading_and_curvature(points, ds, closed)
    tightest = int(np.argmax(np.abs(kappa)))
    radius = 1.0 / max(abs(float(kappa[tightest])), 1e-9)
    if radius < width / 2:  # the inner edge would fold over itself: no distance field, no lane
        x, y = points[tightest]
        raise TrackError(f"{path}: the path turns with a {radius:.1f} m radius near ({x:.1f}, {y:.1f}); a track "
                         f"{width:g} m wide needs at least {width / 2:g} m (space the waypoints out or widen the bend)")
    lane_width = width / lanes
    if closed:
        return Track("waypoints", seed, points, ds, closed=True, lanes=lanes, lane_width=lane_width,
                     walls=False, start_s=0.0, finish_s=None)
    length = (len(points) - 1) * ds
    return Track("waypoints", seed, points, ds, closed=False, lanes=lanes, lane_width=lane_width,
                 walls=False, start_s=0.0, finish_s=max(length - 5.0, ds))


_BUILDERS = {"road": _road, "circuit": _circuit, "ninety": _ninety, "waypoints": _waypoints}


def freeze_params(params: dict | None) -> tuple:
    return tuple(sorted((params or {}).items()))


def make_track(style: str, seed: int = 0, **params) -> Track:
    """Build a track; the same (style, seed, params) always gives the same track."""
    if style not in _BUILDERS:
        raise TrackError(f"unknown track style {style!r}; expected one of {', '.join(STYLES)}")
    if style == "waypoints" and "path" not in params:
        raise TrackError("style 'waypoints' needs params {'path': 'file.csv'}")
    try:
        track = _BUILDERS[style](int(seed), **params)
    except TypeError as exc:
        raise TrackError(f"bad params for style {style!r}: {exc}") from None
    object.__setattr__(track, "params", freeze_params(params))
    return track


def check_seed(value, what: str = "track seed") -> int:
    """A track seed: a whole number >= 0 (``what`` names it in the error)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer, float, np.floating)) \
            or value != value or (isinstance(value, (float, np.floating)) and not float(value).is_integer()):
        raise TrackError(f"{what} {value!r}: expected a whole number >= 0")
    if value < 0 or value >= 2**63:
        raise TrackError(f"{what} {value!r}: expected a whole number >= 0")
    return int(value)


def track_set(style: str, tracks=None) -> list[int]:
    """Track seeds from a set name ``"<style>/<split>"`` (``None``: the train set), one
    seed, or a list of seeds: ``track_set('road', 'road/val')`` -> seeds 1000-1019."""
    if tracks is None:
        return list(TRACK_SETS["train"])
    if isinstance(tracks, str):
        if "/" not in tracks:
            raise TrackError(f"tracks {tracks!r}: expected '<style>/<split>' such as '{style}/train', "
                             "or a list of seeds")
        t_style, split = tracks.split("/", 1)
        if t_style != style:
            raise TrackError(f"tracks {tracks!r} are {t_style} tracks but this env drives style {style!r}")
        if split not in TRACK_SETS:
            raise TrackError(f"tracks {tracks!r}: unknown split {split!r}; expected one of {', '.join(TRACK_SETS)}")
        return list(TRACK_SETS[split])
    if np.ndim(tracks) == 0:
        return [check_seed(tracks)]
    seeds = [check_seed(t) for t in tracks]
    if not seeds:
        raise TrackError("tracks: the list of track seeds is empty")
    return seeds
