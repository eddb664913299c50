"""TrackBank: tracks and their rasters, built once and kept in a bounded LRU.

Every track in the bank lives in a *slot*. Its tiles, tile map and centreline sit in
three shared pools (growable arrays), so the numba kernels see all tracks at once and a
car changes track by changing its slot number: a reset onto a cached track is an index
swap. Building a new track and its raster costs a few milliseconds (timed in the
benchmark); a track built once is kept in the on-disk cache (:mod:`.cache`), so later
processes read it instead. When the bank is full, the least recently used slot that no car is on is
evicted; if every slot is in use the bank grows rather than evict a live track.
"""

from __future__ import annotations

import mmap
from collections import OrderedDict

import numpy as np

from . import raster as R
from .cache import RasterCache
from .tracks import Track, freeze_params, make_track

RASTER_MARGIN = 4.0  # metres of grass kept in the raster beyond the road edge
HUGE_POOL_BYTES = 4 << 20  # pools this large are mapped for huge pages where the OS has them


class _Pool:
    """A growable array of blocks; freed blocks are reclaimed by compaction."""

    def __init__(self, tail: tuple, dtype, capacity: int = 1024, fill=0):
        self.tail, self.dtype, self.fill = tail, dtype, fill
        self.data = self._empty(capacity)
        self.used = 0
        self.blocks: dict[int, tuple[int, int]] = {}  # slot -> (start, size)

    def add(self, slot: int, block: np.ndarray) -> bool:
        """Append a slot's block; True when the pool compacted (every start moved)."""
        n = len(block)
        compacted = self.used + n > len(self.data)
        if compacted:
            self._compact(extra=n)
        self.data[self.used:self.used + n] = block
        self.blocks[slot] = (self.used, n)
        self.used += n
        return compacted

    def remove(self, slot: int) -> None:
        self.blocks.pop(slot, None)

    def _compact(self, extra: int) -> None:
        live = sum(n for _, n in self.blocks.values())
        cap = len(self.data)
        while cap < 2 * (live + extra):
            cap *= 2
        new = self._empty(cap)
        pos = 0
        for slot, (start, n) in sorted(self.blocks.items(), key=lambda kv: kv[1][0]):
            new[pos:pos + n] = self.data[start:start + n]
            self.blocks[slot] = (pos, n)
            pos += n
        self.data, self.used = new, pos

    def reserve(self, capacity: int) -> None:
        """Room for ``capacity`` rows without another compaction."""
        if capacity > len(self.data):
            new = self._empty(capacity)
            new[:self.used] = self.data[:self.used]
            self.data = new

    def _empty(self, capacity: int) -> np.ndarray:
        """Zeroed room for ``capacity`` rows, mapped lazily: a pool sized for a thousand roads
        costs only what is copied in (np.full wrote every page: seconds per growth)."""
        shape = (capacity,) + self.tail
        nbytes = int(np.prod(shape)) * np.dtype(self.dtype).itemsize
        if self.fill != 0 or nbytes < HUGE_POOL_BYTES or not hasattr(mmap, "MADV_HUGEPAGE"):
            return np.full(shape, self.fill, dtype=self.dtype)
        # anonymous memory is zeroed; huge pages make first writes and the kernels' scattered
        # reads over a gigabyte of tiles cheaper (fewer page faults and TLB misses)
        buf = mmap.mmap(-1, nbytes)
        buf.madvise(mmap.MADV_HUGEPAGE)
        return np.frombuffer(buf, dtype=self.dtype).reshape(shape)

    def start(self, slot: int) -> int:
        return self.blocks[slot][0]


