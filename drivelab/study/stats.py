"""Statistics fit for few runs: every interval treats the training run as the unit.

Scores are a matrix ``(runs, tasks)``: one row per training seed, one column per
evaluation episode of a suite (each episode is its own track and start, so a "task").
Every run drives every episode, so a run that learned well scores well on all of them: the
episodes of one run are not independent draws, and only the runs are.

- interquartile mean (IQM): the mean of the middle 50 % of scores (a quarter, rounded down,
  trimmed from each end, as ``scipy.stats.trim_mean``; Agarwal et al. 2021, "Deep RL at the
  edge of the statistical precipice");
- a learner's interval (``run_interval``): the statistic (IQM or mean) of each run's
  episodes, then the mean over runs and its t interval (n - 1 degrees of freedom);
- probability of improvement P(X > Y): per task, the fraction of (run of X, run of Y)
  pairs where X scores higher (ties count a half), averaged over tasks - a point estimate;
- a claimed ordering (``verdict``): Welch's t interval of the difference between the two
  arms' means over runs, and its verdict.

What few runs can say (``MIN_RUNS``): from fewer than 3 training seeds no interval and no
probability of improvement is computed. Those cells show the runs' values and their count.
From 3 runs on: the mean +- the sample std (ddof 1) and the t intervals above.

Why t intervals and no bootstrap: rliable's stratified bootstrap draws runs independently
for each task, which is right where each task is trained separately (Atari games) but here
averages the seed-to-seed differences away: on 3 runs x 20 episodes whose runs differ as
much as their episodes its "95 %" interval of the mean covered the true mean in 32 % of 400
simulations (41 % at 5 runs; the t interval over runs 95 and 96 %). A percentile bootstrap
of whole runs sees only 3 values and uses normal quantiles: its interval of a difference
covers the true one in about 79 % of 3-vs-3 comparisons (90 % at 5 vs 5), so a claim with no
effect would be called supported or contradicted one time in five. The t intervals cover
about 95 % in both (checked by simulation in the tests).
"""

from __future__ import annotations

import numpy as np

MIN_RUNS = 3  # training seeds per arm below which no interval is computed


def iqm(scores) -> float:
    """Interquartile mean of all the scores: a quarter (rounded down) trimmed from each end,
    as rliable's ``aggregate_iqm`` (``scipy.stats.trim_mean(scores, 0.25, axis=None)``)."""
    x = np.sort(np.asarray(scores, dtype=np.float64).ravel())
    if len(x) == 0:
        return float("nan")
    cut = int(0.25 * len(x))
    return float(x[cut:len(x) - cut].mean())


def _t(level: float, df: float) -> float:
    from scipy import stats as sps

    return float(sps.t.ppf(0.5 + level / 2, df))


def mean_interval(values, level: float = 0.95) -> tuple[float, float, float]:
    """(mean, low, high): the mean of independent values and its t interval (n - 1 degrees of freedom)."""
    v = np.asarray(values, np.float64).ravel()
    m = float(v.mean())
    half = _t(level, len(v) - 1) * float(v.std(ddof=1)) / np.sqrt(len(v))
    return m, m - half, m + half


def run_interval(scores, statistic=iqm, level: float = 0.95) -> tuple[float, float, float]:
    """(estimate, low, high) for a ``(runs, tasks)`` matrix: ``statistic`` of each run's
    scores, then their mean over runs and its t interval."""
    return mean_interval([statistic(row) for row in np.atleast_2d(np.asarray(scores, np.float64))], level)


def probability_of_improvement(x, y) -> float:
    """P(X > Y) for score matrices (runs_x, tasks) and (runs_y, tasks) over the same tasks."""
    x, y = np.atleast_2d(np.asarray(x, np.float64)), np.atleast_2d(np.asarray(y, np.float64))
    if x.shape[1] != y.shape[1]:
        raise ValueError(f"probability of improvement needs the same tasks: {x.shape[1]} and {y.shape[1]} columns")
    gt = (x[:, None, :] > y[None, :, :]).astype(np.float64)
    eq = (x[:, None, :] == y[None, :, :]).astype(np.float64)
    return float((gt + 0.5 * eq).mean(axis=(0, 1)).mean())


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
    x, y = np.asarray(x, np.float64).ravel(), np.asarray(y, np.float64).ravel()
    d = float(x.mean() - y.mean())
    vx, vy = x.var(ddof=1) / len(x), y.var(ddof=1) / len(y)
    se = float(np.sqrt(vx + vy))
    if se == 0.0:
        return d, d, d
    df = (vx + vy) ** 2 / (vx ** 2 / (len(x) - 1) + vy ** 2 / (len(y) - 1))
    q = _t(level, df)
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
    _, lo, hi = difference_interval(x, y)
    return {**out, "low": lo, "high": hi, "verdict": _word(lo, hi, higher_is_better, f"n = {len(x)} vs {len(y)}")}


def paired_verdict(x, y, higher_is_better: bool = True) -> dict:
    """``verdict`` for arms measured in pairs (``x[k]`` and ``y[k]`` from the same seed, e.g. the
    same initial model): the t interval of the mean of the differences over the complete pairs
    (a pair with a missing value is left out), and ``n`` the number of pairs."""
    d = np.array([float(a) - float(b) for a, b in zip(x, y) if a is not None and b is not None])
    out = {"n": [len(d), len(d)], "diff": float(d.mean()) if len(d) else None, "low": None, "high": None}
    if len(d) < MIN_RUNS:
        return {**out, "verdict": f"not resolved at n = {len(d)} pairs"}
    _, lo, hi = mean_interval(d)
    return {**out, "low": lo, "high": hi, "verdict": _word(lo, hi, higher_is_better, f"n = {len(d)} pairs")}


def _word(low: float, high: float, higher_is_better: bool, n: str) -> str:
    """The verdict of an interval of "x - y" on the claim "x is better"."""
    sign = 1.0 if higher_is_better else -1.0
    lo, hi = sorted((sign * low, sign * high))
    return "supported" if lo > 0 else "contradicted" if hi < 0 else f"not resolved at {n}"
