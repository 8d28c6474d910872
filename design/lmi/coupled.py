"""Coupled-Lyapunov LMIs for Gilbert-Elliott channels, with vertex certificates
(docs/theory.md §10.4).

Conditional form (§10.2): ``Z_s = E[P | s]`` satisfies
``Z_s = c_s A (sum_r p_sr Z_r) A' + c_s Q + (1 - c_s) V`` (two-state chains are
reversible) and ``J = sum_s pi_s tr Z_s``.  So

    Z_s >= c_s A (sum_r p_sr Z_r) A' + c_s Q + (1 - c_s) P_bar   for s = g, b

implies ``Z_s >= E[P | s]`` (the difference ``D`` obeys ``D >= T(D)``, ``T``
positive with ``rho(T) < 1``), and the reverse inequalities with the
eavesdropper's data imply ``Y_s <= E[P^e | s]``; the eavesdropper's LMI is
jointly linear in ``(Y, mu)``.

**Vertices.**  For fixed ``Z`` the right-hand side of row ``s`` is affine in
``c_s`` and in the row ``p_s.`` of the transition matrix, hence multi-affine
on the box of ``(l_good, l_bad, p_gb, p_bg)`` (each row of a two-state
transition matrix is a segment of the simplex, parametrised by one
probability); a multi-affine matrix function is a convex combination of its
values at the vertices, so LMIs that hold at the vertices hold on the box.
The stationary weights ``pi`` enter only the objective; ``pi_bad`` ranges over
``[pi_lo, pi_hi]`` (its extremes are at vertices), so the certified bounds
are ``max`` (user) / ``min`` (eavesdropper) of ``sum_s pi_s tr Z_s`` over
those two ends.

**Rigorous check** (docs/numerics.md).  The LMIs are posed in the balanced
coordinates of :mod:`design.lmi.balance` (``Z_s = L Z~_s L'``, ``L L' = P_OP``),
and every certificate is checked like the i.i.d. ones (:mod:`design.lmi.rigorous`):
the slack of every row at every vertex is formed in double-double from the exact
balanced data, with ``c_s``, ``1 - c_s`` and the transition probabilities
``1 - p_gb``, ``1 - p_bg`` in double-double, and its smallest eigenvalue is proven
``>= -d`` (rounding and data errors included).  Then ``S_s >= -d L L'`` and the
difference ``D_s = Z_s - E[P | s]`` obeys ``D >= T(D) - d P_OP'``; since
``T^j(M)_s <= c_max^j A^j M A'^j`` for a state-independent ``M >= 0``,
``D_s >= -d L(sqrt(c_max) A, P_OP')``, which moves the bound by at most
:func:`design.lmi.rigorous.deficit_cost` at ``c_max``.  The traces carry their own
error bounds and the range of ``pi_bad`` is widened by its rounding, so a bound
marked ``valid`` is a proven bound of the plant's own double matrices.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cvxpy as cp
import numpy as np

from eavesguard.design.lmi.balance import Balanced, balanced
from eavesguard.design.lmi.problems import (
    SolveInfo,
    _accepted,
    _sym,
    _trace_with_err,
    cached_problem,
    solve_problem,
)
from eavesguard.design.lmi.rigorous import (
    DD,
    congruence,
    dd_const,
    dd_scalar,
    dd_scalar_mul,
    dd_sub_scalar,
    dd_times,
    deficit_cost,
    proven_min_eig,
    rounded,
)
from eavesguard.models.base.errors import SolverFailure
from eavesguard.models.base.records import record_dict
from eavesguard.models.base.validation import present
from eavesguard.models.expectations.steady import SteadyState
from eavesguard.models.linalg.doubled import EPS, dd_add
from eavesguard.models.system.gilbert_elliott import GilbertElliott

__all__ = ["MarkovBound", "MarkovLegitUpperLMI", "MarkovEavesLowerLMI",
           "markov_confidential_mu", "check_markov_bound", "cached_markov_lmi"]


@dataclass(frozen=True)
class MarkovBound:
    """A checked coupled-Lyapunov certificate over a box of Gilbert-Elliott chains.

    Attributes
    ----------
    kind : {"legit upper", "eaves lower"}
    mu : float
    Z : (2, n, n) ndarray
        ``Z_s``, bounds of ``E[P | s]`` (user, from above) or ``E[P^e | s]``
        (eavesdropper, from below) at every chain of the box.
    bound : float
        Certified ``max J`` (user) or ``min J_e`` (eavesdropper) over the box,
        corrected for the slack's eigenvalue deficit.
    raw : float
        The LMI's objective before the correction.
    min_slack : float
        Smallest eigenvalue of every slack at every vertex (relative to ``tr P_OP``).
    vertices : int
    solve : SolveInfo
    valid : bool
        ``bound`` is proven (module docstring, "Rigorous check"); ``False``: ``bound``
        is ``nan`` (a deficit where ``c_max rho(A)^2 >= 1``).
    """

    kind: str
    mu: float
    Z: np.ndarray
    bound: float
    raw: float
    min_slack: float
    vertices: int
    solve: SolveInfo
    valid: bool = True

    def __str__(self) -> str:
        return f"MarkovBound({self.kind}, mu = {self.mu:.6g}, bound = {self.bound:.6g})"

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return record_dict(self)


_BALANCED: dict[tuple, Balanced] = {}


def _balanced(ss: SteadyState) -> Balanced:
    """:func:`design.lmi.balance.balanced`, kept for the last few plants (the exact
    double-double congruences cost about 0.1 s; grids of checks reuse them)."""
    W = ss.plant.W
    key = (ss.plant.A.tobytes(), ss.plant.Q.tobytes(), ss.P_bar.tobytes(),
           ss.P_noise.tobytes(), ss.P_open_loop.tobytes(), None if W is None else W.tobytes())
    if key not in _BALANCED:
        if len(_BALANCED) >= 8:
            _BALANCED.pop(next(iter(_BALANCED)))
        _BALANCED[key] = balanced(ss)
    return _BALANCED[key]


def _pi_ends(box: GilbertElliott) -> tuple[float, float]:
    return box.bad_share_range()


def _pi_ends_widened(box: GilbertElliott) -> tuple[float, float]:
    """``[pi_lo, pi_hi]`` widened past the rounding of ``p_gb / (p_gb + p_bg)``."""
    lo, hi = _pi_ends(box)
    return max(0.0, lo * (1 - 4 * EPS)), min(1.0, hi * (1 + 4 * EPS))


def _dd_add_scalar(x: tuple[float, float], y: tuple[float, float]) -> tuple[float, float]:
    return dd_sub_scalar(x, (-y[0], -y[1]))


def _rows(chain: GilbertElliott) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """The transition matrix's rows in double-double (``1 - p`` exact to ``eps^2``)."""
    one = dd_scalar(1.0)
    gb, bg = dd_scalar(chain.p_gb), dd_scalar(chain.p_bg)
    return [(dd_sub_scalar(one, gb), gb), (bg, dd_sub_scalar(one, bg))]


