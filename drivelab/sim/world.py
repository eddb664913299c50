"""World: N cars, each on its own track, stepped together.

State is struct-of-arrays: ``world.state[FIELD]`` is a float64 array over cars, and
``world.slots`` says which TrackBank slot each car drives on. One numba kernel steps
every car (vehicle model, projection, progress, laps, checkpoints, episode events);
sensors are separate kernels (:mod:`.camera`, :mod:`.rays`).

Episode events and the two termination modes (docs/contracts.md):

- the car's centre leaves the road surface (``|offset| > half width``), or the car
  body touches a wall (tracks with walls), or ``|cte| > cte_limit`` where one is set;
- ``terminate``: the car is marked done and stops moving until reset;
- ``intervene``: a safety driver puts it back on the lane centre at the nearest
  centreline point, heading along the lane, speed kept but capped at the target speed;
  the intervention is counted once and the episode goes on.

The projection (:func:`project_car`) is the one routine behind cte, heading error,
curvature ahead, progress and edge distance: experts, rewards and metrics all read it.
Signs: cte and offsets are + right of the lane centre; heading error is + when the car
points right of the lane direction; curvature ahead is + for a right-hand bend.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from . import apply_threads, parallel_kernel
from . import raster as R
from . import vehicle as V
from .bank import TrackBank
from .tracks import CHECKPOINT_SPACING

# State rows: ``world.state[ROW]`` is that quantity for every car. Upper layers read
# them by name (``world.car.cte``, ``world.event.lap``); only the World writes them (use
# World.freeze to end an episode in place).
(X, Y, YAW,                      # pose: metres, radians (world frame)
 SPEED, STEER,                   # m/s (negative: reversing); front-wheel angle, radians
 SPEED_INTEGRAL,                 # the PI speed controller's integral term
 YAW_RATE, ACCEL,                # rad/s (+ = turning right); longitudinal m/s^2
 OFFSET, ARC_S,                  # signed offset from the road centreline; arc length of the projection
 CTE, HEADING_ERROR,             # to the lane centre (+ = right of it); lane direction - yaw
 CURV5, CURV10, CURV20,          # centreline curvature 5/10/20 m ahead (+ = right-hand bend)
 EDGE_DIST,                      # metres from the car's centre to the road edge
 PROGRESS, DISTANCE,             # arc length gained this episode; path length driven
 LAPS, CHECKPOINTS, INTERVENTIONS, STEPS,  # counts this episode
 DONE, FINISHED,                 # 1.0: the car is frozen until reset; it reached the road's end
 PREV_CTE,                       # cte before this step (the cte_delta reward)
 ARC_VALID,                      # 1.0 when the projection found the car inside its track's band
 STEP_CTE) = range(27)           # the cte this step's motion reached, before any intervention
NSTATE = 27
CURV_AHEAD = (5.0, 10.0, 20.0)

# event rows (this step only)
E_OFF_ROAD, E_COLLISION, E_CTE_LIMIT, E_LAP, E_CHECKPOINT, E_FINISH, E_INTERVENED = range(7)
NEVENT = 7

STATE_NAMES = ("x", "y", "yaw", "speed", "steer", "speed_integral", "yaw_rate", "accel", "offset", "arc_s", "cte",
               "heading_error", "curv5", "curv10", "curv20", "edge_dist", "progress", "distance", "laps",
               "checkpoints", "interventions", "steps", "done", "finished", "prev_cte", "arc_valid", "step_cte")
EVENT_NAMES = ("off_road", "collision", "cte_limit", "lap", "checkpoint", "finish", "intervened")


def _named_rows(class_name: str, names: tuple[str, ...], doc: str) -> type:
    """A class whose attributes are the rows of a (rows x cars) array, by name: views, never
    copies, so they follow the array as the World steps."""
    def row(i):
        return property(lambda self: self.array[i], doc=f"row {i} ({names[i]}) for every car")

    return type(class_name, (), {"__slots__": ("array",), "__doc__": doc,
                                 "__init__": lambda self, array: setattr(self, "array", array),
                                 **{name: row(i) for i, name in enumerate(names)}})


CarState = _named_rows("CarState", STATE_NAMES, "``world.car.cte``: the state rows by name (``world.state[CTE]``).")
Events = _named_rows("Events", EVENT_NAMES, "``world.event.lap``: this step's event rows by name "
                                            "(``world.events[E_LAP]``; nonzero: it happened).")

TERMINATIONS = ("terminate", "intervene")
OUTSIDE = 1.0e4  # offset and cte recorded for a car outside its track's raster band


@njit(cache=True)
def _wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@njit(cache=True)
def project_car(st, i, slot, tiles, maps, mf, mi, line):
    """Fill the projection rows of car i from its position (offset, s, cte, ...)."""
    off, s = R.sample(tiles, maps, mf, mi, slot, st[X, i], st[Y, i])
    if math.isnan(off):
        st[OFFSET, i] = OUTSIDE
        st[ARC_VALID, i] = 0.0
        st[CTE, i] = OUTSIDE
        st[EDGE_DIST, i] = -OUTSIDE
        return
    st[ARC_VALID, i] = 1.0
    st[OFFSET, i] = off
    st[ARC_S, i] = s
    st[CTE, i] = off - mf[slot, R.F_LANE_CENTER]
    _, _, h, _ = R.line_at(line, mf, mi, slot, s)
    st[HEADING_ERROR, i] = _wrap(h - st[YAW, i])
    _, _, _, k5 = R.line_at(line, mf, mi, slot, s + 5.0)
    _, _, _, k10 = R.line_at(line, mf, mi, slot, s + 10.0)
    _, _, _, k20 = R.line_at(line, mf, mi, slot, s + 20.0)
    st[CURV5, i] = -k5
    st[CURV10, i] = -k10
    st[CURV20, i] = -k20
    st[EDGE_DIST, i] = mf[slot, R.F_HALF] - abs(off)


@njit(cache=True)
def _place(st, i, slot, s, lateral, line, mf, mi):
    """Put car i at arc length s, `lateral` metres right of the centreline, along the lane."""
    x, y, h, _ = R.line_at(line, mf, mi, slot, s)
    st[X, i] = x + lateral * math.sin(h)
    st[Y, i] = y - lateral * math.cos(h)
    st[YAW, i] = h
    st[STEER, i] = 0.0


@parallel_kernel
def reset_kernel(st, ev, slots, idx, new_slots, start_s, start_speed, start_lateral, start_heading,
                 tiles, maps, mf, mi, line):
    for j in prange(idx.shape[0]):
        i = idx[j]
        slot = new_slots[j]
        slots[i] = slot
        for r in range(NSTATE):
            st[r, i] = 0.0
        for e in range(NEVENT):
            ev[e, i] = 0
        _place(st, i, slot, start_s[j], mf[slot, R.F_LANE_CENTER] + start_lateral[j], line, mf, mi)
        st[YAW, i] = _wrap(st[YAW, i] - start_heading[j])  # + heading points right of the lane
        st[SPEED, i] = start_speed[j]
        project_car(st, i, slot, tiles, maps, mf, mi, line)
        st[PREV_CTE, i] = st[CTE, i]
        st[STEP_CTE, i] = st[CTE, i]


@njit(cache=True)
def intervene_kernel(st, ev, slots, idx, cap_speed, tiles, maps, mf, mi, line):
    """The safety driver's move: back on the lane centre at the nearest centreline point."""
    for j in range(idx.shape[0]):
        i = idx[j]
        slot = slots[i]
        _place(st, i, slot, st[ARC_S, i], mf[slot, R.F_LANE_CENTER], line, mf, mi)
        st[SPEED, i] = min(st[SPEED, i], cap_speed)
        project_car(st, i, slot, tiles, maps, mf, mi, line)
        st[INTERVENTIONS, i] += 1.0
        ev[E_INTERVENED, i] = 1


