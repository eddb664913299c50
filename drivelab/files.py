"""Atomic file writes: a file is written whole under a temporary name, then renamed.

An interrupted write never leaves a half-written file behind, and a reader never sees
one. This module sits below every layer (it imports nothing of drivelab), so the
simulator's caches and the run directories use the same one.
"""

from __future__ import annotations

import os
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def atomic_path(path: str | Path):
    """Yield a temporary path beside ``path`` (same suffix, for writers that read it);
    on success rename it to ``path``, on failure remove it and leave ``path`` as it was."""
    tmp = temp_beside(path)
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def temp_beside(path: str | Path) -> Path:
    """A temporary name beside ``path`` (its folder made), with the same suffix."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return path.with_name(f".{path.stem}.{os.getpid()}.tmp{path.suffix}")


def atomic_write(path: str | Path, data: bytes | str) -> Path:
    """Write bytes (or text, as UTF-8) to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data.encode() if isinstance(data, str) else data)
    return Path(path)


def check_writable_dir(path: str | Path) -> None:
    """Create ``path`` if needed and prove it takes files; raises OSError naming why not
    (an existing file, a read-only folder), so a command fails before its work, not after."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise NotADirectoryError(f"{path}: is a file, not a folder")
    path.mkdir(parents=True, exist_ok=True)
    probe = path / f".drivelab_write_test.{os.getpid()}"
    probe.write_bytes(b"")
    probe.unlink()
