"""Driving data: recordings (Udacity layout, Donkey tub v2), transforms, balancing, datasets."""

from __future__ import annotations

from pathlib import Path

from .donkey import read_tub
from .images import DataError
from .log import DrivingLog, concat
from .udacity import UdacityWriter, read_udacity


def read_dataset(root: str | Path, skip_bad: bool = False) -> DrivingLog:
    """A Udacity-layout folder or a Donkey tub, told apart by their files."""
    root = Path(root)
    if (root / "manifest.json").is_file():
        return read_tub(root, skip_bad)
    if (root / "driving_log.csv").is_file() or root.suffix == ".csv":
        return read_udacity(root, skip_bad)
    raise DataError(f"{root}: neither a Udacity dataset (driving_log.csv) nor a Donkey tub (manifest.json)")


def read_datasets(roots, skip_bad: bool = False) -> DrivingLog:
    """Several recordings combined into one log."""
    return concat([read_dataset(r, skip_bad) for r in roots])


__all__ = ["DataError", "DrivingLog", "UdacityWriter", "concat", "read_dataset", "read_datasets", "read_tub",
           "read_udacity"]
