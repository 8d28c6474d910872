"""Threshold design for the Shiryaev detector from sampled false-alarm estimates.

Time line (shared with :mod:`models.expectations.trajectory` and the Monte Carlo loop):
the user's detector consumes ``lambda_k`` for ``k = 1 .. horizon - 1``; the
attack starts at ``k = attack_time`` (``Lambda = attack_time``), so the
observations ``k = 1 .. attack_time - 1`` are pre-change (699 of them in the
paper's example, ``attack_time = 700``).  A **false alarm** is
``tau < attack_time``; an alarm at ``tau >= attack_time`` is a detection with
delay ``tau - attack_time >= 0`` (the paper: alarm at ``k = 779``, delay 79).

Sampled method (docs/theory.md §3): ``paths`` pre-change paths are simulated
once and each path's running minimum of the log-odds ``L_k`` is kept, so
``PFA(h) = P(min_k L_k <= log(h / (1 - h)))`` is one empirical CDF for every
``h``.  The designed ``h`` is the largest one whose one-sided Clopper-Pearson
upper bound at the requested confidence is at most the target ``pfa`` (up
to a relative ``1e-9`` on the log-odds axis below the next order statistic).
The delay at that ``h`` comes from continuing the same paths after the change
(fresh observations from ``f1``), so the delay statistics are **conditional on
no false alarm**; the false-alarm fraction is reported beside them.  When every
path false-alarms (sampled) or the no-false-alarm probability is below
``NO_FALSE_ALARM_MIN = 1e-12`` (exact), the conditional statistics are
undefined and every one of them, ``never`` included, is ``None`` (JSON null).

Exact method: :mod:`design.threshold.exact` (a grid on the log-odds axis).
The Bayesian criterion of eq:cost is in :mod:`design.threshold.bayes`.

Size limits (:func:`check_work`, called before any work): both methods loop in
Python over the steps and keep per-step arrays, so a mistyped horizon would hang
or end in a ``MemoryError``.  A design is refused with a :class:`SpecError`
naming the field when ``horizon > MAX_HORIZON = 10^7`` steps, ``paths >
MAX_PATHS = 10^7`` (about 0.5 GB of per-path arrays), or its estimated work is
beyond ``MAX_WORK = 10^10`` path-steps (sampled: ``paths x (horizon - 1)``,
a few minutes at the measured 5e7 path-steps/s) or grid cell-steps (exact:
``1.75 N x (horizon - 1)`` for the ``N``, ``N/2`` and ``N/4`` runs, plus
``8 N x (attack_time - 1)`` for the root search of a ``pfa`` target; about
3e8 cell-steps/s).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import brentq
from scipy.special import expit, logit

from eavesguard.design.threshold.exact import DEFAULT_GRID, first_passage
from eavesguard.design.threshold.sampled import (
    NO_FALSE_ALARM_MIN,
    DelayStats,
    PreChangeSample,
    clopper_pearson_lower,
    clopper_pearson_upper,
    continue_after_change,
    delay_from_pmf,
    delay_from_samples,
    simulate_pre_change,
)
from eavesguard.models.base.choices import ThresholdMethod
from eavesguard.models.base.errors import InfeasibleDesignError, SpecError, SpecTypeError
from eavesguard.models.base.records import record_dict
from eavesguard.models.base.validation import (
    as_choice,
    as_positive_int,
    as_probability,
    present,
)
from eavesguard.models.detection.shiryaev import DetectorParameters
from eavesguard.models.system.spec import DetectorSpec

__all__ = [
    "MAX_HORIZON",
    "MAX_PATHS",
    "MAX_WORK",
    "check_work",
    "DelayStats",
    "ThresholdDesign",
    "PreChangeSample",
    "FalseAlarmCurve",
    "threshold_design",
    "simulate_pre_change",
    "false_alarm_curve",
    "clopper_pearson_upper",
    "clopper_pearson_lower",
]


#: Largest ``horizon`` (observations per path) any threshold computation accepts.
MAX_HORIZON = 10**7
#: Largest number of sampled paths (each keeps a few float64 arrays of length ``paths``).
MAX_PATHS = 10**7
#: Largest estimated work: sampled path-steps or exact grid cell-steps.
MAX_WORK = 10**10


def check_work(*, steps: int, steps_name: str, value: int | None = None,
               paths: int | None = None, paths_name: str = "paths", grid: int | None = None,
               search_steps: int = 0, curves: int = 1) -> None:
    """Refuse a computation beyond :data:`MAX_HORIZON`, :data:`MAX_PATHS` or :data:`MAX_WORK`.

    Parameters
    ----------
    steps : int
        Steps per path (or per grid propagation).
    steps_name, value : str, int
        The field that sets ``steps`` and its value (default ``steps``), for the
        messages: ``"detector.horizon"``, ``horizon`` for ``steps = horizon - 1``.
    paths : int, optional
        Sampled paths (``paths_name`` names the field); ``None`` for the exact method.
    grid : int, optional
        Exact method: cells ``N``; the work is ``1.75 N`` cell-steps per step
        (the ``N``, ``N/2`` and ``N/4`` runs) plus ``8 N x search_steps`` for the
        root search of a ``pfa`` target.
    curves : int
        Independent repetitions (thresholds of an exact false-alarm curve).

    Raises
    ------
    SpecError
        Naming the field, the limit and the fix.
    """
    value = steps if value is None else value
    if value > MAX_HORIZON:
        raise SpecError(f"{steps_name} = {value} is beyond the limit of {MAX_HORIZON:.0e} "
                        f"steps per path (design.threshold.MAX_HORIZON); use {steps_name} "
                        f"<= {MAX_HORIZON}")
    if paths is not None:
        if paths > MAX_PATHS:
            raise SpecError(f"{paths_name} = {paths} is beyond the limit of {MAX_PATHS:.0e} "
                            f"sampled paths (design.threshold.MAX_PATHS, memory); use "
                            f"{paths_name} <= {MAX_PATHS}, or method = 'exact'")
        work: float = paths * steps * curves
        if work > MAX_WORK:
            raise SpecError(f"{paths_name} x {steps_name} = {paths} x {value} = {work:.2g} "
                            f"path-steps is beyond the limit of {MAX_WORK:.0e} "
                            f"(design.threshold.MAX_WORK); reduce {paths_name} or "
                            f"{steps_name}, or use method = 'exact'")
    if grid is not None:
        work = (1.75 * steps + 8 * search_steps) * grid * curves
        if work > MAX_WORK:
            raise SpecError(f"the exact method on {grid} cells over {steps_name} = {value} "
                            f"needs about {work:.2g} grid cell-steps, beyond the limit of "
                            f"{MAX_WORK:.0e} (design.threshold.MAX_WORK); reduce "
                            f"{steps_name} or use method = 'sampled'")


@dataclass(frozen=True)
class ThresholdDesign:
    """A designed (or evaluated) detector threshold ``h`` with its false-alarm and delay data.

    Attributes
    ----------
    h : float
        Threshold on the no-change posterior (eq:stop).
    pfa : float
        False-alarm probability ``P(tau < attack_time)`` (estimate, or grid value).
    pfa_upper : float or None
        One-sided Clopper-Pearson upper bound at ``confidence`` (sampled only).
    confidence : float or None
        Confidence of that bound (``None`` for exact).
    method : {"sampled", "exact"}
    paths, seed : int or None
        Sample size and seed (``None`` for exact).
    delay : DelayStats
    target_pfa : float or None
        The requested ``pfa`` when ``h`` was designed; ``None`` when ``h`` was given.
    false_alarms : int or None
        Paths with a false alarm (sampled).
    pfa_error : float or None
        Discretisation error estimate of ``pfa`` (exact: the largest deviation of the
        ``N/2``- and ``N/4``-cell results from the ``N``-cell one).  An empirical
        estimate, not a bound: against full enumeration of short horizons the true
        error stayed within 1.4x of it (the tests require within 10x).
    delay_mean_error : float or None
        The same estimate for ``delay.mean`` (exact; ``None`` when a mean is undefined).
    grid : int or None
        Grid cells of the exact method.
    delay_pmf : ndarray
        ``P(delay = d, detected | no false alarm)``, ``d = 0 .. horizon - 1 - attack_time``;
        empty when the conditioning event is empty (``delay.never is None``).
    delay_samples : ndarray or None
        Delays of the detected sampled paths (for histograms); not in ``to_dict``.
    """

    h: float
    pfa: float
    pfa_upper: float | None
    confidence: float | None
    method: str
    paths: int | None
    seed: int | None
    delay: DelayStats
    target_pfa: float | None
    kappa: float
    gamma: float
    gamma_bar: float
    attack_time: int
    horizon: int
    false_alarms: int | None = None
    pfa_error: float | None = None
    delay_mean_error: float | None = None
    grid: int | None = None
    timings: dict = field(default_factory=dict)
    delay_pmf: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False,
                                  metadata={"json": False})
    delay_samples: np.ndarray | None = field(default=None, repr=False, metadata={"json": False})

    @property
    def log_odds_threshold(self) -> float:
        """``log(h / (1 - h))``."""
        return float(logit(self.h))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary from the fields (the delay samples and pmf, summarised by
        ``delay``, stay out), with the log-odds threshold and the false-alarm event."""
        return {**record_dict(self), "log_odds_threshold": self.log_odds_threshold,
                "false_alarm_definition": f"tau < attack_time = {self.attack_time}"}


