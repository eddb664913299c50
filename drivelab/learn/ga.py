"""The simple genetic algorithm of the neuroevolution study / Such et al. 2017 (Deep GA).

Generation 1 samples pop networks from their own initialisation. Afterwards:
parents are the top ``truncation`` individuals of the last generation; pop - 1
children are a random parent plus sigma * noise; the last individual is the elite,
unmodified. The elite is chosen among the ``elite_candidates`` best of the
generation (and the previous elite) by re-evaluating them on the validation episodes.

Every individual is a chain of noise seeds (``Genome``): workers rebuild it from a few
integers, and the checkpoint stores only the chains.
"""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
from pydantic import Field

from ..parallel import Genome
from .evolution import PARENTS, SAMPLE, EvolutionConfig, Strategy, rng, seeds
from .evolution import train  # the shared loop is this method's loop
from .settings import Section, setting


class GASettings(Section):
    truncation: int = setting(10, "parents are the top T", flag=True, ge=1)
    elite_candidates: int = Field(3, ge=1, description="top candidates re-evaluated on val episodes for the elite")


class GA(Strategy):
    @classmethod
    def check(cls, config) -> None:
        if config.ga.truncation > config.pop - 1:
            raise ValueError(f"truncation {config.ga.truncation} must be below pop {config.pop}")

    def __init__(self, config, flat):
        super().__init__(config, flat)
        self.parents: list[Genome] = []
        self.elite: Genome | None = None
        self.elite_val: float | None = None

    def ask(self, generation):
        c = self.config
        s = seeds(rng(c.seed, generation, SAMPLE), c.pop)
        if self.elite is None:
            return [Genome(init_seed=x) for x in s], None
        pick = rng(c.seed, generation, PARENTS).integers(0, len(self.parents), size=c.pop - 1)
        children = [self.parents[k].mutated(x, c.sigma) for k, x in zip(pick, s)]
        return children + [self.elite], None

    def tell(self, generation, genomes, result, evaluate, val_task):
        c = self.config
        order = np.argsort(-result.fitness, kind="stable")
        self.parents = [genomes[i] for i in order[:c.ga.truncation]]
        candidates = [genomes[i] for i in order[:c.ga.elite_candidates]]
        if self.elite is not None and self.elite not in candidates:
            candidates.append(self.elite)
        val = evaluate(candidates, None, val_task).fitness
        best = int(np.argmax(val))
        self.elite, self.elite_val = candidates[best], float(val[best])

    def solution(self):
        return self.elite, None, self.elite_val

    def state(self):
        return {"parents": [g.to_list() for g in self.parents], "elite": self.elite.to_list(),
                "elite_val": self.elite_val}

    def load_state(self, state):
        self.parents = [Genome.from_list(g) for g in state["parents"]]
        self.elite, self.elite_val = Genome.from_list(state["elite"]), state["elite_val"]


class Config(EvolutionConfig):
    method: Literal["ga"] = "ga"
    ga: GASettings = GASettings()
    STRATEGY: ClassVar[type[Strategy]] = GA


__all__ = ["Config", "train", "GA"]
