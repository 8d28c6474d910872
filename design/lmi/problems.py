"""Lyapunov LMIs that bound ``J`` from above and ``J_e`` from below (docs/theory.md §2, fact 4).

For the user (Lemma 2), with ``a = gamma_bar + (1 - gamma_bar) mu``,

    X >= a (A X A' + Q) + (1 - a) P_bar        implies   X >= E[P],

because ``X - E[P] = L(sqrt(a) A, R)`` with ``R`` the (PSD) slack.  The
minimum of ``tr X`` is ``J``.  For the naive eavesdropper (Lemma 3)

    Y <= gamma_e (A Y A' + Q) + (1 - gamma_e)((1 - mu) P_bar + mu P_n)   implies   Y <= E[P^e],

jointly linear in ``(Y, mu)``; the maximum of ``tr Y`` is ``J_e``.

**Vertex property.**  For fixed ``X`` the slack is affine in ``a`` (and
``a`` is affine in ``gamma_bar``), and for fixed ``Y`` affine in
``gamma_e``, so one matrix whose LMI holds at both ends of a channel
interval holds on the whole interval (the minimum eigenvalue of an affine
matrix function is concave).  For ``gamma_bar in [lo, hi]`` the robust
minimum of ``tr X`` equals ``J(gamma_bar = hi)``: ``E[P](a_hi)`` also meets
the ``a_lo`` LMI, since its slack there is ``(a_hi - a_lo)(A X A' + Q -
P_bar) >= 0`` (``A X A' + Q >= A P_bar A' + Q = M >= P_bar``).  For
``gamma_e`` intervals one shared ``Y`` can lie well below the true worst
case (``J_e`` is not monotone in ``gamma_e``, docs/theory.md §2 note): the
design uses the subdivided, affine-in-``gamma_e`` certificate of
:mod:`design.lmi.pieces` instead.

The problems are built once per plant with cvxpy ``Parameter`` s for every
scalar (DPP), so re-solves skip the compilation; they are posed in balanced
coordinates (:mod:`design.lmi.balance`: the similarity ``L`` with ``L L' = P_OP``,
every matrix of order one, traces in the original coordinates), so that
Clarabel's tolerances are relative and ill-conditioned plants stay well
posed.  :func:`solve_problem` maps the solver status explicitly, and every
returned matrix is checked with numpy (:func:`check_legit`,
:func:`check_eaves`) on the exact balanced data in double-double
(:mod:`design.lmi.rigorous`): the certified bound is ``tr X`` plus the cost of
the proven slack deficit, ``d (tr L(sqrt(a_max) A, P_OP) + ...)`` (resp. minus for
``Y``), a bound on the truth of the plant's own matrices whatever the solver's
accuracy and the rounding.
"""

from __future__ import annotations

import threading
import time
import warnings
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, TypeVar

import cvxpy as cp
import numpy as np
import scipy.linalg

from eavesguard.design.lmi.balance import Balanced, balanced
from eavesguard.design.lmi.rigorous import (
    DD,
    ExactBalanced,
    congruence,
    dd_const,
    dd_scalar,
    dd_scalar_mul,
    dd_sub_scalar,
    dd_times,
    deficit_cost,
    inner,
    proven_min_eig,
    rounded,
)
from eavesguard.models.base.errors import InaccurateSolutionWarning, SolverFailure
from eavesguard.models.base.validation import present
from eavesguard.models.expectations.steady import SteadyState
from eavesguard.models.linalg.doubled import EPS, dd_add

__all__ = [
    "SolveInfo",
    "LegitBound",
    "EavesBound",
    "LegitUpperLMI",
    "EavesLowerLMI",
    "RobustConfidentialityLMI",
    "solve_problem",
    "check_legit",
    "check_eaves",
    "cached_lmi",
    "cached_problem",
    "solve_counts",
    "PRIMARY_SOLVER",
    "FALLBACK_SOLVER",
]

