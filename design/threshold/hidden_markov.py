"""Threshold design of the hidden-Markov Shiryaev detector, and what the i.i.d. detector
does under bursty losses (docs/theory.md §10.3).

Time line and false-alarm definition as in :mod:`design.threshold.design`: the
observations ``k = 1 .. attack_time - 1`` are pre-change, a false alarm is
``tau < attack_time``.  Sampled: ``paths`` pre-change paths of the user's
Gilbert-Elliott chain run the filter of :mod:`models.detection.hidden_markov`, each path
keeps its running minimum of the log-odds, and ``h`` is the largest threshold
whose one-sided Clopper-Pearson upper bound meets the target; the same paths
continue after the change (the chain keeps its state) for the delay.  Exact:
the grid propagation of :mod:`design.threshold.hidden_markov_exact` (false alarms; the
delay statistics are then sampled, and the result says so).

The i.i.d. detector of :mod:`models.detection.shiryaev`, designed for the same target
with the stationary loss rates as if losses were i.i.d., is run on bursty
pre-change paths and its false-alarm rate measured (with Clopper-Pearson
bounds): bursts of ordinary losses look like an attack to it.

Seeds: one ``SeedSequence(seed)``; children 0-1 are the i.i.d. design's own
streams (:func:`design.threshold.design.threshold_design`), 2-3 the hidden-Markov
pre- and post-change paths, 4 the bursty paths fed to the i.i.d. detector.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy.optimize import brentq
from scipy.special import expit, logit

from eavesguard.design.threshold.design import (
    ThresholdDesign,
    _choose_h,
    _representable,
    _resolve,
    threshold_design,
)
from eavesguard.design.threshold.exact import DEFAULT_GRID
from eavesguard.design.threshold.hidden_markov_exact import (
    DEFAULT_HMM_GRID,
    HmmExactFalseAlarm,
    hmm_false_alarm_exact,
)
from eavesguard.design.threshold.sampled import (
    PreChangeSample,
    clopper_pearson_lower,
    clopper_pearson_upper,
    delay_from_samples,
)
from eavesguard.models.base.records import record_dict
from eavesguard.models.base.validation import present
from eavesguard.models.detection.hidden_markov import (
    HmmDetectorModel,
    chain_step,
    hmm_detector_model,
)
from eavesguard.models.detection.shiryaev import DetectorParameters
from eavesguard.models.system.channels import ChannelSpec
from eavesguard.models.system.spec import DetectorSpec

__all__ = ["IidUnderBursts", "BurstyThresholdDesign", "hmm_threshold_design",
           "iid_false_alarm_under_bursts", "simulate_hmm_pre_change"]


@dataclass(frozen=True)
class IidUnderBursts:
    """The i.i.d. Shiryaev detector's false alarms, designed vs measured under bursts.

    Attributes
    ----------
    h : float
        Its threshold (designed for the target as if losses were i.i.d.).
    gamma, gamma_bar : float
        The stationary loss rates it assumes.
    designed_pfa, designed_upper : float
        Its false-alarm estimate and Clopper-Pearson upper bound under i.i.d. losses.
    measured_pfa : float
        Its false-alarm rate on ``paths`` bursty pre-change paths.
    measured_lower, measured_upper : float
        One-sided Clopper-Pearson bounds of ``measured_pfa`` at ``confidence``.
    false_alarms, paths : int
        Counts behind ``measured_pfa``.
    confidence : float
    """

    h: float
    gamma: float
    gamma_bar: float
    designed_pfa: float
    designed_upper: float
    measured_pfa: float
    measured_lower: float
    measured_upper: float
    false_alarms: int
    paths: int
    confidence: float

    def __str__(self) -> str:
        return (f"i.i.d. detector h = {self.h:.3g}: false alarms {self.designed_pfa:.3g} "
                f"designed, {self.measured_pfa:.3g} under bursts")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return record_dict(self)


@dataclass(frozen=True)
class BurstyThresholdDesign:
    """Threshold design for bursty losses: the hidden-Markov detector and the i.i.d. check.

    Attributes
    ----------
    design : ThresholdDesign
        The hidden-Markov detector's ``h``, false alarms and delays (``gamma``,
        ``gamma_bar`` there are the stationary loss rates).
    exact : HmmExactFalseAlarm or None
        The grid result at ``h`` (method ``"exact"``).
    iid : IidUnderBursts or None
        The i.i.d. detector measured on the same kind of paths.
    channel : dict
        The user's chains (spec form).
    notes : tuple of str
    detector : str
        ``"hidden-markov"``.
    """

    design: ThresholdDesign = field(metadata={"json": False})
    exact: HmmExactFalseAlarm | None
    iid: IidUnderBursts | None
    channel: dict
    notes: tuple[str, ...] = ()
    detector: str = "hidden-markov"

    def __str__(self) -> str:
        return f"BurstyThresholdDesign(h = {self.design.h:.4g}, pfa = {self.design.pfa:.3g})"

    def to_dict(self) -> dict[str, Any]:
        """What the hidden-Markov design adds to its ``design`` (the detector kind, the
        grid result, the i.i.d. check); ``design`` itself is reported beside it."""
        return record_dict(self)


@dataclass(frozen=True)
class _HmmPaths:
    sample: PreChangeSample
    state: np.ndarray
    bad: np.ndarray


def simulate_hmm_pre_change(model: HmmDetectorModel, *, paths: int, steps: int,
                            rng: np.random.Generator, seed: int | None = None) -> _HmmPaths:
    """Pre-change paths of the user's chain through the hidden-Markov filter.

    Returns the running minima (a :class:`PreChangeSample`), and the final
    filter state and channel state of every path, for the continuation.
    """
    state = model.initial(paths)
    bad = rng.random(paths) < model.before.stationary[1]  # s_0 stationary
    low = np.full(paths, np.inf)
    for _ in range(steps):
        bad, lam = chain_step(rng, bad, model.before)
        state = model.step(state, lam)
        np.minimum(low, state[2], out=low)  # running minimum of L_k
    return _HmmPaths(PreChangeSample(low, state[2].copy(), steps, paths, seed), state, bad)


def _continue(model: HmmDetectorModel, run: _HmmPaths, keep: np.ndarray, c: float, *,
              steps: int, rng: np.random.Generator) -> np.ndarray:
    """Alarm step (0-based after the change) of each kept path, ``-1`` if none."""
    state, bad = run.state[:, keep], run.bad[keep]
    tau = np.full(bad.size, -1, dtype=np.int64)
    idx = np.arange(bad.size)
    for j in range(steps):
        if idx.size == 0:
            break
        bad, lam = chain_step(rng, bad, model.after)  # the chain keeps its state
        state = model.step(state, lam)
        hit = state[2] <= c  # M_k <= h (eq:stop)
        tau[idx[hit]] = j
        idx, state, bad = idx[~hit], state[:, ~hit], bad[~hit]
    return tau


def _exact_threshold(model: HmmDetectorModel, pfa: float, pre: int,
                     grid: tuple[int, int, int]) -> float:
    """Log-odds threshold meeting ``pfa`` on the grid: Brent on ``log PFA`` with a grid of
    half the nodes, then secant steps on the full grid."""
    def f(c: float, g: tuple[int, int, int]) -> float:
        p = hmm_false_alarm_exact(model, float(expit(c)), steps=pre, grid=g,
                                  error_estimate=False).pfa
        return math.log(max(p, 1e-300)) - math.log(pfa)

    n_u, n_v, n_L = (max(5, (n + 1) // 2) for n in grid)
    coarse = (n_u, n_v, n_L)
    # P(tau < attack_time | no change by then) <= h / (1 - kappa)^pre for any observation law
    c_lo = float(logit(pfa * math.exp(pre * model.log_keep)))
    if f(c_lo, grid) >= 0:
        return c_lo
    c_hi = c_lo + 1.0
    while f(c_hi, coarse) < 0 and c_hi < 60:
        c_hi += 2.0
    a = brentq(lambda c: f(c, coarse), c_lo, c_hi, xtol=1e-3)
    fa = f(a, grid)
    b = a - 0.05 if fa > 0 else a + 0.05
    fb = f(b, grid)
    for _ in range(6):  # secant on the full grid, towards log PFA = log pfa
        if abs(fb) < 1e-4 or fb == fa:
            break
        a, fa, b = b, fb, b - fb * (b - a) / (fb - fa)
        fb = f(b, grid)
    return b if fb <= 1e-4 else min((a, fa), (b, fb), key=lambda t: t[1])[0]


def hmm_threshold_design(detector: DetectorSpec, channel: ChannelSpec, *,
                         pfa: float | None = None, h: float | None = None,
                         method: str | None = None, paths: int | None = None,
                         seed: int | None = None, grid: tuple[int, int, int] = DEFAULT_HMM_GRID,
                         iid_check: bool = True) -> BurstyThresholdDesign:
    """Design (or evaluate) ``h`` of the hidden-Markov detector for a Markov user channel.

    Parameters
    ----------
    detector : DetectorSpec
        ``kappa``, ``attack_time``, ``horizon``, ``confidence``, defaults.
    channel : ChannelSpec
        Channels; the user's chains come from :meth:`ChannelSpec.user_chains`
        (intervals: their midpoints, with a note).
    pfa, h : float, optional
        Target or fixed threshold (at most one).
    method : {"sampled", "exact"}, optional
    paths, seed : int, optional
        Sampled paths and root seed.
    grid : (nu, nv, nl), optional
        Exact method: nodes per axis.
    iid_check : bool, optional
        Also measure the i.i.d. detector's false alarms under these bursts.

    Returns
    -------
    BurstyThresholdDesign
    """
    pfa, h, method, paths, seed = _resolve(detector, pfa, h, method, paths, seed)
    notes = []
    if channel.is_interval:
        channel = channel.nominal()
        notes.append("channel intervals replaced by their midpoints")
    before, after = channel.user_chains()
    model = hmm_detector_model(before, after, kappa=detector.kappa)
    pre = detector.attack_time - 1
    exact = None
    t0 = time.perf_counter()
    if method == "exact" and pfa is not None:
        h = _representable(float(expit(_exact_threshold(model, pfa, pre, grid))), detector)
    children = np.random.SeedSequence(seed).spawn(5)
    run = simulate_hmm_pre_change(model, paths=paths, steps=pre,
                                  rng=np.random.default_rng(children[2]), seed=seed)
    target = pfa
    if method == "sampled" and pfa is not None:
        h = _representable(_choose_h(run.sample, pfa, detector.confidence), detector)
    h = present(h, "h, given or chosen for the pfa target")
    c = float(logit(h))
    fa = run.sample.min_log_odds <= c
    count = int(fa.sum())
    tau = _continue(model, run, ~fa, c, steps=detector.horizon - detector.attack_time,
                    rng=np.random.default_rng(children[3]))
    delays = tau[tau >= 0]
    stats = delay_from_samples(delays, int((tau < 0).sum()), count, paths)
    design = ThresholdDesign(
        h=h, pfa=count / paths,
        pfa_upper=float(clopper_pearson_upper(count, paths, detector.confidence)),
        confidence=detector.confidence, method="sampled", paths=paths, seed=seed, delay=stats,
        target_pfa=target, kappa=detector.kappa, gamma=before.mean_loss,
        gamma_bar=after.mean_loss, attack_time=detector.attack_time, horizon=detector.horizon,
        false_alarms=count, timings={"total_s": time.perf_counter() - t0},
        delay_samples=delays)
    if method == "exact":
        exact = hmm_false_alarm_exact(model, h, steps=pre, grid=grid)
        design = replace(design, method="exact", pfa=exact.pfa, pfa_error=exact.error,
                         pfa_upper=None, false_alarms=None, grid=int(np.prod(grid)))
        notes.append(f"false alarms from the grid {grid[0]} x {grid[1]} x {grid[2]} of (u, v, L);"
                     f" delay statistics from {paths} sampled paths")
    iid = (iid_false_alarm_under_bursts(detector, channel, h=None if target else h, pfa=target,
                                        paths=paths, seed=seed) if iid_check else None)
    return BurstyThresholdDesign(design=design, exact=exact, iid=iid,
                                 channel={"gamma": before.to_dict(),
                                          "gamma_bar": after.to_dict()},
                                 notes=tuple(notes))


def iid_false_alarm_under_bursts(detector: DetectorSpec, channel: ChannelSpec, *,
                                 pfa: float | None = None, h: float | None = None,
                                 paths: int | None = None,
                                 seed: int | None = None) -> IidUnderBursts:
    """Measure the i.i.d. detector's real false-alarm rate when the losses come in bursts.

    The i.i.d. detector assumes ``gamma`` and ``gamma_bar`` equal to the
    stationary loss rates of the user's chains; with a target ``pfa`` its
    ``h`` is designed as today (sampled, i.i.d. paths), with ``h`` given it is
    used as is.  It is then run on ``paths`` bursty pre-change paths.

    Parameters
    ----------
    detector : DetectorSpec
    channel : ChannelSpec
        With a Markov user channel (point probabilities).
    pfa, h : float, optional
        Target of the i.i.d. design, or its threshold.
    paths, seed : int, optional
        Paths (i.i.d. design and bursty measurement) and root seed.

    Returns
    -------
    IidUnderBursts
    """
    pfa, h, _, paths, seed = _resolve(detector, pfa, h, "sampled", paths, seed)
    before, _after = channel.user_chains()
    g0, g1 = before.mean_loss, channel.user_chains()[1].mean_loss
    iid = threshold_design(detector, gamma=g0, gamma_bar=g1, pfa=pfa, h=h, method="sampled",
                           paths=paths, seed=seed, grid=DEFAULT_GRID)
    params = DetectorParameters(g0, g1, detector.kappa)
    rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(5)[4])
    bad = rng.random(paths) < before.stationary[1]
    L, low = np.full(paths, np.inf), np.full(paths, np.inf)
    for _ in range(detector.attack_time - 1):
        bad, lam = chain_step(rng, bad, before)  # bursty pre-change losses
        L = params.prior_map(L) + params.llr(lam)  # the i.i.d. recursion of docs/theory.md §3
        np.minimum(low, L, out=low)
    count = int((low <= iid.log_odds_threshold).sum())
    conf = detector.confidence
    designed_upper = present(iid.pfa_upper, "pfa_upper of a sampled design")
    return IidUnderBursts(h=iid.h, gamma=g0, gamma_bar=g1, designed_pfa=iid.pfa,
                          designed_upper=float(designed_upper), measured_pfa=count / paths,
                          measured_lower=float(clopper_pearson_lower(count, paths, conf)),
                          measured_upper=float(clopper_pearson_upper(count, paths, conf)),
                          false_alarms=count, paths=paths, confidence=conf)