def _resolve(detector: DetectorSpec, pfa: float | None, h: float | None, method: str | None,
             paths: int | None, seed: int | None) -> tuple[float | None, float | None, str, int,
                                                          int]:
    if not isinstance(detector, DetectorSpec):
        raise SpecTypeError(f"detector must be a DetectorSpec ([detector] section); got "
                        f"{type(detector).__name__}")
    if pfa is not None and h is not None:
        raise SpecError("give pfa (a false-alarm target) or h (a fixed threshold), not both")
    if pfa is None and h is None:
        pfa, h = detector.pfa, detector.h
    if pfa is None and h is None:
        raise SpecError("no threshold: give pfa (a false-alarm target) or h (a fixed "
                        "threshold) in [detector], or --pfa / --h on the command line")
    pfa = None if pfa is None else as_probability(pfa, "pfa")
    h = None if h is None else as_probability(h, "h")
    method = as_choice(detector.method if method is None else method, "method", ThresholdMethod)
    paths = as_positive_int(detector.paths if paths is None else paths, "paths")
    seed = as_positive_int(detector.seed if seed is None else seed, "seed", minimum=0)
    if detector.attack_time < 2:
        raise SpecError("detector.attack_time must be >= 2: false alarms are alarms at "
                        f"k < attack_time, and k starts at 1; got {detector.attack_time}")
    return pfa, h, method, paths, seed


