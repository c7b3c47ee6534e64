"""Aggregates across tasks and seeds: interquartile mean with stratified bootstrap intervals."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats

__all__ = ["interquartile_mean", "AggregateEstimate", "iqm_with_ci"]


def interquartile_mean(scores) -> float:
    """Mean of the middle 50 % of all scores (the 25 % trimmed mean), as rliable recommends."""
    x = np.asarray(scores, dtype=np.float64).reshape(-1)
    if x.size == 0:
        raise ValueError("interquartile_mean needs at least one score.")
    return float(stats.trim_mean(x, 0.25))


@dataclass
class AggregateEstimate:
    """A point estimate and its bootstrap confidence interval."""

    value: float
    low: float
    high: float
    confidence: float


def iqm_with_ci(
    scores_by_task: dict[str, list[float]] | list[list[float]],
    *,
    confidence: float = 0.95,
    resamples: int = 2000,
    seed: int = 0,
) -> AggregateEstimate:
    """IQM of normalised scores over tasks and seeds, with a stratified bootstrap CI.

    Agarwal et al. ("Deep RL at the Edge of the Statistical Precipice", NeurIPS 2021, the
    ``rliable`` method): runs are resampled with replacement *within each task*, and the IQM
    of the pooled resample is the statistic. We call :func:`scipy.stats.bootstrap` with one
    sample per task, which resamples each independently -- exactly that stratification --
    rather than depending on ``rliable`` itself (which pulls pandas, seaborn and arch).

    Examples:
        >>> est = iqm_with_ci({"hopper": [0.9, 1.0, 0.8], "walker": [0.5, 0.7, 0.6]}, resamples=200)
        >>> round(est.value, 3), est.low <= est.value <= est.high
        (0.75, True)
    """
    groups = list(scores_by_task.values()) if isinstance(scores_by_task, dict) else list(scores_by_task)
    groups = [np.asarray(g, dtype=np.float64).reshape(-1) for g in groups]
    if not groups or any(g.size == 0 for g in groups):
        raise ValueError("Every task needs at least one score.")
    value = interquartile_mean(np.concatenate(groups))
    if all(g.size == 1 for g in groups):
        return AggregateEstimate(value, value, value, confidence)  # nothing to resample

    # a task with one score resamples to itself: it joins every resample as a constant (scipy's
    # bootstrap needs two or more observations per sample)
    varying = [g for g in groups if g.size > 1]
    fixed = np.concatenate([g for g in groups if g.size == 1] or [np.empty(0)])

    def statistic(*samples, axis=-1):
        batch = samples[0].shape[:-1]
        pooled = np.concatenate([*samples, np.broadcast_to(fixed, (*batch, fixed.size))], axis=-1)
        return stats.trim_mean(pooled, 0.25, axis=-1)

    result = stats.bootstrap(varying, statistic, confidence_level=confidence, n_resamples=resamples,
                             method="percentile", vectorized=True, random_state=np.random.default_rng(seed))
    return AggregateEstimate(value, float(result.confidence_interval.low), float(result.confidence_interval.high),
                             confidence)
