"""CMA-ES through pycma (``cma``): ask / tell, sep-CMA (diagonal) above ``cmaes.diagonal_above`` (1,000) parameters.

Candidates are not seed chains, so they ship as vectors (``Genome(base=i)``). pycma
minimises, so it is told the negated fitness; a failed individual (-inf) is told the
worst finite cost plus one. pycma's normal draws come from a generator re-seeded with
(seed, generation) every generation, so a resumed run samples what the uninterrupted
one did.
"""

from __future__ import annotations

import pickle
from typing import ClassVar, Literal

import numpy as np
from pydantic import Field

from ..parallel import Genome
from .evolution import SAMPLE, EvolutionConfig, Strategy, rng
from .evolution import train  # the shared loop is this method's loop
from .settings import Section


class CMAESSettings(Section):
    diagonal_above: int = Field(1000, ge=0, description="sep-CMA (diagonal covariance) above this many parameters")


class _Randn:
    """``np.random.randn``'s signature over a generator the strategy re-seeds (picklable)."""

    def __init__(self):
        self.gen = np.random.default_rng(0)

    def reseed(self, seed: int, generation: int) -> None:
        self.gen = rng(seed, generation, SAMPLE)

    def __call__(self, *shape):
        return self.gen.standard_normal(shape)


class CMAES(Strategy):
    def __init__(self, config, flat):
        super().__init__(config, flat)
        try:
            import cma
        except ImportError:
            raise RuntimeError("CMA-ES needs pycma: pip install cma") from None
        self.randn = _Randn()
        opts = {"popsize": config.pop, "randn": self.randn, "verbose": -9,
                "CMA_diagonal": flat.dim > config.cmaes.diagonal_above, "tolfun": 0, "tolx": 0, "tolflatfitness": 10**9}
        self.es = cma.CMAEvolutionStrategy(flat.initial(config.seed).astype(np.float64), config.sigma, opts)
        self.candidates: np.ndarray | None = None

    def ask(self, generation):
        self.randn.reseed(self.config.seed, generation)
        self.candidates = np.asarray(self.es.ask(), dtype=np.float64)
        return [Genome(base=i) for i in range(len(self.candidates))], self.candidates.astype(np.float32)

    def tell(self, generation, genomes, result, evaluate, val_task):
        fit = result.fitness
        finite = fit[np.isfinite(fit)]
        worst = -finite.min() + 1.0 if len(finite) else 1.0
        cost = np.where(np.isfinite(fit), -fit, worst)
        self.es.tell(list(self.candidates), cost.tolist())

    def solution(self):
        return Genome(base=0), np.asarray(self.es.mean, dtype=np.float32)[None], None

    def metrics(self):
        # the step size CMA-ES adapts, overall and as the mean of the coordinates' own
        return {"sigma": float(self.es.sigma), "std_mean": float(np.mean(self.es.stds))}

    def state(self):
        return {"es": pickle.dumps(self.es)}

    def load_state(self, state):
        self.es = pickle.loads(state["es"])
        self.randn = self.es.opts["randn"]  # the one object pycma's sampler also holds


class Config(EvolutionConfig):
    method: Literal["cmaes"] = "cmaes"
    cmaes: CMAESSettings = CMAESSettings()
    STRATEGY: ClassVar[type[Strategy]] = CMAES


__all__ = ["Config", "train", "CMAES"]