class TrackBank:
    """Tracks by key ``(style, seed, params)`` -> slot, with their rasters."""

    def __init__(self, capacity: int = 64, cache: RasterCache | None | bool = True):
        """``cache``: the on-disk raster cache (True: the default folder, see
        :mod:`.cache`; False or None: none; or a :class:`RasterCache`)."""
        if capacity < 1:
            raise ValueError("TrackBank capacity must be at least 1")
        self.capacity = capacity
        self.cache = RasterCache() if cache is True else (cache or None)
        self.tiles = _Pool((R.APRON, R.APRON, 2), np.float32, 256, fill=0)
        self.maps = _Pool((), np.int32, 4096, fill=0)
        self.lines = _Pool((4,), np.float64, 8192)
        self.mf = np.zeros((capacity, R.NF), dtype=np.float64)
        self.mi = np.zeros((capacity, R.NI), dtype=np.int64)
        self.tracks: list[Track | None] = [None] * capacity
        self._lru: OrderedDict[tuple, int] = OrderedDict()
        self.builds = 0  # how many rasters were built (cache misses)

    # -- public -------------------------------------------------------------------
    def arrays(self):
        """The arrays every kernel takes: (tiles, maps, mf, mi, line)."""
        return self.tiles.data, self.maps.data, self.mf, self.mi, self.lines.data

    def slot(self, style: str, seed: int, params: dict | None = None, in_use=()) -> int:
        """Slot of a track, building it (and maybe evicting another) on a miss."""
        key = (style, int(seed), freeze_params(params))
        if key in self._lru:
            self._lru.move_to_end(key)
            return self._lru[key]
        return self.add(*self._make(key), in_use=in_use)

    def _make(self, key: tuple) -> tuple[Track, tuple]:
        """(track, raster) for a key: from the disk cache, else built (and saved there)."""
        cached = self.cache.load(key) if self.cache is not None else None
        if cached is not None:
            return cached
        style, seed, params = key
        track = make_track(style, seed, **dict(params))
        return track, self._rasterize(track)

    def _rasterize(self, track: Track) -> tuple:
        """Build a track's raster (counted in ``builds``) and keep it in the disk cache."""
        raster = R.build_raster(track.points, track.ds, track.closed, track.half_width + RASTER_MARGIN)
        self.builds += 1
        if self.cache is not None:
            self.cache.save(track, raster)
        return raster

    def add(self, track: Track, raster: tuple | None = None, in_use=()) -> int:
        """Slot of ``track`` (with its raster if already built, e.g. read from the cache)."""
        key = track.key
        if key in self._lru:
            self._lru.move_to_end(key)
            return self._lru[key]
        if raster is None:
            raster = self._rasterize(track)
        slot = self._free_slot(set(int(s) for s in np.asarray(in_use).ravel()))
        self._store(slot, track, raster)
        self._lru[key] = slot
        return slot

    def track(self, slot: int) -> Track:
        tr = self.tracks[slot]
        if tr is None:
            raise KeyError(f"slot {slot} holds no track")
        return tr

    def __len__(self) -> int:
        return len(self._lru)

    # -- internals ----------------------------------------------------------------
    def _free_slot(self, in_use: set[int]) -> int:
        for slot, tr in enumerate(self.tracks):
            if tr is None:
                return slot
        if len(self._lru) >= self.capacity:
            for key, slot in self._lru.items():
                if slot not in in_use:
                    del self._lru[key]
                    self._evict(slot)
                    return slot
        return self._grow()

    def _grow(self) -> int:
        old = len(self.tracks)
        new = max(2 * old, 1)
        self.mf = np.vstack([self.mf, np.zeros((new - old, R.NF))])
        self.mi = np.vstack([self.mi, np.zeros((new - old, R.NI), dtype=np.int64)])
        self.tracks += [None] * (new - old)
        return old

    def _evict(self, slot: int) -> None:
        for pool in (self.tiles, self.maps, self.lines):
            pool.remove(slot)
        self.tracks[slot] = None

    def _store(self, slot: int, track: Track, raster: tuple) -> None:
        ox, oy, ntx, nty, tile_map, tiles = raster
        line = np.column_stack([track.points, track.heading, track.curvature])
        blocks = ((self.tiles, tiles), (self.maps, tile_map), (self.lines, line))
        if not self.tiles.blocks:  # the first track: room for a full bank of tracks its size (lazily
            for pool, block in blocks:  # mapped, so unused room costs nothing; growing copied everything)
                pool.reserve(int(1.25 * self.capacity * len(block)))
        moved = [pool.add(slot, block) for pool, block in blocks]
        self.tracks[slot] = track
        mf = np.zeros(R.NF)
        mf[R.F_OX], mf[R.F_OY] = ox, oy
        mf[R.F_LENGTH] = track.length
        mf[R.F_HALF] = track.half_width
        mf[R.F_LANE_CENTER] = track.lane_center
        mf[R.F_START] = track.start_s
        mf[R.F_FINISH] = -1.0 if track.finish_s is None else track.finish_s
        mf[R.F_DS] = track.ds
        mf[R.F_LANE_WIDTH] = track.lane_width
        self.mf[slot] = mf
        mi = np.zeros(R.NI, dtype=np.int64)
        mi[R.I_NTX], mi[R.I_NTY] = ntx, nty
        mi[R.I_NLINE] = len(line)
        mi[R.I_CLOSED] = int(track.closed)
        mi[R.I_WALLS] = int(track.walls)
        mi[R.I_LANES] = track.lanes
        self.mi[slot] = mi
        for moved_pool, pool, column in zip(moved, (self.tiles, self.maps, self.lines), (R.I_TILE0, R.I_MAP0, R.I_LINE0)):
            for s in (pool.blocks if moved_pool else (slot,)):  # a compaction moved every block
                self.mi[s, column] = pool.start(s)
