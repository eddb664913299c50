"""Driving metrics, defined once for every method and every table.

All functions take plain per-step or per-episode numbers (so a gymnasium user can feed
them the ``info`` of any run) and return plain floats; ``None`` where a metric is not
defined (no laps on an open road, no time driven). Time is simulated time: steps x dt.

- MLHP, mid-lane hit percentage (the neuroevolution study's Eq. 3): ``sum_t max(0, 1 - |cte_t| / max_cte) / T``,
  always with Eq. 1 and the suite's ``max_cte``, whatever the training reward.
- Eval (the neuroevolution study's Eq. 5): ``distance * MLHP``.
- interventions per lap and mean lap time (the RC-car thesis's Table 1); interventions per km
  (open roads); interventions per 5 minutes of driving (the RC-car thesis's Table 5, endurance).
- autonomy (PilotNet): ``1 - interventions * 6 s / elapsed``, clipped at 0.
- crash rate: the fraction of episodes that ended by leaving the road or hitting a wall.
- progress relative to the expert: the driver's progress / the expert's on the same episode.
- offline steering metrics (:func:`steering_metrics`; behavior cloning): MAE, balanced
  MAE (the mean of per-bin MAEs over 10 steering bins, so straight driving cannot hide
  bad turns), accuracy within +-0.05 and +-0.1, and the macro F1 of three buckets
  (left < -0.1 <= straight <= 0.1 < right). Never Keras' ``accuracy`` on a regression.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ..envs.rewards import eq1
from ..sim.vehicle import DT

INTERVENTION_PENALTY_S = 6.0  # PilotNet's cost of one intervention, in seconds
ENDURANCE_WINDOW_S = 300.0  # the RC-car thesis counts interventions per 5 minutes


def mlhp(cte: Sequence[float], max_cte: float) -> float | None:
    """Mid-lane hit percentage (a fraction in [0, 1]) of one episode's cte trace."""
    if max_cte <= 0:
        raise ValueError(f"max_cte must be positive, got {max_cte}")
    c = np.abs(np.asarray(cte, dtype=np.float64))
    if c.size == 0:
        return None
    return float(eq1(c, max_cte).mean())


def eval_score(distance: float, mlhp_value: float | None) -> float | None:
    """The neuroevolution study's Eval = distance covered (m) x MLHP."""
    return None if mlhp_value is None else float(distance) * float(mlhp_value)


def interventions_per_lap(interventions: int, laps: float) -> float | None:
    return None if laps is None or laps <= 0 else interventions / laps


def lap_time(steps: int, laps: float, dt: float = DT) -> float | None:
    """Mean seconds per completed lap."""
    return None if laps is None or laps <= 0 else steps * dt / laps


def interventions_per_km(interventions: int, distance_m: float) -> float | None:
    return None if distance_m <= 0 else interventions / (distance_m / 1000.0)


def interventions_per_5min(interventions: int, steps: int, dt: float = DT) -> float | None:
    elapsed = steps * dt
    return None if elapsed <= 0 else interventions * ENDURANCE_WINDOW_S / elapsed


def autonomy(interventions: int, steps: int, dt: float = DT) -> float | None:
    """PilotNet's autonomy: 1 - interventions x 6 s / elapsed time, at least 0."""
    elapsed = steps * dt
    if elapsed <= 0:
        return None
    return max(0.0, 1.0 - interventions * INTERVENTION_PENALTY_S / elapsed)


def crash_rate(crashed: Sequence[bool]) -> float | None:
    c = np.asarray(crashed, dtype=bool)
    return None if c.size == 0 else float(c.mean())


def relative_progress(progress: float, expert_progress: float) -> float | None:
    """The driver's progress as a fraction of the expert's on the same episode."""
    return None if expert_progress <= 0 else float(progress) / float(expert_progress)


def summarize(values: Sequence[float | None]) -> dict[str, float | None]:
    """mean, std, best, worst of the defined values (None when none is defined)."""
    v = np.array([x for x in values if x is not None], dtype=np.float64)
    if v.size == 0:
        return {"mean": None, "std": None, "best": None, "worst": None}
    return {"mean": float(v.mean()), "std": float(v.std()), "best": float(v.max()), "worst": float(v.min())}


STEER_BUCKET = 0.1  # |steering| above this is a turn for the three-bucket F1


def steering_metrics(pred: Sequence[float], true: Sequence[float], bins: int = 10) -> dict[str, float | None]:
    """Offline agreement of predicted and true steering (both in [-1, 1])."""
    p, t = np.asarray(pred, dtype=np.float64), np.asarray(true, dtype=np.float64)
    if len(p) == 0:
        return {"mae": None, "balanced_mae": None, "acc_0.05": None, "acc_0.1": None, "f1_3bucket": None}
    err = np.abs(p - t)
    which = np.clip(((t + 1.0) / 2.0 * bins).astype(int), 0, bins - 1)
    per_bin = [err[which == b].mean() for b in range(bins) if (which == b).any()]
    bucket = lambda x: np.where(x < -STEER_BUCKET, 0, np.where(x > STEER_BUCKET, 2, 1))  # noqa: E731
    bp, bt = bucket(p), bucket(t)
    f1s = []
    for c in range(3):
        tp = np.sum((bp == c) & (bt == c))
        denom = np.sum(bp == c) + np.sum(bt == c)
        if np.sum(bt == c):
            f1s.append(2 * tp / denom if denom else 0.0)
    return {"mae": float(err.mean()), "balanced_mae": float(np.mean(per_bin)),
            "acc_0.05": float(np.mean(err <= 0.05)), "acc_0.1": float(np.mean(err <= 0.1)),
            "f1_3bucket": float(np.mean(f1s))}
