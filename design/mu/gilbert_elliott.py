"""Design of ``mu`` for Gilbert-Elliott channels, certified by coupled-Lyapunov LMIs
(docs/theory.md §10.4).

The same problems as :func:`design.mu.design.design_mu` (maximise
``J_e - J`` or ``(J_e - J) / J`` under the user budget and the
confidentiality condition, one plant or several sharing ``mu``), with
``J`` and ``J_e`` from the coupled Lyapunov equations of §10.2:

* point chains: ``J`` exactly (one ``2 n^2`` solve per ``mu``), ``J_e``
  exactly and affine in ``mu``; the feasible lower end in closed form;
* chains with interval probabilities: the certified worst case over the box,
  ``max J`` from :class:`design.lmi.coupled.MarkovLegitUpperLMI` and ``min J_e``
  from :class:`design.lmi.coupled.MarkovEavesLowerLMI` (vertex certificates,
  one DPP re-solve per ``mu``), the lower end from one SDP jointly linear in
  ``(Y, mu)``.

``J`` is increasing in ``mu`` (§10.2), so the budget end is a root; the
outer search is a grid over the feasible interval (``OUTER_POINTS``, fewer
when every evaluation is an SDP) then a bounded Brent search in the best
bracket (the Markov ``J`` is not known to be convex, so no bisection on a
slope is assumed).  At the optimum every plant gets both certificates,
checked rigorously (:func:`design.lmi.coupled.check_markov_bound`, docs/numerics.md).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from eavesguard.design.lmi.coupled import (
    MarkovBound,
    MarkovEavesLowerLMI,
    MarkovLegitUpperLMI,
    cached_markov_lmi,
    markov_confidential_mu,
)
from eavesguard.design.mu.plants import DesignPlant
from eavesguard.design.mu.whole_decoys import best_decoy_count
from eavesguard.design.settings import CERT_RTOL, MU_UPPER_MARGIN
from eavesguard.models.base.choices import Noise
from eavesguard.models.base.errors import InfeasibleDesignError
from eavesguard.models.base.records import record_dict
from eavesguard.models.expectations.coupled import (
    markov_eaves_error_trace,
    markov_legit_error_trace,
)
from eavesguard.models.expectations.steady import SteadyState, steady_state
from eavesguard.models.system.channels import ChannelSpec
from eavesguard.models.system.encoding import decoy_mu
from eavesguard.models.system.plant import PlantSpec
from eavesguard.models.system.spec import DesignSpec, DetectorSpec

if TYPE_CHECKING:  # imported on use (a detector is optional)
    from eavesguard.design.threshold.design import ThresholdDesign

__all__ = ["MarkovPlantDesign", "MarkovMuDesign", "design_mu_markov", "OUTER_POINTS"]

#: Outer grid over the feasible interval: point chains / interval chains (SDP per point).
OUTER_POINTS = (129, 17)


@dataclass(frozen=True)
class MarkovPlantDesign:
    """One plant at the designed ``mu``.

    Attributes
    ----------
    name : str
    trace_P_open_loop : float
    J, J_e : float
        Exact at the nominal chains.
    J_upper, J_e_lower : float
        Certified over the channel boxes (equal to ``J``, ``J_e`` to about
        1e-8 for point chains).
    mu_open_loop : float
        ``J_e(mu_OP) = tr P_OP`` (certified for a box).
    legit, eaves : MarkovBound
        The certificates.
    """

    name: str
    trace_P_open_loop: float
    J: float
    J_e: float
    J_upper: float
    J_e_lower: float
    mu_open_loop: float
    legit: MarkovBound = field(repr=False)
    eaves: MarkovBound = field(repr=False)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return record_dict(self)


@dataclass(frozen=True)
class MarkovMuDesign:
    """A designed ``mu`` for Gilbert-Elliott channels.

    Attributes
    ----------
    mu : float
    value : float
        Aggregated objective at ``mu`` (certified values for boxes).
    objective, aggregate : str
    feasible : (float, float)
        The shared feasible interval.
    binding : {"confidentiality", "user budget", "interior"}
    plants : tuple of MarkovPlantDesign
    robust : bool
        Whether any chain has interval probabilities.
    evaluations : int
        Objective evaluations of the outer search.
    channel : dict
    threshold : object or None
        The hidden-Markov threshold design (:mod:`design.threshold.hidden_markov`).
    notes : tuple of str
    timings : dict
    decoys : int or None
        With ``noise = "decoy"``: the designed ``K``, ``mu = K / (K + 1)``.
    """

    mu: float
    value: float
    objective: str
    aggregate: str
    feasible: tuple[float, float]
    binding: str
    plants: tuple[MarkovPlantDesign, ...]
    robust: bool
    evaluations: int
    channel: dict
    threshold: ThresholdDesign | None = None
    notes: tuple[str, ...] = ()
    timings: dict = field(default_factory=dict)
    method: str = "coupled-lyapunov"
    decoys: int | None = None

    @property
    def J(self) -> float:
        """The user's certified ``J`` of the first plant (``plants`` has them all)."""
        return self.plants[0].J_upper

    @property
    def J_e(self) -> float:
        """The eavesdropper's certified ``J_e`` of the first plant."""
        return self.plants[0].J_e_lower

    def __str__(self) -> str:
        return (f"MarkovMuDesign(mu = {self.mu:.6g}, {self.objective} = {self.value:.6g}, "
                f"binding: {self.binding})")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return record_dict(self)


