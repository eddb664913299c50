"""Population evaluation backends behind one interface.

``evaluator.evaluate(genomes, vectors, task) -> RolloutResult`` for all three:

* ``local``: in this process, the whole population in one World;
* ``pool``: spawned worker processes, each owning its World and model; a task carries
  genomes (seed chains) and, only where the genomes start from them, the shipped
  vectors (the ES centre, CMA-ES candidates);
* ``ray``: the same workers as Ray actors (``--address`` joins a running cluster).

The population is cut into chunks of ``chunk`` individuals and every chunk is computed
with the same batch shape, so an individual's fitness is the same on every backend and
for any number of workers.
"""

from __future__ import annotations

import multiprocessing as mp
import os
from contextlib import contextmanager

import numpy as np
import torch

from .. import sim
from ..sim.bank import TrackBank
from .genome import Genome
from .rollout import BatchedPolicy, PolicySpec, RolloutResult, RolloutTask, rollout
from .tasks import BACKENDS


class GenomeCache:
    """Vectors of the last generation's genomes: a GA child costs one noise draw."""

    def __init__(self):
        self.current: dict[Genome, np.ndarray] = {}

    def build(self, flat, genomes: list[Genome], vectors) -> np.ndarray:
        lookup = dict(self.current)
        thetas = np.stack([flat.materialize(g, vectors, lookup) for g in genomes]) if genomes else \
            np.zeros((0, flat.dim), dtype=np.float32)
        # only seed-chain individuals are worth keeping: vector-based ones change every generation
        self.current = {g: t for g, t in zip(genomes, thetas) if g.base is None}
        return thetas


def set_threads(n: int | None) -> None:
    """torch and numba share the cores: both get the same explicit count; None: both
    follow the idle cores (:func:`drivelab.sim.auto_threads`), checked per rollout."""
    sim.set_num_threads(None if n is None else min(n, sim.numba.config.NUMBA_NUM_THREADS))
    torch.set_num_threads(sim.auto_threads() if n is None else n)


@contextmanager
def threads_fixed(n: int | None):
    """``set_threads(n)`` for a block, then the counts from before; None changes nothing.
    A fixed count makes torch's sums independent of the machine's load."""
    if n is None:
        yield
        return
    before = torch.get_num_threads(), sim.fixed_num_threads()
    set_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(before[0])
        sim.set_num_threads(before[1])


class _Worker:
    """What every backend runs: materialise the genomes, drive them, return fitnesses."""

    def __init__(self, spec: PolicySpec, chunk: int, threads: int | None, device: str = "cpu"):
        set_threads(threads)
        self.threads = threads
        self.policy = BatchedPolicy(spec, device)
        self.chunk = chunk
        self.cache = GenomeCache()
        self.bank = TrackBank(capacity=64)

    def evaluate(self, genomes, vectors, task, progress=None, obs_moments=False) -> RolloutResult:
        if self.threads is None:
            torch.set_num_threads(sim.auto_threads())
        thetas = self.cache.build(self.policy.flat, list(genomes), vectors)
        return rollout(self.policy, thetas, task, self.chunk, progress=progress, bank=self.bank,
                       obs_moments=obs_moments)


def _merge(parts: list[RolloutResult]) -> RolloutResult:
    return RolloutResult(np.concatenate([r.fitness for r in parts]), np.concatenate([r.steps for r in parts]),
                         np.concatenate([r.failed for r in parts]), np.concatenate([r.returns for r in parts]))