def threshold_design(detector: DetectorSpec, *, gamma: float, gamma_bar: float,
                     pfa: float | None = None, h: float | None = None, method: str | None = None,
                     paths: int | None = None, seed: int | None = None,
                     grid: int = DEFAULT_GRID,
                     progress: Callable[[int, int], None] | None = None) -> ThresholdDesign:
    """Design ``h`` for a false-alarm target, or evaluate a given ``h`` (eq:stop).

    Parameters
    ----------
    detector : DetectorSpec
        ``kappa``, ``attack_time``, ``horizon``, ``confidence`` and defaults of
        ``pfa``/``h``, ``paths``, ``seed``, ``method``.
    gamma, gamma_bar : float
        Dropout probability before and after the attack (``gamma < gamma_bar``).
    pfa, h : float, optional
        Override the spec's target or threshold (at most one of them).
    method : {"sampled", "exact"}, optional
    paths, seed : int, optional
        Sampled method: paths and root seed (``SeedSequence``).
    grid : int, optional
        Exact method: grid cells on the log-odds axis.
    progress : callable, optional
        Sampled method: called as ``progress(done, total)`` with the steps of
        the recursion run so far (a progress bar).

    Returns
    -------
    ThresholdDesign

    Raises
    ------
    SpecError
        Bad parameters, both or neither of ``pfa`` and ``h``, or a computation beyond
        the size limits (:func:`check_work`).
    InfeasibleDesignError
        Too few paths for the target even with zero false alarms.
    """
    paths_name = "detector.paths" if paths is None else "paths"
    pfa, h, method, paths, seed = _resolve(detector, pfa, h, method, paths, seed)
    if method == ThresholdMethod.EXACT:
        check_work(steps=detector.horizon - 1, steps_name="detector.horizon",
                   value=detector.horizon, grid=as_positive_int(grid, "grid", minimum=4),
                   search_steps=0 if pfa is None else detector.attack_time - 1)
    else:
        check_work(steps=detector.horizon - 1, steps_name="detector.horizon",
                   value=detector.horizon, paths=paths, paths_name=paths_name)
    params = DetectorParameters(gamma, gamma_bar, detector.kappa)
    if method == ThresholdMethod.EXACT:
        return _exact_design(detector, params, pfa, h, grid)
    return _sampled_design(detector, params, pfa, h, paths, seed, progress)