PRIMARY_SOLVER = "CLARABEL"
FALLBACK_SOLVER = "SCS"
#: SCS settings of the fallback: tight tolerances (SCS is a fallback, not a default).
FALLBACK_OPTIONS: dict[str, Any] = {"eps_abs": 1e-10, "eps_rel": 1e-10, "max_iters": 200_000}
#: Per-thread state: the problem cache of :func:`cached_lmi`, the counts of :func:`solve_counts`.
_LOCAL = threading.local()


@dataclass(frozen=True)
class SolveInfo:
    """How a conic problem was solved.

    Attributes
    ----------
    solver : str
        Solver that produced the accepted solution.
    status : str
        cvxpy status of that solution (``"optimal"`` or ``"optimal_inaccurate"``).
    inaccurate : bool
        Whether an inaccurate solution was seen (then a fallback was tried).
    attempts : tuple of (solver, status)
        Every attempt, in order.
    solve_time, compilation_time : float
        Seconds, from cvxpy (``compilation_time`` is cvxpy's timing of
        ``get_problem_data``, which it reports on DPP re-solves too: it is not
        a test for recompilation; ``compiled`` is).
    compiled : bool
        Whether this solve (re)compiled the problem: cvxpy's cached parametric
        program (``problem._cache.param_prog``, cvxpy 1.9) was absent or
        replaced.  ``False`` means a DPP re-solve that only applied new
        parameter values.
    """

    solver: str
    status: str
    inaccurate: bool
    attempts: tuple[tuple[str, str], ...]
    solve_time: float
    compilation_time: float
    compiled: bool = False

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {"solver": self.solver, "status": self.status, "inaccurate": self.inaccurate,
                "attempts": [list(a) for a in self.attempts], "solve_time": self.solve_time,
                "compilation_time": self.compilation_time, "compiled": self.compiled}


def _attempt(problem: cp.Problem, solver: str, options: dict[str, Any]) -> str:
    try:
        with warnings.catch_warnings():  # cvxpy's generic warning; solve_problem warns itself
            warnings.filterwarnings("ignore", message="Solution may be inaccurate")
            problem.solve(solver=solver, **options)
    except cp.error.SolverError as exc:
        return f"solver_error: {str(exc).splitlines()[0] if str(exc) else 'no message'}"
    return str(problem.status)


def solve_counts() -> dict[str, int]:
    """This thread's running counts of LMI solves and of the compilations among them.

    Incremented by :func:`solve_problem` (the first attempt of each call): a
    solve counts as a compilation when cvxpy built a new parametric program
    for it (:attr:`SolveInfo.compiled`), else it was a DPP re-solve.  Take
    differences around a computation to count its solves and compilations.
    """
    counts = getattr(_LOCAL, "counts", None)
    if counts is None:
        counts = _LOCAL.counts = {"solves": 0, "compilations": 0}
    return counts


def _param_prog(problem: cp.Problem) -> Any:
    """cvxpy's cached parametric program of ``problem`` (None before the first solve)."""
    cache = getattr(problem, "_cache", None)
    return getattr(cache, "param_prog", None)


def _recompiled(problem: cp.Problem, before: Any) -> bool:
    """Whether a solve built a new parametric program (a compilation, not a re-solve)."""
    after = _param_prog(problem)
    return before is None or after is not before


