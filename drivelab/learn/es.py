"""Evolution strategies: OpenAI ES (Salimans et al. 2017) and the plain ES of the neuroevolution study.

``openai``: pop/2 noise seeds, each evaluated mirrored (theta + sigma*eps, theta -
sigma*eps); fitnesses become centered ranks in [-0.5, 0.5]; the gradient estimate
g = sum_k (r+_k - r-_k) eps_k / pop; Adam on (-g + l2 * theta).

``plain`` (the neuroevolution study, Karpathy's notebook): pop independent seeds; returns standardised
to A_i; theta <- theta + lr / (pop * sigma) * sum_i A_i eps_i.

An individual is ``Genome(base=0).mutated(seed, +-sigma)``: the centre ships once per
generation, the individuals as seeds.
"""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
from pydantic import Field

from ..parallel import Genome, noise
from .evolution import SAMPLE, EvolutionConfig, Strategy, ranks_centered, rng, seeds
from .evolution import train  # the shared loop is this method's loop
from .settings import Section, setting


class ESSettings(Section):
    variant: Literal["openai", "plain"] = "openai"
    lr: float = setting(0.01, "ES step size (Adam for openai, plain SGD for plain)", flag=True, gt=0.0)
    l2: float = Field(0.005, ge=0.0, description="weight decay (openai)")


class Adam:
    """Adam on a flat vector (the OpenAI ES optimiser: beta 0.9 / 0.999, eps 1e-8)."""

    def __init__(self, dim: int, lr: float):
        self.lr, self.t = lr, 0
        self.m = np.zeros(dim, dtype=np.float32)
        self.v = np.zeros(dim, dtype=np.float32)

    def step(self, grad: np.ndarray) -> np.ndarray:
        self.t += 1
        self.m = 0.9 * self.m + 0.1 * grad
        self.v = 0.999 * self.v + 0.001 * grad * grad
        a = self.lr * np.sqrt(1 - 0.999**self.t) / (1 - 0.9**self.t)
        return (-a * self.m / (np.sqrt(self.v) + 1e-8)).astype(np.float32)


class ES(Strategy):
    @classmethod
    def check(cls, config) -> None:
        if config.es.variant == "openai" and config.pop % 2:
            raise ValueError(f"pop {config.pop}: OpenAI ES samples mirrored pairs, so pop must be even")

    def __init__(self, config, flat):
        super().__init__(config, flat)
        self.center = flat.initial(config.seed)
        self.adam = Adam(flat.dim, config.es.lr)
        self.noise_seeds: list[int] = []

    def ask(self, generation):
        c = self.config
        mirrored = c.es.variant == "openai"
        self.noise_seeds = seeds(rng(c.seed, generation, SAMPLE), c.pop // 2 if mirrored else c.pop)
        base = Genome(base=0)
        if mirrored:
            genomes = [base.mutated(s, sign * c.sigma) for s in self.noise_seeds for sign in (1.0, -1.0)]
        else:
            genomes = [base.mutated(s, c.sigma) for s in self.noise_seeds]
        return genomes, self.center[None]

    def tell(self, generation, genomes, result, evaluate, val_task):
        c = self.config
        fit = result.fitness
        if c.es.variant == "openai":
            r = ranks_centered(fit).reshape(-1, 2)
            weights = r[:, 0] - r[:, 1]
        else:
            finite = fit[np.isfinite(fit)]
            floor = finite.min() - 1.0 if len(finite) else 0.0
            f = np.where(np.isfinite(fit), fit, floor)
            weights = (f - f.mean()) / (f.std() + 1e-8)
        grad = np.zeros(self.flat.dim, dtype=np.float32)
        for w, s in zip(weights, self.noise_seeds):
            if w != 0.0:
                grad += np.float32(w) * noise(s, self.flat.dim)
        if c.es.variant == "openai":
            grad /= len(fit)
            self.center = self.center + self.adam.step(-grad + np.float32(c.es.l2) * self.center)
        else:
            self.center = self.center + np.float32(c.es.lr / (len(fit) * c.sigma)) * grad

    def solution(self):
        return Genome(base=0), self.center[None], None

    def state(self):
        return {"center": self.center, "m": self.adam.m, "v": self.adam.v, "t": self.adam.t}

    def load_state(self, state):
        self.center, self.adam.m, self.adam.v, self.adam.t = state["center"], state["m"], state["v"], state["t"]


class Config(EvolutionConfig):
    method: Literal["es"] = "es"
    es: ESSettings = ESSettings()
    STRATEGY: ClassVar[type[Strategy]] = ES


__all__ = ["Config", "train", "ES"]
