"""CMA-ES through pycma (``cma``): ask / tell, sep-CMA (diagonal) above 1,000 parameters.

Candidates are not seed chains, so they ship as vectors (``Genome(base=i)``). pycma
minimises, so it is told the negated fitness; a failed individual (-inf) is told the
worst finite cost plus one. pycma draws from numpy's global generator, so its state is
seeded from the run seed and saved in the checkpoint with the strategy.
"""

from __future__ import annotations

import pickle

import numpy as np

from ..parallel import Genome
from .evolution import Strategy

DIAGONAL_ABOVE = 1000


class CMAES(Strategy):
    def __init__(self, config, flat):
        super().__init__(config, flat)
        try:
            import cma
        except ImportError:
            raise RuntimeError("CMA-ES needs pycma: pip install cma") from None
        np.random.seed(config.seed % 2**32)
        opts = {"popsize": config.pop, "seed": config.seed + 1, "verbose": -9,
                "CMA_diagonal": flat.dim > DIAGONAL_ABOVE, "tolfun": 0, "tolx": 0, "tolflatfitness": 10**9}
        self.es = cma.CMAEvolutionStrategy(flat.initial(config.seed).astype(np.float64), config.sigma, opts)
        self.candidates: np.ndarray | None = None

    def ask(self, generation):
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

    def state(self):
        return {"es": pickle.dumps(self.es), "np_random": np.random.get_state()}

    def load_state(self, state):
        self.es = pickle.loads(state["es"])
        np.random.set_state(state["np_random"])
