"""Population evaluation: P individuals x E episodes, batched, on one of three backends.

``make_evaluator("local" | "pool" | "ray", spec)`` returns an evaluator whose
``evaluate(genomes, vectors, task)`` gives each individual's fitness; see
:mod:`.backends` for how the work is cut, :mod:`.rollout` for the batched episode loop
and :mod:`.genome` for individuals as seed chains.
"""

from .backends import BACKENDS, LocalEvaluator, PoolEvaluator, RayEvaluator, make_evaluator
from .genome import FlatParams, Genome, noise
from .rollout import BatchedPolicy, PolicySpec, RolloutResult, RolloutTask, rollout

__all__ = ["BACKENDS", "LocalEvaluator", "PoolEvaluator", "RayEvaluator", "make_evaluator", "FlatParams",
           "Genome", "noise", "BatchedPolicy", "PolicySpec", "RolloutResult", "RolloutTask", "rollout"]