def _c_dd(chain: GilbertElliott, mu: float, upper: bool) -> list[tuple[float, float]]:
    """``c_s`` in double-double: ``l + (1 - l) mu`` (user) or ``l`` (eavesdropper)."""
    out = []
    for loss in (chain.loss_good, chain.loss_bad):
        lv = dd_scalar(loss)
        if upper:
            lv = _dd_add_scalar(lv, dd_scalar_mul(dd_sub_scalar(dd_scalar(1.0), lv),
                                                  dd_scalar(mu)))
        out.append(lv)
    return out


def _row_slack(b: Balanced, Zb: np.ndarray, s: int, c: tuple[float, float],
               row: tuple[tuple[float, float], tuple[float, float]], mu: float,
               upper: bool) -> tuple[np.ndarray, float]:
    """Slack of row ``s`` in double-double and its error bound (module docstring)."""
    ex = b.exact
    M: DD = dd_add(dd_times(row[0], dd_const(Zb[0])), dd_times(row[1], dd_const(Zb[1])))
    m_norm = float(np.linalg.norm(Zb[0], 2) + np.linalg.norm(Zb[1], 2))
    mapped = dd_times(c, dd_add(congruence(ex.A, M), ex.Q))
    one_c = dd_sub_scalar(dd_scalar(1.0), c)
    cv = abs(c[0])
    n = b.n
    eA, nA = ex.err["A"], float(np.linalg.norm(ex.A[0], 2))  # data error of A~ (as _map_err)
    err = cv * ((2 * eA * nA + eA * eA) * m_norm + ex.err["Q"]) \
        + 8 * (n + 2) * EPS * EPS * cv * float(np.linalg.norm(ex.A[0], 2)) ** 2 * m_norm
    if upper:
        S, e = rounded([(1, dd_const(Zb[s])), (-1, mapped), (-1, dd_times(one_c, ex.P))])
        return S, e + err + abs(one_c[0]) * ex.err["P"]
    acc, acc_err = _accepted(b, one_c, mu)
    S, e = rounded([(1, mapped), *acc, (-1, dd_const(Zb[s]))])
    return S, e + err + acc_err