def _blocks(n: int, chunk: int, workers: int) -> list[slice]:
    """Whole chunks, dealt out as evenly as possible: one contiguous block per worker."""
    n_chunks = -(-n // chunk)
    per = -(-n_chunks // max(1, workers))
    return [slice(i * per * chunk, min(n, (i + 1) * per * chunk)) for i in range(workers) if i * per * chunk < n]


def _needed_vectors(genomes: list[Genome], vectors):
    """Ship only the vectors these genomes start from (re-indexed), not all of them."""
    if vectors is None:
        return genomes, None
    used = sorted({g.base for g in genomes if g.base is not None})
    if not used:
        return genomes, None
    index = {b: i for i, b in enumerate(used)}
    regenomed = [g if g.base is None else Genome(None, index[g.base], g.mutations) for g in genomes]
    return regenomed, np.asarray(vectors)[used]


class LocalEvaluator:
    name = "local"

    def __init__(self, spec: PolicySpec, chunk: int = 16, threads: int | None = None, device: str = "cpu"):
        self.worker = _Worker(spec, chunk, threads, device)  # None: the idle cores
        self.workers = 1

    def evaluate(self, genomes, vectors, task: RolloutTask, progress=None, obs_moments=False) -> RolloutResult:
        return self.worker.evaluate(genomes, vectors, task, progress, obs_moments)

    def close(self) -> None:
        pass


# -- process pool -------------------------------------------------------------------
_POOL_WORKER: _Worker | None = None


def _pool_init(spec, chunk, threads, device):
    global _POOL_WORKER
    _POOL_WORKER = _Worker(spec, chunk, threads, device)


def _pool_evaluate(genomes, vectors, task):
    return _POOL_WORKER.evaluate(genomes, vectors, task)


class PoolEvaluator:
    """Spawned worker processes (one thread each unless told), one block of chunks each."""

    name = "pool"

    def __init__(self, spec: PolicySpec, chunk: int = 16, workers: int | None = None, threads: int = 1,
                 device: str = "cpu"):
        self.workers = workers or max(1, (os.cpu_count() or 1) // threads)
        self.chunk = chunk
        self.pool = mp.get_context("spawn").Pool(self.workers, initializer=_pool_init,
                                                 initargs=(spec, chunk, threads, device))

    def evaluate(self, genomes, vectors, task: RolloutTask, progress=None) -> RolloutResult:
        genomes = list(genomes)
        jobs = []
        for block in _blocks(len(genomes), self.chunk, self.workers):
            g, v = _needed_vectors(genomes[block], vectors)
            jobs.append(self.pool.apply_async(_pool_evaluate, (g, v, task)))
        return _merge([j.get() for j in jobs])

    def close(self) -> None:
        self.pool.terminate()
        self.pool.join()


# -- Ray ---------------------------------------------------------------------------
class RayEvaluator:
    """The workers as Ray actors; ``address`` joins a cluster, else a local Ray starts."""

    name = "ray"

    def __init__(self, spec: PolicySpec, chunk: int = 16, workers: int | None = None, threads: int = 1,
                 address: str | None = None, device: str = "cpu"):
        from .cluster import check_fits, ray_init

        self.ray = ray = ray_init(address)
        n_cpus = int(ray.cluster_resources().get("CPU", 1))
        self.workers = workers or max(1, n_cpus // threads)
        check_fits(ray, self.workers, threads)
        self.chunk = chunk
        gpus = 1.0 / self.workers if device != "cpu" and ray.cluster_resources().get("GPU") else 0
        actor = ray.remote(num_cpus=threads, num_gpus=gpus)(_Worker)
        self.actors = [actor.remote(spec, chunk, threads, device) for _ in range(self.workers)]

    def evaluate(self, genomes, vectors, task: RolloutTask, progress=None) -> RolloutResult:
        genomes = list(genomes)
        refs = []
        for actor, block in zip(self.actors, _blocks(len(genomes), self.chunk, self.workers)):
            g, v = _needed_vectors(genomes[block], vectors)
            refs.append(actor.evaluate.remote(g, v, task))
        return _merge(self.ray.get(refs))

    def close(self) -> None:
        for a in self.actors:
            self.ray.kill(a)
        self.actors = []


def make_evaluator(backend: str, spec: PolicySpec, chunk: int = 16, workers: int | None = None,
                   threads: int | None = None, address: str | None = None, device: str = "cpu"):
    """``device``: where the networks run (``auto``: CUDA when torch sees it)."""
    if backend == "local":
        return LocalEvaluator(spec, chunk, threads, device)
    if backend == "pool":
        return PoolEvaluator(spec, chunk, workers, threads or 1, device)
    if backend == "ray":
        return RayEvaluator(spec, chunk, workers, threads or 1, address, device)
    raise ValueError(f"unknown backend {backend!r}; expected one of {', '.join(BACKENDS)}")
