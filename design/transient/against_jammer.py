"""Design ``(mu, h, detector)`` against the worst jammer (docs/theory.md §12.5).

The jammer picks the user's loss rate ``g`` from a grid ``G``; the design
maximises the worst case over ``g`` of the window objective of docs/theory.md
§9.6, ``V_g(mu, h) = eaves_window_mean - user_window_mean`` (the naive
eavesdropper of eq:esteavesdropper, with its loss ``gamma_e(g)``), subject to

* the user's window budget at every ``g``,
  ``max_g user_window_mean_g <= legit_budget tr P_OP``;
* the steady constraints (``mu`` in the feasible interval of
  :func:`eavesguard.design.mu.design.design_mu`);
* the false-alarm target ``detector.pfa``: the Shiryaev detector's threshold
  ``h <= h_max`` (the sampled design's threshold, as
  :mod:`eavesguard.design.transient.design`); the robust detectors at their
  exact thresholds for the target (:mod:`eavesguard.design.threshold.robust`).

The search:

1. *Inner, fixed detector and threshold.*  One grid pass per ``g`` serves every
   ``mu`` (the law of ``tau`` does not depend on ``mu``); each ``V_g`` is concave in
   ``mu``, so ``min_g V_g`` is concave, and the budget's left-hand side is increasing:
   the shrinking brackets of :data:`MU_POINTS` points find the optimum.
2. *Outer, the Shiryaev threshold.*  :data:`H_POINTS_PER_DECADE` log-spaced values per
   decade over :data:`H_DECADES` decades below ``h_max``, then golden-section
   refinement (:data:`H_REFINE_STEPS` steps) around the best.
3. *The detector.*  The best of the Shiryaev design and the robust detectors.

*Always-on encoding* (encoding from step 0, no detector) is evaluated the same
way, with its own best ``mu``: the limit for a jammer that may stay covert.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from eavesguard.design.mu.design import design_mu
from eavesguard.design.settings import MU_UPPER_MARGIN
from eavesguard.design.threshold.attack_loss import check_attack_losses
from eavesguard.design.threshold.design import threshold_design
from eavesguard.design.threshold.detectors import (
    DETECTOR_KINDS,
    DesignedDetector,
    design_detector,
    shiryaev_detector,
)
from eavesguard.design.transient.jammer import window_metrics_against_loss
from eavesguard.models.base.choices import ThresholdMethod
from eavesguard.models.base.errors import InfeasibleDesignError, SpecError
from eavesguard.models.expectations.steady import SteadyState, steady_state
from eavesguard.models.expectations.trajectory import sensor_covariances
from eavesguard.models.expectations.transient import AlarmStream, check_horizon
from eavesguard.models.expectations.transient_window import WindowMetrics, check_window
from eavesguard.models.system.channels import ChannelSpec, Interval
from eavesguard.models.system.plant import PlantSpec
from eavesguard.models.system.spec import DesignSpec, DetectorSpec

__all__ = ["JammerCandidate", "AgainstJammerDesign", "design_against_jammer",
           "always_on_stream", "worst_case_inner", "H_DECADES", "H_POINTS_PER_DECADE",
           "H_REFINE_STEPS", "MU_POINTS"]

#: Decades of the Shiryaev threshold scanned below ``h_max``.
H_DECADES = 3
#: Scanned thresholds per decade (log-spaced).
H_POINTS_PER_DECADE = 3
#: Golden-section steps in log ``h`` around the best scanned threshold.
H_REFINE_STEPS = 6
#: Points of each bracket of the inner search in ``mu``.
MU_POINTS = 65
#: Width at which the inner brackets in ``mu`` stop.
MU_BRACKET_TOL = 1e-7


@dataclass(frozen=True)
class JammerCandidate:
    """One ``(detector, threshold)`` with its best ``mu`` against the worst ``g``.

    Attributes
    ----------
    label : str
        ``"shiryaev (gamma_bar = 0.5)"``, ``"mixture on [0.3, 0.5]"``, ``"always-on"``.
    kind : {"shiryaev", "mixture", "glr", "always-on"}
    threshold_name, threshold : str, float or None
    mu : float or None
        The best ``mu`` (``None``: the budget fails at every ``mu``).
    worst_objective : float
        ``min_g V_g(mu)`` (``-inf`` when infeasible).
    worst_loss : float or None
        The ``g`` attaining it.
    objective, leakage, exposed_steps, user_window_mean, false_alarm_cost : (G,) ndarray
        Per ``g`` at ``mu``.
    false_alarm_probability : float
    """

    label: str
    kind: str
    threshold_name: str | None
    threshold: float | None
    mu: float | None
    worst_objective: float
    worst_loss: float | None
    objective: np.ndarray = field(repr=False)
    leakage: np.ndarray = field(repr=False)
    exposed_steps: np.ndarray = field(repr=False)
    user_window_mean: np.ndarray = field(repr=False)
    false_alarm_cost: np.ndarray = field(repr=False)
    false_alarm_probability: float = math.nan

    @property
    def feasible(self) -> bool:
        """Whether some ``mu`` meets the window budget at every ``g``."""
        return self.mu is not None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        out: dict[str, Any] = {}
        for name in self.__dataclass_fields__:
            v = getattr(self, name)
            out[name] = v.tolist() if isinstance(v, np.ndarray) else v
        if not math.isfinite(self.worst_objective):
            out["worst_objective"] = None
        return out


@dataclass(frozen=True)
class AgainstJammerDesign:
    """The design against the worst jammer and what it was chosen from.

    Attributes
    ----------
    best : JammerCandidate
        The detector, threshold and ``mu`` of largest worst-case objective.
    candidates : tuple of JammerCandidate
        The best of each detector kind (the Shiryaev one at its best scanned threshold).
    always_on : JammerCandidate
        Encoding from step 0, no detector, its own best ``mu``.
    losses, gamma_e : (G,) ndarray
        The jammer's rates and the eavesdropper's loss at each.
    budget : float
        ``legit_budget tr P_OP`` (window mean, every ``g``).
    feasible_mu : (float, float)
    h_max : float
        Largest Shiryaev threshold meeting the false-alarm target (sampled).
    scanned_h : (H,) ndarray
        The Shiryaev thresholds evaluated, in order (scan, then refinement).
    scanned_objective : (H,) ndarray
        The worst-case objective at each.
    pfa_target : float
    window : int
    evaluations : int
        Grid passes (one per threshold and ``g``).
    eavesdropper : str
    timings : dict
    notes : tuple of str
    """

    best: JammerCandidate
    candidates: tuple[JammerCandidate, ...]
    always_on: JammerCandidate
    losses: np.ndarray
    gamma_e: np.ndarray
    budget: float
    feasible_mu: tuple[float, float]
    h_max: float
    scanned_h: np.ndarray
    scanned_objective: np.ndarray
    pfa_target: float
    window: int
    evaluations: int
    eavesdropper: str = "naive (eq:esteavesdropper, trusts every packet)"
    timings: dict = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    @property
    def gain_over_always_on(self) -> float:
        """Worst-case objective of the design minus that of the always-on encoding."""
        return self.best.worst_objective - self.always_on.worst_objective

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        out: dict[str, Any] = {}
        for name in self.__dataclass_fields__:
            v = getattr(self, name)
            if isinstance(v, JammerCandidate):
                v = v.to_dict()
            elif isinstance(v, tuple):
                v = [c.to_dict() if isinstance(c, JammerCandidate) else c for c in v]
            elif isinstance(v, np.ndarray):
                v = v.tolist()
            out[name] = v
        out["gain_over_always_on"] = self.gain_over_always_on
        return out

    def __str__(self) -> str:
        b, a = self.best, self.always_on
        return (f"AgainstJammerDesign({b.label}, {b.threshold_name} = {b.threshold:.4g}, "
                f"mu = {b.mu:.6g}: worst objective {b.worst_objective:.5g} at g = "
                f"{b.worst_loss:.4g}; always-on {a.worst_objective:.5g})")


def worst_case_inner(metrics: list[WindowMetrics], lo: float, hi: float, budget: float
                     ) -> tuple[float, float] | None:
    """Best ``mu`` of ``min_g V_g`` under ``max_g user_g <= budget``: ``(mu, value)`` or ``None``.

    ``min_g V_g`` is concave and ``max_g user_g`` increasing in ``mu`` (module
    docstring), so the objective restricted to the budget is unimodal on ``[lo, hi]``
    and its maximiser stays between the neighbours of the best of :data:`MU_POINTS`
    points; the answer is the best evaluated point of the last round.
    """
    a, b = lo, hi
    while True:
        mus = np.linspace(a, b, MU_POINTS)
        per_g = [m(mus) for m in metrics]
        worst = np.min([p["objective"] for p in per_g], axis=0)
        user = np.max([p["user_window_mean"] for p in per_g], axis=0)
        ok = user <= budget
        if not ok[0] and a == lo:
            return None
        value = np.where(ok, worst, -np.inf)
        i = int(np.argmax(value))
        if b - a <= MU_BRACKET_TOL:
            return float(mus[i]), float(value[i])
        a, b = float(mus[max(i - 1, 0)]), float(mus[min(i + 1, MU_POINTS - 1)])


def always_on_stream(ss: SteadyState, *, gamma: float, attack_loss: float, attack_time: int,
                     steps: int) -> AlarmStream:
    """The alarm stream of an encoding on from step 0: ``tau = 0`` on every path.

    The encoding is on from ``tau + 1 = 1`` (docs/theory.md §9.1): the user's
    ``k = 0`` covariance is that of the loop without encoding, every later step
    follows the post-alarm recursion.
    """
    attack, steps = check_horizon(attack_time, steps)
    Pi, Ps = sensor_covariances(ss, steps)
    q = np.where(np.arange(steps) < attack, 1.0 - gamma, 1.0 - attack_loss)
    n = Pi.shape[1]
    pmf = np.zeros(steps)
    pmf[0] = 1.0
    alarm_mom = np.zeros((steps, n, n))
    alarm_mom[0] = q[0] * Ps[0] + (1.0 - q[0]) * Pi[0]     # k = 0: no encoding yet
    return AlarmStream(alarm_pmf=pmf, survival=np.zeros(steps), alarm_moment=alarm_mom,
                       surviving_moment=np.zeros((steps, n, n)), received=q, state_cov=Pi,
                       sensor_cov=Ps, attack_time=attack, steps=steps, grid=0, h=math.nan,
                       kappa=math.nan, gamma=gamma, gamma_bar=attack_loss)


def _candidate(label: str, kind: str, threshold_name: str | None, threshold: float | None,
               metrics: list[WindowMetrics], losses: np.ndarray, lo: float, hi: float,
               budget: float) -> JammerCandidate:
    best = worst_case_inner(metrics, lo, hi, budget)
    fa = metrics[0].false_alarm
    if best is None:
        empty = np.full(losses.size, math.nan)
        return JammerCandidate(label, kind, threshold_name, threshold, None, -math.inf, None,
                               empty, empty, empty, empty, empty, fa)
    mu, value = best
    per_g = [m(np.array([mu])) for m in metrics]
    col = {k: np.array([float(p[k][0]) for p in per_g])
           for k in ("objective", "leakage", "exposed_steps", "user_window_mean",
                     "false_alarm_cost")}
    worst = float(losses[int(np.argmin(col["objective"]))])
    return JammerCandidate(label, kind, threshold_name, threshold, mu, value, worst,
                           col["objective"], col["leakage"], col["exposed_steps"],
                           col["user_window_mean"], col["false_alarm_cost"], fa)


def _golden(value: Any, a: float, b: float) -> None:
    """Golden-section search of ``value`` on ``[a, b]`` (log ``h``); results kept by ``value``."""
    r = (math.sqrt(5.0) - 1.0) / 2.0
    c, d = b - r * (b - a), a + r * (b - a)
    fc, fd = value(c), value(d)
    for _ in range(H_REFINE_STEPS):
        if fc >= fd:
            b, d, fd = d, c, fc
            c = b - r * (b - a)
            fc = value(c)
        else:
            a, c, fc = c, d, fd
            d = a + r * (b - a)
            fd = value(d)


def design_against_jammer(plant: PlantSpec, channel: ChannelSpec, design: DesignSpec, *,
                          detector: DetectorSpec, losses: np.ndarray,
                          detectors: tuple[str, ...] = DETECTOR_KINDS, noise: object = "paper",
                          grid: int | None = None) -> AgainstJammerDesign:
    """``(mu, h, detector)`` maximising the worst-case window objective over ``g`` (module doc).

    Parameters
    ----------
    plant : PlantSpec
        One plant.
    channel : ChannelSpec
        i.i.d. channels: ``gamma``, ``gamma_bar`` (the Shiryaev design point; an interval's
        midpoint, and the robust detectors' grid), ``gamma_e`` and ``gamma_e(g)``.
    design : DesignSpec
        ``legit_budget``, ``eaves_margin``, ``window``.
    detector : DetectorSpec
        ``kappa``, ``attack_time``, ``horizon``, ``pfa`` (the target), sampled-design paths.
    losses : (G,) array_like
        The jammer's rates, each in ``(gamma, 1)``.
    detectors : tuple of str
        Which detector kinds to consider.
    noise : {"paper", "matched"} or array
    grid : int, optional
        Log-odds grid cells of the Shiryaev detector's transient (default 2048).

    Returns
    -------
    AgainstJammerDesign

    Raises
    ------
    SpecError
        Bad input, no ``detector.pfa``, bursty channels.
    InfeasibleDesignError
        No candidate meets the window budget at every ``g``.
    """
    t0 = time.perf_counter()
    channel.require_iid("the design against the worst jammer")
    if not isinstance(plant, PlantSpec):
        raise SpecError("the design against the worst jammer is for one plant ([plant])")
    if detector is None or detector.pfa is None:
        raise SpecError("the design against the worst jammer needs the false-alarm target "
                        "detector.pfa in [detector]")
    for k in detectors:
        if k not in DETECTOR_KINDS:
            raise SpecError(f"detector must be one of {', '.join(DETECTOR_KINDS)}; got {k!r}")
    gamma = channel.gamma.nominal if isinstance(channel.gamma, Interval) else channel.gamma
    losses = check_attack_losses(np.atleast_1d(np.asarray(losses, dtype=float)), gamma)
    window = check_window(design.window, detector.attack_time, detector.horizon)
    curve = channel.eaves_loss_curve()
    gamma_e = np.asarray(curve(losses), dtype=float)
    steady = design_mu(plant, channel, design, noise=noise)
    lo, hi = steady.feasible[0], min(steady.feasible[1], 1.0 - MU_UPPER_MARGIN)
    ss = steady_state(plant, noise)
    budget = design.legit_budget * ss.trace_P_open_loop
    kw = {"attack_time": detector.attack_time, "window": window}
    gb = channel.gamma_bar.nominal if isinstance(channel.gamma_bar, Interval) \
        else channel.gamma_bar
    threshold = threshold_design(detector, gamma=gamma, gamma_bar=gb, pfa=detector.pfa,
                                 method=ThresholdMethod.SAMPLED)
    h_max = threshold.h
    t1 = time.perf_counter()
    evaluations = [0]
    scanned: dict[float, JammerCandidate] = {}

    def shiryaev_value(log_h: float) -> float:
        if log_h not in scanned:
            h = math.exp(log_h)
            d = shiryaev_detector(gamma=gamma, gamma_bar=gb, kappa=detector.kappa, h=h)
            metrics = window_metrics_against_loss(ss, d, losses, gamma_e, grid=grid, **kw)
            evaluations[0] += losses.size
            scanned[log_h] = _candidate(d.label(), "shiryaev", "h", h, metrics, losses, lo, hi,
                                        budget)
        return scanned[log_h].worst_objective

    candidates = []
    if "shiryaev" in detectors:
        top = math.log(h_max)
        points = top - np.arange(H_DECADES * H_POINTS_PER_DECADE + 1) * math.log(10.0) / \
            H_POINTS_PER_DECADE
        values = [shiryaev_value(float(x)) for x in points]
        i = int(np.argmax(values))
        if values[i] > -math.inf:
            a, b = float(points[min(i + 1, points.size - 1)]), float(points[max(i - 1, 0)])
            _golden(shiryaev_value, a, b)
        candidates.append(max(scanned.values(), key=lambda c: c.worst_objective))
    t2 = time.perf_counter()
    notes = [f"gamma_e(g): {curve.source}",
             f"shiryaev threshold scanned below h_max = {h_max:.4g} (sampled design for pfa "
             f"= {detector.pfa:g}); robust detectors at their exact thresholds for it"]
    for kind in detectors:
        if kind == "shiryaev":
            continue
        d: DesignedDetector = design_detector(kind, detector, channel, losses)
        metrics = window_metrics_against_loss(ss, d, losses, gamma_e, **kw)
        evaluations[0] += losses.size
        candidates.append(_candidate(d.label(), kind, d.threshold_name, d.threshold, metrics,
                                     losses, lo, hi, budget))
        notes.extend(f"{kind}: {n}" for n in d.notes)
    t3 = time.perf_counter()
    on = [WindowMetrics(always_on_stream(ss, gamma=gamma, attack_loss=float(g),
                                         attack_time=detector.attack_time,
                                         steps=detector.attack_time + window), ss,
                        gamma_e=float(e), window=window) for g, e in zip(losses, gamma_e,
                                                                         strict=True)]
    always = _candidate("always-on (encoding from k = 0, no detector)", "always-on", None,
                        None, on, losses, lo, hi, budget)
    feasible = [c for c in candidates if c.feasible]
    if not feasible:
        raise InfeasibleDesignError(
            f"no detector and mu meet the window budget legit_budget = {design.legit_budget:g} "
            f"(E tr P window mean <= {budget:.6g}) at every jammer rate g in "
            f"[{losses.min():g}, {losses.max():g}]; raise design.legit_budget, shorten "
            "design.window or narrow --attack-loss")
    best = max(feasible, key=lambda c: c.worst_objective)
    order = sorted(scanned)
    return AgainstJammerDesign(
        best=best, candidates=tuple(candidates), always_on=always, losses=losses,
        gamma_e=gamma_e, budget=budget, feasible_mu=(lo, hi), h_max=h_max,
        scanned_h=np.exp(np.array(order)),
        scanned_objective=np.array([scanned[x].worst_objective for x in order]),
        pfa_target=detector.pfa, window=window, evaluations=evaluations[0],
        timings={"steady_and_threshold_s": t1 - t0, "shiryaev_scan_s": t2 - t1,
                 "robust_s": t3 - t2, "always_on_s": time.perf_counter() - t3},
        notes=tuple(notes))
