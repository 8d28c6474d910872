"""Design of the noise probability ``mu`` (eq:muchoice): nominal, robust, several plants.

``design_mu`` maximises ``J_e - J`` (or ``(J_e - J) / J``, fig:relperformance)
subject to the user budget ``J <= legit_budget tr P_OP``, the confidentiality
condition ``J_e >= (1 + eaves_margin) tr P_OP`` and ``0 <= mu < 1`` (docs/theory.md
§2, fact 3; the paper's Lemma 4 makes ``J < tr P_OP`` never active).

How (docs/theory.md §2, facts 1-5):

1. The feasible interval of ``mu`` is found in closed form: ``J_e`` is
   affine in ``mu``, ``J`` is increasing (bisection on the budget).
   For a ``gamma_e`` interval the lower end is the true worst-case
   threshold ``min {mu : min_g J_e(g, mu) >= level}`` (:mod:`design.mu.worst_case`).
2. The outer problem in ``mu`` is unimodal (:mod:`design.mu.outer`) and solved
   by bisection on the sign of the slope -- except for ``objective =
   "relative"`` with ``aggregate = "sum"`` over two or more plants, the
   only case that may be multimodal, which uses a dense grid (2049
   points) then bisection in the best bracket (:mod:`design.mu.outer`
   docstring) -- with the fast analytic traces (:mod:`design.mu.curves`); for a
   ``gamma_e`` interval the eavesdropper's term is the TRUE worst case
   ``min_g J_e(g, mu)`` (dense grid in ``g`` + Newton, exact; concave in ``mu``
   with supergradient ``J_e(g*, 1) - J_e(g*, 0)``).  The ``gamma_bar``
   interval's worst case is its upper end exactly (:mod:`design.lmi.problems`, vertex
   property; ``J`` increases with ``a`` and ``a`` with ``gamma_bar``).
3. At the optimum, every plant gets LMI certificates ``X >= E[P]`` and
   ``Y <= E[P^e]`` valid on the whole channel intervals, checked with numpy
   against the analytic values (point channel) or the true worst case
   (interval channel); for a ``gamma_e`` interval the certificate is
   subdivided until it is within ``EAVES_CERT_RTOL = 1e-6`` of the true worst
   case (:mod:`design.lmi.pieces`), and the thresholds it proves are
   reported beside the true ones (:mod:`design.mu.certify`).

With ``outer="lmi"`` (point channels, unimodal objectives) steps 1-2 run
on LMI values instead (:class:`design.mu.outer.LmiPlant`): every outer step
re-solves the DPP LMIs written once per plant (``J`` from the X LMI, ``J_e`` from the Y
LMI, slopes from their duals; the lower end from the joint ``(Y, mu)`` SDP)
and :func:`design.mu.outer.secant_bracket` brackets the optimum to
``LMI_MU_TOL``; ``MuDesign.lmi_counts`` proves that nothing is recompiled.
The default stays ``"analytic"``: both meet the 5x goal against the 10^4-point
grid search, but the analytic search is several times faster still, more
accurate (bracket 1e-11 vs 1e-7) and covers interval channels and the
multimodal case, and its end point is certified by the same LMIs
(benchmarks/design.md).

``design_mu_grid`` (:mod:`design.mu.grid`, re-exported here) runs steps 1-2
analytically for a whole grid of point channels at once, for robustness studies.
"""

from __future__ import annotations

import dataclasses
import importlib
import math
import time
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from eavesguard.design.mu.certify import certified_threshold, plant_designs, shared_worst_case
from eavesguard.design.mu.curves import EavesLine, PlantCurves
from eavesguard.design.mu.grid import design_mu_grid
from eavesguard.design.mu.outer import (
    LmiPlant,
    aggregate,
    bisect_supergradient,
    grid_then_bisect,
    is_unimodal,
    objective_and_slope,
    secant_bracket,
    verification_grid,
)
from eavesguard.design.mu.plants import DesignPlant
from eavesguard.design.mu.results import MuDesign, PlantDesign
from eavesguard.design.mu.whole_decoys import best_decoy_count
from eavesguard.design.mu.worst_case import EavesWorstCase
from eavesguard.design.settings import (
    LMI_MU_TOL,
    MU_TOL,
    MU_UPPER_MARGIN,
    MULTIMODAL_POINTS,
    VERIFY_POINTS,
)
from eavesguard.models.base.choices import (
    Aggregate,
    Binding,
    ChannelModel,
    Noise,
    Objective,
    Outer,
)
from eavesguard.models.base.errors import InfeasibleDesignError, SpecError, SpecTypeError
from eavesguard.models.base.validation import as_choice, present
from eavesguard.models.expectations.analysis import admissible_interval
from eavesguard.models.expectations.steady import (
    SteadyState,
    steady_state,
)
from eavesguard.models.system.channels import ChannelSpec, Interval
from eavesguard.models.system.encoding import decoy_mu
from eavesguard.models.system.plant import PlantSpec
from eavesguard.models.system.spec import DesignSpec, DetectorSpec