def solve_problem(problem: cp.Problem, *, what: str,
                  solver_options: dict[str, Any] | None = None) -> SolveInfo:
    """Solve with Clarabel, map the status, retry an inaccurate solution with SCS.

    ``optimal`` returns; ``optimal_inaccurate`` warns
    (:class:`~models.base.errors.InaccurateSolutionWarning`), retries with SCS at
    tight tolerances and keeps the better-status answer, flagged; anything
    else (infeasible, unbounded, user limit, solver error) raises.

    Parameters
    ----------
    problem : cvxpy.Problem
    what : str
        What the problem is, for messages.
    solver_options : dict, optional
        Extra keyword options for Clarabel.

    Raises
    ------
    SolverFailure
        With the status and the solver name.
    """
    t0 = time.perf_counter()
    prog = _param_prog(problem)
    counts = solve_counts()
    attempts = []
    status = _attempt(problem, PRIMARY_SOLVER, dict(solver_options or {}))
    attempts.append((PRIMARY_SOLVER, status))
    comp = float(problem.compilation_time or 0.0)
    counts["solves"] += 1
    counts["compilations"] += int(_recompiled(problem, prog))
    if status == cp.OPTIMAL:
        return SolveInfo(PRIMARY_SOLVER, status, False, tuple(attempts),
                         time.perf_counter() - t0, comp, _recompiled(problem, prog))
    if status != cp.OPTIMAL_INACCURATE:
        raise SolverFailure(f"{what}: solver {PRIMARY_SOLVER} returned status '{status}'; "
                            "no certificate (check the plant and channel values)")
    warnings.warn(f"{what}: {PRIMARY_SOLVER} returned 'optimal_inaccurate'; retrying with "
                  f"{FALLBACK_SOLVER}", InaccurateSolutionWarning, stacklevel=3)
    status2 = _attempt(problem, FALLBACK_SOLVER, dict(FALLBACK_OPTIONS))
    attempts.append((FALLBACK_SOLVER, status2))
    if status2 == cp.OPTIMAL:
        return SolveInfo(FALLBACK_SOLVER, status2, True, tuple(attempts),
                         time.perf_counter() - t0, comp, True)
    status3 = _attempt(problem, PRIMARY_SOLVER, dict(solver_options or {}))  # keep Clarabel's
    attempts.append((PRIMARY_SOLVER, status3))
    if status3 not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        raise SolverFailure(f"{what}: solver {PRIMARY_SOLVER} returned status '{status3}' on "
                            f"the retry after {FALLBACK_SOLVER} returned '{status2}'")
    return SolveInfo(PRIMARY_SOLVER, cp.OPTIMAL_INACCURATE, True, tuple(attempts),
                     time.perf_counter() - t0, comp, True)


def _sym(M: np.ndarray) -> np.ndarray:
    return 0.5 * (M + M.T)


def _lyap_identity_trace(A: np.ndarray, scale: float, W: np.ndarray | None = None) -> float:
    """``tr L(sqrt(scale) A, I)`` (``tr(W L(.))`` with a weight): turns an eigenvalue deficit
    into a trace correction."""
    L = scipy.linalg.solve_discrete_lyapunov(np.sqrt(scale) * A, np.eye(A.shape[0]))
    return float(np.trace(L)) if W is None else float(np.sum(W * L.T))


def _scaled(ss: SteadyState) -> tuple[float, int, np.ndarray, np.ndarray, np.ndarray,
                                       np.ndarray]:
    """``(scale, n, A, Q, P_bar, P_n - P_bar)`` with covariances in units of ``tr P_OP``.

    Unit-scale data in the original coordinates (used by :mod:`design.lmi.coupled`);
    the LMIs of this module use the balanced coordinates of :mod:`design.lmi.balance`.
    """
    scale = ss.trace_P_open_loop
    return (scale, ss.plant.n, ss.plant.A, ss.plant.Q / scale, ss.P_bar / scale,
            (ss.P_noise - ss.P_bar) / scale)


@dataclass(frozen=True)
class LegitBound:
    """A checked certificate ``X >= E[P]`` on a set of vertices ``a``.

    Attributes
    ----------
    X : (n, n) ndarray
        The certificate.
    trace_X : float
        ``tr X`` as returned.
    J_upper : float
        Rigorous upper bound on ``J`` for every ``a`` in the vertex hull:
        ``tr X`` plus the correction for a negative slack eigenvalue.
    a : tuple of float
        Vertices.
    min_eig : tuple of float
        ``lambda_min`` of the slack ``X - a (A X A' + Q) - (1 - a) P_bar`` per vertex,
        in balanced coordinates (:mod:`design.lmi.balance`: relative to ``P_OP``).
    slack_norm : tuple of float
        ``|slack|_F / |X|_F`` per vertex (0 at a tight optimum).
    solve : SolveInfo
    slope : tuple of float
        ``d(min tr X)/d a_v`` per vertex from the duals ``Lambda_v``:
        ``<Lambda_v, A X A' + Q - P_bar>`` (for one vertex, ``dJ/da``; the
        outer LMI search multiplies by ``1 - gamma_bar`` for ``dJ/dmu``).
    """

    X: np.ndarray = field(repr=False)
    trace_X: float
    J_upper: float
    a: tuple[float, ...]
    min_eig: tuple[float, ...]
    slack_norm: tuple[float, ...]
    solve: SolveInfo
    slope: tuple[float, ...] = ()


