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

What few runs can say (``MIN_RUNS``): from fewer than 3 training seeds no interval and no
probability of improvement is computed - a bootstrap over one run has zero width, and one
over two runs knows two values. Those cells show the runs' values and their count. From 3
runs on: the mean +- the sample std (ddof 1), IQM and mean with 95 % percentile-bootstrap
intervals, and, for an ordering a paper claims, Welch's t interval of the difference between
the two arms' means over runs and its verdict (``verdict``).

Why Welch and not a bootstrap for the verdicts: a percentile bootstrap of a mean over 3 runs
sees only 3 values and uses normal quantiles, so its "95 %" interval of a difference covers
the true one in about 79 % of 3-vs-3 comparisons (normal runs, 1,000 simulations; 90 % at 5
vs 5, 93 % at 10 vs 10), and a claim with no effect would be called supported or contradicted
one time in five. Welch's interval (the t quantile at the Welch-Satterthwaite degrees of
freedom) covers 96 % at 3 vs 3 (``tests/test_study.py`` checks it by simulation).

Everything takes a seed: the same scores and seed give the same intervals.
"""

from __future__ import annotations

import numpy as np

MIN_RUNS = 3  # training seeds per arm below which no interval is computed
REPS = 2000  # bootstrap resamples (at least)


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


def runs_text(values, spec: str, count: bool = True) -> str:
    """One table cell from per-run values: ``mean +- std`` (ddof 1) from 3 runs, else the
    values themselves and ``(n = 1)`` / ``(n = 2)`` (no spread is claimed from so few);
    ``count=False`` leaves the count to the table's own runs column."""
    xs = [float(v) for v in values if v is not None]
    if not xs:
        return "-"
    if len(xs) < MIN_RUNS:
        return ", ".join(spec.format(x) for x in xs) + (f" (n = {len(xs)})" if count else "")
    return f"{spec.format(float(np.mean(xs)))} +- {spec.format(float(np.std(xs, ddof=1)))}"


def difference_interval(x, y, level: float = 0.95) -> tuple[float, float, float]:
    """mean(x) - mean(y) over runs, with Welch's t interval (unequal variances; degrees of
    freedom by Welch-Satterthwaite). Runs that all score the same on both arms give a
    zero-width interval at the difference."""
    from scipy import stats as sps

    x, y = np.asarray(x, np.float64).ravel(), np.asarray(y, np.float64).ravel()
    d = float(x.mean() - y.mean())
    vx, vy = x.var(ddof=1) / len(x), y.var(ddof=1) / len(y)
    se = float(np.sqrt(vx + vy))
    if se == 0.0:
        return d, d, d
    df = (vx + vy) ** 2 / (vx ** 2 / (len(x) - 1) + vy ** 2 / (len(y) - 1))
    q = float(sps.t.ppf(0.5 + level / 2, df))
    return d, d - q * se, d + q * se


def verdict(x, y, higher_is_better: bool = True) -> dict:
    """Does the claim "arm x is better than arm y" hold on these per-run values?

    ``supported``: the 95 % Welch interval of mean(x) - mean(y) excludes 0 in the claimed
    direction; ``contradicted``: it excludes 0 the other way; ``not resolved at n = ...``
    otherwise, and always (with no interval) when an arm has fewer than MIN_RUNS runs."""
    x = [float(v) for v in x if v is not None]
    y = [float(v) for v in y if v is not None]
    out = {"n": [len(x), len(y)], "diff": None, "low": None, "high": None}
    if not x or not y:
        return {**out, "verdict": f"not resolved at n = {len(x)} vs {len(y)}"}
    out["diff"] = float(np.mean(x) - np.mean(y))
    if min(len(x), len(y)) < MIN_RUNS:
        return {**out, "verdict": f"not resolved at n = {len(x)} vs {len(y)}"}
    d, lo, hi = difference_interval(x, y)
    sign = 1.0 if higher_is_better else -1.0
    lo_s, hi_s = sorted((sign * lo, sign * hi))
    word = "supported" if lo_s > 0 else "contradicted" if hi_s < 0 else f"not resolved at n = {len(x)} vs {len(y)}"
    return {**out, "low": lo, "high": hi, "verdict": word}
