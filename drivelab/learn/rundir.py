"""The run directory every learner writes (docs/contracts.md).

``RUN_DIR/config.yaml``, ``metrics.jsonl`` (one JSON object per generation or epoch),
``checkpoints/last.pkl`` (everything needed to resume), ``driver.pt``,
``learning_curve.png``, ``eval/`` and ``result.json``. Every file is written to a temporary name and
renamed, so an interrupted run never leaves a half-written file behind.
"""

from __future__ import annotations

import json
import math
import pickle
import shutil
import zlib
from pathlib import Path
from typing import Annotated

import yaml
from pydantic import AfterValidator

from ..files import atomic_write, check_writable_dir

CHECKPOINT = "checkpoints/last.pkl"
ZLIB_HEADER = b"\x78"  # a pickle starts with 0x80, zlib data (any level, 32 K window) with 0x78
UNSTARTED = ("config.yaml", "metrics.jsonl", "checkpoints")  # what may be there before the first checkpoint
FITNESS_CACHE = "cache.jsonl"  # AGBC's default fitness cache: results in their own right
KEPT_UNSTARTED = (FITNESS_CACHE,)  # may be there before the first checkpoint, and kept when a run starts afresh


def _known_suites(names: list[str]) -> list[str]:
    from ..eval.suites import get_suite

    for name in names:
        get_suite(name)  # raises naming the unknown suite and the known ones
    return names


SuiteNames = Annotated[list[str], AfterValidator(_known_suites)]  # config fields: suites to evaluate on


class RunDirError(ValueError):
    """A run directory that cannot be started or resumed."""




def read_config_file(path: str | Path) -> dict:
    """An experiment file (YAML mapping of config fields); errors name the file."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise RunDirError(f"{path}: no such config file") from None
    except yaml.YAMLError as exc:
        raise RunDirError(f"{path}: not valid YAML ({exc})") from None
    if not isinstance(data, dict):
        raise RunDirError(f"{path}: expected a mapping of settings, got {type(data).__name__}")
    return data


def _finite(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


class RunDir:
    def __init__(self, path: str | Path, warn=None, method: str | None = None):
        self.path = Path(path)
        self.warn = warn  # called with a message about what was found and mended (a torn metrics line)
        self.method = method  # the learner whose checkpoints these are: stamped in each, checked on load

    # -- starting and resuming -----------------------------------------------------
    def unstarted(self) -> bool:
        """True when OUT holds nothing but what a run writes before its first checkpoint
        (config.yaml, metrics.jsonl) and the fitness cache: such a run never started and may be
        started again (the cache is kept)."""
        if not self.path.exists():
            return True
        return not self.checkpoint_path.exists() and all(p.name in UNSTARTED + KEPT_UNSTARTED
                                                         for p in self.path.iterdir())

    def check_fresh(self) -> None:
        """A fresh run needs a writable folder that holds no run; fails before any work."""
        if self.path.exists() and not self.path.is_dir():
            raise RunDirError(f"{self.path}: is a file, not a run directory; choose another --out")
        if not self.unstarted():
            raise RunDirError(f"{self.path}: already holds a run; pass --resume to continue it, "
                              "or choose another --out")
        try:
            check_writable_dir(self.path)
        except OSError as exc:
            raise RunDirError(f"{self.path}: cannot write the run here ({exc.strerror or exc})") from None

    def check_resumable(self) -> None:
        if not self.checkpoint_path.is_file():
            raise RunDirError(f"{self.path}: nothing to resume (no {CHECKPOINT})")

    def discard_unstarted(self) -> None:
        """Remove what a run that never checkpointed wrote (nothing else is touched)."""
        if self.path.is_dir() and self.unstarted():
            for name in UNSTARTED:
                part = self.path / name
                if part.is_dir():
                    shutil.rmtree(part)  # no checkpoint in it: only temporary files
                else:
                    part.unlink(missing_ok=True)
            if not any(self.path.iterdir()):
                self.path.rmdir()

    def read_config(self) -> dict:
        return read_config_file(self.path / "config.yaml")

    def write_config(self, config: dict) -> None:
        atomic_write(self.path / "config.yaml", yaml.safe_dump(config, sort_keys=False).encode())

    # -- metrics --------------------------------------------------------------------
    @property
    def metrics_path(self) -> Path:
        return self.path / "metrics.jsonl"

    def log(self, row: dict) -> None:
        """Append one row; a non-finite number is written as null (JSON has no Infinity)."""
        with self.metrics_path.open("a") as f:
            f.write(json.dumps(_finite(row), allow_nan=False) + "\n")
            f.flush()

    def metrics(self) -> list[dict]:
        """The rows of metrics.jsonl; a torn last line (a crash mid-append) is dropped."""
        if not self.metrics_path.is_file():
            return []
        lines = [(k, line) for k, line in enumerate(self.metrics_path.read_text().splitlines(), 1) if line.strip()]
        rows = []
        for j, (k, line) in enumerate(lines):
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError as exc:
                if j == len(lines) - 1:
                    if self.warn is not None:
                        self.warn(f"{self.metrics_path}: its last line {k} was cut off mid-write (a crash); "
                                  "that row is dropped and the run resumes from its checkpoint")
                    break
                raise RunDirError(f"{self.metrics_path}: line {k} is not JSON ({exc})") from None
        return rows

    def truncate_metrics(self, keep) -> None:
        """Drop rows written after the checkpoint a resume starts from."""
        rows = [r for r in self.metrics() if keep(r)]
        atomic_write(self.metrics_path, "".join(json.dumps(r) + "\n" for r in rows).encode())

    # -- checkpoints ----------------------------------------------------------------
    @property
    def checkpoint_path(self) -> Path:
        return self.path / CHECKPOINT

    def save_checkpoint(self, state: dict, compress: bool = False) -> None:
        """``compress``: zlib at level 1, for states that shrink (DDQN's replay of rendered frames:
        a full seed001 checkpoint, replay and env's track tiles included, 425 MB to 116 MB in 8.5 s
        on one core, every 10 minutes); weights barely do, and CMA-ES's 1.6 GB at seed001 would
        take 50 s a generation, so the others write a plain pickle."""
        if self.method is not None:
            state = {**state, "method": self.method}
        data = pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL)
        atomic_write(self.checkpoint_path, zlib.compress(data, 1) if compress else data)

    def load_checkpoint(self) -> dict:
        """The checkpoint's state, from a compressed or a plain pickle; a checkpoint another
        learner wrote is refused (one from before the stamp, with none, is read)."""
        try:
            data = self.checkpoint_path.read_bytes()
            state = pickle.loads(zlib.decompress(data) if data[:1] == ZLIB_HEADER else data)
        except (OSError, pickle.UnpicklingError, EOFError, zlib.error) as exc:
            raise RunDirError(f"{self.checkpoint_path}: unreadable checkpoint ({exc})") from None
        found = state.get("method") if isinstance(state, dict) else None
        if self.method is not None and found not in (None, self.method):
            raise RunDirError(f"{self.checkpoint_path}: a {found} checkpoint, not {self.method}")
        return state