class _MarkovPlant:
    """Per-plant evaluations: exact for point chains, certified LMI bounds for boxes.

    A :class:`design.mu.plants.DesignPlant`.
    """

    def __init__(self, ss: SteadyState, channel: ChannelSpec, design: DesignSpec,
                 solver_options: dict | None):
        self.ss, self.opts = ss, solver_options
        self.name, self.tr = ss.plant.name, ss.trace_P_open_loop
        self.user, self.eav = channel.user_chains()[1], channel.eaves_chain()
        self.user_lmi = cached_markov_lmi(MarkovLegitUpperLMI, ss, self.user)
        self.eaves_lmi = cached_markov_lmi(MarkovEavesLowerLMI, ss, self.eav)
        self.design = design
        self.target_e = (1.0 + design.eaves_margin) * self.tr
        self.target_j = design.legit_budget * self.tr

        self._line = (None if self.eav.is_interval else
                      markov_eaves_error_trace(self.ss, self.eav, np.array([0.0, 1.0])))

    def J(self, mu: float | np.ndarray) -> float | np.ndarray:
        """Exact ``J`` (point chain; arrays batched) or the certified ``max J`` (box)."""
        if self.user.is_interval:
            return _each(lambda m: self.user_lmi.solve(m, solver_options=self.opts).bound, mu)
        return markov_legit_error_trace(self.ss, self.user, mu)

    def J_e(self, mu: float | np.ndarray) -> float | np.ndarray:
        """Exact ``J_e`` (point chain: affine in ``mu``) or the certified ``min J_e`` (box)."""
        if self._line is None:
            return _each(lambda m: self.eaves_lmi.solve(m, solver_options=self.opts).bound, mu)
        j0, j1 = np.asarray(self._line)
        return j0 + np.asarray(mu, dtype=float) * (j1 - j0) if np.ndim(mu) else \
            float(j0 + mu * (j1 - j0))

    def min_mu_for(self, level: float) -> float:
        """Smallest ``mu`` with ``J_e >= level`` (``inf`` when even ``mu = 1`` falls short)."""
        if self.eav.is_interval:
            return markov_confidential_mu(self.ss, self.eav, level, solver_options=self.opts)
        j0, j1 = self.J_e(0.0), self.J_e(1.0)
        if j1 < level:
            return float("inf")
        if not j1 > j0:  # J_e does not grow with mu (a chain that never receives): any mu
            return 0.0
        return float(max(0.0, (level - j0) / (j1 - j0)))

    def interval(self) -> tuple[float, float]:
        """The feasible ``[lo, hi]`` of ``mu`` on the chains (raises naming the constraint)."""
        design = self.design
        lo = self.min_mu_for(self.target_e)
        if not lo <= 1.0:
            raise InfeasibleDesignError(
                f"eaves_margin {design.eaves_margin:g} cannot be met for plant '{self.name}' on "
                f"these gilbert-elliott channels: even mu = 1 gives J_e/tr P_OP = "
                f"{self.J_e(1.0) / self.tr:.6g}; lower eaves_margin")
        top = 1.0 - MU_UPPER_MARGIN
        if self.J(0.0) > self.target_j:
            raise InfeasibleDesignError(
                f"legit_budget {design.legit_budget:g} is below J(0)/tr P_OP = "
                f"{self.J(0.0) / self.tr:.6g} for plant '{self.name}' (bursty channel under "
                "attack, no noise); raise the budget")
        if self.J(top) <= self.target_j:
            return lo, top
        return lo, brentq(lambda m: self.J(m) - self.target_j, 0.0, top, xtol=1e-12)


