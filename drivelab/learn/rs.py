"""Random search as the neuroevolution study defines it: every generation is sampled afresh, the best is kept.

No individual is made from another. With ``sigma == 0`` (the default) an individual
is the network's own initialisation under a fresh seed; with ``sigma > 0`` its weights
are drawn from N(0, sigma^2). The best of each generation is validated and the best by
validation is what the run returns (the loop keeps it).
"""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
from pydantic import Field

from ..parallel import Genome
from .evolution import SAMPLE, EvolutionConfig, Strategy, rng, seeds
from .evolution import train  # the shared loop is this method's loop


class RandomSearch(Strategy):
    def __init__(self, config, flat):
        super().__init__(config, flat)
        self.best: Genome | None = None
        self.zero = np.zeros((1, flat.dim), dtype=np.float32)

    def _vectors(self):
        return self.zero if self.config.sigma > 0 else None

    def ask(self, generation):
        s = seeds(rng(self.config.seed, generation, SAMPLE), self.config.pop)
        if self.config.sigma > 0:
            return [Genome(base=0).mutated(x, self.config.sigma) for x in s], self.zero
        return [Genome(init_seed=x) for x in s], None

    def tell(self, generation, genomes, result, evaluate, val_task):
        self.best = genomes[int(np.argmax(result.fitness))]

    def solution(self):
        return self.best, self._vectors(), None

    def state(self):
        return {"best": self.best.to_list()}

    def load_state(self, state):
        self.best = Genome.from_list(state["best"])


class Config(EvolutionConfig):
    method: Literal["rs"] = "rs"
    sigma: float = Field(0.0, ge=0.0, description="0: each network's own initialisation; > 0: N(0, sigma^2) weights")
    NEEDS_SIGMA: ClassVar[bool] = False
    STRATEGY: ClassVar[type[Strategy]] = RandomSearch


__all__ = ["Config", "train", "RandomSearch"]