@dataclass(frozen=True)
class EavesBound:
    """A checked certificate ``Y <= E[P^e]`` on a set of vertices ``gamma_e`` at ``mu``.

    Attributes mirror :class:`LegitBound`; ``J_e_lower`` is ``tr Y`` minus the
    correction for a negative slack eigenvalue; ``slope`` is ``dJ_e_lower/dmu``
    from the duals (a supergradient of the concave bound).
    """

    Y: np.ndarray = field(repr=False)
    trace_Y: float
    J_e_lower: float
    gamma_e: tuple[float, ...]
    mu: float
    min_eig: tuple[float, ...]
    slack_norm: tuple[float, ...]
    slope: float
    solve: SolveInfo


def _trace_with_err(b: Balanced, Xb: np.ndarray) -> tuple[float, float]:
    """``tr(W L X~ L') = <L' W L, X~>`` and a bound on its error (rounding and data)."""
    ex = b.exact
    val, err = inner(ex.W, Xb)
    return val, err + ex.err["W"] * b.n * float(np.linalg.norm(Xb, 2))


def _trace_bound(b: Balanced, Xb: np.ndarray, lower: bool) -> float:
    """:func:`_trace_with_err` rounded down (``lower``) or up past its error."""
    val, err = _trace_with_err(b, Xb)
    return val - err if lower else val + err


def _map_err(ex: ExactBalanced, Xb: np.ndarray) -> float:
    """Bound on the error of ``A~ X~ A~'`` from the data error of ``A~``."""
    eA, nA = ex.err["A"], float(np.linalg.norm(ex.A[0], 2))
    return (2 * eA * nA + eA * eA) * float(np.linalg.norm(Xb, 2))


def _legit_slack(b: Balanced, Xb: np.ndarray, a: float) -> tuple[np.ndarray, float]:
    """``X~ - a (A~ X~ A~' + Q~) - (1 - a) P~`` in double-double (design.lmi.rigorous)."""
    ex = b.exact
    av = dd_scalar(a)
    mapped = dd_add(congruence(ex.A, dd_const(Xb)), ex.Q)
    S, err = rounded([(1, dd_const(Xb)), (-1, dd_times(av, mapped)),
                      (-1, dd_times(dd_sub_scalar(dd_scalar(1.0), av), ex.P))])
    return S, err + a * (_map_err(ex, Xb) + ex.err["Q"]) + (1.0 - a) * ex.err["P"]


def _accepted(b: Balanced, w: tuple[float, float], mu: float) -> tuple[list[tuple[float, DD]],
                                                                        float]:
    """``w ((1 - mu) P~ + mu P_n~)`` as double-double terms (``w`` a double-double scalar),
    and the data error bound of the sum."""
    ex = b.exact
    m = dd_scalar(mu)
    terms: list[tuple[float, DD]] = [
        (1.0, dd_times(dd_scalar_mul(w, dd_sub_scalar(dd_scalar(1.0), m)), ex.P)),
        (1.0, dd_times(dd_scalar_mul(w, m), ex.Pn))]
    err = abs(w[0]) * ((1.0 - mu) * float(ex.err["P"]) + mu * float(ex.err["Pn"]))
    return terms, float(err * (1 + 4 * EPS))