@parallel_kernel
def pose_kernel(st, slots, idx, x, y, yaw, tiles, maps, mf, mi, line):
    for j in prange(idx.shape[0]):
        i = idx[j]
        st[X, i] = x[j]
        st[Y, i] = y[j]
        st[YAW, i] = yaw[j]
        project_car(st, i, slots[i], tiles, maps, mf, mi, line)
        st[PREV_CTE, i] = st[CTE, i]
        st[STEP_CTE, i] = st[CTE, i]


@parallel_kernel
def step_kernel(st, ev, slots, steer_cmd, throttle_cmd, hold_speed, p, tiles, maps, mf, mi, line):
    n = st.shape[1]
    dt = p[V.P_DT]
    for i in prange(n):
        for e in range(NEVENT):
            ev[e, i] = 0
        if st[DONE, i] != 0.0:
            continue
        slot = slots[i]
        st[PREV_CTE, i] = st[CTE, i]
        # --- controls: steering-rate limit, then throttle (or the PI speed controller)
        target = min(max(steer_cmd[i], -1.0), 1.0) * p[V.P_MAX_STEER]
        rate = p[V.P_STEER_RATE] * dt
        delta = st[STEER, i] + min(max(target - st[STEER, i], -rate), rate)
        st[STEER, i] = delta
        v = st[SPEED, i]
        if not math.isnan(hold_speed[i]):
            err = hold_speed[i] - v
            st[SPEED_INTEGRAL, i] = min(max(st[SPEED_INTEGRAL, i] + err * dt, -2.0), 2.0)
            thr = p[V.P_KP] * err + p[V.P_KI] * st[SPEED_INTEGRAL, i]
        else:
            thr = throttle_cmd[i]
        thr = min(max(thr, -1.0), 1.0)
        if thr >= 0.0:
            a = thr * (p[V.P_MAX_BRAKE] if v < -0.01 else p[V.P_MAX_ACCEL])
        elif v > 0.01:
            a = thr * p[V.P_MAX_BRAKE]
        else:
            a = thr * p[V.P_MAX_ACCEL]
        a -= p[V.P_DRAG] * v
        v_new = v + a * dt
        if v > 0.0 and thr < 0.0 and v_new < 0.0:
            v_new = 0.0  # braking stops the car; reversing starts on the next step
        if v < 0.0 and thr > 0.0 and v_new > 0.0:
            v_new = 0.0
        v_new = min(max(v_new, -p[V.P_MAX_REVERSE]), p[V.P_MAX_SPEED])
        st[ACCEL, i] = (v_new - v) / dt
        v = v_new
        st[SPEED, i] = v
        # --- kinematic bicycle about the CG
        L = p[V.P_WHEELBASE]
        beta = math.atan(p[V.P_LR] / L * math.tan(delta))
        yaw_rate = v * math.cos(beta) * math.tan(delta) / L  # + = turning right
        st[YAW_RATE, i] = yaw_rate
        course = st[YAW, i] - beta
        st[X, i] += v * math.cos(course) * dt
        st[Y, i] += v * math.sin(course) * dt
        st[YAW, i] = _wrap(st[YAW, i] - yaw_rate * dt)
        st[DISTANCE, i] += abs(v) * dt
        st[STEPS, i] += 1.0
        # --- projection, progress, checkpoints, laps, finish
        s_prev = st[ARC_S, i]
        project_car(st, i, slot, tiles, maps, mf, mi, line)
        closed = mi[slot, R.I_CLOSED] != 0
        length = mf[slot, R.F_LENGTH]
        if st[ARC_VALID, i] != 0.0:
            dsp = st[ARC_S, i] - s_prev
            if closed:
                dsp = (dsp + 0.5 * length) % length - 0.5 * length
            st[PROGRESS, i] += dsp
        else:
            st[ARC_S, i] = s_prev
        st[STEP_CTE, i] = st[CTE, i]
        cp = math.floor(st[PROGRESS, i] / CHECKPOINT_SPACING)
        if cp > st[CHECKPOINTS, i]:
            ev[E_CHECKPOINT, i] = int(cp - st[CHECKPOINTS, i])
            st[CHECKPOINTS, i] = cp
        if closed:
            lap = math.floor(st[PROGRESS, i] / length)
            if lap > st[LAPS, i]:
                ev[E_LAP, i] = 1
                st[LAPS, i] = lap
        elif st[ARC_VALID, i] != 0.0 and st[ARC_S, i] >= mf[slot, R.F_FINISH]:
            ev[E_FINISH, i] = 1
            st[FINISHED, i] = 1.0
            st[DONE, i] = 1.0
        # --- leaving the road, touching a wall, or exceeding the cte limit
        half = mf[slot, R.F_HALF]
        a_off = abs(st[OFFSET, i])
        event = False
        if mi[slot, R.I_WALLS] != 0 and a_off + p[V.P_HALF_WIDTH] > half:
            ev[E_COLLISION, i] = 1
            event = True
        elif a_off > half:
            ev[E_OFF_ROAD, i] = 1
            event = True
        if p[V.P_CTE_LIMIT] > 0.0 and abs(st[CTE, i]) > p[V.P_CTE_LIMIT] and not event:
            ev[E_CTE_LIMIT, i] = 1
            event = True
        if event and st[FINISHED, i] == 0.0:
            if p[V.P_INTERVENE] != 0.0:
                _place(st, i, slot, st[ARC_S, i], mf[slot, R.F_LANE_CENTER], line, mf, mi)
                st[SPEED, i] = min(st[SPEED, i], p[V.P_RESET_SPEED])
                project_car(st, i, slot, tiles, maps, mf, mi, line)
                st[INTERVENTIONS, i] += 1.0
                ev[E_INTERVENED, i] = 1
            else:
                st[DONE, i] = 1.0


