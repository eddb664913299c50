"""Individuals as integers: a noise source keyed by seeds, and flat parameter vectors.

An ES, GA or random-search individual is a :class:`Genome`: where it starts (a network
initialised from a seed, or one of the vectors shipped with the generation, e.g. the ES
centre) and a chain of ``(noise_seed, scale)`` mutations. Messages and checkpoints
carry these few integers instead of millions of weights (Such et al. 2017); CMA-ES,
whose candidates are not seed chains, ships its vectors.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from ..models import build_model


@dataclass(frozen=True)
class Genome:
    init_seed: int | None = None  # start from build_model(spec) after torch.manual_seed(init_seed) ...
    base: int | None = None  # ... or from vectors[base], shipped with the generation
    mutations: tuple[tuple[int, float], ...] = ()  # theta += scale * noise(seed) for each

    def __post_init__(self):
        if (self.init_seed is None) == (self.base is None):
            raise ValueError("a Genome starts from exactly one of init_seed or base")

    def mutated(self, seed: int, scale: float) -> "Genome":
        return Genome(self.init_seed, self.base, self.mutations + ((int(seed), float(scale)),))

    def to_list(self) -> list:
        return [self.init_seed, self.base, [list(m) for m in self.mutations]]

    @classmethod
    def from_list(cls, data) -> "Genome":
        init_seed, base, muts = data
        return cls(init_seed, base, tuple((int(s), float(c)) for s, c in muts))


def noise(seed: int, dim: int) -> np.ndarray:
    """The standard normal vector keyed by ``seed`` (float32, the same on every machine)."""
    return np.random.default_rng(int(seed)).standard_normal(dim, dtype=np.float32)


class FlatParams:
    """A model's parameters as one flat float32 vector, and back.

    ``split(theta)`` gives the per-parameter tensors (views of theta) in the module's
    own order, the form ``torch.func.functional_call`` takes.
    """

    def __init__(self, model_spec: dict):
        self.model_spec = dict(model_spec)
        template = build_model(self.model_spec)
        self.names = [n for n, _ in template.named_parameters()]
        self.shapes = [tuple(p.shape) for _, p in template.named_parameters()]
        self.sizes = [int(np.prod(s)) for s in self.shapes]
        self.dim = int(sum(self.sizes))
        self.buffers = {n: b.clone() for n, b in template.named_buffers()}
        self.template = template

    def initial(self, seed: int) -> np.ndarray:
        """The module's own initialisation under ``torch.manual_seed(seed)`` (deterministic on CPU)."""
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(int(seed))
            model = build_model(self.model_spec)
        return self.flatten(model)

    def flatten(self, model: nn.Module) -> np.ndarray:
        return torch.cat([p.detach().reshape(-1) for p in model.parameters()]).numpy().astype(np.float32)

    def split(self, theta: torch.Tensor) -> dict[str, torch.Tensor]:
        """theta (..., D) -> {name: (..., *shape)} views."""
        lead = theta.shape[:-1]
        out, k = {}, 0
        for name, shape, size in zip(self.names, self.shapes, self.sizes):
            out[name] = theta[..., k:k + size].reshape(*lead, *shape)
            k += size
        return out

    def state_dict(self, theta: np.ndarray) -> dict[str, torch.Tensor]:
        """A state dict for ``build_model(spec)`` holding theta (buffers as initialised)."""
        t = torch.from_numpy(np.asarray(theta, dtype=np.float32).copy())
        sd = {k: v.clone() for k, v in self.split(t).items()}
        sd.update({k: v.clone() for k, v in self.buffers.items()})
        return sd

    def materialize(self, genome: Genome, vectors: np.ndarray | None = None, cache: dict | None = None) -> np.ndarray:
        """The parameter vector a genome stands for.

        ``cache`` maps genomes to vectors already built (a parent's), so a GA child costs
        one noise draw instead of its whole chain.
        """
        if cache is not None and genome in cache:
            return cache[genome]
        if genome.mutations:
            parent = Genome(genome.init_seed, genome.base, genome.mutations[:-1])
            seed, scale = genome.mutations[-1]
            theta = self.materialize(parent, vectors, cache) + np.float32(scale) * noise(seed, self.dim)
        elif genome.base is not None:
            if vectors is None or not 0 <= genome.base < len(vectors):
                raise ValueError(f"genome starts from vector {genome.base}, but {0 if vectors is None else len(vectors)} were shipped")
            theta = np.asarray(vectors[genome.base], dtype=np.float32)
        else:
            theta = self.initial(genome.init_seed)
        if cache is not None:
            cache[genome] = theta
        return theta
