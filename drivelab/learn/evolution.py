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

from dataclasses import dataclass
from typing import Callable, ClassVar, Literal

import numpy as np
import torch
from pydantic import Field, model_validator

from ..drivers.base import RandomDriver
from ..envs.drive import DriveCore
from ..envs.loop import Step, drive_until_done
from ..parallel import FlatParams, Genome, PolicySpec, RolloutResult, RolloutTask, make_evaluator
from ..sim.tracks import track_set
from .base import Budget, ConfigError, LearnerConfig, Selection, Trained, begin
from .rundir import RunDirError
from .settings import BackendName, ModelSpec, RewardName, Section, StyleName, setting

# rng purposes: one independent stream per use within a generation
TRAIN_EPISODES, SAMPLE, PARENTS, REFERENCE = 0, 1, 2, 3


class PolicyConfig(Section):
    model: ModelSpec
    normalize: bool = Field(False, description="standardise vector inputs by moments measured at the start")
    obs_mode: str | list[str] = "rays"
    action_mode: Literal["continuous", "steer", "discrete", "neat"] = "steer"
    camera_shape: list[int] = [80, 80]
    cameras: list[str] = ["center"]

    def spec(self, norm: list | None = None, reference: np.ndarray | None = None) -> PolicySpec:
        """The population's policy; ``norm`` = measured input (means, stds), ``reference`` =
        a VBN model's reference frames, if any."""
        obs = self.obs_mode if isinstance(self.obs_mode, str) else tuple(self.obs_mode)
        model = self.model.spec() if norm is None else {**self.model.spec(), "norm": norm}
        return PolicySpec(model, obs, self.action_mode, tuple(self.camera_shape), tuple(self.cameras),
                          reference=reference)

    @property
    def vbn(self) -> int:
        """The size of the model's VBN reference batch (0: no virtual batch normalization)."""
        return int(self.model.kwargs.get("vbn") or 0)


class EvolutionConfig(LearnerConfig):
    """The settings every neuroevolution method shares; each method's own knobs are in
    its section (``es:``, ``ga:``) of its ``Config`` (es.py, ga.py, rs.py, cmaes.py)."""

    preset: str
    policy: PolicyConfig
    # episodes
    style: StyleName = "road"
    reward: RewardName = setting("cte", "training reward (cte is Eq. 1, cte_delta Eq. 2)", flag=True)
    episodes: int = Field(2, ge=1, description="training episodes per individual per generation")
    episode_steps: int = Field(600, ge=1)
    cte_limit: float | None = 1.75
    random_start: bool = False
    selection: Selection = Field(Selection(), description="how the kept network is chosen (learn.base.Selection)")
    # population
    pop: int = setting(32, "population size", flag=True, ge=2)
    sigma: float = setting(0.02, "mutation / sampling noise", flag=True, ge=0.0)
    # budget and compute
    budget_steps: int | None = setting(None, "environment steps to spend", flag=True, resumable=True, ge=1)
    backend: BackendName = setting("local", "where the population is evaluated", flag=True,
                                                       resumable=True)
    workers: int | None = setting(None, "pool / ray workers (default: one per core)", flag=True, resumable=True, ge=1)
    address: str | None = setting(None, "ray: address of a running cluster", flag=True, resumable=True)
    chunk: int = Field(16, ge=1, description="individuals per batched network call (fixed batch shape)")

    NEEDS_SIGMA: ClassVar[bool] = True
    STRATEGY: ClassVar[type["Strategy"]]  # the method's ask / tell class; its module sets it

    @model_validator(mode="after")
    def _checks(self):
        if self.budget_steps is None and self.budget_minutes is None:
            raise ValueError("give a budget: budget_steps and/or budget_minutes")
        if self.NEEDS_SIGMA and self.sigma <= 0:
            raise ValueError(f"{self.method} needs sigma > 0")
        self.STRATEGY.check(self)
        return self

    def generation_steps(self) -> int:
        """A generation's training steps when no episode ends early (selection steps come on top)."""
        return self.pop * self.episodes * self.episode_steps

    def make_strategy(self, flat: FlatParams) -> "Strategy":
        return self.STRATEGY(self, flat)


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

    @classmethod
    def check(cls, config: EvolutionConfig) -> None:
        """The method's own checks across its settings (raise ValueError naming the fault)."""

    def ask(self, generation: int) -> tuple[list[Genome], np.ndarray | None]:
        raise NotImplementedError

    def tell(self, generation: int, genomes: list[Genome], result: RolloutResult,
             evaluate: Callable, val_task: RolloutTask) -> None:
        raise NotImplementedError

    def solution(self) -> tuple[Genome, np.ndarray | None, float | None]:
        """The current answer: genome, its vectors, and its val fitness if already known."""
        raise NotImplementedError

    def metrics(self) -> dict:
        """Extra per-generation values for metrics.jsonl (e.g. an adapted step size)."""
        return {}

    def state(self) -> dict:
        raise NotImplementedError

    def load_state(self, state: dict) -> None:
        raise NotImplementedError