def _each(f: Callable[[float], float], mu: float | np.ndarray) -> float | np.ndarray:
    """``f`` at a scalar, or at every entry of an array (one SDP each)."""
    if np.ndim(mu) == 0:
        return f(float(mu))
    return np.array([f(float(m)) for m in np.ravel(mu)]).reshape(np.shape(mu))


def _objective(name: str, J: float | np.ndarray, J_e: float | np.ndarray) -> float | np.ndarray:
    return J_e - J if name == "difference" else (J_e - J) / J


def _search(f: Callable[[float | np.ndarray], float | np.ndarray], lo: float, hi: float,
            points: int, xatol: float) -> tuple[float, int]:
    """Grid over ``[lo, hi]``, then bounded Brent in the best bracket; returns the argmax."""
    if hi - lo <= xatol:
        return lo, 1
    grid = np.linspace(lo, hi, points)
    vals = np.asarray(f(grid), dtype=float)  # the whole grid at once
    k = int(np.argmax(vals))
    a, b = grid[max(k - 1, 0)], grid[min(k + 1, points - 1)]
    res = minimize_scalar(lambda m: -f(m), bounds=(a, b), method="bounded",
                          options={"xatol": xatol})
    best = float(res.x) if -res.fun >= vals[k] else float(grid[k])
    return best, points + int(res.nfev)