def _eaves_slack(b: Balanced, Yb: np.ndarray, g: float, mu: float) -> tuple[np.ndarray, float]:
    """``g (A~ Y~ A~' + Q~) + (1 - g)((1 - mu) P~ + mu P_n~) - Y~`` in double-double."""
    ex = b.exact
    gv = dd_scalar(g)
    mapped = dd_add(congruence(ex.A, dd_const(Yb)), ex.Q)
    acc, acc_err = _accepted(b, dd_sub_scalar(dd_scalar(1.0), gv), mu)
    S, err = rounded([(1, dd_times(gv, mapped)), *acc, (-1, dd_const(Yb))])
    return S, err + g * (_map_err(ex, Yb) + ex.err["Q"]) + acc_err


def check_legit(X: np.ndarray | None, ss: SteadyState, a: tuple[float, ...], solve: SolveInfo,
                slope: tuple[float, ...] = (), *, Xb: np.ndarray | None = None,
                bal: Balanced | None = None) -> LegitBound:
    """Check ``X >= a (A X A' + Q) + (1 - a) P_bar`` with numpy at each vertex ``a``.

    On the certificate ``X = L X~ L'`` with the exact balanced data in double-double
    (:mod:`design.lmi.rigorous`): ``S~ >= -d I`` proven at every vertex gives
    ``J_upper = tr X + cost(d)``, a bound on the exact ``J`` of the plant's own
    double matrices whatever the rounding (pass ``Xb`` for a balanced ``X~``).
    """
    b = bal if bal is not None else balanced(ss)
    Xb = (_sym(np.asarray(Xb, dtype=float)) if Xb is not None
          else b.to_balanced(present(X, "X or Xb")))
    eigs, norms, deficit = [], [], 0.0
    for av in a:
        S, err = _legit_slack(b, Xb, av)
        e, d = proven_min_eig(S, err)
        eigs.append(e)
        norms.append(float(np.linalg.norm(S) / max(float(np.linalg.norm(Xb)), 1e-300)))
        deficit = max(deficit, d)
    tr = b.trace(Xb)
    J_upper = _trace_bound(b, Xb, lower=False) + deficit_cost(ss, max(a), deficit)
    return LegitBound(X=b.to_original(Xb), trace_X=tr, J_upper=J_upper, a=tuple(a),
                      min_eig=tuple(eigs), slack_norm=tuple(norms), solve=solve,
                      slope=tuple(slope))


def check_eaves(Y: np.ndarray | None, ss: SteadyState, gamma_e: tuple[float, ...], mu: float,
                solve: SolveInfo, slope: float = float("nan"), *, Yb: np.ndarray | None = None,
                bal: Balanced | None = None) -> EavesBound:
    """Check ``Y <= gamma_e (A Y A' + Q) + (1 - gamma_e)((1 - mu) P_bar + mu P_n)`` with numpy.

    On ``Y = L Y~ L'`` with the exact balanced data, like :func:`check_legit`.
    """
    b = bal if bal is not None else balanced(ss)
    Yb = (_sym(np.asarray(Yb, dtype=float)) if Yb is not None
          else b.to_balanced(present(Y, "Y or Yb")))
    eigs, norms, deficit = [], [], 0.0
    for g in gamma_e:
        S, err = _eaves_slack(b, Yb, g, mu)
        e, d = proven_min_eig(S, err)
        eigs.append(e)
        norms.append(float(np.linalg.norm(S) / max(float(np.linalg.norm(Yb)), 1e-300)))
        deficit = max(deficit, d)
    tr = b.trace(Yb)
    lower = _trace_bound(b, Yb, lower=True) - deficit_cost(ss, max(gamma_e), deficit)
    return EavesBound(Y=b.to_original(Yb), trace_Y=tr, J_e_lower=lower, gamma_e=tuple(gamma_e),
                      mu=float(mu), min_eig=tuple(eigs), slack_norm=tuple(norms),
                      slope=float(slope), solve=solve)