def check_markov_bound(Z: np.ndarray | None, ss: SteadyState, box: GilbertElliott, mu: float,
                       *, kind: str, Zb: np.ndarray | None = None,
                       bal: Balanced | None = None) -> tuple[float, float]:
    """Smallest slack eigenvalue over the vertices and the proven certified bound.

    Parameters
    ----------
    Z : (2, n, n) ndarray or None
        Candidate certificate (in the plant's units); or pass the balanced ``Zb``.
    ss : SteadyState
    box : GilbertElliott
        The chain box (user under attack, or eavesdropper).
    mu : float
    kind : {"legit upper", "eaves lower"}
    Zb : (2, n, n) ndarray, optional
        The certificate in balanced coordinates (``Z_s = L Zb_s L'``).
    bal : Balanced, optional

    Returns
    -------
    min_slack : float
        ``lambda_min`` of the balanced slacks (relative to ``P_OP``; ``>= 0``: every
        vertex LMI holds up to rounding).
    bound : float
        Proven ``max J`` / ``min J_e`` over the box implied by the certificate
        (module docstring; ``nan`` when nothing is proven).
    """
    b = bal if bal is not None else _balanced(ss)
    Zb = (np.stack([_sym(np.asarray(z, dtype=float)) for z in Zb]) if Zb is not None
          else np.stack([b.to_balanced(z) for z in present(Z, "Z or Zb")]))
    upper = kind == "legit upper"
    worst, deficit, c_max = np.inf, 0.0, 0.0
    for v in box.vertices():
        cs, rows = _c_dd(v, mu, upper), _rows(v)
        for s in (0, 1):
            e, d = proven_min_eig(*_row_slack(b, Zb, s, cs[s], rows[s], mu, upper))
            worst, deficit = min(worst, e), max(deficit, d)
            c_max = max(c_max, (cs[s][0] + cs[s][1]) * (1 + 2 * EPS))
    return float(worst), _objective_bound(b, ss, Zb, box, upper, deficit, c_max)


def _objective_bound(b: Balanced, ss: SteadyState, Zb: np.ndarray, box: GilbertElliott,
                     upper: bool, deficit: float, c_max: float) -> float:
    """``max`` / ``min`` over ``pi_bad`` of ``sum_s pi_s tr(W Z_s)``, rounded outwards,
    moved by the deficit's cost."""
    sign = 1.0 if upper else -1.0
    tr = []
    for s in (0, 1):
        val, err = _trace_with_err(b, Zb[s])
        tr.append(val + sign * err)
    ends = [(1 - p) * tr[0] + p * tr[1] for p in _pi_ends_widened(box)]
    best = max(ends) if upper else min(ends)
    best += sign * 4 * EPS * (abs(tr[0]) + abs(tr[1]))
    if deficit > 0 and c_max * float(np.max(np.abs(np.linalg.eigvals(ss.plant.A)))) ** 2 >= 1:
        return float("nan")  # T need not be a contraction: nothing is proven
    cost = deficit_cost(ss, min(c_max, 1.0), deficit)
    if not np.isfinite(cost) or cost < 0:
        return float("nan")
    return float(best + sign * cost)


def _cp_trace(W: np.ndarray):
    """``<W, Z~>`` of a cvxpy matrix (balanced trace weight, docs/theory.md §11.3)."""
    return lambda Z: cp.sum(cp.multiply(W, Z))  # W symmetric: sum W_ij Z_ij = tr(W Z)


class _CoupledLMI:
    """Shared construction: variables ``Z~_g, Z~_b`` on balanced data
    (:mod:`design.lmi.balance`), one LMI pair per vertex, ``mu`` a parameter (DPP:
    re-solves do not recompile)."""

    def __init__(self, ss: SteadyState, box: GilbertElliott, *, upper: bool):
        self.ss, self.box, self.upper = ss, box, upper
        self.bal = b = _balanced(ss)
        self.scale, n, A, Qs, Ps, dPs = b.scale, b.n, b.A, b.Q, b.P, b.D
        self.Z = [cp.Variable((n, n), symmetric=True, name=f"Z{s}") for s in (0, 1)]
        self.mu = cp.Parameter(nonneg=True, name="mu")
        self.cons = []
        for v in box.vertices():
            loss, P = v.losses, v.transition_matrix
            for s in (0, 1):
                if upper:
                    c = loss[s] + (1.0 - loss[s]) * self.mu  # parameter-affine
                    U = c * (Qs - Ps) + Ps
                else:
                    c = loss[s]
                    U = c * Qs + (1.0 - c) * (Ps + self.mu * dPs)
                R = c * (A @ (P[s, 0] * self.Z[0] + P[s, 1] * self.Z[1]) @ A.T) + U
                S = self.Z[s] - R if upper else R - self.Z[s]
                self.cons.append(0.5 * (S + S.T) >> 0)
        lo, hi = _pi_ends(box)
        self.t = cp.Variable(name="t")
        tr = _cp_trace(b.W)
        ends = [(1 - p) * tr(self.Z[0]) + p * tr(self.Z[1]) for p in (lo, hi)]
        if upper:
            self.problem = cp.Problem(cp.Minimize(self.t), self.cons + [self.t >= e for e in ends])
        else:
            self.problem = cp.Problem(cp.Maximize(self.t), self.cons + [self.t <= e for e in ends])

    def solve(self, mu: float, *, solver_options: dict | None = None) -> MarkovBound:
        """Certificate at ``mu``, checked rigorously (:func:`check_markov_bound`)."""
        self.mu.value = float(mu)
        kind = "legit upper" if self.upper else "eaves lower"
        info = solve_problem(self.problem, what=f"coupled-Lyapunov {kind} LMI (§10.4)",
                             solver_options=solver_options)
        Zb = np.stack([_sym(present(z.value, "Z after a solve")) for z in self.Z])
        slack, bound = check_markov_bound(None, self.ss, self.box, float(mu), kind=kind,
                                          Zb=Zb, bal=self.bal)
        Z = np.stack([self.bal.to_original(z) for z in Zb])
        return MarkovBound(kind=kind, mu=float(mu), Z=Z, bound=bound,
                           raw=float(present(self.t.value, "t after a solve")) * self.scale,
                           min_slack=slack, vertices=len(self.box.vertices()), solve=info,
                           valid=bool(np.isfinite(bound)))


