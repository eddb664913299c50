"""A driving log in memory: image paths per camera and labels, one row per recorded step.

Every reader (Udacity layout, Donkey tub v2) returns a :class:`DrivingLog`; several
combine with :func:`concat`. ``recording`` says which source a row came from and
``episode`` which drive within it, so validation can be split by drive rather than by
frame; ``frame`` orders rows within a drive (frame memory); ``recovery`` marks rows of
recovery corrections.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

CAMERAS = ("center", "left", "right")


@dataclass
class DrivingLog:
    paths: dict[str, np.ndarray]  # camera -> (N,) str paths; "" where a row has no such image
    steering: np.ndarray
    throttle: np.ndarray
    brake: np.ndarray
    speed: np.ndarray  # m/s; NaN where unknown
    recording: np.ndarray  # (N,) int index into sources
    episode: np.ndarray  # (N,) int drive within the recording (0 when a format has none)
    frame: np.ndarray  # (N,) int position within its drive
    recovery: np.ndarray  # (N,) bool
    sources: list[str] = field(default_factory=list)
    skipped: int = 0  # bad rows skipped while reading

    def __len__(self) -> int:
        return len(self.steering)

    @property
    def drives(self) -> np.ndarray:
        """(N,) one id per (recording, episode): the unit of the validation split."""
        return self.recording * 1_000_000 + self.episode

    @property
    def cameras(self) -> list[str]:
        return [c for c in CAMERAS if c in self.paths and (self.paths[c] != "").any()]

    def subset(self, idx) -> "DrivingLog":
        idx = np.asarray(idx)
        return DrivingLog({c: p[idx] for c, p in self.paths.items()}, self.steering[idx], self.throttle[idx],
                          self.brake[idx], self.speed[idx], self.recording[idx], self.episode[idx], self.frame[idx],
                          self.recovery[idx], list(self.sources), self.skipped)


LABEL_RANGES = {"steering": (-1.0, 1.0), "throttle": (-1.0, 1.0), "brake": (0.0, 1.0)}


def check_labels(row: dict, where: str) -> None:
    """A label outside its range (or not a finite number) makes a bad row, never a silently
    clipped one: raises a DataError naming the row and the field."""
    from .images import DataError

    for name, (lo, hi) in LABEL_RANGES.items():
        if name in row:
            v = row[name]
            if not np.isfinite(v) or not lo - 1e-3 <= v <= hi + 1e-3:
                raise DataError(f"{where}: {name} {v!r} is outside [{lo:g}, {hi:g}]")


def make_log(rows: list[dict], source: str, skipped: int = 0) -> DrivingLog:
    """Rows of ``{center, left, right, steering, throttle, brake, speed, recovery, episode, step}``."""
    n = len(rows)
    episode = np.array([int(r.get("episode", 0)) for r in rows], dtype=np.int64)
    frame = np.array([int(r.get("step", k)) for k, r in enumerate(rows)], dtype=np.int64)
    col = lambda k, d=np.nan: np.array([r.get(k, d) for r in rows], dtype=np.float32)  # noqa: E731
    paths = {c: np.array([r.get(c) or "" for r in rows], dtype=object) for c in CAMERAS}
    return DrivingLog(paths, col("steering"), col("throttle", 0.0), col("brake", 0.0), col("speed"),
                      np.zeros(n, dtype=np.int64), episode, frame,
                      np.array([bool(r.get("recovery", False)) for r in rows], dtype=bool), [source], skipped)


def concat(logs: list[DrivingLog]) -> DrivingLog:
    """Several recordings as one log; ``recording`` indexes the combined ``sources``."""
    if not logs:
        raise ValueError("no recordings to combine")
    offset, recs = 0, []
    for log in logs:
        recs.append(log.recording + offset)
        offset += len(log.sources)
    cat = lambda k: np.concatenate([getattr(log, k) for log in logs])  # noqa: E731
    return DrivingLog({c: np.concatenate([log.paths.get(c, np.full(len(log), "", dtype=object)) for log in logs])
                       for c in CAMERAS},
                      cat("steering"), cat("throttle"), cat("brake"), cat("speed"), np.concatenate(recs),
                      cat("episode"), cat("frame"), cat("recovery"), [s for log in logs for s in log.sources],
                      sum(log.skipped for log in logs))
