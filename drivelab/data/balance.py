"""Rebalancing a steering distribution: the AGBC paper's flattening, the RC-car thesis's upsampling,
and recovery sampling. Each returns row indices into the log (upsampling repeats rows).
"""

from __future__ import annotations

import numpy as np


def flatten(steering: np.ndarray, rng: np.random.Generator, bins: int = 25) -> np.ndarray:
    """The AGBC paper: a 25-bin histogram over [-1, 1]; a row in a bin with more than the mean
    count is kept with probability mean / count (the others always)."""
    edges = np.linspace(-1.0, 1.0, bins + 1)
    which = np.clip(np.digitize(steering, edges) - 1, 0, bins - 1)
    counts = np.bincount(which, minlength=bins)
    mean = counts[counts > 0].mean()
    keep_p = np.minimum(1.0, mean / np.maximum(counts, 1))[which]
    return np.flatnonzero(rng.random(len(steering)) < keep_p)


def upsample(steering: np.ndarray, rng: np.random.Generator, width: float = 0.01) -> np.ndarray:
    """The RC-car thesis: bins of ``width``; rows of a bin below the mean count are duplicated
    (drawn at random) until the bin reaches the mean. Nothing is dropped."""
    which = np.floor((np.clip(steering, -1.0, 1.0) + 1.0) / width).astype(np.int64)
    bins, inverse, counts = np.unique(which, return_inverse=True, return_counts=True)
    target = int(round(counts.mean()))
    extra = []
    for b, c in enumerate(counts):
        if c < target:
            members = np.flatnonzero(inverse == b)
            extra.append(rng.choice(members, size=target - c, replace=True))
    idx = np.concatenate([np.arange(len(steering))] + extra) if extra else np.arange(len(steering))
    return np.sort(idx, kind="stable")


def drop_before_recovery(recovery: np.ndarray, recording: np.ndarray, frames: int = 10) -> np.ndarray:
    """The RC-car thesis's §3.1.7: drop the ``frames`` rows that lead into each recovery (the
    coercion that put the car in trouble), keep the recovery itself."""
    keep = np.ones(len(recovery), dtype=bool)
    starts = np.flatnonzero(recovery & ~np.concatenate([[False], recovery[:-1]]))
    for s in starts:
        lo = s
        while lo > 0 and s - lo < frames and recording[lo - 1] == recording[s] and not recovery[lo - 1]:
            lo -= 1
        keep[lo:s] = False
    return np.flatnonzero(keep)


def histogram(values: np.ndarray, bins: int = 25, lo: float = -1.0, hi: float = 1.0):
    """(counts, edges) of values over [lo, hi] - what ``data stats`` plots."""
    return np.histogram(np.clip(values, lo, hi), bins=bins, range=(lo, hi))
