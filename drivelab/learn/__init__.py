"""Learners: one module per method, one registry, one entry point.

    from drivelab import learn
    config = learn.make_config("es", preset="rays", budget_steps=200_000, es={"lr": 0.03})
    result = learn.run(config, "runs/es")          # the whole run directory, evaluated
    result.result["eval"]["road/test"]["summary"]["mlhp_mean"]

:data:`METHODS` is the only list of methods: name -> the module holding the method's
config model (``Config``) and its loop (``train``); its presets and default sweeps are in
``presets.py``. Adding a method is one module in ``learn/`` plus one line here; the CLI's
``drivelab train METHOD`` picks it up, with one option per flagged setting (``settings.py``).

``pretrain.py`` is a tool beside the methods, not one of them: it trains a ResNet-50
backbone on lane geometry (no driver, no run directory) for behavior cloning's
``resnet50_frozen`` (``drivelab pretrain-backbone``).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from pathlib import Path

from . import presets as _presets
from .base import ConfigError, LearnerConfig, RunResult, Trained, make_config, run
from .rundir import RunDir, RunDirError


@dataclass(frozen=True)
class Method:
    name: str  # also its module: drivelab/learn/<name>.py
    title: str  # one line for --help
    own_config_file: bool = False  # the module's ``write_config(path)`` writes its own format's default (NEAT's INI)

    def load(self):
        return importlib.import_module(f"{__name__}.{self.name}")

    @property
    def config(self) -> type[LearnerConfig]:
        return self.load().Config

    @property
    def presets(self) -> tuple[str, ...]:
        """The presets of presets.py that set this method, the default first."""
        return _presets.presets_of(self.name)

    @property
    def default_sweeps(self) -> bool:
        """Whether ``--sweep KEY`` alone has values (presets.SWEEPS)."""
        return _presets.has_sweeps(self.name)

    def defaults(self, preset: str | None) -> dict:
        return _presets.defaults(self.name, preset)

    def train(self, *args, **kwargs) -> Trained:
        return self.load().train(*args, **kwargs)

    def default_sweep(self, preset: str | None, key: str) -> list:
        """The values ``--sweep KEY`` (no values given) runs; ValueError for a method without them."""
        if not self.default_sweeps:
            raise ValueError(f"{self.name} has no default values to sweep: give them, e.g. --sweep {key}=a,b,c")
        return _presets.default_sweep(self.name, preset, key)

    def write_config(self, path) -> Path:
        return self.load().write_config(path)


METHODS: dict[str, Method] = {
    "bc": Method("bc", "Behavior cloning: a camera-to-steering network from recorded driving (the AGBC paper, the RC-car thesis)"),
    "es": Method("es", "Evolution strategies: OpenAI ES, or the plain ES of the neuroevolution study (es.variant)"),
    "ga": Method("ga", "The simple genetic algorithm of Such et al. (the neuroevolution study)"),
    "rs": Method("rs", "Random search (the neuroevolution study)"),
    "cmaes": Method("cmaes", "CMA-ES through pycma; sep-CMA for big networks"),
    "neat": Method("neat", "NEAT on rays with the NEAT driving paper's reproduction schemes (neat-python, batched "
                           "evaluator)", own_config_file=True),
    "ddqn": Method("ddqn", "Double DQN over 15 steering bins, the neuroevolution study's baseline (Felix Yu's Donkey DDQN)"),
    "dagger": Method("dagger", "DAgger: fine-tune a behavior-cloning run with a programmed or human expert (the RC-car thesis)"),
    "agbc": Method("agbc", "AGBC: a genetic algorithm designs the behavior-cloning CNN (the AGBC paper); --search random"),
}


__all__ = ["METHODS", "Method", "make_config", "run", "RunResult", "Trained", "LearnerConfig", "ConfigError",
           "RunDir", "RunDirError"]
