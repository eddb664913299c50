"""A persistent on-disk cache of tracks and their rasters, so a new process (a worker,
the next training run) resets onto a track it has never built at the cost of a read.

Entries live under ``$DRIVELAB_CACHE_DIR`` (default ``$XDG_CACHE_HOME/drivelab`` or
``~/.cache/drivelab``; ``DRIVELAB_CACHE_DIR=off`` disables the cache), in a folder named
by the track generator's and the raster's versions, one file per (style, seed, params):
a JSON header (the key, the track's fields, each array's dtype, shape and place, a CRC-32
of the arrays) and the raw arrays, read in one go. Writes go to a temporary file renamed
into place, so processes writing the same entry at once are safe (both write the same
bytes). A corrupt, truncated or mismatched entry is rebuilt, never trusted.
User tracks (``waypoints``: a file that may change) are not cached.
"""

from __future__ import annotations

import hashlib
import json
import os
import zlib
from pathlib import Path

import numpy as np

from ..files import atomic_path
from .raster import RASTER_VERSION
from .tracks import GENERATOR_VERSION, Track

UNCACHED_STYLES = ("waypoints",)
MAGIC = b"drivelab-raster\n"


def default_dir() -> Path | None:
    """The cache folder, or None when ``DRIVELAB_CACHE_DIR`` turns the cache off."""
    env = os.environ.get("DRIVELAB_CACHE_DIR")
    if env is not None:
        return None if env.strip().lower() in ("", "0", "off", "none", "false") else Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "drivelab"


class RasterCache:
    """``load(key) -> (track, raster) | None`` and ``save(track, raster)`` on disk."""

    def __init__(self, root: str | Path | None = None):
        root = Path(root) if root is not None else default_dir()
        self.root = None if root is None else root / f"tracks-v{GENERATOR_VERSION}-raster-v{RASTER_VERSION}"
        self.hits = self.misses = self.rejected = 0

    def path(self, key: tuple) -> Path | None:
        style, seed, params = key
        if self.root is None or style in UNCACHED_STYLES:
            return None
        tag = hashlib.sha224(repr(params).encode()).hexdigest()[:12] if params else "default"
        return self.root / f"{style}_{int(seed)}_{tag}.bin"

    def load(self, key: tuple) -> tuple[Track, tuple] | None:
        path = self.path(key)
        if path is None:
            return None
        try:
            data = path.read_bytes()
        except FileNotFoundError:
            self.misses += 1
            return None
        except OSError:
            return None
        try:
            if not data.startswith(MAGIC):
                raise ValueError("not a drivelab raster cache entry")
            size = int.from_bytes(data[len(MAGIC):len(MAGIC) + 8], "little")
            start = len(MAGIC) + 8 + size
            meta = json.loads(data[len(MAGIC) + 8:start])
            payload = memoryview(data)[start:]
            if meta["key"] != repr(key) or meta["crc"] != zlib.crc32(payload):
                raise ValueError("an entry for another key, or corrupt")
            arrays = {name: np.frombuffer(payload, dtype=dtype, count=int(np.prod(shape)), offset=offset).reshape(shape)
                      for name, dtype, shape, offset in meta["arrays"]}
        except Exception:  # noqa: BLE001 - anything unreadable is rebuilt
            self.rejected += 1
            try:
                path.unlink()
            except OSError:
                pass
            return None
        t = meta["track"]
        line = arrays["line"]
        track = Track.restore(key, arrays["points"].copy(), line[:, 0].copy(), line[:, 1].copy(), t["ds"],
                              t["closed"], t["lanes"], t["lane_width"], t["walls"], t["start_s"], t["finish_s"])
        self.hits += 1
        return track, (meta["ox"], meta["oy"], meta["ntx"], meta["nty"], arrays["tile_map"], arrays["tiles"])

    def save(self, track: Track, raster: tuple) -> None:
        path = self.path(track.key)
        if path is None:
            return
        ox, oy, ntx, nty, tile_map, tiles = raster
        arrays = {"points": track.points, "line": np.stack([track.heading, track.curvature], axis=1),
                  "tile_map": tile_map, "tiles": tiles}
        layout, chunks, offset = [], [], 0
        for name, a in arrays.items():
            a = np.ascontiguousarray(a)
            layout.append([name, a.dtype.str, list(a.shape), offset])
            chunks.append(a.tobytes())
            offset += a.nbytes
        payload = b"".join(chunks)
        meta = json.dumps({"key": repr(track.key), "ox": float(ox), "oy": float(oy), "ntx": int(ntx),
                           "nty": int(nty), "arrays": layout, "crc": zlib.crc32(payload),
                           "track": {"ds": track.ds, "closed": track.closed, "lanes": track.lanes,
                                     "lane_width": track.lane_width, "walls": track.walls,
                                     "start_s": track.start_s, "finish_s": track.finish_s}}).encode()
        try:
            with atomic_path(path) as tmp:
                tmp.write_bytes(MAGIC + len(meta).to_bytes(8, "little") + meta + payload)
        except OSError:
            pass  # a read-only or full cache only costs the next process a rebuild
