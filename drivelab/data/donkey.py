"""Donkey Car tub v2 import (``donkeycar.parts.tub_v2``).

A tub is a folder with ``manifest.json`` (five JSON lines: inputs, types, metadata,
manifest metadata, catalog metadata with ``paths`` and ``deleted_indexes``),
``catalog_N.catalog`` files (one JSON record per line) and ``images/``. Records carry
``cam/image_array`` (a JPEG name in ``images/``), ``user/angle``, ``user/throttle`` and
``_index``; deleted indexes are skipped. Donkey records no speed (NaN here).
"""

from __future__ import annotations

import json
from pathlib import Path

from .images import DataError
from .log import DrivingLog, check_labels, make_log


def read_tub(root: str | Path, skip_bad: bool = False, check_images: bool = True) -> DrivingLog:
    root = Path(root)
    manifest = root / "manifest.json"
    if not manifest.is_file():
        raise DataError(f"{manifest}: missing (not a Donkey tub v2 folder)")
    lines = [ln for ln in manifest.read_text().splitlines() if ln.strip()]
    try:
        parts = [json.loads(ln) for ln in lines]
    except json.JSONDecodeError as exc:
        raise DataError(f"{manifest}: not five JSON lines ({exc})") from None
    if len(parts) < 5 or not isinstance(parts[4], dict):
        raise DataError(f"{manifest}: expected 5 JSON lines (inputs, types, metadata, manifest, catalogs), got {len(parts)}")
    inputs = parts[0]
    if not isinstance(inputs, list) or not all(isinstance(k, str) for k in inputs):
        raise DataError(f"{manifest}: line 1 (inputs) must be a list of names, got {str(inputs)[:80]}")
    for key in ("cam/image_array", "user/angle"):
        if key not in inputs:
            raise DataError(f"{manifest}: inputs lack {key!r} (have {inputs})")
    deleted = parts[4].get("deleted_indexes", [])
    if not isinstance(deleted, list) or not all(isinstance(i, int) and not isinstance(i, bool) for i in deleted):
        raise DataError(f"{manifest}: line 5: deleted_indexes must be a list of record indexes, got {str(deleted)[:80]}")
    deleted = set(deleted)
    catalogs = parts[4].get("paths") or sorted(p.name for p in root.glob("catalog_*.catalog"))
    if not isinstance(catalogs, list) or not all(isinstance(c, str) for c in catalogs):
        raise DataError(f"{manifest}: line 5: paths must be a list of catalog file names, got {str(catalogs)[:80]}")
    rows, skipped = [], 0
    for name in catalogs:
        path = root / name
        if not path.is_file():
            raise DataError(f"{manifest}: lists {name}, which is missing")
        for lineno, line in enumerate(path.read_text().splitlines(), 1):
            if not line.strip():
                continue
            try:
                rec = _record(json.loads(line) if line.strip() else {}, root, path, lineno, check_images)
            except (DataError, json.JSONDecodeError) as exc:
                if not skip_bad:
                    raise DataError(f"{path}: line {lineno}: {exc}") if isinstance(exc, json.JSONDecodeError) else exc
                skipped += 1
                continue
            if rec.pop("_index") not in deleted:
                rows.append(rec)
    if not rows:
        raise DataError(f"{root}: no usable records")
    return make_log(rows, str(root), skipped)


def _record(rec: dict, root: Path, path: Path, lineno: int, check_images: bool) -> dict:
    where = f"{path}: line {lineno}"
    if not isinstance(rec, dict):
        raise DataError(f"{where}: a record must be a JSON object, got {type(rec).__name__}")
    try:
        image = root / "images" / rec["cam/image_array"]
        angle, throttle = float(rec["user/angle"]), float(rec.get("user/throttle", 0.0))
        index = int(rec["_index"])
    except (KeyError, TypeError, ValueError) as exc:
        raise DataError(f"{where}: bad record ({type(exc).__name__}: {exc})") from None
    if check_images and not image.is_file():
        raise DataError(f"{where}: image {image.name!r} not found in {root / 'images'}")
    row = {"center": str(image), "steering": angle, "throttle": throttle, "brake": 0.0,
           "speed": float("nan"), "_index": index}
    check_labels(row, where)
    return row

