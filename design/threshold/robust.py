"""Thresholds of the robust detectors for a false-alarm target, and their delays against ``g``.

The detectors (:mod:`eavesguard.models.detection.robust`): the mixture
Shiryaev statistic and the GLR over a two-point grid ``(lo, hi)`` of attack
loss rates (``channel.gamma_bar = [lo, hi]``).  Before the attack the
observations are the same i.i.d. losses whatever the jammer does, so the
false-alarm law ``P(tau < attack_time)`` is the one of the detector's
statistic under ``f0``, exactly as for the Shiryaev detector
(docs/theory.md §12.4):

* *exact*: the law of the pair of recursions is propagated on a product grid
  (:class:`~eavesguard.models.detection.pair_grid.PairGrid`) for the
  ``attack_time - 1`` pre-change steps; the threshold meeting the target is the
  root of ``log PFA(level) = log pfa`` (Brent on half the cells per axis, then
  a secant on the full grid); the error estimate is the deviation of the
  half-grid result;
* *sampled*: the running maximum of the statistic on pre-change paths gives
  ``PFA`` at every threshold as one empirical distribution; the designed
  threshold is the smallest one whose one-sided Clopper-Pearson bound at the
  requested confidence meets the target (as
  :mod:`eavesguard.design.threshold.design`).

The delays at the designed threshold, against the true ``g``, are exact
(:func:`eavesguard.design.threshold.attack_loss.loss_sweep`).

Brackets of the root search.  Mixture: under the prior, ``P(tau < Lambda) <= h``,
so ``P(tau < attack_time) <= h / (1 - kappa)^(attack_time - 1)`` (as the Shiryaev
design).  GLR: each of the ``2 (attack_time - 1)`` sums
``sum_{i = nu..k} l_j`` is a likelihood ratio martingale in ``k`` under ``f0``, so
by Ville's inequality ``P(tau < attack_time) <= 2 (attack_time - 1) e^-b``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import brentq

from eavesguard.design.threshold.attack_loss import LossSweep, loss_sweep
from eavesguard.design.threshold.sampled import clopper_pearson_upper
from eavesguard.models.base.errors import InfeasibleDesignError, SpecError
from eavesguard.models.base.validation import as_positive_int, as_probability
from eavesguard.models.detection.drift import critical_loss
from eavesguard.models.detection.pair_grid import PAIR_GRID, PairGrid
from eavesguard.models.detection.robust import (
    GridGLR,
    MixtureShiryaev,
    robust_detector,
    running_max,
)

__all__ = ["RobustThreshold", "robust_threshold", "robust_false_alarm", "robust_loss_sweep"]


@dataclass(frozen=True)
class RobustThreshold:
    """A robust detector's threshold for a false-alarm target, with its exact delays.

    Attributes
    ----------
    detector : MixtureShiryaev or GridGLR
        The detector at its designed threshold.
    kind : {"mixture", "glr"}
    threshold_name : {"h", "b"}
    threshold : float
    method : {"exact", "sampled"}
    target_pfa : float
    pfa : float
        Exact false-alarm probability at the threshold (grid value; for the sampled
        method, the exact value of the sampled design's threshold).
    pfa_error : float
        Its grid error estimate (half the cells per axis).
    pfa_sampled, pfa_upper : float or None
        Sampled method: false-alarm fraction and one-sided Clopper-Pearson bound.
    paths, seed : int or None
    confidence : float or None
    sweep : LossSweep or None
        Exact delays against the true loss rate at the threshold.
    grid : int
        Cells per axis.
    timings : dict
    """

    detector: MixtureShiryaev | GridGLR
    kind: str
    threshold_name: str
    threshold: float
    method: str
    target_pfa: float
    pfa: float
    pfa_error: float
    grid: int
    pfa_sampled: float | None = None
    pfa_upper: float | None = None
    paths: int | None = None
    seed: int | None = None
    confidence: float | None = None
    sweep: LossSweep | None = None
    timings: dict = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        out = {k: getattr(self, k) for k in ("kind", "threshold_name", "threshold", "method",
                                             "target_pfa", "pfa", "pfa_error", "pfa_sampled",
                                             "pfa_upper", "paths", "seed", "confidence",
                                             "grid", "timings")}
        out["losses"] = list(self.detector.losses)
        out["sweep"] = None if self.sweep is None else self.sweep.to_dict()
        return out

    def __str__(self) -> str:
        return (f"RobustThreshold({self.kind} on {list(self.detector.losses)}, "
                f"{self.threshold_name}={self.threshold:.6g}, pfa {self.pfa:.4g} "
                f"(target {self.target_pfa:g}, {self.method}))")


def _threshold_of(kind: str, level: float) -> float:
    """The threshold (``h`` or ``b``) of an alarm level."""
    return 1.0 / (1.0 + math.exp(level)) if kind == "mixture" else level


def robust_false_alarm(detector: MixtureShiryaev | GridGLR, *, attack_time: int,
                       grid: int = PAIR_GRID) -> float:
    """Exact ``P(tau < attack_time)`` of a robust detector (grid propagation under ``f0``)."""
    steps = as_positive_int(attack_time, "detector.attack_time", minimum=2) - 1
    (lo1, lo2), _ = detector.box()
    if detector.alarmed(np.array([lo1]), np.array([lo2]))[0]:
        return 1.0                                           # every reachable point alarms
    G = PairGrid(detector, grid)
    fa, v = G.first_step(1.0 - detector.gamma)
    T = G.matrix(1.0 - detector.gamma)
    for _ in range(2, steps + 1):
        out = T @ v
        fa += out[0]
        v = out[1:]
    return float(fa)


def _bracket(base: MixtureShiryaev | GridGLR, pfa: float, pre: int) -> tuple[float, float]:
    """Alarm levels below and above the root (module docstring)."""
    if isinstance(base, MixtureShiryaev):
        h_lo = pfa * math.exp(pre * math.log1p(-base.kappa))  # PFA <= h / (1-kappa)^pre
        floor = max(base.box()[0]) + 1.0                      # below it: alarm at k = 1 or 2
        return floor, math.log1p(-h_lo) - math.log(h_lo)
    return 1e-6, math.log(2.0 * pre / pfa)                    # PFA <= 2 pre e^-b


def _exact_level(base: MixtureShiryaev | GridGLR, pfa: float, attack_time: int,
                 grid: int) -> float:
    pre = attack_time - 1

    def f(level: float, cells: int) -> float:
        d = base.with_threshold(_threshold_of(base.name, level))
        return math.log(max(robust_false_alarm(d, attack_time=attack_time, grid=cells),
                            1e-300)) - math.log(pfa)

    lo, hi = _bracket(base, pfa, pre)
    coarse = max(grid // 2, 4)
    if f(lo, coarse) <= 0:
        return lo                                            # even the lowest level meets it
    x0 = brentq(lambda x: f(x, coarse), lo, hi, xtol=1e-3)
    a, fa = x0, f(x0, grid)
    b = x0 + 0.05 * math.copysign(1.0, fa)
    fb = f(b, grid)
    for _ in range(8):                                       # secant on the full grid
        if abs(fb) < 1e-6 or fb == fa:
            break
        a, fa, b = b, fb, min(max(b - fb * (b - a) / (fb - fa), lo), hi)
        fb = f(b, grid)
    return b if abs(fb) < 1e-4 else brentq(lambda x: f(x, grid), lo, hi, xtol=1e-6)


def _sampled_level(base: MixtureShiryaev | GridGLR, pfa: float, attack_time: int, paths: int,
                   seed: int, confidence: float) -> tuple[float, float, float]:
    """Smallest level whose Clopper-Pearson bound meets ``pfa``: (level, fraction, bound)."""
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    peak, _, _ = running_max(base, gamma=base.gamma, paths=paths, steps=attack_time - 1,
                             rng=rng)
    if clopper_pearson_upper(0, paths, confidence) > pfa:
        need = math.ceil(math.log(1 - confidence) / math.log1p(-pfa))
        raise InfeasibleDesignError(f"paths = {paths} is too few for pfa = {pfa:g} at "
                                    f"confidence {confidence:g}; use paths >= {need}")
    lo, hi = 0, paths - 1                                    # largest x with upper(x) <= pfa
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if clopper_pearson_upper(mid, paths, confidence) <= pfa:
            lo = mid
        else:
            hi = mid - 1
    s = np.sort(peak)[::-1]
    nxt = float(s[lo])                                       # the (x* + 1)-th largest peak
    level = nxt + 1e-9 * max(1.0, abs(nxt))                  # just above it: x* alarms
    count = int((peak >= level).sum())
    return level, count / paths, float(clopper_pearson_upper(count, paths, confidence))


def robust_loss_sweep(detector: MixtureShiryaev | GridGLR, losses: np.ndarray, *,
                      attack_time: int, horizon: int, grid: int = PAIR_GRID,
                      error_estimate: bool = True) -> LossSweep:
    """Exact false alarms and delays of a robust detector against the true loss rate."""
    return loss_sweep(lambda n: PairGrid(detector, max(int(n), 4)), detector=detector.name,
                      threshold_name=detector.threshold_name,
                      threshold=_threshold_of(detector.name, detector.level),
                      gamma=detector.gamma, losses=losses, attack_time=attack_time,
                      horizon=horizon, grid=grid,
                      critical=critical_loss(detector.gamma, detector.losses[0]),
                      error_estimate=error_estimate)


def robust_threshold(kind: str, *, gamma: float, losses: tuple[float, float], kappa: float,
                     pfa: float, attack_time: int, horizon: int,
                     attack_losses: np.ndarray | None = None, method: str = "exact",
                     grid: int = PAIR_GRID, paths: int = 20_000, seed: int = 0,
                     confidence: float = 0.95, delays: bool = True) -> RobustThreshold:
    """Design a robust detector's threshold for ``P(tau < attack_time) <= pfa``.

    Parameters
    ----------
    kind : {"mixture", "glr"}
        The mixture Shiryaev statistic or the GLR (module docstring).
    gamma : float
        The user's dropout probability before the attack.
    losses : (float, float)
        The grid ``(lo, hi)`` of attack loss rates (``channel.gamma_bar = [lo, hi]``).
    kappa : float
        Prior rate of the attack time (the mixture's prior; unused by the GLR).
    pfa : float
        False-alarm target.
    attack_time, horizon : int
        ``Lambda`` and the horizon of the delays.
    attack_losses : (G,) array_like, optional
        True loss rates at which to compute the exact delays (default: ``losses``).
    method : {"exact", "sampled"}
        How the threshold is chosen (the reported ``pfa`` is exact either way).
    grid : int
        Product-grid cells per axis.
    paths, seed, confidence
        Sampled method.
    delays : bool
        Compute the exact delays at ``attack_losses`` (``sweep``; default True).

    Returns
    -------
    RobustThreshold

    Examples
    --------
    >>> r = robust_threshold("glr", gamma=0.2, losses=(0.3, 0.5), kappa=5e-6, pfa=0.01,
    ...                      attack_time=300, horizon=600, grid=64)
    >>> abs(r.pfa - 0.01) < 1e-4
    True
    """
    t0 = time.perf_counter()
    pfa = as_probability(pfa, "pfa")
    attack_time = as_positive_int(attack_time, "detector.attack_time", minimum=2)
    grid = as_positive_int(grid, "grid", minimum=4)
    base = robust_detector(kind, gamma=gamma, losses=losses, kappa=kappa)
    if method == "exact":
        level = _exact_level(base, pfa, attack_time, grid)
        sampled = upper = None
        paths_used = seed_used = conf = None
    elif method == "sampled":
        paths_used = as_positive_int(paths, "paths")
        seed_used = as_positive_int(seed, "seed", minimum=0)
        conf = as_probability(confidence, "confidence")
        level, sampled, upper = _sampled_level(base, pfa, attack_time, paths_used, seed_used,
                                               conf)
    else:
        raise SpecError(f"method must be 'exact' or 'sampled'; got {method!r}")
    detector = base.with_threshold(_threshold_of(kind, level))
    t1 = time.perf_counter()
    exact = robust_false_alarm(detector, attack_time=attack_time, grid=grid)
    half = robust_false_alarm(detector, attack_time=attack_time, grid=max(grid // 2, 4))
    losses_eval = detector.losses if attack_losses is None else attack_losses
    sweep = (robust_loss_sweep(detector, np.atleast_1d(np.asarray(losses_eval, dtype=float)),
                               attack_time=attack_time, horizon=horizon, grid=grid)
             if delays else None)
    t2 = time.perf_counter()
    return RobustThreshold(detector=detector, kind=kind, threshold_name=detector.threshold_name,
                           threshold=_threshold_of(kind, level), method=method, target_pfa=pfa,
                           pfa=exact, pfa_error=abs(exact - half), grid=grid,
                           pfa_sampled=sampled, pfa_upper=upper, paths=paths_used,
                           seed=seed_used, confidence=conf, sweep=sweep,
                           timings={"threshold_s": t1 - t0, "delays_s": t2 - t1})
