"""Joint design of the noise probability ``mu`` and the threshold ``h`` (docs/theory.md §9).

Maximise the window average of ``E tr P^e_k - E tr P_k`` over
``k = attack_time .. attack_time + window - 1`` (exact, :mod:`models.expectations.transient`)
subject to

* the user's window budget ``mean_k E tr P_k <= legit_budget tr P_OP``;
* the steady constraints of :func:`design.mu.design.design_mu`
  (``mu`` in its feasible interval ``[mu_lo, mu_hi]``);
* the false-alarm target, a **sampled** estimate with its one-sided
  Clopper-Pearson bound at ``detector.confidence``, as
  :func:`design.threshold.design.threshold_design`: the feasible thresholds are
  ``0 < h <= h_max``, ``h_max`` the threshold that design returns (the count of
  sampled false alarms, and so its bound, only grows with ``h``).

The search (why it finds the optimum: docs/theory.md §9):

1. *Inner problem, fixed ``h``.*  The law of ``tau`` does not depend on ``mu``
   (the detector sees arrivals, noise or not), so one grid pass per ``h``
   serves every ``mu``.  The eavesdropper's window mean is affine in ``mu``,
   the user's convex and increasing, so the objective is concave: it is
   maximised over ``[mu_lo, mu_hi]`` by shrinking brackets around the best of
   :data:`MU_POINTS` points (concavity keeps the maximiser within one point of
   the best one); if the maximiser breaks the window budget, the optimum is the
   budget's root (the objective increases up to it), found the same way.
2. *Outer problem in ``h``.*  One-dimensional and bounded: a scan of
   :data:`H_POINTS_PER_DECADE` log-spaced thresholds per decade over
   :data:`H_DECADES` decades below ``h_max`` (at the bottom the alarm comes
   long after the window and the metrics no longer move), then golden-section
   refinement in log ``h`` between the neighbours of the best scanned point.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from eavesguard.design.mu.design import design_mu
from eavesguard.design.mu.whole_decoys import decoy_range
from eavesguard.design.settings import MU_UPPER_MARGIN
from eavesguard.design.threshold.design import false_alarm_curve, threshold_design
from eavesguard.design.transient.cost import TransientProgress
from eavesguard.models.base.choices import Noise, ThresholdMethod
from eavesguard.models.base.errors import InfeasibleDesignError, SpecError
from eavesguard.models.base.validation import present
from eavesguard.models.expectations.steady import SteadyState, steady_state
from eavesguard.models.expectations.transient import (
    TRANSIENT_GRID,
    alarm_stream,
    check_transient_size,
)
from eavesguard.models.expectations.transient_window import (
    TransientExpectation,
    WindowMetrics,
    check_window,
    transient_expectation,
)
from eavesguard.models.system.channels import ChannelSpec
from eavesguard.models.system.interval import Interval
from eavesguard.models.system.plant import PlantSpec
from eavesguard.models.system.spec import DesignSpec, DetectorSpec

__all__ = ["TransientDesign", "design_transient", "H_DECADES", "H_POINTS_PER_DECADE",
           "MU_POINTS", "H_REFINE_STEPS", "MU_BRACKET_TOL"]

#: Decades of ``h`` scanned below ``h_max``.
H_DECADES = 6
#: Scanned thresholds per decade (log-spaced).
H_POINTS_PER_DECADE = 4
#: Golden-section steps in log ``h`` around the best scanned threshold.
H_REFINE_STEPS = 8
#: Points of each bracket of the inner search in ``mu``.
MU_POINTS = 129
#: Thresholds of the scan, then of the golden-section refinement (one grid pass each).
SCANNED = H_DECADES * H_POINTS_PER_DECADE + 1
SEARCHED = SCANNED + 2 + H_REFINE_STEPS
#: Most whole decoy counts evaluated per threshold by a decoy design.
MAX_TRANSIENT_DECOYS = 4096
#: Width at which the inner brackets in ``mu`` stop.
MU_BRACKET_TOL = 1e-7


@dataclass(frozen=True)
class TransientDesign:
    """The joint ``(mu, h)`` design and today's separate design, with exact transient metrics.

    Attributes
    ----------
    mu, h : float
        The designed pair.
    transient : TransientExpectation
        Exact transient expectations and window metrics at ``(mu, h)``.
    separate : TransientExpectation
        The same at today's separate design: ``mu`` from the steady design,
        ``h = h_max`` from the false-alarm target.
    binding : {"window budget", "steady interval", "none"}
        What stops ``mu`` at the optimum.
    h_binding : {"false-alarm target", "scan floor", "interior"}
        Where ``h`` sits: at ``h_max``, at the bottom of the scanned range (the
        objective prefers an alarm after the window), or inside.
    feasible_mu : (float, float)
        Steady feasible interval of ``mu`` (:func:`design.mu.design.design_mu`).
    h_max : float
        Largest threshold meeting the false-alarm target (the separate design's ``h``).
    pfa_target, confidence : float
        The target and the confidence of its Clopper-Pearson bound.
    pfa_sampled, pfa_upper : float
        Sampled false-alarm fraction at ``h`` and its one-sided bound (``<= pfa_target``).
    paths, seed : int
        Pre-change paths of the sampled false-alarm curve and their seed.
    budget : float
        The user's window budget ``legit_budget tr P_OP``.
    evaluations : int
        Thresholds evaluated (one grid pass each).
    grid : int
        Log-odds grid cells.
    timings : dict
        Seconds per step.
    notes : tuple of str
    decoys : int or None
        With ``noise = "decoy"``: the designed ``K``; ``mu = K / (K + 1)``, the
        search runs over whole decoy counts only (docs/theory.md §5.4).
    """

    mu: float
    h: float
    transient: TransientExpectation
    separate: TransientExpectation
    binding: str
    h_binding: str
    feasible_mu: tuple[float, float]
    h_max: float
    pfa_target: float
    confidence: float
    pfa_sampled: float
    pfa_upper: float
    paths: int
    seed: int
    budget: float
    evaluations: int
    grid: int
    timings: dict = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    decoys: int | None = None

    @property
    def gain(self) -> float:
        """Objective of the joint design minus that of the separate one (``>= 0``)."""
        return self.transient.objective - self.separate.objective

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields; ``transient`` and ``separate`` are the window metrics."""
        out: dict[str, Any] = {}
        for name in self.__dataclass_fields__:
            value = getattr(self, name)
            if isinstance(value, TransientExpectation):
                value = {**value.metrics(), "objective": value.objective,
                         "grid_error": value.grid_error}
            elif isinstance(value, tuple):
                value = list(value)
            out[name] = value
        out["gain"] = self.gain
        return out

    def __str__(self) -> str:
        return (f"TransientDesign(mu={self.mu:.6g}, h={self.h:.4g}: objective "
                f"{self.transient.objective:.5g} vs separate (mu={self.separate.mu:.4g}, "
                f"h={self.separate.h:.4g}) {self.separate.objective:.5g}; binding "
                f"{self.binding})")


class _Problem:
    """Exact window metrics of one spec as functions of ``(mu, h)``."""

    def __init__(self, ss: SteadyState, channel: ChannelSpec, detector: DetectorSpec,
                 window: int, grid: int, bar: TransientProgress | None = None):
        self.ss, self.detector, self.window, self.grid = ss, detector, window, grid
        self.bar = bar
        self.gamma, self.gamma_bar = channel.gamma, channel.gamma_bar
        self.gamma_e = channel.gamma_e
        self.steps = detector.attack_time + window
        self.evaluations = 0

    def metrics(self, h: float) -> WindowMetrics:
        """``mu -> window metrics`` at threshold ``h`` (one grid pass)."""
        self.evaluations += 1
        if self.bar is not None:  # the pass before this one is done
            self.bar.advance(10 if self.evaluations > 1 else 0, "scan of h" if
                             self.evaluations <= SCANNED else "refining h")
        stream = alarm_stream(self.ss, gamma=self.gamma, gamma_bar=self.gamma_bar,
                              kappa=self.detector.kappa, h=h,
                              attack_time=self.detector.attack_time, steps=self.steps,
                              grid=self.grid)
        return WindowMetrics(stream, self.ss, gamma_e=self.gamma_e, window=self.window)

    def expectation(self, mu: float, h: float) -> TransientExpectation:
        return transient_expectation(
            self.ss, gamma=self.gamma, gamma_bar=self.gamma_bar, gamma_e=self.gamma_e, mu=mu,
            kappa=self.detector.kappa, h=h, attack_time=self.detector.attack_time,
            steps=self.steps, window=self.window, grid=self.grid, error_estimate=True)


def _inner(metrics: WindowMetrics, lo: float, hi: float, budget: float
           ) -> tuple[float, float, str] | None:
    """Best ``mu`` at one ``h``: ``(mu, objective, binding)``, or ``None`` if the budget fails.

    The objective is concave and the user's window mean increasing in ``mu``, so the
    objective restricted to the budget (``-inf`` beyond it) is unimodal on ``[lo, hi]``:
    its maximiser stays between the neighbours of the best of :data:`MU_POINTS` points, and
    each round shrinks the bracket by ``(MU_POINTS - 1) / 2``.  The answer is the best
    evaluated point of the last round, so it meets the budget exactly.
    """
    a, b = lo, hi
    while True:
        mus = np.linspace(a, b, MU_POINTS)
        m = metrics(mus)
        ok = m["user_window_mean"] <= budget
        if not ok[0] and a == lo:
            return None  # even the smallest feasible mu breaks the window budget
        value = np.where(ok, m["objective"], -np.inf)
        i = int(np.argmax(value))
        if b - a <= MU_BRACKET_TOL:
            break
        a, b = float(mus[max(i - 1, 0)]), float(mus[min(i + 1, MU_POINTS - 1)])
    mu = float(mus[i])
    if i + 1 < MU_POINTS and not ok[i + 1]:
        binding = "window budget"
    elif mu in (lo, hi):
        binding = "steady interval"
    else:
        binding = "none"
    return mu, float(value[i]), binding


def _golden(value: Callable[[float], float], a: float, b: float) -> tuple[float, float]:
    """Golden-section maximum of ``value`` on ``[a, b]`` (log ``h``), with the best point seen."""
    r = (math.sqrt(5.0) - 1.0) / 2.0
    c, d = b - r * (b - a), a + r * (b - a)
    fc, fd = value(c), value(d)
    best = max((fc, c), (fd, d))
    for _ in range(H_REFINE_STEPS):
        if fc >= fd:
            b, d, fd = d, c, fc
            c = b - r * (b - a)
            fc = value(c)
        else:
            a, c, fc = c, d, fd
            d = a + r * (b - a)
            fd = value(d)
        best = max(best, (fc, c), (fd, d))
    return best[1], best[0]


def _check_inputs(plant: PlantSpec, channel: ChannelSpec, detector: DetectorSpec | None
                  ) -> DetectorSpec:
    if not isinstance(plant, PlantSpec):
        raise SpecError("the transient design is for one plant ([plant]); got "
                        f"{type(plant).__name__}")
    channel.require_iid("the transient design")
    if any(isinstance(getattr(channel, k), Interval) for k in ("gamma", "gamma_bar",
                                                               "gamma_e")):
        raise SpecError("the transient design needs point channels (gamma, gamma_bar, "
                        "gamma_e numbers, not intervals)")
    if detector is None or detector.pfa is None:
        raise SpecError("the transient design chooses h jointly with mu and needs the "
                        "false-alarm target detector.pfa in [detector] (instead of detector.h)")
    return detector


def _inner_shares(metrics: WindowMetrics, shares: np.ndarray, budget: float
                  ) -> tuple[float, float, str] | None:
    """Best of the given shares ``mu`` at one ``h`` (whole decoy counts, docs/theory.md §5.4)."""
    m = metrics(shares)
    ok = m["user_window_mean"] <= budget
    if not ok.any():
        return None
    value = np.where(ok, m["objective"], -np.inf)
    i = int(np.argmax(value))
    binding = "window budget" if i + 1 < shares.size and not ok[i + 1] else (
        "steady interval" if i in (0, shares.size - 1) else "none")
    return float(shares[i]), float(value[i]), binding


def _scan(problem: _Problem, lo: float, hi: float, budget: float, h_max: float,
          shares: np.ndarray | None = None) -> tuple[float, float, str, float]:
    """Steps 1-2 of the module docstring: ``(mu, h, binding, best window user mean at lo)``."""
    results: dict[float, tuple[float, float, str] | None] = {}
    cheapest = [math.inf]  # smallest window user mean at mu_lo over the thresholds seen

    def value(log_h: float) -> float:
        metrics = problem.metrics(math.exp(log_h))
        results[log_h] = best = (_inner(metrics, lo, hi, budget) if shares is None
                                 else _inner_shares(metrics, shares, budget))
        if best is None:  # for the message: how far the budget is from feasible
            cheapest[0] = min(cheapest[0], float(metrics(np.array([lo]))["user_window_mean"][0]))
            return -math.inf
        return best[1]

    top = math.log(h_max)
    grid = top - np.arange(H_DECADES * H_POINTS_PER_DECADE + 1) * math.log(10.0) / \
        H_POINTS_PER_DECADE
    values = [value(float(x)) for x in grid]
    i = int(np.argmax(values))
    if values[i] == -math.inf:
        return math.nan, math.nan, "infeasible", cheapest[0]
    a, b = float(grid[min(i + 1, grid.size - 1)]), float(grid[max(i - 1, 0)])
    log_h, refined = _golden(value, a, b)
    if values[i] >= refined:  # keep the scanned point unless refinement improved it
        log_h = float(grid[i])
    mu, _, binding = present(results[log_h], "the inner result of a feasible threshold")
    return mu, math.exp(log_h), binding, cheapest[0]


def _h_binding(h: float, h_max: float) -> tuple[str, tuple[str, ...]]:
    floor = h_max * 10.0 ** -H_DECADES
    if h == h_max:
        return "false-alarm target", ()
    if h <= floor * (1.0 + 1e-12):
        return "scan floor", (
            f"h sits at the bottom of the scanned range (h_max x 1e-{H_DECADES}): the window "
            "objective E tr P^e - E tr P prefers the alarm after the window, because the "
            "encoding costs the user more than the eavesdropper there; the eavesdropper "
            "then reads true estimates for most of the window (exposed_steps, leakage)",)
    return "interior", ()


def design_transient(plant: PlantSpec, channel: ChannelSpec, design: DesignSpec, *,
                     detector: DetectorSpec | None, noise: object = "paper",
                     grid: int = TRANSIENT_GRID,
                     progress: Callable[[int, int, str], None] | None = None
                     ) -> TransientDesign:
    """Design ``(mu, h)`` jointly for the window through the attack (module docstring).

    Parameters
    ----------
    plant : PlantSpec
        One plant.
    channel : ChannelSpec
        Point channels ``gamma`` (before the attack), ``gamma_bar`` (under attack), ``gamma_e``.
    design : DesignSpec
        ``legit_budget`` (steady and window budget), ``eaves_margin``, ``window``.
    detector : DetectorSpec
        ``kappa``, ``attack_time``, ``pfa`` (the target), ``confidence``, ``paths``, ``seed``.
    noise : {"paper", "matched"} or (n, n) array_like
        Noise covariance choice.
    grid : int, optional
        Log-odds grid cells of the exact metrics.
    progress : callable, optional
        ``progress(done, total, part)``, ``total`` known from the first call: the
        threshold, each grid pass of the search and the final expectations weighted
        by their cost (:class:`~eavesguard.design.transient.cost.TransientProgress`).

    Returns
    -------
    TransientDesign

    Raises
    ------
    SpecError
        Bad input, or a window longer than the horizon after the attack.
    InfeasibleDesignError
        The steady constraints, the false-alarm target (too few paths) or the window
        budget cannot be met; the message says what would make it feasible.
    """
    detector = _check_inputs(plant, channel, detector)
    window = check_window(design.window, detector.attack_time, detector.horizon)
    check_transient_size(detector.horizon, plant.A.shape[0], grid)  # before the threshold
    t0 = time.perf_counter()
    bar = TransientProgress(progress, evaluations=SEARCHED, n=plant.A.shape[0],
                            steps=detector.attack_time + window, grid=grid,
                            paths=detector.paths, attack_time=detector.attack_time)
    bar.start()
    steady = design_mu(plant, channel, design, noise=noise)
    lo, hi = steady.feasible[0], min(steady.feasible[1], 1.0 - MU_UPPER_MARGIN)
    threshold = threshold_design(detector, gamma=channel.gamma, gamma_bar=channel.gamma_bar,
                                 pfa=detector.pfa, method=ThresholdMethod.SAMPLED)
    t1 = time.perf_counter()
    ss = steady_state(plant, noise)
    bar.advance(bar.threshold, "scan of h")
    problem = _Problem(ss, channel, detector, window, grid, bar)
    budget = design.legit_budget * ss.trace_P_open_loop
    shares = None
    if ss.noise == Noise.DECOY:  # whole decoy counts only: mu = K / (K + 1)
        k_lo, k_hi = decoy_range(lo, hi)
        ks = np.arange(k_lo, min(k_hi, k_lo + MAX_TRANSIENT_DECOYS) + 1)
        shares = ks / (ks + 1.0)
    mu, h, binding, cheapest = _scan(problem, lo, hi, budget, threshold.h, shares)
    if binding == "infeasible":
        need = cheapest / ss.trace_P_open_loop
        raise InfeasibleDesignError(
            f"the user's window budget legit_budget = {design.legit_budget:g} (window mean of "
            f"E tr P <= {budget:.6g}) cannot be met: even mu = {lo:.6g} (the smallest steady-"
            f"feasible mu) gives a window mean of {cheapest:.6g} = {need:.6g} tr P_OP at the "
            f"best threshold; raise design.legit_budget to at least {math.ceil(need * 1e6) / 1e6:g}"
            " or shorten design.window")
    h_binding, notes = _h_binding(h, threshold.h)
    decoys = None if shares is None else int(round(mu / (1.0 - mu)))
    t2 = time.perf_counter()
    bar.advance(bar.total - bar.expectations - bar.done, "final expectations")
    joint, separate = problem.expectation(mu, h), problem.expectation(steady.mu, threshold.h)
    curve = false_alarm_curve(np.array([h]), gamma=channel.gamma, gamma_bar=channel.gamma_bar,
                              kappa=detector.kappa, attack_time=detector.attack_time,
                              paths=detector.paths, seed=detector.seed,
                              confidence=detector.confidence)
    t3 = time.perf_counter()
    bar.finish()
    return TransientDesign(
        mu=mu, h=h, transient=joint, separate=separate, binding=binding, h_binding=h_binding,
        feasible_mu=(lo, hi), h_max=threshold.h,
        pfa_target=present(detector.pfa, "detector.pfa (checked by _check_inputs)"),
        confidence=detector.confidence, pfa_sampled=float(curve.pfa[0]),
        pfa_upper=float(present(curve.pfa_upper, "pfa_upper of a sampled curve")[0]),
        paths=detector.paths, seed=detector.seed,
        budget=budget, evaluations=problem.evaluations, grid=grid,
        timings={"steady_and_threshold_s": t1 - t0, "search_s": t2 - t1, "final_s": t3 - t2},
        notes=notes, decoys=decoys)