def train_task(config: EvolutionConfig, generation: int) -> RolloutTask:
    pool = track_set(config.style, f"{config.style}/train")
    g = rng(config.seed, generation, TRAIN_EPISODES)
    tracks = tuple(int(pool[i]) for i in g.integers(0, len(pool), size=config.episodes))
    return RolloutTask(config.style, tracks, tuple(seeds(g, config.episodes)), config.episode_steps,
                       config.reward, config.cte_limit, config.random_start)


def val_task(config: EvolutionConfig) -> RolloutTask:
    """The selection episodes (``config.selection``): fixed tracks from their start, scored
    with the selection reward (by default the training reward)."""
    sel = config.selection
    tracks = tuple(sel.track_seeds(config.style))
    return RolloutTask(config.style, tracks, tuple(range(len(tracks))), sel.steps, sel.reward_of(config),
                       config.cte_limit, False)


# -- the loop -------------------------------------------------------------------------
def train(config: EvolutionConfig, run_dir, resume: bool, progress, log) -> Trained:
    """Evolve until the budget is spent; checkpoint every generation; resume where it stopped."""
    most = config.generation_steps()
    if config.budget_steps is not None and most > 10 * config.budget_steps:
        raise ConfigError(f"one generation (pop {config.pop} x {config.episodes} episode(s) x {config.episode_steps} "
                          f"steps = up to {most:,} steps) is over 10 times budget_steps {config.budget_steps:,}: "
                          "raise the budget or lower pop")
    log(f"a generation takes up to {most:,} environment steps (pop {config.pop} x {config.episodes} episode(s) x "
        f"{config.episode_steps} steps) plus its selection episodes; the budget stops at the first generation past "
        f"{config.budget_steps or 0:,} steps" + (" (below one generation: the run stops after its first)"
                                                 if config.budget_steps and config.budget_steps < most else ""))
    generation, steps, last_selection = 0, 0, 0
    best_val, best_theta = -np.inf, None
    ck = begin(run_dir, config, resume, covers=lambda row, ck: row["generation"] <= ck["generation"])
    norm = None if ck is None else ck.get("norm")
    reference = None if ck is None else ck.get("reference")
    if ck is None and config.policy.vbn:
        progress(0, config.budget_steps, f"collecting {config.policy.vbn} reference frames for VBN (generation 0)")
        reference, steps = collect_reference(config)
    if ck is None and config.policy.normalize and "norm" not in config.policy.model.kwargs:
        progress(steps, config.budget_steps, "measuring input moments (generation 0)")
        norm, more = measure_input_norm(config, reference)
        steps += more
    spec = config.policy.spec(norm, reference)
    flat = FlatParams(spec.model)
    strategy = config.make_strategy(flat)
    vtask = val_task(config)
    budget = Budget(config.budget_minutes, 0.0 if ck is None else ck["elapsed"], steps=config.budget_steps)
    if ck is not None:
        strategy.load_state(ck["strategy"])
        generation, steps = ck["generation"], ck["steps"]
        best_val, best_theta = ck["best_val"], ck["best_theta"]
        last_selection = ck.get("last_selection", 0)
    evaluate = Evaluate(make_evaluator(config.backend, spec, chunk=config.chunk, workers=config.workers,
                                       threads=config.threads, address=config.address, device=config.device), steps)
    try:
        while not budget.spent(evaluate.steps):
            budget.lap()
            generation += 1
            genomes, vectors = strategy.ask(generation)
            result = evaluate(genomes, vectors, train_task(config, generation))
            if result.failed.any():
                log(f"generation {generation}: {int(result.failed.sum())} individual(s) failed "
                    "(non-finite weights or outputs); fitness -inf")
            strategy.tell(generation, genomes, result, evaluate, vtask)
            genome, sol_vectors, val = strategy.solution()
            if config.selection.due(evaluate.steps, last_selection, final=budget.spent(evaluate.steps)):
                if val is None:
                    val = float(evaluate([genome], sol_vectors, vtask).fitness[0])
                last_selection = evaluate.steps
                if val > best_val:
                    best_val, best_theta = val, flat.materialize(genome, sol_vectors).copy()
            else:
                val = None
            seconds = budget.stop()
            finite = result.fitness[np.isfinite(result.fitness)]
            row = {"generation": generation, "steps": evaluate.steps, "elapsed_s": round(budget.elapsed, 3),
                   "fitness_best": float(finite.max()) if len(finite) else None,
                   "fitness_mean": float(finite.mean()) if len(finite) else None,
                   "fitness_median": float(np.median(finite)) if len(finite) else None,
                   "failed": int(result.failed.sum()), "val": val, "val_best": best_val,
                   "steps_per_s": round(int(result.steps.sum()) / max(seconds, 1e-9), 1),
                   **strategy.metrics()}
            run_dir.log(row)
            run_dir.save_checkpoint({"generation": generation, "steps": evaluate.steps,
                                     "elapsed": budget.elapsed, "best_val": best_val, "best_theta": best_theta,
                                     "last_selection": last_selection,
                                     "norm": norm, "reference": reference, "strategy": strategy.state()})
            progress(evaluate.steps, config.budget_steps,
                     f"gen {generation}  best {_num(row['fitness_best'])}  mean {_num(row['fitness_mean'])}  "
                     f"val {_num(val)}  {row['steps_per_s']:,.0f} steps/s")
    finally:
        evaluate.evaluator.close()
    if best_theta is None:
        raise RunDirError(f"{run_dir.path}: the budget was spent before the first generation ended")
    summary = {"steps": evaluate.steps, "generations": generation, "train_s": round(budget.elapsed, 2),
               "budget_overshoot_steps": max(0, evaluate.steps - config.budget_steps) if config.budget_steps else None,
               "budget": {"steps": config.budget_steps, "minutes": config.budget_minutes},
               "pop": config.pop, "sigma": config.sigma, "best_val": best_val}
    return Trained(config, spec.driver(best_theta).to(config.device), summary, ("steps", "environment steps"),
                   [("training return per episode", [("fitness_best", "best individual"),
                                                     ("fitness_mean", "population mean")]),
                    (f"selection return ({config.selection.reward_of(config)}, "
                     f"{config.selection.tracks or config.style + '/val'})", [("val", "current solution"),
                                                                           ("val_best", "best so far (kept)")])],
                   f"{config.method} on preset {config.preset} (seed {config.seed})")