@parallel_kernel
def lane_points_kernel(out_xy, out_k, st, slots, dists, tiles, maps, mf, mi, line):
    """Lane-centre points at arc lengths s + d in each car's frame (x forward, y right)."""
    for i in prange(st.shape[1]):
        slot = slots[i]
        c, sn = math.cos(st[YAW, i]), math.sin(st[YAW, i])
        lc = mf[slot, R.F_LANE_CENTER]
        for j in range(dists.shape[0]):
            x, y, h, k = R.line_at(line, mf, mi, slot, st[ARC_S, i] + dists[j])
            px = x + lc * math.sin(h) - st[X, i]
            py = y - lc * math.cos(h) - st[Y, i]
            out_xy[i, j, 0] = px * c + py * sn
            out_xy[i, j, 1] = px * sn - py * c
            out_k[i, j] = -k


@parallel_kernel
def offset_at_kernel(out_cte, out_he, st, slots, forward, tiles, maps, mf, mi, line):
    """cte and heading error of a point `forward` metres ahead of the CG (the front axle)."""
    for i in prange(st.shape[1]):
        slot = slots[i]
        px = st[X, i] + forward * math.cos(st[YAW, i])
        py = st[Y, i] + forward * math.sin(st[YAW, i])
        off, s = R.sample(tiles, maps, mf, mi, slot, px, py)
        if math.isnan(off):
            out_cte[i] = st[CTE, i]
            out_he[i] = st[HEADING_ERROR, i]
            continue
        _, _, h, _ = R.line_at(line, mf, mi, slot, s)
        out_cte[i] = off - mf[slot, R.F_LANE_CENTER]
        out_he[i] = _wrap(h - st[YAW, i])


