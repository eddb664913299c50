"""The Udacity simulator's dataset layout: ``IMG/`` and ``driving_log.csv``.

Rows are ``center,left,right,steering,throttle,brake,speed``. The simulator writes no
header, absolute (often Windows) image paths, and speed in mph; Udacity's sample data
has a header and relative paths. :func:`read_udacity` accepts all of them: a path is
resolved as given, then relative to the dataset, then by its file name in ``IMG/``.

drivelab's own recordings (:class:`UdacityWriter`) add ``drivelab.json`` (speed in
m/s, cameras, format) and ``drivelab_meta.csv`` (per row: recovery flag, episode,
track seed, step); image names come from the simulated clock, so the same seed writes
the same dataset. Each image is complete on disk before its CSV row is written, and
each row is written whole and flushed: an interrupted recording is a readable dataset.
"""

from __future__ import annotations

import csv
import datetime as dt
import json
import re
from pathlib import Path

import numpy as np

from ..files import atomic_write as write_atomic
from .images import DEFAULT_JPEG_QUALITY, DataError, encode
from .log import CAMERAS, DrivingLog, check_labels, make_log

COLUMNS = ("center", "left", "right", "steering", "throttle", "brake", "speed")
MPH = 0.44704  # m/s per mph
EPOCH = dt.datetime(2000, 1, 1)  # the simulated clock's zero: no wall clock in names
META = "drivelab_meta.csv"
SIDECAR = "drivelab.json"


def _resolve(root: Path, raw: str) -> Path:
    raw = raw.strip()
    p = Path(raw)
    if p.is_absolute() and p.is_file():
        return p
    if (root / raw).is_file():
        return root / raw
    name = re.split(r"[\\/]", raw)[-1]  # Windows or POSIX, absolute or not: the file name in IMG/
    return root / "IMG" / name


def read_udacity(root: str | Path, skip_bad: bool = False, speed_unit: str = "auto",
                 check_images: bool = True) -> DrivingLog:
    """Read a Udacity-layout dataset folder (or its ``driving_log.csv``).

    ``speed_unit``: ``"auto"`` (m/s for drivelab recordings, else mph as the simulator
    writes), ``"mph"`` or ``"mps"``. A malformed row or a missing image raises a
    :class:`DataError` naming the file and row; with ``skip_bad`` it is skipped and
    counted in ``log.skipped``.
    """
    root = Path(root)
    csv_path = root if root.suffix == ".csv" else root / "driving_log.csv"
    root = csv_path.parent
    if not csv_path.is_file():
        raise DataError(f"{csv_path}: no driving_log.csv here")
    sidecar = root / SIDECAR
    if speed_unit == "auto":
        speed_unit = "mps" if sidecar.is_file() else "mph"
    if speed_unit not in ("mph", "mps"):
        raise ValueError(f"speed_unit {speed_unit!r}: expected auto, mph or mps")
    meta = _read_meta(root / META)
    header = _has_header(csv_path)
    rows, skipped = [], 0
    with csv_path.open(newline="", errors="surrogateescape") as f:
        for lineno, fields in enumerate(csv.reader(f), 1):
            if not fields or all(not x.strip() for x in fields):
                continue
            if lineno == 1 and fields[0].strip().lower() == "center":
                continue  # the header row Udacity's sample data has
            try:
                rows.append(_parse_row(root, fields, csv_path, lineno, speed_unit, check_images))
                rows[-1].update(meta.get(lineno - header, {}))
            except DataError:
                if not skip_bad:
                    raise
                skipped += 1
    if not rows:
        raise DataError(f"{csv_path}: no usable rows" + (f" ({skipped} bad rows skipped)" if skipped else ""))
    return make_log(rows, str(root), skipped)


def _has_header(csv_path: Path) -> bool:
    with csv_path.open(errors="surrogateescape") as f:
        return f.readline().split(",")[0].strip().lower() == "center"