def _num(x) -> str:
    return "-" if x is None else f"{x:.1f}"


def collect_reference(config: EvolutionConfig) -> tuple[np.ndarray, int]:
    """VBN's reference batch: ``vbn`` frames as the model takes them (uint8 (R, C, H, W)),
    one per car of ``vbn`` cars that a seeded random driver drives on training roads, each
    frame drawn uniformly from its car's episode (the steps count against the budget)."""
    size, spec = config.policy.vbn, config.policy.spec()
    pool = track_set(config.style, f"{config.style}/train")
    g = rng(config.seed, 0, REFERENCE)
    tracks = [int(pool[i]) for i in g.integers(0, len(pool), size=size)]
    core = DriveCore(size, config.style, obs_mode=spec.obs_mode if isinstance(spec.obs_mode, str) else
                     list(spec.obs_mode), action_mode=spec.action_mode, reward=config.reward,
                     camera_shape=spec.camera_shape, cameras=spec.cameras, tracks=sorted(set(tracks)),
                     max_episode_steps=config.episode_steps, cte_limit=config.cte_limit,
                     random_start=config.random_start)
    core.reset_cars(np.arange(size), seeds(g, size), {"track_seed": tracks})
    driver, random = spec.driver(), RandomDriver(spec.action_mode, seed=seeds(g, 1)[0])
    kept, seen = None, np.zeros(size)

    def keep(s: Step):  # reservoir sampling of one frame per car
        nonlocal kept
        frames = (driver.inputs(s.obs)[0] * 255.0).round().to(torch.uint8)
        kept = frames.clone() if kept is None else kept
        seen[s.live] += 1
        swap = torch.from_numpy(s.live & (g.random(size) * seen < 1.0))
        kept[swap] = frames[swap]

    drive_until_done(core, lambda obs, live: random.act(obs, None), on_step=keep)
    return kept.numpy(), int(seen.sum())


def measure_input_norm(config: EvolutionConfig, reference: np.ndarray | None = None) -> tuple[list, int]:
    """Input (means, stds) from generation 0: ``pop`` networks from their initialisation
    drive one generation's training episodes (the steps count against the budget)."""
    spec = config.policy.spec(reference=reference)
    evaluator = make_evaluator("local", spec, chunk=config.chunk, threads=config.threads, device=config.device)
    try:
        genomes = [Genome(init_seed=s) for s in seeds(rng(config.seed, 0, SAMPLE), config.pop)]
        res = evaluator.evaluate(genomes, None, train_task(config, 0), obs_moments=True)
    finally:
        evaluator.close()
    count, total, squares = res.obs_moments
    mean = total / max(count, 1)
    std = np.sqrt(np.maximum(squares / max(count, 1) - mean * mean, 0.0)) + 1e-3
    return [mean.round(6).tolist(), std.round(6).tolist()], int(res.steps.sum())


def ranks_centered(x: np.ndarray) -> np.ndarray:
    """Centered ranks in [-0.5, 0.5] (Salimans et al.). Equal fitnesses share their mean
    rank: a discrete policy that small noise leaves unchanged drives identical episodes,
    and ranks broken by position would turn those ties into a step along the noise."""
    _, group, counts = np.unique(x, return_inverse=True, return_counts=True)
    first = np.cumsum(counts) - counts  # the rank of each value's first copy
    r = first[group] + (counts[group] - 1) / 2.0
    return r / max(len(x) - 1, 1) - 0.5