class LegitUpperLMI:
    """``min tr X`` s.t. ``X >= a_v (A X A' + Q) + (1 - a_v) P_bar`` for ``v = 1..vertices``.

    Built once (DPP); :meth:`solve` sets the ``a_v`` parameters and re-solves.

    Parameters
    ----------
    ss : SteadyState
        Plant matrices.
    vertices : int
        1 (nominal) or 2 (both ends of a ``gamma_bar`` interval).
    """

    def __init__(self, ss: SteadyState, *, vertices: int = 1):
        self.ss = ss
        self.bal = b = balanced(ss)
        self.scale, n, A, Qs, Ps = b.scale, b.n, b.A, b.Q, b.P
        self.X = cp.Variable((n, n), symmetric=True, name="X")
        self._A, self._Qs, self._Ps = A, Qs, Ps
        self.a = [cp.Parameter(nonneg=True, name=f"a{v}") for v in range(vertices)]
        self.cons = []
        for av in self.a:
            S = self.X - av * (A @ self.X @ A.T + Qs - Ps) - Ps  # slack, affine in a
            self.cons.append(0.5 * (S + S.T) >> 0)
        self.problem = cp.Problem(cp.Minimize(cp.sum(cp.multiply(b.W, self.X))), self.cons)

    def solve(self, a: tuple[float, ...], *, solver_options: dict[str, Any] | None = None
              ) -> LegitBound:
        """Certificate for the vertices ``a`` (one per parameter)."""
        for p, v in zip(self.a, a, strict=True):
            p.value = float(v)
        info = solve_problem(self.problem, what="upper-bound LMI on J (Lemma 2)",
                             solver_options=solver_options)
        Xs = self.X.value
        dS = self._A @ Xs @ self._A.T + self._Qs - self._Ps  # -d(slack)/da at the optimum
        slope = tuple(float(np.sum(np.asarray(c.dual_value) * dS)) * self.scale
                      if c.dual_value is not None else float("nan") for c in self.cons)
        return check_legit(None, self.ss, tuple(a), info, slope=slope, Xb=Xs, bal=self.bal)


class EavesLowerLMI:
    """``max tr Y`` s.t. ``Y <= g_v (A Y A' + Q) + (1 - g_v)((1 - mu) P_bar + mu P_n)``.

    Parameters ``g_v`` (the ``gamma_e`` vertices) and ``w_v = (1 - g_v) mu``
    keep the problem DPP (no product of two parameters).  The duals ``Lambda_v``
    give ``dJ_e_lower/dmu = sum_v (1 - g_v) <Lambda_v, P_n - P_bar>``.
    """

    def __init__(self, ss: SteadyState, *, vertices: int = 1):
        self.ss = ss
        self.bal = b = balanced(ss)
        self.scale, n, A, Qs, Ps, self._D = b.scale, b.n, b.A, b.Q, b.P, b.D
        self.Y = cp.Variable((n, n), symmetric=True, name="Y")
        self.g = [cp.Parameter(nonneg=True, name=f"g{v}") for v in range(vertices)]
        self.w = [cp.Parameter(nonneg=True, name=f"w{v}") for v in range(vertices)]
        self.cons = []
        for g, w in zip(self.g, self.w, strict=True):
            S = g * (A @ self.Y @ A.T + Qs) + (1 - g) * Ps + w * self._D - self.Y
            self.cons.append(0.5 * (S + S.T) >> 0)
        self.problem = cp.Problem(cp.Maximize(cp.sum(cp.multiply(b.W, self.Y))), self.cons)

    def solve(self, gamma_e: tuple[float, ...], mu: float, *,
              solver_options: dict[str, Any] | None = None) -> EavesBound:
        """Certificate at ``mu`` for the vertices ``gamma_e``, with the dual slope."""
        for g, w, gv in zip(self.g, self.w, gamma_e, strict=True):
            g.value = float(gv)
            w.value = float((1.0 - gv) * mu)
        info = solve_problem(self.problem, what="lower-bound LMI on J_e (Lemma 3)",
                             solver_options=solver_options)
        slope = 0.0
        for c, gv in zip(self.cons, gamma_e, strict=True):
            lam = c.dual_value
            if lam is not None:  # dp/dmu = sum_v <Lambda_v, dS_v/dmu>, in units of tr P_OP
                slope += (1.0 - gv) * float(np.sum(np.asarray(lam) * self._D))
        return check_eaves(None, self.ss, tuple(gamma_e), mu, info, slope=slope * self.scale,
                           Yb=self.Y.value, bal=self.bal)


