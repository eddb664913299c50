"""Statistics fit for few runs (Agarwal et al. 2021, "Deep RL at the edge of the
statistical precipice"; rliable's definitions, written out in numpy).

Scores are a matrix ``(runs, tasks)``: one row per training seed, one column per
evaluation episode of a suite (each episode is its own track and start, so a "task").

- interquartile mean (IQM): the mean of the middle 50 % of all scores (a quarter,
  rounded down, trimmed from each end, as ``scipy.stats.trim_mean``);
- stratified bootstrap: each resample draws runs with replacement within every task,
  independently, and recomputes the statistic; the 95 % interval is the 2.5 and 97.5
  percentiles over resamples (rliable: ``StratifiedBootstrap``, percentile method);
- probability of improvement P(X > Y): per task, the fraction of (run of X, run of Y)
  pairs where X scores higher (ties count a half), averaged over tasks.

Everything takes a seed: the same scores and seed give the same intervals.
"""

from __future__ import annotations

import numpy as np


def iqm(scores) -> float:
    """Interquartile mean of all the scores: a quarter (rounded down) trimmed from each end,
    as rliable's ``aggregate_iqm`` (``scipy.stats.trim_mean(scores, 0.25, axis=None)``)."""
    x = np.sort(np.asarray(scores, dtype=np.float64).ravel())
    if len(x) == 0:
        return float("nan")
    cut = int(0.25 * len(x))
    return float(x[cut:len(x) - cut].mean())


def stratified_bootstrap(scores, statistic, reps: int = 2000, seed: int = 0) -> np.ndarray:
    """``statistic`` on ``reps`` resamples: runs drawn with replacement within each task."""
    s = np.asarray(scores, dtype=np.float64)
    if s.ndim == 1:
        s = s[:, None]
    runs, tasks = s.shape
    rng = np.random.default_rng(seed)
    picks = rng.integers(0, runs, size=(reps, runs, tasks))
    resampled = np.take_along_axis(np.broadcast_to(s, (reps, runs, tasks)), picks, axis=1)
    return np.array([statistic(r) for r in resampled])


def interval(scores, statistic=iqm, reps: int = 2000, seed: int = 0, level: float = 0.95) -> tuple[float, float, float]:
    """(point estimate, low, high): the statistic and its stratified-bootstrap percentile interval."""
    boot = stratified_bootstrap(scores, statistic, reps, seed)
    a = (1.0 - level) / 2
    return float(statistic(np.asarray(scores, dtype=np.float64))), float(np.quantile(boot, a)), float(np.quantile(boot, 1 - a))


def probability_of_improvement(x, y) -> float:
    """P(X > Y) for score matrices (runs_x, tasks) and (runs_y, tasks) over the same tasks."""
    x, y = np.atleast_2d(np.asarray(x, np.float64)), np.atleast_2d(np.asarray(y, np.float64))
    if x.shape[1] != y.shape[1]:
        raise ValueError(f"probability of improvement needs the same tasks: {x.shape[1]} and {y.shape[1]} columns")
    gt = (x[:, None, :] > y[None, :, :]).astype(np.float64)
    eq = (x[:, None, :] == y[None, :, :]).astype(np.float64)
    return float((gt + 0.5 * eq).mean(axis=(0, 1)).mean())


def poi_interval(x, y, reps: int = 2000, seed: int = 0, level: float = 0.95) -> tuple[float, float, float]:
    """P(X > Y) with a stratified-bootstrap interval (both methods' runs resampled per task)."""
    x, y = np.atleast_2d(np.asarray(x, np.float64)), np.atleast_2d(np.asarray(y, np.float64))
    rng = np.random.default_rng(seed)
    tasks = x.shape[1]
    cols = np.arange(tasks)
    boot = np.empty(reps)
    for k in range(reps):
        xs = x[rng.integers(0, len(x), size=(len(x), tasks)), cols]
        ys = y[rng.integers(0, len(y), size=(len(y), tasks)), cols]
        boot[k] = probability_of_improvement(xs, ys)
    a = (1.0 - level) / 2
    return probability_of_improvement(x, y), float(np.quantile(boot, a)), float(np.quantile(boot, 1 - a))