if TYPE_CHECKING:  # imported on use (a detector is optional)
    from eavesguard.design.threshold.design import ThresholdDesign

__all__ = ["design_mu", "design_mu_grid", "certify_mu"]


#: The default design (a frozen dataclass, safe to share).
DEFAULT_DESIGN = DesignSpec()


class _Plant:
    """Per-plant state of one design: analytic curves, true worst case, feasible interval.

    A :class:`design.mu.plants.AnalyticPlant` (so a :class:`~design.mu.plants.DesignPlant`).
    """

    def __init__(self, ss: SteadyState, channel: ChannelSpec, design: DesignSpec,
                 solver_options: dict | None):
        self.ss = ss
        self.name = ss.plant.name
        self.tr = ss.trace_P_open_loop
        self.curves = PlantCurves(ss)
        gb, ge = channel.interval("gamma_bar"), channel.interval("gamma_e")
        self.gb_vertices: tuple[float, ...] = (gb.lo, gb.hi) if gb.lo < gb.hi else (gb.lo,)
        self.ge_vertices: tuple[float, ...] = (ge.lo, ge.hi) if ge.lo < ge.hi else (ge.lo,)
        self.gb_worst = gb.hi  # J increases with gamma_bar (design.lmi docstring)
        self.robust_e = len(self.ge_vertices) == 2
        self.opts = solver_options
        self.design = design
        self.target_e = (1.0 + design.eaves_margin) * self.tr
        # [design] legit_max, when given, is the budget (tr E[P] <= legit_max, §13), as a
        # fraction of tr P_OP at most 1 (Lemma 4: J < tr P_OP for every mu < 1)
        self.budget = (design.legit_budget if design.legit_max is None
                       else min(design.legit_max / self.tr, 1.0))
        self.target_j = self.budget * self.tr
        if self.robust_e:  # the true worst case over the interval (design.worst_case)
            self.worst = EavesWorstCase(ss, ge.lo, ge.hi)
            self.J_e_at_one = float(self.worst.minimum(1.0)[0])
        else:
            self.line = EavesLine(ss, self.ge_vertices[0])
            self.J_e_at_one = float(self.line.value(1.0))
        self.J_at_zero = float(self.curves.J(self.gb_worst, 0.0)[0])

    def eaves(self, mu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``J_e`` (its true worst case over a ``gamma_e`` interval) and slope at each ``mu``."""
        if not self.robust_e:
            return self.line.value(mu), np.broadcast_to(self.line.slope, np.shape(mu))
        vals, slopes, _ = self.worst.minimum(mu)
        return vals, slopes

    def min_mu_for(self, level: float) -> float:
        """Smallest ``mu`` with ``J_e >= level`` (at the worst ``gamma_e`` of an interval)."""
        if not self.robust_e:
            return max(float(self.line.mu_at(level)), 0.0)
        return self.worst.threshold(level)[0]

    def check(self) -> None:
        """Raise when a constraint alone is infeasible (from ``J(0)`` and ``J_e(1)``)."""
        where = (f" at the worst gamma_e = {float(self.worst.minimum(1.0)[2]):.6g} of "
                 f"[{self.ge_vertices[0]:g}, {self.ge_vertices[-1]:g}]" if self.robust_e else "")
        if self.J_e_at_one < self.target_e:
            r = self.J_e_at_one / self.tr
            raise InfeasibleDesignError(
                f"eaves_margin {self.target_e / self.tr - 1:g} cannot be met for plant "
                f"'{self.name}': even mu = 1 gives J_e/tr P_OP = {r:.6g}{where}, below "
                f"1 + eaves_margin = {self.target_e / self.tr:g}; lower eaves_margin to at most "
                f"{_rounded(r - 1, up=False):g}")
        if self.J_at_zero > self.target_j:
            r = self.J_at_zero / self.tr
            raise InfeasibleDesignError(
                f"legit_budget {self.target_j / self.tr:g} is below J(0)/tr P_OP = {r:.6g} for "
                f"plant '{self.name}' (the user's error under attack with no noise at all, "
                f"gamma_bar = {self.gb_worst:g}); raise the budget to at least "
                f"{_rounded(r, up=True):g}")

    def interval(self) -> tuple[float, float]:
        """This plant's feasible ``[lo, hi]``; raises when a constraint alone is infeasible.

        :func:`models.expectations.analysis.admissible_interval` at the worst ``gamma_bar``;
        with a ``gamma_e`` interval the lower end is the true worst-case threshold
        instead (:mod:`design.mu.worst_case`).
        """
        self.check()
        iv = admissible_interval(self.ss, self.gb_worst, self.ge_vertices[0],
                                 legit_budget=self.budget,
                                 eaves_margin=self.design.eaves_margin)
        self.lo = self.min_mu_for(self.target_e) if self.robust_e else iv.lo
        self.mu_open_loop = (self.lo if self.target_e == self.tr else self.min_mu_for(self.tr))
        self.hi = iv.hi
        return self.lo, self.hi

    def objective(self, name: str, mu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """This plant's objective and slope at ``mu`` (worst ``gamma_bar``, certified ``J_e``)."""
        J, dJ = self.curves.J(self.gb_worst, mu)
        J_e, dJ_e = self.eaves(mu)
        return objective_and_slope(name, J, dJ, J_e, dJ_e)


def _as_plants(plants: PlantSpec | Sequence[PlantSpec]) -> tuple[PlantSpec, ...]:
    out = (plants,) if isinstance(plants, PlantSpec) else tuple(plants)
    if not out or not all(isinstance(p, PlantSpec) for p in out):
        raise SpecError(f"plants must be a PlantSpec or a non-empty sequence of them; got "
                        f"{plants!r:.80}")
    names = [p.name for p in out]
    if len(set(names)) != len(names):
        raise SpecError(f"plant names must be unique in a multi-plant design; got {names}")
    return out


def _infeasible_gap(plants: list[_Plant], design: DesignSpec, lo: float, hi: float) -> str:
    p_lo = max(plants, key=lambda p: p.lo)
    p_hi = min(plants, key=lambda p: p.hi)
    r = float(p_hi.curves.J(p_hi.gb_worst, lo)[0]) / p_hi.tr
    what = ("mu_open_loop" if design.eaves_margin == 0 and not p_lo.robust_e else "mu_lo")
    other = f" of plant '{p_lo.name}'" if p_lo is not p_hi else ""
    worst = ""
    if p_lo.robust_e:
        cert = certified_threshold(p_lo, p_lo.target_e, lo)
        worst = (f" at the true worst gamma_e = {p_lo.worst.threshold(p_lo.target_e)[1]:.6g} "
                 f"of [{p_lo.ge_vertices[0]:g}, {p_lo.ge_vertices[1]:g}]")
        if not cert == lo:
            worst += f" (the LMI certificate reaches it from mu = {cert:.6g})"
    return (f"legit_budget {design.legit_budget:g} is below J({what})/tr P_OP = {r:.6g} for plant "
            f"'{p_hi.name}', where {what} = {lo:.6g} is the smallest mu meeting the "
            f"confidentiality constraint J_e >= (1 + eaves_margin) tr P_OP{other}{worst} "
            f"(eaves_margin = {design.eaves_margin:g}); lower eaves_margin or raise the budget "
            f"to at least {_rounded(r, up=True):g}")


def _rounded(x: float, *, up: bool, digits: int = 6) -> float:
    """``x`` to ``digits`` significant digits, rounded up or down (advice that stays true)."""
    if x == 0 or not math.isfinite(x):
        return x
    k = digits - 1 - math.floor(math.log10(abs(x)))
    step = 10.0 ** -k
    return (math.ceil(x / step) if up else math.floor(x / step)) * step


def certify_mu(plants: PlantSpec | Sequence[PlantSpec], channel: ChannelSpec, mu: float,
               design: DesignSpec = DEFAULT_DESIGN, *, noise: object = "paper",
               solver_options: dict | None = None) -> tuple[PlantDesign, ...]:
    """Certificates and true worst cases of a given ``mu`` (no optimisation).

    For each plant: the LMI bounds ``J_upper``, ``J_e_lower`` valid on the whole
    channel intervals, checked with numpy, and (interval channels) the true
    worst case by dense evaluation.  ``feasible`` is the plant's admissible
    interval, ``(nan, nan)`` when a constraint alone cannot be met.

    Parameters
    ----------
    plants, channel, design, noise, solver_options
        As :func:`design_mu`.
    mu : float
        Probability of sending noise, in ``[0, 1)``.

    Returns
    -------
    MuDesign
        With the certificates at the given ``mu`` (no optimisation).
    """
    plist = _as_plants(plants)
    m = float(mu)
    if not 0.0 <= m < 1.0:
        raise SpecError(f"mu must be in [0, 1); got {mu}")
    probs = [_Plant(steady_state(p, noise), channel, design, solver_options) for p in plist]
    for p in probs:
        try:
            p.interval()
        except InfeasibleDesignError:
            p.lo = p.hi = float("nan")
            p.mu_open_loop = p.min_mu_for(p.tr) if p.J_e_at_one >= p.tr else float("nan")
    return tuple(plant_designs(probs, m, design.objective))


def _threshold(detector: DetectorSpec | None, channel: ChannelSpec
               ) -> tuple[ThresholdDesign | None, list[str]]:
    if detector is None:
        return None, []
    if detector.pfa is None and detector.h is None:
        return None, ["detector threshold not designed: [detector] gives neither pfa (a "
                      "false-alarm target) nor h (a fixed threshold)"]
    from eavesguard.design.threshold.design import threshold_design

    def mid(v: Any) -> float:
        return v.nominal if isinstance(v, Interval) else float(v)
    return threshold_design(detector, gamma=mid(channel.gamma),
                            gamma_bar=mid(channel.gamma_bar)), []


#: Channel models with a design of their own: model -> (module, function), imported on use
#: (docs/architecture.md). The i.i.d. design is :func:`design_mu` itself.
OTHER_CHANNEL_MODELS: dict[ChannelModel, tuple[str, str]] = {
    ChannelModel.GILBERT_ELLIOTT: ("eavesguard.design.mu.gilbert_elliott", "design_mu_markov"),
}


def _channel_designer(model: ChannelModel) -> Callable[..., Any]:
    """The design function of a registered channel model."""
    module, name = OTHER_CHANNEL_MODELS[model]
    return getattr(importlib.import_module(module), name)


def design_mu(plants: PlantSpec | Sequence[PlantSpec], channel: ChannelSpec,
              design: DesignSpec = DEFAULT_DESIGN, *, noise: object = "paper",
              detector: DetectorSpec | None = None,
              solver_options: dict | None = None, outer: str = Outer.ANALYTIC) -> MuDesign:
    """Design ``mu`` for one or several plants, point or interval channels (module docstring).

    Parameters
    ----------
    plants : PlantSpec or sequence of PlantSpec
        One plant or a family sharing one ``mu``; each keeps its own matched
        Kalman filter and its own constraints.
    channel : ChannelSpec
        ``gamma_bar`` (user's dropout probability under attack) and
        ``gamma_e`` (eavesdropper's dropout probability) may be intervals;
        ``gamma`` (before the attack) only matters for the threshold design.
    design : DesignSpec
        ``legit_budget``, ``eaves_margin``, ``objective``, ``aggregate``.
        ``objective = "relative"`` with ``aggregate = "sum"`` and two or more
        plants is the one case searched on a dense grid of ``mu`` (2049
        points) before bisection; all others
        bisect only (``MuDesign.method`` says which ran).
    noise : {"paper", "matched"} or (n, n) array_like
        Noise covariance choice (:func:`models.system.encoding.noise_covariance`).
    detector : DetectorSpec, optional
        With a ``pfa`` target (or an ``h``), the threshold ``h`` is designed
        too (``design.threshold``) at the nominal ``gamma`` and ``gamma_bar``.
    solver_options : dict, optional
        Extra Clarabel options for every LMI.
    outer : {"analytic", "lmi"}
        The outer search in ``mu``.  ``"analytic"`` (default): bisection on
        the slope sign with the fast analytic traces (module docstring, step
        2), then the LMI certificates.  ``"lmi"`` (point channels only,
        unimodal objectives): the feasible interval and every outer step come
        from DPP re-solves of the LMIs written once per plant
        (:class:`design.mu.outer.LmiPlant`: ``J`` from the X LMI, ``J_e`` from
        the Y LMI, slopes from their duals, the lower end from the joint
        ``(Y, mu)`` SDP), bracketed by
        :func:`design.mu.outer.secant_bracket` to ``LMI_MU_TOL``; the counts of
        re-solves and compilations are in ``lmi_counts``.  It is several times
        slower than ``"analytic"`` (benchmarks/design.md), hence not the default.

    Returns
    -------
    MuDesign

    Raises
    ------
    InfeasibleDesignError
        Naming the constraint that cannot be met and by how much.
    SolverFailure
        If an LMI solve fails (status and solver named).
    """
    t_start = time.perf_counter()
    plist = _as_plants(plants)
    if isinstance(channel, ChannelSpec) and channel.model in OTHER_CHANNEL_MODELS:
        designer = _channel_designer(channel.model)  # docs/theory.md §10.4
        return designer(plist, channel, design, noise=noise, detector=detector,
                        solver_options=solver_options)
    _check_design_inputs(plist, channel, design, outer)
    from eavesguard.design.lmi.problems import solve_counts

    counts = [dict(solve_counts())]
    timings: dict[str, float] = {}
    t = time.perf_counter()
    states = [steady_state(p, noise) for p in plist]
    timings["steady_state"] = time.perf_counter() - t
    t = time.perf_counter()
    probs = [_Plant(ss, channel, design, solver_options) for ss in states]
    lmis = [LmiPlant(p) for p in probs] if outer == Outer.LMI else None
    lo, hi = _feasible_interval(probs, lmis, design)
    timings["feasible_interval"] = time.perf_counter() - t
    t = time.perf_counter()
    counts.append(dict(solve_counts()))
    search = _outer_search(probs, lmis, design, lo, hi)
    decoys = None
    if states[0].noise == Noise.DECOY:  # whole decoy counts only (docs/theory.md §5.4)
        search, decoys = _decoy_search(probs, design, search, lo, hi)
    counts.append(dict(solve_counts()))
    timings["outer"] = time.perf_counter() - t
    t = time.perf_counter()
    designs = plant_designs(probs, search.mu, design.objective)
    timings["certificate"] = time.perf_counter() - t
    t = time.perf_counter()
    threshold, notes = _threshold(detector, channel)
    timings["threshold"] = time.perf_counter() - t
    counts.append(dict(solve_counts()))
    lmi_counts = _lmi_counts(counts, search.evaluations)
    notes += _design_notes(design, search, designs, lmi_counts, outer)
    timings["total"] = time.perf_counter() - t_start
    result = _assemble(probs, designs, search, design, channel, states[0].noise, outer,
                       threshold=threshold, notes=notes, timings=timings,
                       lmi_counts=lmi_counts, feasible=(lo, hi))
    return result if decoys is None else dataclasses.replace(result, decoys=decoys)


def _decoy_search(probs: list[_Plant], design: DesignSpec, search: _Search, lo: float,
                  hi: float) -> tuple[_Search, int]:
    """The whole decoy count nearest the continuous optimum that is best (docs/theory.md §5.4)."""
    name, how = design.objective, design.aggregate

    def value(mu: np.ndarray) -> np.ndarray:
        vs = np.vstack([p.objective(name, np.atleast_1d(mu))[0] for p in probs])
        return vs.sum(axis=0) if how == Aggregate.SUM else vs.min(axis=0)

    K = best_decoy_count(value, search.mu, lo, hi,
                         unimodal=is_unimodal(name, how, len(probs)))
    mu = decoy_mu(K)
    binding = search.binding if mu in (lo, hi) else Binding.NONE
    return dataclasses.replace(
        search, mu=mu, binding=binding,
        method=search.method + f"; then the best whole decoy count K = {K} (mu = K/(K+1)) "
        f"beside the continuous optimum {search.mu:.6g}"), K


def _check_design_inputs(plist: tuple[PlantSpec, ...], channel: ChannelSpec,
                         design: DesignSpec, outer: str) -> None:
    """Step 0 of :func:`design_mu`: the argument types and the ``outer`` choice."""
    if not isinstance(channel, ChannelSpec):
        raise SpecTypeError(f"channel must be a ChannelSpec; got {type(channel).__name__}")
    if not isinstance(design, DesignSpec):
        raise SpecTypeError(f"design must be a DesignSpec; got {type(design).__name__}")
    outer = as_choice(outer, "outer", Outer)
    if outer == Outer.LMI and any(isinstance(getattr(channel, k), Interval)
                                  for k in ("gamma_bar", "gamma_e")):
        raise SpecError("outer='lmi' is the nominal search and needs point values of "
                        "gamma_bar and gamma_e; got an interval channel (robust designs "
                        "already re-solve the J_e LMI at every step): use outer='analytic'")
    if outer == Outer.LMI and not is_unimodal(design.objective, design.aggregate, len(plist)):
        raise SpecError("outer='lmi' needs a unimodal objective; objective 'relative' with "
                        "aggregate 'sum' over several plants may be multimodal: use "
                        "outer='analytic' (dense grid then bisection)")


def _feasible_interval(probs: list[_Plant], lmis: list[LmiPlant] | None,
                       design: DesignSpec) -> tuple[float, float]:
    """Step 1: the shared feasible interval of ``mu`` (raises when it is empty)."""
    for k, p in enumerate(probs):
        plant: DesignPlant = lmis[k] if lmis else p  # LMI values, or the analytic ones
        plant.interval()
    lo, hi = max(p.lo for p in probs), min(p.hi for p in probs)
    if lo > hi:
        raise InfeasibleDesignError(_infeasible_gap(probs, design, lo, hi))
    return lo, hi


@dataclasses.dataclass(frozen=True)
class _Search:
    """What the outer search in ``mu`` found (step 2 of :func:`design_mu`)."""

    mu: float
    binding: str
    iterations: int
    evaluations: int
    method: str
    verification: dict


def _outer_search(probs: list[_Plant], lmis: list[LmiPlant] | None, design: DesignSpec,
                  lo: float, hi: float) -> _Search:
    """Step 2: maximise the aggregated objective over ``[lo, hi]`` (module docstring)."""
    name, how = design.objective, design.aggregate
    robust_e = any(p.robust_e for p in probs)

    def per_plant(mu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        vs, ss_ = zip(*(p.objective(name, mu) for p in probs), strict=True)
        return np.vstack(vs), np.vstack(ss_)

    def value(mu: np.ndarray) -> np.ndarray:
        return aggregate(*per_plant(np.atleast_1d(mu)), how)[0]

    def slope(mu: np.ndarray) -> np.ndarray:
        return aggregate(*per_plant(np.atleast_1d(mu)), how)[1]

    def lmi_slope(mu: float) -> float:
        plants = present(lmis, "the LMI plants of the LMI outer search")
        vs, ss_ = zip(*(lp.objective(name, mu) for lp in plants), strict=True)
        return float(aggregate(np.array(vs)[:, None], np.array(ss_)[:, None], how)[1][0])

    evals = 0
    if lmis:
        mu, binding, iters, evals = secant_bracket(lmi_slope, lo, hi, tol=LMI_MU_TOL)
        method = ("LMI outer search: regula falsi (Illinois) on the slope sign from the LMI "
                  "optimal values and dual slopes, DPP re-solves")
    elif is_unimodal(name, how, len(probs)):
        mu_a, bind_a, iters = bisect_supergradient(slope, np.array([lo]), np.array([hi]),
                                                   tol=MU_TOL)
        mu, binding = float(mu_a[0]), str(bind_a[0])
        shape = "concave" if name == Objective.DIFFERENCE else "pseudo-concave"
        method = f"bisection on the slope sign (unimodal objective: {shape}; no grid)"
    else:
        points = MULTIMODAL_POINTS
        mu, binding, iters = grid_then_bisect(value, slope, lo, hi, points=points, tol=MU_TOL)
        method = (f"dense grid of {points} mu values, then bisection in the best bracket "
                  f"(objective 'relative' summed over {len(probs)} plants: a sum of "
                  "pseudo-concave functions may be multimodal)")
    if not lmis:
        method += (", analytic traces" + (", the true worst case of J_e over the gamma_e "
                                          "interval (dense grid + Newton)" if robust_e else ""))
    verification = verification_grid(value, lo, hi, mu, points=VERIFY_POINTS)
    return _Search(mu=mu, binding=binding, iterations=iters, evaluations=evals, method=method,
                   verification=verification)


def _lmi_counts(counts: list[dict[str, int]], evaluations: int) -> dict[str, int]:
    """LMI solves and compilations of the whole design and of its outer search."""
    c0, c1, c2, c3 = counts
    return {"solves": c3["solves"] - c0["solves"],
            "compilations": c3["compilations"] - c0["compilations"],
            "outer_solves": c2["solves"] - c1["solves"],
            "outer_compilations": c2["compilations"] - c1["compilations"],
            "outer_evaluations": evaluations}


def _design_notes(design: DesignSpec, search: _Search, designs: list[PlantDesign],
                  lmi_counts: dict[str, int], outer: str) -> list[str]:
    """Step 4: the notes a reader of the design needs (margins, certificates, LMI counts)."""
    notes = []
    if design.legit_budget >= 1.0 and search.binding == Binding.BUDGET:
        notes.append(f"legit_budget = 1: the upper end is mu = 1 - {MU_UPPER_MARGIN:g} (the "
                     "paper's strict mu < 1; Lemma 4: J < tr P_OP for every mu < 1)")
    if not all(d.certificate.valid for d in designs):
        notes.append("a certificate does not check out against its reference: see certificate")
    if outer == Outer.LMI:
        notes.append(f"LMI outer search: {search.evaluations} slope evaluations, "
                     f"{lmi_counts['outer_solves']} LMI re-solves and "
                     f"{lmi_counts['outer_compilations']} compilations in the outer search; "
                     f"{lmi_counts['solves']} LMI solves and {lmi_counts['compilations']} "
                     "compilations in the whole design (each problem is compiled once per "
                     "plant and thread, then only re-solved)")
    return notes


def _assemble(probs: list[_Plant], designs: list[PlantDesign], search: _Search,
              design: DesignSpec, channel: ChannelSpec, noise: str, outer: str, *,
              threshold: Any, notes: list[str], timings: dict[str, float],
              lmi_counts: dict[str, int], feasible: tuple[float, float]) -> MuDesign:
    """Step 5: the :class:`MuDesign` from the per-plant designs (critical plant first)."""
    how = design.aggregate
    robust = any(len(p.gb_vertices) == 2 or p.robust_e for p in probs)
    objs = np.array([d.objective for d in designs])
    total = float(objs.sum() if how == Aggregate.SUM else objs.min())
    crit = designs[int(np.argmin(objs))]
    binding_plant = None
    if search.binding == Binding.BUDGET:
        binding_plant = min(probs, key=lambda p: p.hi).name
    elif search.binding == Binding.CONFIDENTIALITY:
        binding_plant = max(probs, key=lambda p: p.lo).name
    status = ("optimal_inaccurate" if any(d.certificate.inaccurate for d in designs)
              else "optimal")
    solver = "+".join(sorted({d.certificate.solver for d in designs}))
    worst = shared_worst_case(crit.worst_case, designs, feasible[0])
    return MuDesign(mu=search.mu, J=crit.J, J_e=crit.J_e,
                    mu_open_loop=max(d.mu_open_loop for d in designs), feasible=feasible,
                    objective=total, objective_name=design.objective, aggregate=how,
                    binding=search.binding, binding_plant=binding_plant,
                    critical_plant=crit.name, certificate=crit.certificate, solver=solver,
                    status=status, method=search.method, iterations=search.iterations,
                    verification=search.verification, timings=timings, worst_case=worst,
                    plants=tuple(designs), threshold=threshold, notes=tuple(notes),
                    robust=robust, channel=channel.to_dict(), design=dict(design.__dict__),
                    noise=noise, outer=outer, lmi_counts=lmi_counts)