#: A designed threshold must keep ``1 - h`` above this, or ``h`` (a float near 1) no longer
#: carries the log-odds threshold it stands for (``logit(h)`` would round).
H_GAP_MIN = 1e-10


def _representable(h: float, detector: DetectorSpec) -> float:
    """Refuse a designed ``h`` too close to 1 to be a faithful float (tiny ``kappa``)."""
    if not 1.0 - h >= H_GAP_MIN:
        raise SpecError(
            f"detector.kappa = {detector.kappa:g} is so small that the designed threshold h is "
            f"within {1.0 - h:.1e} of 1 (log-odds {float(logit(h)) if h < 1 else float('inf'):.4g}"
            f"), beyond what a probability in floating point can carry (1 - h >= "
            f"{H_GAP_MIN:g}); use a larger kappa (a prior attack rate of at least about 1e-9)")
    return h


def _choose_h(sample: PreChangeSample, pfa: float, confidence: float) -> float:
    """Largest ``h`` whose Clopper-Pearson upper bound is ``<= pfa``."""
    n = sample.paths
    if clopper_pearson_upper(0, n, confidence) > pfa:
        need = math.ceil(math.log(1 - confidence) / math.log1p(-pfa))
        raise InfeasibleDesignError(
            f"paths = {n} is too few for pfa = {pfa:g} at confidence {confidence:g}: "
            f"even zero false alarms give an upper bound of "
            f"{float(clopper_pearson_upper(0, n, confidence)):.3g}; use paths >= "
            f"{need if need < 10**9 else format(need, '.3g')}")
    lo, hi = 0, n - 1                                          # largest x with upper(x) <= pfa
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if clopper_pearson_upper(mid, n, confidence) <= pfa:
            lo = mid
        else:
            hi = mid - 1
    s = np.sort(sample.min_log_odds)
    nxt = float(s[lo])                                         # the (x* + 1)-th smallest minimum
    return float(expit(nxt - 1e-9 * max(1.0, abs(nxt))))


def _counter(progress: Callable[[int, int], None] | None, total: int) -> Callable[[], None] | None:
    """A ``tick()`` that reports ``progress(done, total)`` (``None`` without ``progress``)."""
    if progress is None:
        return None
    done = 0

    def tick() -> None:
        nonlocal done
        done += 1
        progress(done, total)
    return tick


def _sampled_design(detector: DetectorSpec, params: DetectorParameters, pfa: float | None,
                    h: float | None, paths: int, seed: int,
                    progress: Callable[[int, int], None] | None = None) -> ThresholdDesign:
    t0 = time.perf_counter()
    pre_seed, post_seed = np.random.SeedSequence(seed).spawn(2)
    tick = _counter(progress, detector.horizon - 1)
    sample = simulate_pre_change(params, paths=paths, steps=detector.attack_time - 1,
                                 rng=np.random.default_rng(pre_seed), seed=seed, tick=tick)
    t1 = time.perf_counter()
    if pfa is not None:
        h = _representable(_choose_h(sample, pfa, detector.confidence), detector)
    h = present(h, "h, given or chosen for the pfa target")
    c = float(logit(h))
    fa = sample.min_log_odds <= c
    count = int(fa.sum())
    post_steps = detector.horizon - detector.attack_time       # k = attack_time .. horizon-1
    tau = continue_after_change(params, sample.final_log_odds[~fa], c, steps=post_steps,
                                 rng=np.random.default_rng(post_seed), tick=tick)
    if progress is not None:  # the recursion stops once every path has alarmed: the bar ends
        progress(detector.horizon - 1, detector.horizon - 1)
    delays = tau[tau >= 0]
    t2 = time.perf_counter()
    stats = delay_from_samples(delays, int((tau < 0).sum()), count, paths)
    pmf = (np.bincount(delays, minlength=post_steps)[:post_steps] / tau.size if tau.size
           else np.zeros(0))                                   # empty: every path false-alarmed
    return ThresholdDesign(
        h=h, pfa=count / paths,
        pfa_upper=float(clopper_pearson_upper(count, paths, detector.confidence)),
        confidence=detector.confidence, method=ThresholdMethod.SAMPLED, paths=paths, seed=seed,
        delay=stats, target_pfa=pfa, kappa=detector.kappa, gamma=params.gamma,
        gamma_bar=params.gamma_bar, attack_time=detector.attack_time, horizon=detector.horizon,
        false_alarms=count, timings={"pre_change_s": t1 - t0, "delay_s": t2 - t1},
        delay_pmf=pmf, delay_samples=delays)


