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

Every certificate is checked with numpy: the smallest eigenvalue ``-eps`` of
every slack at every vertex turns into the rigorous correction
``eps tr L(sqrt(c_max) A, I)`` of the bound (``T^j(I)_s <= c_max^j A^j A'^j``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cvxpy as cp
import numpy as np

from eavesguard.design.lmi.problems import (
    SolveInfo,
    _lyap_identity_trace,
    _scaled,
    cached_problem,
    solve_problem,
)
from eavesguard.models.base.errors import SolverFailure
from eavesguard.models.base.records import record_dict
from eavesguard.models.base.validation import present
from eavesguard.models.expectations.steady import SteadyState, weighted_trace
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
    """

    kind: str
    mu: float
    Z: np.ndarray
    bound: float
    raw: float
    min_slack: float
    vertices: int
    solve: SolveInfo

    def __str__(self) -> str:
        return f"MarkovBound({self.kind}, mu = {self.mu:.6g}, bound = {self.bound:.6g})"

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return record_dict(self)


def _pi_ends(box: GilbertElliott) -> tuple[float, float]:
    return box.bad_share_range()


def _rhs(A: np.ndarray, c: np.ndarray, P: np.ndarray, Z: Any, U: list) -> list:
    """``c_s A (sum_r p_sr Z_r) A' + U_s`` for both states (numpy or cvxpy ``Z``)."""
    return [c[s] * (A @ (P[s, 0] * Z[0] + P[s, 1] * Z[1]) @ A.T) + U[s] for s in (0, 1)]


def check_markov_bound(Z: np.ndarray, ss: SteadyState, box: GilbertElliott, mu: float, *,
                       kind: str) -> tuple[float, float]:
    """Smallest slack eigenvalue over the vertices and the corrected certified bound.

    Parameters
    ----------
    Z : (2, n, n) ndarray
        Candidate certificate (in the plant's units).
    ss : SteadyState
    box : GilbertElliott
        The chain box (user under attack, or eavesdropper).
    mu : float
    kind : {"legit upper", "eaves lower"}

    Returns
    -------
    min_slack : float
        Relative to ``tr P_OP`` (``>= 0``: every vertex LMI holds exactly).
    bound : float
        Rigorous ``max J`` / ``min J_e`` over the box implied by ``Z``.
    """
    A, scale, worst, c_max = ss.plant.A, ss.trace_P_open_loop, np.inf, 0.0
    upper = kind == "legit upper"
    for v in box.vertices():
        c, U = _data(ss, v, mu, upper)
        slack = [(Z[s] - R) if upper else (R - Z[s])
                 for s, R in enumerate(_rhs(A, c, v.transition_matrix, Z, U))]
        worst = min(worst, min(float(np.linalg.eigvalsh(0.5 * (S + S.T))[0]) for S in slack))
        c_max = max(c_max, float(c.max()))
    lo, hi = _pi_ends(box)
    W = ss.plant.W  # tr(W Z_s) with the plant's weight (docs/theory.md §11.3)
    traces = np.array([weighted_trace(W, Z[0]), weighted_trace(W, Z[1])])
    ends = [(1 - p) * traces[0] + p * traces[1] for p in (lo, hi)]
    deficit = max(0.0, -worst) * _lyap_identity_trace(A, c_max, W)  # rho(sqrt(c_max) A) < 1
    bound = max(ends) + deficit if upper else min(ends) - deficit
    return worst / scale, float(bound)


def _cp_trace(W: np.ndarray | None):
    """``tr Z`` or ``tr(W Z)`` of a cvxpy matrix (the plant's weight, docs/theory.md §11.3)."""
    if W is None:
        return cp.trace
    return lambda Z: cp.sum(cp.multiply(W, Z))  # W symmetric: sum W_ij Z_ij = tr(W Z)


def _data(ss: SteadyState, chain: GilbertElliott, mu: float, upper: bool):
    """``c`` and the constant terms ``U_s`` of one point chain (plant units)."""
    loss = chain.losses
    if upper:
        c = loss + (1.0 - loss) * mu  # user: lost or noise
        return c, [c[s] * ss.plant.Q + (1.0 - c[s]) * ss.P_bar for s in (0, 1)]
    V = (1.0 - mu) * ss.P_bar + mu * ss.P_noise
    return loss, [loss[s] * ss.plant.Q + (1.0 - loss[s]) * V for s in (0, 1)]


class _CoupledLMI:
    """Shared construction: variables ``Z_g, Z_b`` on unit-scale data, one LMI pair per
    vertex, ``mu`` a parameter (DPP: re-solves do not recompile)."""

    def __init__(self, ss: SteadyState, box: GilbertElliott, *, upper: bool):
        self.ss, self.box, self.upper = ss, box, upper
        self.scale, n, A, Qs, Ps, dPs = _scaled(ss)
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
        tr = _cp_trace(ss.plant.W)
        ends = [(1 - p) * tr(self.Z[0]) + p * tr(self.Z[1]) for p in (lo, hi)]
        if upper:
            self.problem = cp.Problem(cp.Minimize(self.t), self.cons + [self.t >= e for e in ends])
        else:
            self.problem = cp.Problem(cp.Maximize(self.t), self.cons + [self.t <= e for e in ends])

    def solve(self, mu: float, *, solver_options: dict | None = None) -> MarkovBound:
        """Certificate at ``mu``, checked with numpy (:func:`check_markov_bound`)."""
        self.mu.value = float(mu)
        kind = "legit upper" if self.upper else "eaves lower"
        info = solve_problem(self.problem, what=f"coupled-Lyapunov {kind} LMI (§10.4)",
                             solver_options=solver_options)
        Z = np.stack([present(z.value, "Z after a solve") for z in self.Z]) * self.scale
        Z = 0.5 * (Z + np.swapaxes(Z, 1, 2))
        slack, bound = check_markov_bound(Z, self.ss, self.box, float(mu), kind=kind)
        return MarkovBound(kind=kind, mu=float(mu), Z=Z, bound=bound,
                           raw=float(present(self.t.value, "t after a solve")) * self.scale,
                           min_slack=slack,
                           vertices=len(self.box.vertices()), solve=info)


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
    scale, n, A, Qs, Ps, dPs = _scaled(ss)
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
        tr = _cp_trace(ss.plant.W)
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