def design_mu_markov(plants: PlantSpec | Sequence[PlantSpec], channel: ChannelSpec,
                     design: DesignSpec, *, noise: object = "paper",
                     detector: DetectorSpec | None = None,
                     solver_options: dict | None = None) -> MarkovMuDesign:
    """Design ``mu`` for Gilbert-Elliott channels (module docstring).

    Parameters
    ----------
    plants : PlantSpec or sequence of PlantSpec
    channel : ChannelSpec
        With at least one Gilbert-Elliott side (``channel.model``).
    design : DesignSpec
    noise : {"paper", "matched"} or (n, n) array_like, optional
    detector : DetectorSpec, optional
        With ``pfa`` or ``h``: the hidden-Markov threshold is designed too.
    solver_options : dict, optional
        Extra Clarabel options.

    Returns
    -------
    MarkovMuDesign

    Raises
    ------
    InfeasibleDesignError
        Naming the constraint that cannot be met.
    """
    t0 = time.perf_counter()
    plist = (plants,) if isinstance(plants, PlantSpec) else tuple(plants)
    probs = [_MarkovPlant(steady_state(p, noise), channel, design, solver_options)
             for p in plist]
    designing: list[DesignPlant] = list(probs)
    ends = [p.interval() for p in designing]
    lo, hi = max(e[0] for e in ends), min(e[1] for e in ends)
    if lo > hi:
        raise InfeasibleDesignError(
            f"no mu meets both constraints on these gilbert-elliott channels: confidentiality "
            f"needs mu >= {lo:.6g}, the user budget {design.legit_budget:g} allows mu <= "
            f"{hi:.6g}; lower eaves_margin or raise the budget")
    robust = channel.is_interval

    def value(mu: float | np.ndarray) -> float | np.ndarray:
        vals = np.array([_objective(design.objective, p.J(mu), p.J_e(mu)) for p in probs])
        out = vals.min(axis=0) if design.aggregate == "min" else vals.sum(axis=0)
        return float(out) if np.ndim(out) == 0 else out

    t1 = time.perf_counter()
    mu, evaluations = _search(value, lo, hi, OUTER_POINTS[1 if robust else 0],
                              1e-7 if robust else 1e-10)
    decoys = None
    if probs[0].ss.noise == Noise.DECOY:  # whole decoy counts only (docs/theory.md §5.4)
        decoys = best_decoy_count(value, mu, lo, hi)
        mu = decoy_mu(decoys)
    t2 = time.perf_counter()
    results = tuple(_certify(p, mu) for p in probs)
    tol = 1e-6 * max(hi - lo, 1e-12)
    binding = ("confidentiality" if mu - lo <= tol else
               "user budget" if hi - mu <= tol and hi < 1.0 - MU_UPPER_MARGIN else "interior")
    notes = _notes(results, robust)
    threshold = None
    if detector is not None and (detector.pfa is not None or detector.h is not None):
        from eavesguard.design.threshold.hidden_markov import hmm_threshold_design

        threshold = hmm_threshold_design(detector, channel, iid_check=False).design
    return MarkovMuDesign(
        mu=mu, value=float(value(mu)), objective=design.objective, aggregate=design.aggregate,
        feasible=(lo, hi), binding=binding, plants=results, robust=robust,
        evaluations=evaluations, channel=channel.to_dict(), threshold=threshold,
        notes=tuple(notes), decoys=decoys,
        timings={"interval_s": t1 - t0, "outer_s": t2 - t1,
                 "total_s": time.perf_counter() - t0})


def _certify(p: _MarkovPlant, mu: float) -> MarkovPlantDesign:
    legit = p.user_lmi.solve(mu, solver_options=p.opts)
    eaves = p.eaves_lmi.solve(mu, solver_options=p.opts)
    nominal_user, nominal_eav = p.user.nominal(), p.eav.nominal()
    return MarkovPlantDesign(
        name=p.name, trace_P_open_loop=p.tr,
        J=float(markov_legit_error_trace(p.ss, nominal_user, mu)),
        J_e=float(markov_eaves_error_trace(p.ss, nominal_eav, mu)),
        J_upper=legit.bound, J_e_lower=eaves.bound, mu_open_loop=p.min_mu_for(p.tr),
        legit=legit, eaves=eaves)


def _notes(results: tuple[MarkovPlantDesign, ...], robust: bool) -> list[str]:
    notes = []
    for r in results:
        if not robust and not (abs(r.J_upper / r.J - 1) <= 10 * CERT_RTOL
                               and abs(r.J_e_lower / r.J_e - 1) <= 10 * CERT_RTOL):
            notes.append(f"plant '{r.name}': certificates differ from the exact values by more "
                         f"than {10 * CERT_RTOL:g} (J {r.J_upper:.8g} vs {r.J:.8g}, J_e "
                         f"{r.J_e_lower:.8g} vs {r.J_e:.8g})")
    for r in results:
        if not (r.legit.valid and r.eaves.valid):
            notes.append(f"plant '{r.name}': a coupled certificate is not proven (a slack "
                         "deficit where c_max rho(A)^2 >= 1); its bound is nan")
    if robust:
        notes.append("interval chain probabilities: J and J_e are the certified worst cases "
                     "over the boxes (vertex certificates)")
    return notes