class World:
    """N cars on tracks from a :class:`TrackBank`, stepped by one numba kernel.

    ``termination`` is ``"terminate"`` or ``"intervene"``; ``cte_limit`` (metres) adds
    an event when ``|cte|`` exceeds it. Cars are placed with :meth:`reset` before the
    first :meth:`step`.
    """

    def __init__(self, n_cars: int, bank: TrackBank | None = None, vehicle: V.VehicleParams | None = None,
                 termination: str = "terminate", cte_limit: float | None = None):
        if n_cars < 1:
            raise ValueError(f"n_cars must be at least 1, got {n_cars}")
        if termination not in TERMINATIONS:
            raise ValueError(f"unknown termination {termination!r}; expected one of {', '.join(TERMINATIONS)}")
        self.n = int(n_cars)
        self.bank = bank if bank is not None else TrackBank(capacity=max(64, 2 * self.n))
        self.vehicle = vehicle or V.VehicleParams()
        self.termination = termination
        self.cte_limit = cte_limit
        self.params = self.vehicle.packed(cte_limit, termination == "intervene")
        self.state = np.zeros((NSTATE, self.n), dtype=np.float64)
        self.events = np.zeros((NEVENT, self.n), dtype=np.int32)
        self.car, self.event = CarState(self.state), Events(self.events)  # the rows by name, for readers
        self.slots = np.zeros(self.n, dtype=np.int64)
        self._placed = np.zeros(self.n, dtype=bool)
        self._nan_hold = np.full(self.n, np.nan)
        self._hold = np.empty(self.n)
        self._zeros = np.zeros(self.n)

    # -- episodes -----------------------------------------------------------------
    def reset(self, cars, tracks, start_s=None, start_speed=None, start_lateral=None, start_heading=None) -> None:
        """Place the given cars at the start of the given tracks.

        ``cars``: indices (or a boolean mask); ``tracks``: one slot per car, or one
        ``(style, seed)`` / ``(style, seed, params)`` tuple per car; ``start_s``: arc
        length to start at (default: the track's start line); ``start_lateral``
        (metres right of the lane centre) and ``start_heading`` (radians right of the
        lane direction) perturb the start pose.
        """
        idx = np.flatnonzero(cars) if np.asarray(cars).dtype == bool else np.asarray(cars, dtype=np.int64).ravel()
        if len(idx) == 0:
            return
        if len(tracks) != len(idx):
            raise ValueError(f"reset: {len(idx)} cars but {len(tracks)} tracks")
        keep = np.delete(self.slots, idx)[np.delete(self._placed, idx)]
        new_slots = np.empty(len(idx), dtype=np.int64)
        for j, tr in enumerate(tracks):
            if isinstance(tr, (int, np.integer)):
                new_slots[j] = int(tr)
            else:
                style, seed, *rest = tr
                new_slots[j] = self.bank.slot(style, seed, rest[0] if rest else None,
                                              in_use=np.concatenate([keep, new_slots[:j]]))
        if start_s is None:
            s0 = self.bank.mf[new_slots, R.F_START]
        else:
            s0 = np.broadcast_to(np.asarray(start_s, dtype=np.float64), (len(idx),)).copy()
        per_car = lambda v: np.zeros(len(idx)) if v is None else \
            np.broadcast_to(np.asarray(v, dtype=np.float64), (len(idx),)).copy()  # noqa: E731
        reset_kernel(self.state, self.events, self.slots, idx, new_slots, s0, per_car(start_speed),
                     per_car(start_lateral), per_car(start_heading), *self.bank.arrays())
        self._placed[idx] = True

    def freeze(self, cars) -> None:
        """End these cars' episodes in place: they stop moving until their next reset
        (a batched evaluator's way to hold finished episodes while others drive on)."""
        self.state[DONE, cars] = 1.0

    def intervene(self, cars) -> None:
        """Put these cars back on the lane centre and count an intervention (an event the
        World does not see itself, such as a stall); the event row E_INTERVENED says so."""
        idx = np.asarray(cars, dtype=np.int64).ravel()
        intervene_kernel(self.state, self.events, self.slots, idx, self.vehicle.target_speed, *self.bank.arrays())

    def set_pose(self, cars, x, y, yaw) -> None:
        """Move cars to a pose (a teleport: progress, laps and distance are not counted)."""
        idx = np.asarray(cars, dtype=np.int64).ravel()
        as_arr = lambda v: np.broadcast_to(np.asarray(v, dtype=np.float64), (len(idx),)).copy()  # noqa: E731
        pose_kernel(self.state, self.slots, idx, as_arr(x), as_arr(y), as_arr(yaw), *self.bank.arrays())

    def step(self, steer, throttle=None, hold_speed=None) -> np.ndarray:
        """Advance every car by one ``dt``. Returns the event array ``(NEVENT, N)``.

        ``steer`` in [-1, 1] (+ right); ``throttle`` in [-1, 1]; ``hold_speed`` (m/s,
        NaN = use throttle) makes the PI controller hold that speed instead.
        """
        if not self._placed.all():
            missing = np.flatnonzero(~self._placed)
            raise RuntimeError(f"cars {missing[:8].tolist()} were never reset; call World.reset first")
        steer = np.ascontiguousarray(steer, dtype=np.float64).reshape(self.n)
        throttle = self._zeros if throttle is None else np.ascontiguousarray(throttle, dtype=np.float64).reshape(self.n)
        if hold_speed is None:
            hold = self._nan_hold
        elif np.ndim(hold_speed) == 0:
            hold = self._hold
            hold.fill(hold_speed)
        else:
            hold = np.ascontiguousarray(hold_speed, dtype=np.float64).reshape(self.n)
        for name, arr in (("steer", steer), ("throttle", throttle)):
            if not np.isfinite(arr).all():
                bad = int(np.flatnonzero(~np.isfinite(arr))[0])
                raise ValueError(f"{name} command for car {bad} is {arr[bad]} (not a finite number)")
        apply_threads()  # the kernels of this step and the sensors after it: idle cores only
        step_kernel(self.state, self.events, self.slots, steer, throttle, hold, self.params, *self.bank.arrays())
        return self.events

    # -- views --------------------------------------------------------------------
    def track(self, car: int):
        return self.bank.track(int(self.slots[car]))

    def lane_points(self, dists) -> tuple[np.ndarray, np.ndarray]:
        """Lane-centre points ahead of each car, in its frame, and the curvature there."""
        d = np.ascontiguousarray(dists, dtype=np.float64)
        xy = np.empty((self.n, len(d), 2))
        k = np.empty((self.n, len(d)))
        lane_points_kernel(xy, k, self.state, self.slots, d, *self.bank.arrays())
        return xy, k

    def errors_at(self, forward: float) -> tuple[np.ndarray, np.ndarray]:
        """cte and heading error measured at a point `forward` metres ahead of the CG."""
        cte = np.empty(self.n)
        he = np.empty(self.n)
        offset_at_kernel(cte, he, self.state, self.slots, float(forward), *self.bank.arrays())
        return cte, he
