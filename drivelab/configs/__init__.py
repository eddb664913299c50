"""The experiment and study files drivelab ships, addressable by name.

``configs/`` at the top of a checkout is this folder, so a path such as
``configs/studies/quick.yaml`` works there; an installed drivelab (a wheel) finds the
same files by name: ``drivelab study quick``, ``drivelab train es --config seed001_es``.
"""

from __future__ import annotations

from pathlib import Path

HERE = Path(__file__).resolve().parent
KINDS = {"study": "studies", "experiment": "."}


def shipped(kind: str) -> list[str]:
    """The names of the shipped files of a kind (study | experiment), sorted."""
    return sorted(p.stem for p in (HERE / KINDS[kind]).glob("*.yaml"))


def find_config(name: str | Path, kind: str) -> Path:
    """``name`` when it is a file; else the shipped file of that name (``quick``,
    ``quick.yaml`` or a checkout's ``configs/studies/quick.yaml``); else a ConfigError
    naming it and listing the shipped names."""
    path = Path(name)
    if path.is_file():
        return path
    stem = path.name[:-5] if path.name.endswith(".yaml") else path.name
    candidate = HERE / KINDS[kind] / f"{stem}.yaml"
    if stem and candidate.is_file() and (path.parent == Path(".") or path.parent.name in ("configs", KINDS[kind])):
        return candidate
    from ..learn.base import ConfigError

    raise ConfigError(f"{name}: no such {kind} file, and drivelab ships no {kind} of that name "
                      f"(shipped: {', '.join(shipped(kind))})")
