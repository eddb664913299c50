"""The one neuroevolution loop that ES, GA, random search and CMA-ES share.

A strategy only decides *who* is evaluated (``ask``) and *what is learned from the
fitnesses* (``tell``); this module does everything else, once:

    for each generation:
        episodes  <- drawn from road/train by (seed, generation)
        genomes   <- strategy.ask(generation)
        fitness   <- evaluator.evaluate(genomes)            # P x E cars in one World
        strategy.tell(fitness)                              # may re-evaluate on val episodes
        validate the strategy's current solution on fixed val episodes; keep the best
        log metrics.jsonl, checkpoint, stop on the step or minute budget

Budgets count environment steps (training, validation and re-evaluation alike). All
randomness comes from ``numpy.random.default_rng([seed, generation, purpose])``, so a
run resumed from its checkpoint continues exactly as the uninterrupted run.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from ..envs.drive import parse_tracks
from ..parallel import FlatParams, Genome, PolicySpec, RolloutResult, RolloutTask, make_evaluator
from .presets import PRESETS
from .rundir import RunDir, RunDirError, SuiteNames

METHODS = ("es", "ga", "rs", "cmaes")
# rng purposes: one independent stream per use within a generation
TRAIN_EPISODES, SAMPLE, PARENTS = 0, 1, 2


class PolicyConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")
    model: dict
    normalize: bool = Field(False, description="standardise vector inputs by moments measured at the start")
    obs_mode: str | list[str] = "rays"
    action_mode: Literal["continuous", "steer", "discrete", "neat"] = "steer"
    camera_shape: list[int] = [80, 80]
    cameras: list[str] = ["center"]

    def spec(self) -> PolicySpec:
        obs = self.obs_mode if isinstance(self.obs_mode, str) else tuple(self.obs_mode)
        return PolicySpec(self.model, obs, self.action_mode, tuple(self.camera_shape), tuple(self.cameras))


class EvolutionConfig(BaseModel):
    """Every setting of a neuroevolution run (``config.yaml`` holds exactly this)."""

    model_config = ConfigDict(extra="forbid")
    method: Literal["es", "ga", "rs", "cmaes"]
    preset: str
    seed: int = 0
    policy: PolicyConfig
    # episodes
    style: Literal["road", "circuit", "ninety"] = "road"
    reward: Literal["cte", "cte_delta", "donkey", "checkpoints", "safe"] = "cte"
    episodes: int = Field(2, ge=1, description="training episodes per individual per generation")
    episode_steps: int = Field(600, ge=1)
    cte_limit: float | None = 1.75
    random_start: bool = False
    val_episodes: int = Field(4, ge=1, le=20, description="fixed validation episodes (val tracks)")
    val_steps: int = Field(1200, ge=1)
    # population
    pop: int = Field(32, ge=2)
    sigma: float = Field(0.02, ge=0.0)
    lr: float = Field(0.01, gt=0.0, description="ES step size (Adam for openai, plain SGD for plain)")
    l2: float = Field(0.005, ge=0.0, description="ES weight decay (openai)")
    es_variant: Literal["openai", "plain"] = "openai"
    truncation: int = Field(10, ge=1, description="GA: parents are the top T")
    elite_candidates: int = Field(3, ge=1, description="GA: top candidates re-evaluated for the elite")
    # budget and compute
    budget_steps: int | None = Field(None, ge=1)
    budget_minutes: float | None = Field(None, gt=0)
    backend: Literal["local", "pool", "ray"] = "local"
    workers: int | None = None
    threads: int | None = None
    address: str | None = None
    chunk: int = Field(16, ge=1, description="individuals per batched network call (fixed batch shape)")
    eval_suites: SuiteNames = ["road/test"]


    @model_validator(mode="after")
    def _checks(self):
        if self.budget_steps is None and self.budget_minutes is None:
            raise ValueError("give a budget: budget_steps and/or budget_minutes")
        if self.method == "es" and self.es_variant == "openai" and self.pop % 2:
            raise ValueError(f"pop {self.pop}: OpenAI ES samples mirrored pairs, so pop must be even")
        if self.method == "ga" and self.truncation > self.pop - 1:
            raise ValueError(f"truncation {self.truncation} must be below pop {self.pop}")
        if self.method in ("es", "ga", "cmaes") and self.sigma <= 0:
            raise ValueError(f"{self.method} needs sigma > 0")
        return self


def preset_config(preset: str, method: str, **overrides) -> EvolutionConfig:
    """A preset's settings for one method, with the caller's overrides (None = keep)."""
    if preset not in PRESETS:
        raise ValueError(f"unknown preset {preset!r}; expected one of {', '.join(PRESETS)}")
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; expected one of {', '.join(METHODS)}")
    p = PRESETS[preset]
    data = {k: v for k, v in p.items() if k not in ("methods", "sweep")}
    data.update(p["methods"][method])
    data.update({k: v for k, v in overrides.items() if v is not None})
    return EvolutionConfig(method=method, preset=preset, **data)


# -- the pieces strategies see ------------------------------------------------------
def rng(seed: int, generation: int, purpose: int) -> np.random.Generator:
    return np.random.default_rng([seed, generation, purpose])


def seeds(gen: np.random.Generator, n: int) -> list[int]:
    return [int(s) for s in gen.integers(0, 2**31 - 1, size=n)]


@dataclass
class Evaluate:
    """Evaluates genomes and counts the steps against the budget."""

    evaluator: object
    steps: int = 0

    def __call__(self, genomes: list[Genome], vectors, task: RolloutTask) -> RolloutResult:
        result = self.evaluator.evaluate(genomes, vectors, task)
        self.steps += int(result.steps.sum())
        return result


class Strategy:
    """What ES, GA, RS and CMA-ES implement; see es.py, ga.py, rs.py, cmaes.py."""

    def __init__(self, config: EvolutionConfig, flat: FlatParams):
        self.config, self.flat = config, flat

    def ask(self, generation: int) -> tuple[list[Genome], np.ndarray | None]:
        raise NotImplementedError

    def tell(self, generation: int, genomes: list[Genome], result: RolloutResult,
             evaluate: Callable, val_task: RolloutTask) -> None:
        raise NotImplementedError

    def solution(self) -> tuple[Genome, np.ndarray | None, float | None]:
        """The current answer: genome, its vectors, and its val fitness if already known."""
        raise NotImplementedError

    def state(self) -> dict:
        raise NotImplementedError

    def load_state(self, state: dict) -> None:
        raise NotImplementedError


def train_task(config: EvolutionConfig, generation: int) -> RolloutTask:
    pool = parse_tracks(config.style, f"{config.style}/train")
    g = rng(config.seed, generation, TRAIN_EPISODES)
    tracks = tuple(int(pool[i]) for i in g.integers(0, len(pool), size=config.episodes))
    return RolloutTask(config.style, tracks, tuple(seeds(g, config.episodes)), config.episode_steps,
                       config.reward, config.cte_limit, config.random_start)


def val_task(config: EvolutionConfig) -> RolloutTask:
    """Fixed validation episodes: the first val tracks, from their start, Eq. 1 reward."""
    tracks = tuple(parse_tracks(config.style, f"{config.style}/val")[:config.val_episodes])
    return RolloutTask(config.style, tracks, tuple(range(len(tracks))), config.val_steps, "cte",
                       config.cte_limit, False)


# -- the loop -------------------------------------------------------------------------
@dataclass
class EvolutionResult:
    config: EvolutionConfig  # as run (with the measured input norm)
    run_dir: RunDir
    generations: int
    steps: int
    best_val: float
    best_theta: np.ndarray
    elapsed: float


def strategy_for(config: EvolutionConfig, flat: FlatParams) -> Strategy:
    from .cmaes import CMAES
    from .es import ES
    from .ga import GA
    from .rs import RandomSearch

    return {"es": ES, "ga": GA, "rs": RandomSearch, "cmaes": CMAES}[config.method](config, flat)


def run(config: EvolutionConfig, out, resume: bool = False, progress=None, log=None) -> EvolutionResult:
    """Train until the budget is spent; checkpoint every generation; resume where it stopped.

    ``progress(row)`` is called with each generation's metrics row; ``log(msg)`` with
    notes (failed individuals).
    """
    run_dir = RunDir(out)
    start_steps = 0
    if resume:
        run_dir.start(None, resume=True)  # there must be a checkpoint
        saved = run_dir.read_config()
        if saved.get("method") != config.method:
            raise RunDirError(f"{run_dir.path}: holds a {saved.get('method')} run, not {config.method}")
        config = EvolutionConfig(**{**saved, "budget_steps": config.budget_steps,
                                    "budget_minutes": config.budget_minutes, "eval_suites": config.eval_suites})
    else:
        run_dir.start(None, resume=False, write=False)  # fail before any work if OUT holds a run
        if config.policy.normalize and "norm" not in config.policy.model:
            config, start_steps = measure_input_norm(config)
    run_dir.start(config.model_dump(), resume)
    spec = config.policy.spec()
    flat = FlatParams(spec.model)
    strategy = strategy_for(config, flat)
    vtask = val_task(config)
    generation, steps, elapsed = 0, start_steps, 0.0
    best_val, best_theta = -np.inf, None
    if resume:
        ck = run_dir.load_checkpoint()
        if ck.get("method") != config.method:
            raise RunDirError(f"{run_dir.checkpoint_path}: a {ck.get('method')} checkpoint, not {config.method}")
        strategy.load_state(ck["strategy"])
        generation, steps, elapsed = ck["generation"], ck["steps"], ck["elapsed"]
        best_val, best_theta = ck["best_val"], ck["best_theta"]
        run_dir.truncate_metrics(lambda r: r["generation"] <= generation)
    evaluate = Evaluate(make_evaluator(config.backend, spec, chunk=config.chunk, workers=config.workers,
                                       threads=config.threads, address=config.address), steps)
    try:
        while not _spent(config, evaluate.steps, elapsed):
            t0 = time.perf_counter()
            generation += 1
            genomes, vectors = strategy.ask(generation)
            result = evaluate(genomes, vectors, train_task(config, generation))
            if result.failed.any() and log is not None:
                log(f"generation {generation}: {int(result.failed.sum())} individual(s) failed "
                    "(non-finite weights or outputs); fitness -inf")
            strategy.tell(generation, genomes, result, evaluate, vtask)
            genome, sol_vectors, val = strategy.solution()
            theta = flat.materialize(genome, sol_vectors)
            if val is None:
                val = float(evaluate([genome], sol_vectors, vtask).fitness[0])
            if val > best_val:
                best_val, best_theta = val, theta.copy()
            elapsed += time.perf_counter() - t0
            finite = result.fitness[np.isfinite(result.fitness)]
            row = {"generation": generation, "steps": evaluate.steps, "elapsed_s": round(elapsed, 3),
                   "fitness_best": float(finite.max()) if len(finite) else None,
                   "fitness_mean": float(finite.mean()) if len(finite) else None,
                   "fitness_median": float(np.median(finite)) if len(finite) else None,
                   "failed": int(result.failed.sum()), "val": val, "val_best": best_val,
                   "steps_per_s": round(int(result.steps.sum()) / max(time.perf_counter() - t0, 1e-9), 1)}
            run_dir.log(row)
            run_dir.save_checkpoint({"method": config.method, "generation": generation, "steps": evaluate.steps,
                                     "elapsed": elapsed, "best_val": best_val, "best_theta": best_theta,
                                     "strategy": strategy.state()})
            if progress is not None:
                progress(row)
    finally:
        evaluate.evaluator.close()
    if best_theta is None:
        raise RunDirError(f"{run_dir.path}: the budget was spent before the first generation ended")
    return EvolutionResult(config, run_dir, generation, evaluate.steps, best_val, best_theta, elapsed)


def measure_input_norm(config: EvolutionConfig) -> tuple[EvolutionConfig, int]:
    """Input means and stds from generation 0: ``pop`` networks from their initialisation
    drive one generation's training episodes (the steps count against the budget)."""
    spec = config.policy.spec()
    evaluator = make_evaluator("local", spec, chunk=config.chunk, threads=config.threads)
    try:
        genomes = [Genome(init_seed=s) for s in seeds(rng(config.seed, 0, SAMPLE), config.pop)]
        res = evaluator.evaluate(genomes, None, train_task(config, 0), obs_moments=True)
    finally:
        evaluator.close()
    count, total, squares = res.obs_moments
    mean = total / max(count, 1)
    std = np.sqrt(np.maximum(squares / max(count, 1) - mean * mean, 0.0)) + 1e-3
    policy = config.policy.model_copy(update={"model": {**config.policy.model,
                                                        "norm": [mean.round(6).tolist(), std.round(6).tolist()]}})
    return config.model_copy(update={"policy": policy}), int(res.steps.sum())


def _spent(config: EvolutionConfig, steps: int, elapsed: float) -> bool:
    if config.budget_steps is not None and steps >= config.budget_steps:
        return True
    return config.budget_minutes is not None and elapsed >= 60.0 * config.budget_minutes


def ranks_centered(x: np.ndarray) -> np.ndarray:
    """Centered ranks in [-0.5, 0.5] (Salimans et al.); ties broken by position."""
    r = np.empty(len(x))
    r[np.argsort(x, kind="stable")] = np.arange(len(x))
    return r / max(len(x) - 1, 1) - 0.5


def sweep_values(sweep: str, preset: str, method: str) -> list[float]:
    """``"sigma=a,b,c"`` (or ``"sigma"``: the preset's three values) -> the values."""
    name, _, values = sweep.partition("=")
    if name.strip() != "sigma":
        raise ValueError(f"--sweep {sweep!r}: only sigma can be swept (sigma=a,b,c)")
    if not values:
        return list(PRESETS[preset]["sweep"][method])
    try:
        return [float(v) for v in values.split(",") if v.strip()]
    except ValueError:
        raise ValueError(f"--sweep {sweep!r}: values must be numbers, e.g. sigma=0.002,0.005,0.01") from None