class RobustConfidentialityLMI:
    """Smallest ``mu`` whose certified ``J_e`` lower bound reaches a target.

    ``min mu`` s.t. ``tr Y >= target`` and the eavesdropper LMI at every
    vertex ``g_v`` -- one SDP, since the LMI is jointly linear in ``(Y, mu)``.
    """

    def __init__(self, ss: SteadyState, *, vertices: int = 2):
        self.ss = ss
        b = balanced(ss)
        self.scale, n, A, Qs, Ps, D = b.scale, b.n, b.A, b.Q, b.P, b.D
        self.Y = cp.Variable((n, n), symmetric=True, name="Y")
        self.mu = cp.Variable(name="mu")
        self.g = [cp.Parameter(nonneg=True, name=f"g{v}") for v in range(vertices)]
        self.target = cp.Parameter(name="target")
        cons = [self.mu >= 0, self.mu <= 1, cp.sum(cp.multiply(b.W, self.Y)) >= self.target]
        for g in self.g:
            S = g * (A @ self.Y @ A.T + Qs) + (1 - g) * Ps + ((1 - g) * self.mu) * D - self.Y
            cons.append(0.5 * (S + S.T) >> 0)
        self.problem = cp.Problem(cp.Minimize(self.mu), cons)

    def solve(self, gamma_e: tuple[float, ...], target: float, *,
              solver_options: dict[str, Any] | None = None) -> tuple[float, SolveInfo]:
        """Return ``(mu_min, info)`` for the target ``J_e >= target``."""
        for g, gv in zip(self.g, gamma_e, strict=True):
            g.value = float(gv)
        self.target.value = float(target / self.scale)
        info = solve_problem(self.problem, what="robust confidentiality SDP (min mu)",
                             solver_options=solver_options)
        return float(present(self.mu.value, "mu after a solve")), info


#: Problems kept per thread by :func:`cached_lmi` (least recently used dropped).
CACHE_SIZE = 64


L = TypeVar("L")


def cached_lmi(cls: Callable[..., L], ss: SteadyState, *, vertices: int) -> L:
    """A built LMI problem of class ``cls`` for this plant, reused across designs.

    Problems are keyed by the matrices they hold as constants (``A``, ``Q``,
    ``P_bar``, ``P_n``) and the number of vertices, so designing the same
    plant again is a DPP re-solve, not a recompilation.  The cache is per
    thread (a cvxpy problem holds its parameter values and solution).
    """
    key = (cls.__name__, int(vertices), ss.plant.A.tobytes(), ss.plant.Q.tobytes(),
           ss.P_bar.tobytes(), ss.P_noise.tobytes(),
           None if ss.plant.W is None else ss.plant.W.tobytes())  # the objective's weight
    return cached_problem(key, ss, lambda: cls(ss, vertices=vertices))


def cached_problem(key: tuple, ss: SteadyState, build: Callable[[], L]) -> L:
    """The problem cached under ``key`` in this thread, built by ``build()`` if absent.

    The cache keeps the :data:`CACHE_SIZE` most recently used problems; a reused
    problem gets ``ss`` (the same matrices, possibly a new object).
    """
    cache = getattr(_LOCAL, "cache", None)
    if cache is None:
        cache = _LOCAL.cache = OrderedDict()
    lmi = cache.get(key)
    if lmi is None:
        lmi = cache[key] = build()
        if len(cache) > CACHE_SIZE:
            cache.popitem(last=False)
    else:
        cache.move_to_end(key)
        lmi.ss = ss
    return lmi