def _exact_pfa(params: DetectorParameters, c: float, steps: int, grid: int) -> float:
    return float(first_passage(params, c, change_time=steps + 1, steps=steps,
                               grid=grid).alarm_pmf.sum())


def _solve_exact_threshold(params: DetectorParameters, pfa: float, pre: int, grid: int,
                           c_lo: float, c_hi: float) -> float:
    """Root of ``log PFA_grid(c) = log pfa``: Brent on a coarse grid, secant on the fine one."""
    def f(c: float, g: int) -> float:
        return math.log(max(_exact_pfa(params, c, pre, g), 1e-300)) - math.log(pfa)

    coarse = max(grid // 4, 4)
    f_lo = f(c_lo, coarse)
    if f_lo >= 0:
        return c_lo
    f_hi = f(c_hi, coarse)
    if f_hi <= 0:
        return c_hi
    c0 = brentq(lambda x: f_lo if x == c_lo else f_hi if x == c_hi else f(x, coarse),
                c_lo, c_hi, xtol=1e-3)
    a, fa = c0, f(c0, grid)
    slope = max((f(c0 + 1e-2, coarse) - f(c0, coarse)) / 1e-2, 1e-3)
    b = min(max(c0 - fa / slope, c_lo), c_hi)                 # Newton step, coarse slope
    fb = f(b, grid)
    for _ in range(8):                                         # secant on the fine grid
        if abs(fb) < 1e-9 or fb == fa:
            break
        a, fa, b = b, fb, min(max(b - fb * (b - a) / (fb - fa), c_lo), c_hi)
        fb = f(b, grid)
    if abs(fb) < 1e-7:
        return b
    return brentq(lambda x: f(x, grid), c_lo, c_hi, xtol=1e-6, rtol=1e-10)


def _exact_design(detector: DetectorSpec, params: DetectorParameters, pfa: float | None,
                  h: float | None, grid: int) -> ThresholdDesign:
    t0 = time.perf_counter()
    pre = detector.attack_time - 1
    if pfa is not None:
        # PFA_700(h) <= h / (1 - kappa)^pre (the Shiryaev bound P(tau < Lambda) <= h,
        # restricted to Lambda >= attack_time), so this c has PFA <= pfa: a bracket end.
        c_lo = float(logit(pfa * math.exp(pre * params.log_keep)))
        c_hi = params.log_odds_max - 1e-9
        c = _solve_exact_threshold(params, pfa, pre, grid, c_lo, c_hi)
        h = _representable(float(expit(c)), detector)
    h = present(h, "h, given or chosen for the pfa target")
    c = float(logit(h))
    steps = detector.horizon - 1
    t1 = time.perf_counter()
    runs = [first_passage(params, c, change_time=detector.attack_time, steps=steps, grid=g)
            for g in (grid, grid // 2, grid // 4)]
    t2 = time.perf_counter()
    out = []
    for r in runs:
        fa = float(r.alarm_pmf[:pre].sum())
        cond = 1.0 - fa                                        # P(no false alarm)
        if cond < NO_FALSE_ALARM_MIN:                          # nothing to condition on
            out.append((fa, delay_from_pmf(None, None, fa), np.zeros(0)))
            continue
        out.append((fa, delay_from_pmf(r.alarm_pmf[pre:] / cond, r.survival / cond, fa),
                    r.alarm_pmf[pre:] / cond))
    fa, stats, pmf = out[0]
    pfa_err = max(abs(fa - o[0]) for o in out[1:])
    means = [o[1].mean for o in out if o[1].mean is not None]
    mean_err = (max(abs(means[0] - m) for m in means[1:]) if len(means) == len(out)
                else None)
    return ThresholdDesign(
        h=h, pfa=fa, pfa_upper=None, confidence=None, method=ThresholdMethod.EXACT, paths=None,
        seed=None,
        delay=stats, target_pfa=pfa, kappa=detector.kappa, gamma=params.gamma,
        gamma_bar=params.gamma_bar, attack_time=detector.attack_time, horizon=detector.horizon,
        pfa_error=pfa_err, delay_mean_error=mean_err, grid=runs[0].grid,
        timings={"solve_h_s": t1 - t0, "distribution_s": t2 - t1}, delay_pmf=pmf)


@dataclass(frozen=True)
class FalseAlarmCurve:
    """``PFA(h) = P(tau < attack_time)`` at several thresholds.

    Attributes
    ----------
    h, pfa : (H,) ndarray
    pfa_lower, pfa_upper : (H,) ndarray or None
        One-sided Clopper-Pearson bounds at ``confidence`` each (sampled).
    pfa_error : (H,) ndarray or None
        Grid error estimate (exact).
    """

    h: np.ndarray
    pfa: np.ndarray
    method: str
    steps: int
    pfa_lower: np.ndarray | None = None
    pfa_upper: np.ndarray | None = None
    pfa_error: np.ndarray | None = None
    confidence: float | None = None
    paths: int | None = None
    seed: int | None = None
    grid: int | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return {k: getattr(self, k) for k in ("h", "pfa", "pfa_lower", "pfa_upper", "pfa_error",
                                               "method", "steps", "confidence", "paths", "seed",
                                               "grid")}


def false_alarm_curve(h: np.ndarray, *, gamma: float, gamma_bar: float, kappa: float,
                      attack_time: int, method: str = ThresholdMethod.SAMPLED,
                      paths: int = 20_000,
                      seed: int = 0, confidence: float = 0.95, grid: int = DEFAULT_GRID,
                      sample: PreChangeSample | None = None) -> FalseAlarmCurve:
    """``PFA(h)`` before ``attack_time`` for an array of thresholds.

    The sampled curve comes from one simulation (the empirical CDF of the
    running minima; ``sample`` reuses an existing one); the exact curve runs
    the grid propagation once per threshold, with the ``N / 2`` error estimate.
    """
    h = np.atleast_1d(np.asarray(h, dtype=float))
    for v in h:
        as_probability(float(v), "h")
    params = DetectorParameters(gamma, gamma_bar, kappa)
    steps = as_positive_int(attack_time, "attack_time", minimum=2) - 1
    method = as_choice(method, "method", ThresholdMethod)
    if method == ThresholdMethod.EXACT:
        check_work(steps=steps, steps_name="attack_time", value=steps + 1,
                   grid=as_positive_int(grid, "grid", minimum=4), curves=h.size)
    elif method == ThresholdMethod.SAMPLED and sample is None:
        check_work(steps=steps, steps_name="attack_time", value=steps + 1,
                   paths=as_positive_int(paths, "paths"))
    if method == ThresholdMethod.EXACT:
        p = np.array([[_exact_pfa(params, float(logit(v)), steps, g)
                       for g in (grid, grid // 2, grid // 4)] for v in h])
        err = np.abs(p[:, 1:] - p[:, :1]).max(axis=1)
        return FalseAlarmCurve(h, p[:, 0], ThresholdMethod.EXACT, steps, pfa_error=err, grid=grid)
    if sample is None:
        pre_seed = np.random.SeedSequence(seed).spawn(2)[0]
        sample = simulate_pre_change(params, paths=paths, steps=steps,
                                     rng=np.random.default_rng(pre_seed), seed=seed)
    counts = sample.false_alarms(h)
    n = sample.paths
    return FalseAlarmCurve(h, counts / n, ThresholdMethod.SAMPLED, steps,
                           pfa_lower=clopper_pearson_lower(counts, n, confidence),
                           pfa_upper=clopper_pearson_upper(counts, n, confidence),
                           confidence=confidence, paths=n, seed=sample.seed)
