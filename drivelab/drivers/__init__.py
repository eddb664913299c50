"""Drivers: experts (pure pursuit, Stanley), random, human (pygame, `human.py`), torch policies
(`policy.py`) and driver files (`saved.py`). A driver maps a batch of observations to actions."""

from .base import Driver, RandomDriver
from .experts import PurePursuit, Stanley

BUILTIN = {"expert": PurePursuit, "pure_pursuit": PurePursuit, "stanley": Stanley, "random": RandomDriver}


def builtin_driver(name: str, action_mode: str = "continuous", seed: int = 0):
    """A built-in driver by name: ``expert`` (pure pursuit), ``stanley`` or ``random``."""
    if name not in BUILTIN:
        raise ValueError(f"unknown driver {name!r}; built-in drivers are {', '.join(sorted(BUILTIN))}")
    cls = BUILTIN[name]
    return cls(action_mode, seed=seed) if cls is RandomDriver else cls(action_mode)


__all__ = ["Driver", "RandomDriver", "PurePursuit", "Stanley", "BUILTIN", "builtin_driver"]