class MarkovLegitUpperLMI(_CoupledLMI):
    """``min max_pi sum_s pi_s tr Z_s`` s.t. the user's coupled LMIs at every vertex.

    Parameters
    ----------
    ss : SteadyState
    box : GilbertElliott
        The user's chain under attack (point or box).
    """

    def __init__(self, ss: SteadyState, box: GilbertElliott):
        super().__init__(ss, box, upper=True)


class MarkovEavesLowerLMI(_CoupledLMI):
    """``max min_pi sum_s pi_s tr Y_s`` s.t. the eavesdropper's coupled LMIs at every vertex.

    Parameters
    ----------
    ss : SteadyState
    box : GilbertElliott
        The eavesdropper's chain (point or box).
    """

    def __init__(self, ss: SteadyState, box: GilbertElliott):
        super().__init__(ss, box, upper=False)


def markov_confidential_mu(ss: SteadyState, box: GilbertElliott, level: float, *,
                           solver_options: dict | None = None) -> float:
    """Smallest ``mu`` whose certified ``min J_e`` over the box reaches ``level``.

    One SDP, jointly linear in ``(Y, mu)``: ``min mu`` s.t. the eavesdropper's
    coupled LMIs at every vertex and ``sum_s pi_s tr Y_s >= level`` at both
    ends of ``pi_bad``.  Returns ``inf`` when even ``mu = 1`` cannot.
    """
    b = _balanced(ss)
    scale, n, A, Qs, Ps, dPs = b.scale, b.n, b.A, b.Q, b.P, b.D
    Y = [cp.Variable((n, n), symmetric=True) for _ in (0, 1)]
    mu = cp.Variable()
    cons = [mu >= 0, mu <= 1]
    for v in box.vertices():
        loss, P = v.losses, v.transition_matrix
        for s in (0, 1):
            R = loss[s] * (A @ (P[s, 0] * Y[0] + P[s, 1] * Y[1]) @ A.T) + loss[s] * Qs \
                + (1.0 - loss[s]) * (Ps + mu * dPs)
            S = R - Y[s]
            cons.append(0.5 * (S + S.T) >> 0)
    for p in _pi_ends(box):
        tr = _cp_trace(b.W)
        cons.append((1 - p) * tr(Y[0]) + p * tr(Y[1]) >= level / scale)
    problem = cp.Problem(cp.Minimize(mu), cons)
    try:
        solve_problem(problem, what="coupled-Lyapunov confidentiality SDP (§10.4)",
                      solver_options=solver_options)
    except SolverFailure:  # infeasible: no mu reaches the level
        if problem.status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE):
            return float("inf")
        raise
    return float(present(mu.value, "mu after a solve"))


def cached_markov_lmi(cls: type, ss: SteadyState, box: GilbertElliott) -> _CoupledLMI:
    """A built coupled-Lyapunov LMI for this plant and chain box, reused across designs.

    Keyed by the matrices held as constants (``A``, ``Q``, ``P_bar``, ``P_n``)
    and the box, so designing the same plant and channel again is a DPP
    re-solve, not a recompilation (:func:`design.lmi.problems.cached_problem`).
    """
    key = (cls.__name__, ss.plant.A.tobytes(), ss.plant.Q.tobytes(), ss.P_bar.tobytes(),
           ss.P_noise.tobytes(), repr(box.to_dict()),
           None if ss.plant.W is None else ss.plant.W.tobytes())  # the objective's weight
    return cached_problem(key, ss, lambda: cls(ss, box))
