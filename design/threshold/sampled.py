"""Sampling primitives of the threshold design: Clopper-Pearson bounds, pre-change
paths with running minima, continuation after the change, delay statistics.

See :mod:`design.threshold.design` for the time line and the design rules.  Randomness
comes in as a ``numpy.random.Generator``; nothing here is seeded globally.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.special import logit
from scipy.stats import beta

from eavesguard.models.detection.shiryaev import DetectorParameters

__all__ = [
    "DelayStats",
    "PreChangeSample",
    "simulate_pre_change",
    "continue_after_change",
    "clopper_pearson_upper",
    "clopper_pearson_lower",
    "delay_from_samples",
    "delay_from_pmf",
    "NO_FALSE_ALARM_MIN",
]

#: Exact method: below this no-false-alarm probability the conditional delay statistics are
#: reported as undefined (``None``); dividing by it would only amplify round-off.
NO_FALSE_ALARM_MIN = 1e-12


def clopper_pearson_upper(count: np.ndarray | int, n: int, confidence: float) -> np.ndarray:
    """One-sided Clopper-Pearson upper bound of a binomial proportion."""
    x = np.asarray(count, dtype=float)
    return np.where(x >= n, 1.0, beta.ppf(confidence, x + 1, np.maximum(n - x, 1)))


def clopper_pearson_lower(count: np.ndarray | int, n: int, confidence: float) -> np.ndarray:
    """One-sided Clopper-Pearson lower bound of a binomial proportion."""
    x = np.asarray(count, dtype=float)
    return np.where(x <= 0, 0.0, beta.ppf(1 - confidence, np.maximum(x, 1), n - x + 1))


@dataclass(frozen=True)
class DelayStats:
    """Distribution of the detection delay ``tau - attack_time``, given no false alarm.

    Attributes
    ----------
    mean, median, p10, p90 : float or None
        Over the detected paths (alarm within the horizon); quantiles are the
        smallest delay whose CDF reaches the level.  ``None`` if none detected.
    never : float or None
        Fraction (of paths without a false alarm) not detected by ``k = horizon - 1``.
        ``None`` when no path (sampled) or no probability mass (exact, below
        :data:`NO_FALSE_ALARM_MIN`) is free of false alarms: then every delay
        statistic, being conditional on no false alarm, is undefined and ``None``.
    mean_stderr : float or None
        Standard error of ``mean`` (sampled); ``None`` for exact.
    false_alarm : float
        Fraction of all paths with a false alarm (excluded from the delays).
    """

    mean: float | None
    median: float | None
    p10: float | None
    p90: float | None
    never: float | None
    mean_stderr: float | None = None
    false_alarm: float = 0.0

    @property
    def undefined(self) -> bool:
        """True when every path (or all mass) false-alarms: nothing to condition on."""
        return self.never is None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return {"mean": self.mean, "median": self.median, "p10": self.p10, "p90": self.p90,
                "never": self.never, "mean_stderr": self.mean_stderr,
                "false_alarm": self.false_alarm,
                "conditioning": ("no false alarm; mean and quantiles over detected paths"
                                 + ("; undefined (null): no path or probability mass is free "
                                    "of false alarms" if self.never is None else ""))}


def delay_from_samples(delays: np.ndarray, never: int, false_alarms: int,
                        paths: int) -> DelayStats:
    """Delay statistics from the delays of detected paths (see :class:`DelayStats`).

    ``never`` is the number of paths without a false alarm that were not detected; if
    no path is free of false alarms (``delays.size + never == 0``) every statistic,
    ``never`` included, is ``None``.
    """
    cond = delays.size + never
    fa = false_alarms / paths
    if cond == 0:
        return DelayStats(None, None, None, None, None, None, fa)
    if delays.size == 0:
        return DelayStats(None, None, None, None, never / cond, None, fa)
    q = np.quantile(delays, [0.5, 0.1, 0.9], method="inverted_cdf")
    se = float(delays.std(ddof=1) / math.sqrt(delays.size)) if delays.size > 1 else None
    return DelayStats(float(delays.mean()), float(q[0]), float(q[1]), float(q[2]),
                      never / cond, se, fa)


def delay_from_pmf(pmf: np.ndarray | None, never: float | None,
                   false_alarm: float) -> DelayStats:
    """``pmf[d]`` = P(delay = d, detected | no false alarm).

    ``pmf = None`` (or ``never = None``) means the no-false-alarm probability is below
    :data:`NO_FALSE_ALARM_MIN`: the conditional statistics are all ``None``.
    """
    if pmf is None or never is None:
        return DelayStats(None, None, None, None, None, None, false_alarm)
    total = float(pmf.sum())
    if total <= 0:
        return DelayStats(None, None, None, None, float(never), None, false_alarm)
    cdf = np.cumsum(pmf) / total
    d = np.arange(pmf.size)

    def quant(level: float) -> float:
        return float(np.searchsorted(cdf, level - 1e-12))

    return DelayStats(float(d @ pmf / total), quant(0.5), quant(0.1), quant(0.9),
                      float(never), None, false_alarm)


@dataclass(frozen=True)
class PreChangeSample:
    """Pre-change paths: running minimum and last value of the log-odds.

    Attributes
    ----------
    min_log_odds, final_log_odds : (paths,) ndarray
        ``min_{k < attack_time} L_k`` and ``L_{attack_time - 1}``.
    steps, paths, seed : int
        Pre-change observations per path (``attack_time - 1``), paths, seed.
    """

    min_log_odds: np.ndarray
    final_log_odds: np.ndarray
    steps: int
    paths: int
    seed: int | None

    def false_alarms(self, h: np.ndarray | float) -> np.ndarray:
        """Number of paths with ``min_k M_k <= h`` (vectorised over ``h``)."""
        s = np.sort(self.min_log_odds)
        return np.searchsorted(s, logit(np.asarray(h, dtype=float)), side="right")


def simulate_pre_change(params: DetectorParameters, *, paths: int, steps: int,
                        rng: np.random.Generator, seed: int | None = None,
                        tick: Callable[[], None] | None = None) -> PreChangeSample:
    """Run the log-odds recursion on ``paths`` pre-change paths for ``steps`` observations.

    ``tick``, if given, is called after every step (a progress bar).
    """
    L = np.full(paths, np.inf)
    low = np.full(paths, np.inf)
    q = 1.0 - params.gamma
    for _ in range(steps):
        if tick is not None:
            tick()
        lam = rng.random(paths) < q                            # lambda_k ~ f0
        L = params.prior_map(L) + np.where(lam, params.llr_received, params.llr_lost)
        np.minimum(low, L, out=low)                            # running minimum of L_k
    return PreChangeSample(low, L, steps, paths, seed)


def continue_after_change(params: DetectorParameters, L: np.ndarray, c: float, *, steps: int,
                           rng: np.random.Generator,
                           tick: Callable[[], None] | None = None) -> np.ndarray:
    """Alarm step (0-based after the change) of each path, ``-1`` if none in ``steps``.

    ``tick``, if given, is called after every step (a progress bar).
    """
    tau = np.full(L.size, -1, dtype=np.int64)
    idx = np.arange(L.size)
    q = 1.0 - params.gamma_bar
    for j in range(steps):
        if tick is not None:
            tick()
        if idx.size == 0:
            break
        lam = rng.random(idx.size) < q                         # lambda_k ~ f1
        L = params.prior_map(L) + np.where(lam, params.llr_received, params.llr_lost)
        hit = L <= c                                           # M_k <= h (eq:stop)
        if hit.any():
            tau[idx[hit]] = j
            keep = ~hit
            idx, L = idx[keep], L[keep]
    return tau