def _parse_row(root, fields, csv_path, lineno, speed_unit, check_images) -> dict:
    where = f"{csv_path}: row {lineno}"
    if any("\udc80" <= c <= "\udcff" for x in fields for c in x):  # undecodable bytes, kept by surrogateescape
        raise DataError(f"{where}: not UTF-8 text")
    if len(fields) < len(COLUMNS):
        raise DataError(f"{where}: {len(fields)} columns, expected {len(COLUMNS)} ({','.join(COLUMNS)})")
    row: dict = {}
    for k, name in enumerate(COLUMNS[3:], 3):
        try:
            row[name] = float(fields[k])
        except ValueError:
            raise DataError(f"{where}: {name} {fields[k]!r} is not a number") from None
        if not np.isfinite(row[name]):
            raise DataError(f"{where}: {name} is {fields[k]!r}")
    check_labels(row, where)
    if speed_unit == "mph":
        row["speed"] *= MPH
    for k, cam in enumerate(CAMERAS):
        if not fields[k].strip():
            continue
        path = _resolve(root, fields[k])
        if check_images and not path.is_file():
            raise DataError(f"{where}: {cam} image {fields[k].strip()!r} not found (looked for {path})")
        row[cam] = str(path)
    if "center" not in row:
        raise DataError(f"{where}: no center image")
    return row


def _read_meta(path: Path) -> dict[int, dict]:
    """Row number (1-based, data rows) -> {recovery, episode, step}, from drivelab's sidecar."""
    if not path.is_file():
        return {}
    out = {}
    with path.open(newline="") as f:
        for k, rec in enumerate(csv.DictReader(f), 1):
            try:
                out[k] = {"recovery": rec.get("recovery") == "1", "episode": int(rec["episode"]),
                          "step": int(rec["step"])}
            except (KeyError, TypeError, ValueError):
                break  # a row cut short by an interruption ends the sidecar
    return out


def clock_name(camera: str, step: int, dt_s: float, ext: str) -> str:
    """``center_2000_01_01_00_00_01_250.jpg``: Udacity's pattern on the simulated clock."""
    t = EPOCH + dt.timedelta(milliseconds=round(step * dt_s * 1000))
    return f"{camera}_{t:%Y_%m_%d_%H_%M_%S}_{t.microsecond // 1000:03d}.{ext}"


class UdacityWriter:
    """Append rows to a Udacity-layout dataset, crash-safe (see the module docstring)."""

    def __init__(self, root: str | Path, cameras=("center",), fmt: str = "jpg",
                 quality: int = DEFAULT_JPEG_QUALITY, dt_s: float = 0.05, info: dict | None = None):
        self.root = Path(root)
        for c in cameras:
            if c not in CAMERAS:
                raise ValueError(f"unknown camera {c!r}; expected some of {', '.join(CAMERAS)}")
        if (self.root / "driving_log.csv").exists():
            raise DataError(f"{self.root}: already holds a recording (driving_log.csv); choose another --out")
        (self.root / "IMG").mkdir(parents=True, exist_ok=True)
        self.cameras, self.fmt, self.quality, self.dt = tuple(cameras), fmt, quality, dt_s
        write_atomic(self.root / SIDECAR, json.dumps({
            "format": "drivelab-recording", "version": 1, "speed_unit": "m/s", "cameras": list(cameras),
            "image_format": fmt, "jpeg_quality": quality if fmt == "jpg" else None, "dt": dt_s, **(info or {}),
        }, indent=2).encode())
        self._log = (self.root / "driving_log.csv").open("w", newline="")
        self._meta = (self.root / META).open("w", newline="")
        self._log.write(",".join(COLUMNS) + "\n")
        self._meta.write("recovery,episode,track_seed,step\n")
        self.rows = 0

    def write(self, step: int, images: dict[str, np.ndarray], steering: float, throttle: float, brake: float,
              speed: float, recovery: bool = False, episode: int = 0, track_seed: int = 0) -> None:
        names = {}
        for cam in self.cameras:
            names[cam] = "IMG/" + clock_name(cam, step, self.dt, self.fmt)
            write_atomic(self.root / names[cam], encode(images[cam], self.fmt, self.quality))
        cells = [names.get(c, "") for c in CAMERAS] + [f"{steering:.6f}", f"{throttle:.6f}", f"{brake:.6f}",
                                                        f"{speed:.6f}"]
        self._meta.write(f"{int(recovery)},{episode},{track_seed},{step}\n")
        self._meta.flush()
        self._log.write(",".join(cells) + "\n")  # one write per row: never half a row on disk
        self._log.flush()
        self.rows += 1

    def close(self) -> None:
        self._log.close()
        self._meta.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
