"""The one-dimensional outer search in ``mu`` (docs/theory.md §2, facts 1-3).

Every design objective is a function ``F(mu)`` on an interval ``[lo, hi]``:

* ``"difference"``: ``J_e - J`` is concave (``J_e`` affine or, for interval
  channels, its true worst case ``min_g J_e(g, mu)``, a minimum of affine
  functions of ``mu``, :mod:`design.mu.worst_case`; ``J`` convex);
* ``"relative"``: ``(J_e - J) / J = J_e / J - 1`` with ``J_e > 0``
  concave and ``J > 0`` convex is **quasi-concave**: for ``t >= 0`` the set
  ``{J_e / J >= t} = {J_e - t J >= 0}`` is convex, and ``J_e / J > 0`` so
  levels ``t < 0`` are the whole interval.  It is even pseudo-concave: the
  sign of ``F'`` is the sign of ``phi(mu) = J_e' J - J_e J'``, and
  ``phi' = J_e'' J - J_e J'' <= 0`` (``J_e'' = 0`` for a point channel,
  ``<= 0`` for the concave worst case over a ``gamma_e`` interval), so
  ``F'`` changes sign at most once and the maximiser is unique;
* aggregate ``"min"`` over plants keeps (quasi-)concavity; ``"sum"`` keeps
  concavity of ``"difference"`` but not the quasi-concavity of
  ``"relative"`` (a sum of quasi-concave functions may have several peaks).

For the unimodal cases :func:`bisect_supergradient` bisects on the sign of
a supergradient: if an active piece increases at ``mu`` every maximiser is
``>= mu`` (its superlevel set lies to the right), so the bracket halves each
step, to ``tol`` in ``mu`` after ``log2((hi - lo) / tol)`` steps, vectorised
over many independent cells at once.  Sign-based bisection is accurate to
the rounding of the slope, where a comparison of objective values (golden
section) would stall at ``sqrt(eps)`` relative.

**When the dense-grid fallback is used** (:func:`is_unimodal` is False):
exactly when ``objective = "relative"`` **and** ``aggregate = "sum"`` **and**
there are two or more plants, whatever the channel.  Then
:func:`grid_then_bisect` evaluates the objective on a dense grid of
``MULTIMODAL_POINTS = 2049`` values of ``mu`` over the feasible interval
(analytic for interval channels too: the true worst case needs no LMI) and
bisects on the slope sign in the bracket around the best grid point; it finds
the global maximum up to peaks narrower than
the grid spacing.  Every other case -- ``"relative"`` for one plant, or with
``aggregate = "min"``, or ``"sum"`` over one plant; ``"difference"`` with
either aggregate; point or interval channels -- is unimodal and uses
bisection only (no grid).  Independently of the search, every design is
checked against :func:`verification_grid` (``VERIFY_POINTS = 1025`` analytic
values), which is a check reported in
``MuDesign.verification``, not a search.  ``design_mu(outer="lmi")`` refuses
the grid case (SpecError).

When every evaluation is an LMI solve (``design_mu(..., outer="lmi")``),
evaluations are expensive and :func:`secant_bracket` (regula falsi with the
Illinois modification on the slope, bisection as a safeguard) brackets the
root of the slope in far fewer steps than bisection; the budget end is
bracketed by :func:`convex_level_bracket` (Newton from the right, chord from
the left, both rigorous for a convex increasing ``J``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, overload

import numpy as np

from eavesguard.design.mu.curves import MU_MAX
from eavesguard.design.settings import LMI_MU_TOL
from eavesguard.models.base.choices import Aggregate, Binding, Objective

if TYPE_CHECKING:
    from eavesguard.design.mu.plants import AnalyticPlant
    from eavesguard.models.expectations.steady import SteadyState

__all__ = [
    "objective_and_slope",
    "aggregate",
    "bisect_supergradient",
    "grid_then_bisect",
    "verification_grid",
    "is_unimodal",
    "secant_bracket",
    "convex_level_bracket",
    "LmiPlant",
]

ScalarFn = Callable[[float], float]

SlopeFn = Callable[[np.ndarray], np.ndarray]


@overload
def objective_and_slope(name: str, J: np.ndarray, dJ: np.ndarray, J_e: np.ndarray,
                        dJ_e: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...
@overload
def objective_and_slope(name: str, J: np.ndarray, dJ: float, J_e: np.ndarray,
                        dJ_e: float) -> tuple[np.ndarray, np.ndarray | float]: ...
def objective_and_slope(name: str, J: np.ndarray, dJ: np.ndarray | float, J_e: np.ndarray,
                        dJ_e: np.ndarray | float) -> tuple[np.ndarray, np.ndarray | float]:
    """Objective value and derivative (or supergradient) in ``mu``.

    Parameters
    ----------
    name : {"difference", "relative"}
        ``J_e - J`` or ``(J_e - J) / J`` (fig:relperformance).
    J, dJ : ndarray (dJ: or 0.0 for the value alone)
        User's ``tr E[P]`` and its derivative in ``mu``.
    J_e, dJ_e : ndarray
        Eavesdropper's ``tr E[P^e]`` (or certified lower bound) and its slope.
    """
    if name == Objective.DIFFERENCE:
        return J_e - J, dJ_e - dJ
    return (J_e - J) / J, (dJ_e * J - J_e * dJ) / J**2  # d/dmu (J_e / J)


def aggregate(values: np.ndarray, slopes: np.ndarray, how: str) -> tuple[np.ndarray, np.ndarray]:
    """Combine per-plant objectives, arrays ``(plants, cells)``, into ``(cells,)``.

    ``"min"``: the worst plant and the slope of an active (minimising) plant,
    a supergradient of the minimum; ``"sum"``: sums.
    """
    if how == Aggregate.SUM:
        return values.sum(axis=0), slopes.sum(axis=0)
    k = np.argmin(values, axis=0)
    cols = np.arange(values.shape[1])
    return values[k, cols], slopes[k, cols]


def is_unimodal(objective: str, how: str, plants: int) -> bool:
    """Whether the aggregated objective is known to be unimodal (module docstring).

    False only for ``objective = "relative"`` with ``aggregate = "sum"`` over
    two or more plants: the case that uses the dense-grid fallback
    :func:`grid_then_bisect`.
    """
    return not (objective == Objective.RELATIVE and how == Aggregate.SUM and plants > 1)


def bisect_supergradient(slope: SlopeFn, lo: np.ndarray, hi: np.ndarray, *,
                         tol: float = 1e-12, max_iter: int = 200
                         ) -> tuple[np.ndarray, np.ndarray, int]:
    """Maximise unimodal functions on ``[lo, hi]`` by bisection on the slope sign.

    Parameters
    ----------
    slope : callable
        ``slope(mu)`` for ``mu`` shaped like ``lo``: a supergradient (or any
        number with its sign) of each cell's objective.
    lo, hi : (cells,) ndarray
        Feasible intervals, ``lo <= hi``.
    tol : float
        Final bracket width in ``mu``.

    Returns
    -------
    mu : (cells,) ndarray
        Maximisers.
    binding : (cells,) ndarray of str
        ``"confidentiality"`` where the optimum is ``lo`` (objective not
        increasing there), ``"budget"`` where it is ``hi``, else ``"none"``.
    iterations : int
        Bisection steps taken.
    """
    lo = np.asarray(lo, dtype=float).copy()
    hi = np.asarray(hi, dtype=float).copy()
    s_hi = slope(hi)
    at_hi = s_hi >= 0  # still increasing at the upper end: the upper constraint binds
    s_lo = slope(lo)
    at_lo = (s_lo <= 0) & ~at_hi  # already decreasing at the lower end
    binding = np.where(at_hi, Binding.BUDGET.value,
                       np.where(at_lo, Binding.CONFIDENTIALITY.value, Binding.NONE.value))
    a, b = lo.copy(), hi.copy()
    active = ~(at_hi | at_lo)
    it = 0
    while np.any(active & (b - a > tol)) and it < max_iter:
        it += 1
        mid = 0.5 * (a + b)
        s = slope(mid)
        up = active & (s > 0)
        down = active & ~(s > 0)
        a = np.where(up, mid, a)
        b = np.where(down, mid, b)
    mu = np.where(at_hi, hi, np.where(at_lo, lo, 0.5 * (a + b)))
    return mu, binding, it


def grid_then_bisect(value: SlopeFn, slope: SlopeFn, lo: float, hi: float, *,
                     points: int = 2049, tol: float = 1e-12) -> tuple[float, str, int]:
    """Maximise a possibly multimodal 1-D function: dense grid, then bisection.

    The best grid point's bracket ``[mu_{i-1}, mu_{i+1}]`` is refined by
    :func:`bisect_supergradient`; global optimality holds up to peaks
    narrower than the grid spacing ``(hi - lo) / (points - 1)``.

    Returns
    -------
    mu : float
    binding : str
    iterations : int
    """
    grid = np.linspace(lo, hi, points)
    i = int(np.argmax(value(grid)))
    a, b = grid[max(i - 1, 0)], grid[min(i + 1, points - 1)]
    mu, bind, it = bisect_supergradient(slope, np.array([a]), np.array([b]), tol=tol)
    m = float(mu[0])
    binding = (Binding.BUDGET if m >= hi else Binding.CONFIDENTIALITY if m <= lo
               else Binding.NONE)
    return m, binding, it


def verification_grid(value: SlopeFn, lo: float, hi: float, mu: float, *,
                      points: int = 1025) -> dict:
    """Compare ``F(mu)`` with the best of ``points`` evenly spaced values on ``[lo, hi]``.

    Returns
    -------
    dict
        ``points``, ``grid_best`` (the best grid value), ``grid_best_mu``,
        ``value`` (``F(mu)``) and ``passed`` (``F(mu) >= grid_best`` up to
        ``1e-9`` relative).
    """
    grid = np.linspace(lo, hi, points)
    vals = value(grid)
    i = int(np.argmax(vals))
    v = float(value(np.array([mu]))[0])
    best = float(vals[i])
    passed = bool(v >= best - 1e-9 * max(abs(best), 1e-300))
    return {"points": points, "grid_best": best, "grid_best_mu": float(grid[i]), "value": v,
            "passed": passed}


def secant_bracket(slope: ScalarFn, lo: float, hi: float, *, tol: float = 1e-7,
                   max_iter: int = 200) -> tuple[float, str, int, int]:
    """Maximise a unimodal ``F`` on ``[lo, hi]`` by bracketing the sign change of its slope.

    Regula falsi with the Illinois modification (the retained end's slope is
    halved when the same end is kept twice), and a bisection step whenever
    the bracket failed to halve over two steps: the bracket ``[a, b]`` with
    ``slope(a) > 0 >= slope(b)`` always contains the maximiser and ends
    narrower than ``tol``; the midpoint is returned (error ``<= tol / 2``).

    Parameters
    ----------
    slope : callable
        Scalar ``mu -> F'(mu)`` (or a supergradient: only its sign and, for
        the secant, its size are used).
    lo, hi : float
        Feasible interval.
    tol : float
        Final bracket width.

    Returns
    -------
    mu : float
    binding : {"budget", "confidentiality", "none"}
        As :func:`bisect_supergradient`.
    iterations : int
        Bracketing steps.
    evaluations : int
        Calls of ``slope``.
    """
    s_hi = slope(hi)
    if s_hi >= 0:
        return hi, Binding.BUDGET, 0, 1
    s_lo = slope(lo)
    if s_lo <= 0:
        return lo, Binding.CONFIDENTIALITY, 0, 2
    a, fa, b, fb = float(lo), float(s_lo), float(hi), float(s_hi)
    kept, it, evals, widths = 0, 0, 2, [b - a]
    while b - a > tol and it < max_iter:
        it += 1
        w = b - a
        if len(widths) >= 3 and w > 0.5 * widths[-3]:  # slow: bisect
            c = 0.5 * (a + b)
        else:
            c = b - fb * w / (fb - fa)  # fa > 0 >= fb: c in [a, b]
            c = min(max(c, a + 0.25 * tol), b - 0.25 * tol)  # strictly inside
        fc = float(slope(c))
        evals += 1
        if fc > 0:
            a, fa = c, fc
            if kept == 1:
                fb *= 0.5  # Illinois: b kept twice
            kept = 1
        else:
            b, fb = c, fc
            if kept == -1:
                fa *= 0.5
            kept = -1
        widths.append(b - a)
    return 0.5 * (a + b), Binding.NONE, it, evals


def convex_level_bracket(f: Callable[[float], tuple[float, float]], a: float, b: float,
                         target: float, *, tol: float = 1e-7, max_iter: int = 100
                         ) -> tuple[float, int]:
    """Largest ``x`` in ``[a, b]`` with ``f(x) <= target`` for a convex increasing ``f``.

    Requires ``f(a) <= target < f(b)``.  Newton steps from the right end stay
    at or above the root (the tangent lies below a convex ``f``) and chords
    from the left end stay at or below it (the chord lies above ``f``), so
    ``[a, b]`` always brackets the root; the feasible left end is returned
    once ``b - a <= tol``.

    Parameters
    ----------
    f : callable
        ``x -> (f(x), f'(x))``.
    a, b : float
        ``f(a) <= target < f(b)``.
    target : float
    tol : float
        Final bracket width.

    Returns
    -------
    x : float
        A feasible point within ``tol`` of the root.
    evaluations : int
        Calls of ``f``.
    """
    fa, _ = f(a)
    fb, db = f(b)
    evals = 2
    for _ in range(max_iter):
        if b - a <= tol:
            break
        if db > 0:
            r = b - (fb - target) / db  # Newton from the right: r >= root
            if a < r < b:
                fr, dr = f(r)
                evals += 1
                if fr > target:
                    b, fb, db = r, fr, dr
                else:  # at the root to rounding
                    a, fa = r, fr
                    continue
        if b - a <= tol:
            break
        c = a + (target - fa) * (b - a) / (fb - fa)  # chord from the left: c <= root
        c = min(max(c, a), b)
        fc, dc = f(c)
        evals += 1
        if fc > target:  # only by rounding: the chord lies above f
            b, fb, db = c, fc, dc
            continue
        stalled = c - a < 0.25 * tol
        a, fa = c, fc
        if stalled and b - a > tol:  # probe just right of the root estimate
            c2 = min(b, a + 0.5 * tol)
            fc2, dc2 = f(c2)
            evals += 1
            if fc2 <= target:
                a, fa = c2, fc2
            else:
                b, fb, db = c2, fc2, dc2
    return a, evals


class LmiPlant:
    """One point-channel plant of the LMI-driven outer search (``outer="lmi"``).

    Every value is an LMI optimum re-solved with new DPP parameter values:
    ``J(mu)`` is ``min tr X`` of :class:`design.lmi.problems.LegitUpperLMI` at
    ``a = gamma_bar + (1 - gamma_bar) mu`` (exact for a point channel, docs/theory.md
    §2 fact 5) with ``dJ/dmu = (1 - gamma_bar) <Lambda, A X A' + Q -
    P_bar>`` from its dual; ``J_e(mu)`` is ``max tr Y`` of
    :class:`design.lmi.problems.EavesLowerLMI` with its dual slope; the smallest
    ``mu`` meeting a level of ``J_e`` is the joint ``(Y, mu)`` SDP
    :class:`design.lmi.problems.RobustConfidentialityLMI`.  Values are memoised per ``mu``.

    A :class:`design.mu.plants.DesignPlant` itself (``name``, ``ss``, ``tr``, the
    targets and ``opts`` are those of ``p``).

    Parameters
    ----------
    p : AnalyticPlant
        The plant's design state (:class:`design.mu.plants.AnalyticPlant`: ``ss``,
        ``gb_worst``, ``ge_vertices``, targets, ``check()``); ``interval`` sets its
        ``lo``, ``hi`` and ``mu_open_loop``.
    """

    def __init__(self, p: AnalyticPlant):
        from eavesguard.design.lmi.problems import (
            EavesLowerLMI,
            LegitUpperLMI,
            RobustConfidentialityLMI,
            cached_lmi,
        )

        self.p = p
        self.x = cached_lmi(LegitUpperLMI, p.ss, vertices=1)
        self.y = cached_lmi(EavesLowerLMI, p.ss, vertices=1)
        self.conf = cached_lmi(RobustConfidentialityLMI, p.ss, vertices=1)
        self._J: dict[float, tuple[float, float]] = {}
        self._Je: dict[float, tuple[float, float]] = {}

    @property
    def name(self) -> str:
        """The plant's name."""
        return self.p.name

    @property
    def ss(self) -> SteadyState:
        """The plant's steady state."""
        return self.p.ss

    @property
    def tr(self) -> float:
        """``tr P_OP``."""
        return self.p.tr

    @property
    def target_e(self) -> float:
        """``(1 + eaves_margin) tr P_OP``."""
        return self.p.target_e

    @property
    def target_j(self) -> float:
        """The user's budget ``legit_budget tr P_OP``."""
        return self.p.target_j

    @property
    def opts(self) -> dict | None:
        """Extra solver options."""
        return self.p.opts

    def J(self, mu: float) -> tuple[float, float]:
        """``(J(mu), dJ/dmu)`` from the X LMI and its dual (Lemma 2)."""
        key = float(mu)
        if key not in self._J:
            gb = self.p.gb_worst
            b = self.x.solve((gb + (1.0 - gb) * key,), solver_options=self.p.opts)
            self._J[key] = (b.J_upper, (1.0 - gb) * b.slope[0])
        return self._J[key]

    def J_e(self, mu: float) -> tuple[float, float]:
        """``(J_e(mu), dJ_e/dmu)`` from the Y LMI and its dual (Lemma 3)."""
        key = float(mu)
        if key not in self._Je:
            b = self.y.solve(self.p.ge_vertices, key, solver_options=self.p.opts)
            self._Je[key] = (b.J_e_lower, b.slope)
        return self._Je[key]

    def min_mu_for(self, level: float) -> float:
        """Smallest ``mu`` with ``J_e >= level``: the ``(Y, mu)`` SDP, then checked."""
        mu, _ = self.conf.solve(self.p.ge_vertices, level, solver_options=self.p.opts)
        mu = min(max(mu, 0.0), 1.0)
        for _ in range(5):  # the SDP's answer to its tolerance: step up until J_e >= level
            val, slope = self.J_e(mu)
            if val >= level or mu >= 1.0:
                break
            mu = min(1.0, mu + (level - val) / max(slope, 1e-300) + 1e-12)
        return float(mu)

    def interval(self) -> tuple[float, float]:
        """The feasible ``[lo, hi]`` from LMI values (same errors as the analytic one)."""
        p = self.p
        p.J_at_zero, p.J_e_at_one = self.J(0.0)[0], self.J_e(1.0)[0]
        p.check()
        p.lo = self.min_mu_for(p.target_e)
        p.mu_open_loop = p.lo if p.target_e == p.tr else self.min_mu_for(p.tr)
        if self.J(MU_MAX)[0] <= p.target_j:
            p.hi = MU_MAX
        else:  # J convex increasing in mu: Newton from the right, chords from the left
            a = p.lo if self.J(p.lo)[0] <= p.target_j else 0.0  # J(lo) is needed later too
            p.hi = convex_level_bracket(self.J, a, MU_MAX, p.target_j, tol=LMI_MU_TOL)[0]
        return p.lo, p.hi

    def objective(self, name: str, mu: float) -> tuple[float, float]:
        """Objective and slope at ``mu`` from the two LMI re-solves."""
        J, dJ = self.J(mu)
        J_e, dJ_e = self.J_e(mu)
        v, s = objective_and_slope(name, np.array(J), np.array(dJ), np.array(J_e),
                                   np.array(dJ_e))
        return float(v), float(s)
