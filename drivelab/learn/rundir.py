"""The run directory every learner writes (CONTRACTS.md).

``RUN_DIR/config.yaml``, ``metrics.jsonl`` (one JSON object per generation or epoch),
``checkpoints/last.pkl`` (everything needed to resume), ``driver.pt``,
``learning_curve.png`` and ``eval/``. Every file is written to a temporary name and
renamed, so an interrupted run never leaves a half-written file behind.
"""

from __future__ import annotations

import json
import pickle
from pathlib import Path

from typing import Annotated

import yaml
from pydantic import AfterValidator
from ..files import atomic_write

CHECKPOINT = "checkpoints/last.pkl"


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


class RunDir:
    def __init__(self, path: str | Path):
        self.path = Path(path)

    # -- config ---------------------------------------------------------------------
    def start(self, config: dict | None, resume: bool, write: bool = True) -> None:
        """A fresh run needs an empty (or new) folder; a resumed one needs its checkpoint.

        ``write=False`` only checks (before work that precedes the config)."""
        if resume:
            if not self.checkpoint_path.is_file():
                raise RunDirError(f"{self.path}: nothing to resume (no {CHECKPOINT})")
            return
        if self.path.exists() and any(self.path.iterdir()):
            raise RunDirError(f"{self.path}: already holds a run; pass --resume to continue it, "
                              "or choose another --out")
        if write:
            self.path.mkdir(parents=True, exist_ok=True)
            self.write_config(config)

    def read_config(self) -> dict:
        return read_config_file(self.path / "config.yaml")

    def write_config(self, config: dict) -> None:
        atomic_write(self.path / "config.yaml", yaml.safe_dump(config, sort_keys=False).encode())

    # -- metrics --------------------------------------------------------------------
    @property
    def metrics_path(self) -> Path:
        return self.path / "metrics.jsonl"

    def log(self, row: dict) -> None:
        with self.metrics_path.open("a") as f:
            f.write(json.dumps(row) + "\n")
            f.flush()

    def metrics(self) -> list[dict]:
        if not self.metrics_path.is_file():
            return []
        rows = []
        for k, line in enumerate(self.metrics_path.read_text().splitlines(), 1):
            if line.strip():
                try:
                    rows.append(json.loads(line))
                except json.JSONDecodeError as exc:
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

    def save_checkpoint(self, state: dict) -> None:
        atomic_write(self.checkpoint_path, pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL))

    def load_checkpoint(self) -> dict:
        try:
            with self.checkpoint_path.open("rb") as f:
                return pickle.load(f)
        except (OSError, pickle.UnpicklingError, EOFError) as exc:
            raise RunDirError(f"{self.checkpoint_path}: unreadable checkpoint ({exc})") from None


def finish(run_dir: RunDir, driver, suites: list[str], seed: int = 0, videos: bool = False,
           progress=None) -> dict[str, dict]:
    """Save ``driver.pt`` and evaluate it on each suite into ``eval/<suite>/``.

    Returns each suite's summary (the JSON ``eval`` writes), keyed by suite name.
    """
    from ..drivers.saved import save_driver
    from ..eval.evaluate import evaluate
    from ..eval.report import write_report
    from ..eval.suites import get_suite

    save_driver(driver, run_dir.path / "driver.pt")
    summaries = {}
    for name in suites:
        suite = get_suite(name)
        result = evaluate(driver, suite, name=str(run_dir.path.name), seed=seed, progress=progress)
        write_report(result, run_dir.path / "eval" / name.replace("/", "_"), driver=driver, videos=videos)
        summaries[name] = result.to_json()["summary"]
    return summaries
