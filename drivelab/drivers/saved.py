"""Driver files: one ``driver.pt``, loadable with ``torch.load(weights_only=True)``.

``{"format": "drivelab-driver", "version": 1, "kind": "torch" | "sb3" | "neat" | "builtin",
"config": {...JSON-able...}, "state": {tensors}}``. Wherever a DRIVER is asked for, a
driver file, a run directory holding ``driver.pt``, a Stable-Baselines3 ``model.zip``
(see :mod:`.sb3`), or a built-in name is accepted.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import torch

from . import BUILTIN, builtin_driver
from ..files import atomic_path

FORMAT = "drivelab-driver"
VERSION = 1


class DriverFileError(ValueError):
    """A driver file is missing, corrupt, or of another format or version."""


def _kinds():
    from .neat_net import NEATDriver
    from .policy import TorchDriver
    from .sb3 import SB3Driver

    return {"torch": TorchDriver, "sb3": SB3Driver, "neat": NEATDriver}


def _contents(driver) -> tuple[str, dict, dict]:
    """What a driver file holds for ``driver``: its kind, JSON-able config and state."""
    if getattr(driver, "builtin_name", None):
        return "builtin", {"name": driver.builtin_name, "action_mode": driver.action_mode}, {}
    kind = next((k for k, cls in _kinds().items() if isinstance(driver, cls)), None)
    if kind is None:
        raise TypeError(f"cannot save a {type(driver).__name__}: not a driver kind drivelab knows")
    config = driver.config()
    json.dumps(config)  # the config must stay JSON-able
    return kind, config, driver.state()


def driver_fingerprint(driver) -> str:
    """SHA-256 of a driver's kind, config and state: equal for equal drivers. (A driver
    file's bytes are not: torch.save writes a fresh serialization id each time.)"""
    kind, config, state = _contents(driver)
    h = hashlib.sha256(json.dumps({"kind": kind, "config": config}, sort_keys=True).encode())

    def add(key: str, value) -> None:
        h.update(key.encode())
        if isinstance(value, dict):
            for k in sorted(value, key=str):
                add(f"{key}/{k}", value[k])
        elif isinstance(value, torch.Tensor):
            t = value.detach().cpu().contiguous()
            h.update(f"{t.dtype}{tuple(t.shape)}".encode())
            h.update(t.reshape(-1).view(torch.uint8).numpy().tobytes())
        else:
            h.update(repr(value).encode())

    add("state", state)
    return h.hexdigest()


def save_driver(driver, path: str | Path) -> Path:
    """Write a driver file atomically (temp file, then rename)."""
    path = Path(path)
    kind, config, state = _contents(driver)
    with atomic_path(path) as tmp:
        torch.save({"format": FORMAT, "version": VERSION, "kind": kind, "config": config, "state": state}, tmp)
    return path


def load_driver(spec: str | Path, action_mode: str = "continuous", seed: int = 0, device: str = "cpu",
                obs_mode: str | None = None):
    """A driver from a built-in name, a driver file, or a run directory (torch drivers
    run on ``device``: cpu, cuda, or auto). ``obs_mode`` says what a Stable-Baselines3
    model.zip observes when its space does not (rays, proprio or state)."""
    name = str(spec)
    if name in BUILTIN and not Path(name).exists():
        drv = builtin_driver(name, action_mode, seed=seed)
        drv.builtin_name = name
        return drv
    path = Path(spec)
    if path.is_dir():
        path = path / "driver.pt"
    if path.suffix == ".zip" and path.is_file():  # a Stable-Baselines3 model file
        from .sb3 import SB3Driver

        return SB3Driver.from_zip(path, device=device, obs_mode=obs_mode)
    if not path.is_file():
        raise DriverFileError(f"{path}: no such driver file (and {name!r} is not a built-in driver: "
                              f"{', '.join(sorted(BUILTIN))})")
    try:
        payload = torch.load(path, weights_only=True, map_location="cpu")
    except Exception as exc:  # noqa: BLE001 - any unpickling failure is a corrupt file
        # torch's own advice (reload with weights_only=False) is unsafe for files from others: not repeated
        reason = str(exc).split("\n")[0].split(" (1) ")[0].strip().rstrip(".")
        raise DriverFileError(f"{path}: not a readable driver file ({type(exc).__name__}: {reason})") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise DriverFileError(f"{path}: not a drivelab driver file (format {payload.get('format') if isinstance(payload, dict) else type(payload).__name__!r})")
    if payload.get("version") != VERSION:
        raise DriverFileError(f"{path}: driver file version {payload.get('version')!r}, this drivelab reads version {VERSION}")
    kind, config = payload.get("kind"), payload.get("config", {})
    if kind == "builtin":
        name = config.get("name") if isinstance(config, dict) else None
        if name not in BUILTIN:
            raise DriverFileError(f"{path}: a builtin driver file needs config.name, one of {', '.join(sorted(BUILTIN))}"
                                  f" (got {name!r})")
        drv = builtin_driver(name, config.get("action_mode", action_mode), seed=seed)
        drv.builtin_name = name
        return drv
    kinds = _kinds()
    if kind not in kinds:
        raise DriverFileError(f"{path}: unknown driver kind {kind!r}; this drivelab knows {', '.join(['builtin', *kinds])}")
    try:
        return kinds[kind].from_file(config, payload.get("state", {}), device=device)
    except (KeyError, ValueError, RuntimeError) as exc:
        raise DriverFileError(f"{path}: driver config or state does not fit its kind {kind!r}: {exc}") from None
