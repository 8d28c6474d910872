"""A certified lower bound on ``J_e`` over a ``gamma_e`` interval, tight to a tolerance.

docs/theory.md §2, fact 4 (robust part).  One ``Y`` shared by both ends of an
interval of width ``2h`` (the vertex certificate) lies below the true worst
case by ``O(h)``: near an interior minimum of ``J_e(g)`` the derivative
``dE[P^e]/dg`` is indefinite, and a constant ``Y`` must stay below
``E[P^e](g)`` in every direction over the whole piece.  A certificate that is
**affine in g**, ``Y(g) = Y0 + (g - c) Y1`` on ``[c - h, c + h]``, can follow
``E[P^e](g)`` to first order, and the bound's gap is ``O(h^2)``.  The LMI
slack is then quadratic in ``t = g - c``,

    F(t) = g (A Y(g) A' + Q) + (1 - g) P_m - Y(g) = F0 + t F1 + t^2 F2,
    F0 = c (A Y0 A' + Q) + (1 - c) P_m - Y0,
    F1 = A Y0 A' + Q + c A Y1 A' - P_m - Y1,      F2 = A Y1 A',

(``P_m = (1 - mu) P_bar + mu P_n``), and ``F(t) >= 0`` on ``|t| <= h`` holds when
(S-procedure; Lukacs' representation of a quadratic nonnegative on an interval)

    F(t) = [I; tI]' M [I; tI] + (h^2 - t^2) G,   M = [[F0 - h^2 G, N], [N', F2 + G]] >= 0,
    G >= 0,  N + N' = F1.

Then ``Y(g) <= E[P^e](g)`` for every ``g`` in the piece (``E - Y = L(sqrt(g) A,
F) >= 0``), so ``tr Y(g) <= J_e(g)``; the piece's bound is ``min(tr Y(c - h),
tr Y(c + h))`` (``tr Y`` is affine), maximised by one SDP that is jointly
linear in ``(Y0, Y1, G, N)`` and written once per plant with cvxpy
parameters (DPP).  The returned matrices are checked with numpy: if ``M >=
-dM I`` and ``G >= -dG I`` then ``F(t) >= -(dM (1 + h^2) + dG h^2) I`` and the
bound is lowered by that times ``tr L(sqrt(c + h) A, I)`` -- rigorous
whatever the solver's accuracy.

:func:`subdivided_eaves_bound` cuts the interval in halves, adaptively, only
where a piece's bound is below ``(1 - rtol) W`` with ``W`` the true worst case
(:mod:`design.mu.worst_case`), until every piece clears it: the certified bound
``min_k bound_k`` is then within ``rtol`` of ``W``.  With a gap ``O(h^2)`` the
pieces near the minimiser halve about ``log2(1 / sqrt(rtol))`` times and the
others stop early; a negative bound, or a gap still above ``rtol`` at
``max_pieces``, raises :class:`models.base.errors.SolverFailure`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import cvxpy as cp
import numpy as np

from eavesguard.design.lmi.balance import Balanced, balanced
from eavesguard.design.lmi.problems import (
    SolveInfo,
    _accepted,
    _map_err,
    _sym,
    _trace_with_err,
    cached_lmi,
    solve_problem,
)
from eavesguard.design.lmi.rigorous import (
    congruence,
    dd_const,
    dd_scalar,
    dd_sub_scalar,
    dd_times,
    deficit_cost,
    proven_min_eig,
    rounded,
)
from eavesguard.design.settings import EAVES_CERT_RTOL, EAVES_MAX_PIECES
from eavesguard.models.base.errors import SolverFailure
from eavesguard.models.base.validation import present
from eavesguard.models.expectations.steady import SteadyState
from eavesguard.models.linalg.doubled import EPS, dd_add

__all__ = ["AffineEavesLMI", "EavesPiece", "EavesPieces", "subdivided_eaves_bound",
           "check_positive"]


@dataclass(frozen=True)
class EavesPiece:
    """One piece ``[lo, hi]`` of the ``gamma_e`` interval and its checked bound.

    Attributes
    ----------
    lo, hi : float
        The piece.
    bound : float
        Rigorous lower bound on ``J_e`` over the piece (after the eigenvalue correction).
    min_eig : float
        Smallest eigenvalue of the Gram matrices ``M`` and ``G`` (relative to
        ``tr P_OP``), computed with numpy; ``>= 0`` up to rounding.
    Y_lo, Y_hi : (n, n) ndarray
        The certificate ``Y(g)`` at the two ends.
    """

    lo: float
    hi: float
    bound: float
    min_eig: float
    Y_lo: np.ndarray = field(repr=False)
    Y_hi: np.ndarray = field(repr=False)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (without the matrices)."""
        return {"lo": self.lo, "hi": self.hi, "bound": self.bound, "min_eig": self.min_eig}


@dataclass(frozen=True)
class EavesPieces:
    """A subdivided certificate of ``J_e >= bound`` over a ``gamma_e`` interval at ``mu``.

    Attributes
    ----------
    pieces : tuple of EavesPiece
        In increasing ``gamma_e``.
    bound : float
        Certified lower bound over the interval: the smallest piece bound.
    worst_case : float
        True worst case ``min_g J_e(g, mu)`` (:mod:`design.mu.worst_case`).
    gamma_e : float
        Where the true worst case is attained.
    rtol : float
        Required relative gap; ``gap = (worst_case - bound) / worst_case <= rtol``.
    gap : float
    mu : float
    solves : int
        LMI solves spent.
    solve : SolveInfo
        Of the critical piece.
    """

    pieces: tuple[EavesPiece, ...]
    bound: float
    worst_case: float
    gamma_e: float
    rtol: float
    gap: float
    mu: float
    solves: int
    solve: SolveInfo = field(repr=False)

    @property
    def critical(self) -> EavesPiece:
        """The piece with the smallest bound."""
        return min(self.pieces, key=lambda p: p.bound)

    def __str__(self) -> str:
        return (f"J_e >= {self.bound:.10g} certified on {len(self.pieces)} pieces (true worst "
                f"case {self.worst_case:.10g} at gamma_e = {self.gamma_e:.6g}, gap {self.gap:.2g}"
                f" <= {self.rtol:g})")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {"pieces": [p.to_dict() for p in self.pieces], "bound": self.bound,
                "worst_case": self.worst_case, "gamma_e": self.gamma_e, "rtol": self.rtol,
                "gap": self.gap, "mu": self.mu, "solves": self.solves,
                "solve": self.solve.to_dict()}


class AffineEavesLMI:
    """``max t`` s.t. ``t <= tr Y(c -+ h)`` and the S-procedure LMI (module docstring).

    Parameters ``c``, ``h``, ``h^2``, ``1 - c``, ``mu`` and ``(1 - c) mu`` keep it
    DPP; posed in balanced coordinates with traces in the original ones
    (:mod:`design.lmi.balance`).
    """

    def __init__(self, ss: SteadyState, *, vertices: int = 2):
        self.ss = ss
        self.bal = b = balanced(ss)
        self.scale, n, A, Qs, Ps, D = b.scale, b.n, b.A, b.Q, b.P, b.D
        self.Y0 = cp.Variable((n, n), symmetric=True, name="Y0")
        self.Y1 = cp.Variable((n, n), symmetric=True, name="Y1")
        self.G = cp.Variable((n, n), symmetric=True, name="G")
        self.Z = cp.Variable((n, n), name="Z")  # N = F1 / 2 + (Z - Z')
        self.t = cp.Variable(name="t")
        names = ("c", "h", "h2", "one_minus_c", "mu", "w")
        self.p = {k: cp.Parameter(nonneg=True, name=k) for k in names}
        c, h, h2, omc, mu, w = (self.p[k] for k in names)
        AY0, AY1 = A @ self.Y0 @ A.T, A @ self.Y1 @ A.T
        F0 = c * (AY0 + Qs) + omc * Ps + w * D - self.Y0
        F1 = AY0 + Qs + c * AY1 - Ps - mu * D - self.Y1
        N = 0.5 * F1 + (self.Z - self.Z.T)
        M = cp.bmat([[F0 - h2 * self.G, N], [N.T, AY1 + self.G]])
        tr0, tr1 = cp.sum(cp.multiply(b.W, self.Y0)), cp.sum(cp.multiply(b.W, self.Y1))
        cons = [0.5 * (M + M.T) >> 0, self.G >> 0, self.t <= tr0 - h * tr1,
                self.t <= tr0 + h * tr1]
        self.problem = cp.Problem(cp.Maximize(self.t), cons)

    def solve(self, lo: float, hi: float, mu: float, *,
              solver_options: dict[str, Any] | None = None) -> tuple[EavesPiece, SolveInfo]:
        """The checked bound on ``[lo, hi]`` at ``mu``."""
        c, h = 0.5 * (lo + hi), 0.5 * (hi - lo)
        vals = {"c": c, "h": h, "h2": h * h, "one_minus_c": 1.0 - c, "mu": mu,
                "w": (1.0 - c) * mu}
        for k, v in vals.items():
            self.p[k].value = float(v)
        info = solve_problem(self.problem, what="piecewise lower-bound LMI on J_e (Lemma 3)",
                             solver_options=solver_options)
        return self._check(lo, hi, mu), info

    def _check(self, lo: float, hi: float, mu: float) -> EavesPiece:
        """Rebuild ``M`` and ``G`` with the exact balanced data and prove ``F(t) >= -d I``.

        ``F0``, ``F1``, ``F2`` are formed in double-double from the exact congruences
        of the plant's matrices (:mod:`design.lmi.rigorous`), with error bounds;
        ``M >= -dM I`` and ``G >= -dG I`` give ``F~(t) >= -(dM (1 + h^2) + dG h^2) I``
        on the piece, and the bound is lowered by its cost.
        """
        b, ss = self.bal, self.ss
        c = 0.5 * (lo + hi)
        # the checked half-width covers [lo, hi] exactly: c -+ h in real arithmetic
        h = float(np.nextafter(max(hi - c, c - lo), np.inf))
        Y0 = _sym(present(self.Y0.value, "Y0 after a solve"))
        Y1 = _sym(present(self.Y1.value, "Y1 after a solve"))
        G, Z = _sym(present(self.G.value, "G after a solve")), np.asarray(self.Z.value)
        (F0, e0), (F1, e1), (F2, e2) = _slack_terms(b, Y0, Y1, c, mu)
        N = 0.5 * F1 + (Z - Z.T)
        M = _sym(np.block([[F0 - h * h * G, N], [N.T, F2 + G]]))
        # forming M in double: the blocks' rounding, and N + N' = F1 only to 2 eps |N|
        # (F(t) then carries t (N + N' - F1), at most h times that)
        build = 2 * EPS * (float(np.linalg.norm(F0)) + (1 + h * h) * float(np.linalg.norm(G))
                           + float(np.linalg.norm(F2)))
        eM, dM = proven_min_eig(M, e0 + e1 + e2 + build)
        eG, dG = proven_min_eig(G, 0.0)
        deficit = (dM * (1.0 + h * h) + dG * h * h
                   + h * 2 * EPS * float(np.linalg.norm(N)) * (1 + 4 * EPS))
        (t0, r0), (t1, r1) = _trace_with_err(b, Y0), _trace_with_err(b, Y1)
        ends = min(t0 - h * t1, t0 + h * t1)  # tr Y(g) is affine: its smaller end
        err = r0 + h * r1 + 4 * EPS * (abs(t0) + h * abs(t1))
        lower = ends - err - deficit_cost(ss, hi, deficit)
        return EavesPiece(lo=float(lo), hi=float(hi), bound=float(lower), min_eig=min(eM, eG),
                          Y_lo=b.to_original(Y0 - h * Y1), Y_hi=b.to_original(Y0 + h * Y1))


def _slack_terms(b: Balanced, Y0: np.ndarray, Y1: np.ndarray, c: float, mu: float
                 ) -> list[tuple[np.ndarray, float]]:
    """``F0, F1, F2`` (module docstring), balanced, each with its error bound."""
    ex = b.exact
    cv = dd_scalar(c)
    AY0, AY1 = congruence(ex.A, dd_const(Y0)), congruence(ex.A, dd_const(Y1))
    e0, e1 = _map_err(ex, Y0), _map_err(ex, Y1)
    acc, acc_err = _accepted(b, dd_sub_scalar(dd_scalar(1.0), cv), mu)  # (1 - c) P_m
    pm, pm_err = _accepted(b, dd_scalar(1.0), mu)  # P_m = (1 - mu) P_bar + mu P_n
    F0, r0 = rounded([(1, dd_times(cv, dd_add(AY0, ex.Q))), *acc, (-1, dd_const(Y0))])
    F1, r1 = rounded([(1, AY0), (1, ex.Q), (1, dd_times(cv, AY1)), *[(-s, T) for s, T in pm],
                      (-1, dd_const(Y1))])
    F2, r2 = rounded([(1, AY1)])
    return [(F0, r0 + c * (e0 + ex.err["Q"]) + acc_err),
            (F1, r1 + e0 + ex.err["Q"] + c * e1 + pm_err), (F2, r2 + e1)]


def subdivided_eaves_bound(ss: SteadyState, lo: float, hi: float, mu: float, worst: Any, *,
                           rtol: float = EAVES_CERT_RTOL, max_pieces: int = EAVES_MAX_PIECES,
                           solver_options: dict[str, Any] | None = None,
                           pieces: tuple[tuple[float, float], ...] | None = None
                           ) -> EavesPieces:
    """Certify ``J_e >= (1 - rtol) W`` on ``gamma_e in [lo, hi]`` at ``mu`` (module docstring).

    Parameters
    ----------
    ss : SteadyState
    lo, hi : float
        The ``gamma_e`` interval.
    mu : float
    worst : design.worst_case.EavesWorstCase
        The true worst case on ``[lo, hi]``.
    rtol : float
        Required relative gap between the certified bound and the true worst case.
    max_pieces : int
        Most pieces.
    pieces : tuple of (lo, hi), optional
        Fixed pieces (no subdivision, no gap requirement): re-certify at another ``mu``.

    Raises
    ------
    SolverFailure
        A negative certified bound, or a gap above ``rtol`` with ``max_pieces`` pieces.
    """
    lmi = cached_lmi(AffineEavesLMI, ss, vertices=2)
    W, _, g_w = (float(x) for x in worst.minimum(mu))
    done: dict[tuple[float, float], tuple[EavesPiece, SolveInfo]] = {}
    todo = list(pieces) if pieces is not None else [(float(lo), float(hi))]
    target = W - rtol * abs(W)
    solves = 0
    while True:
        for key in todo:
            done[key] = lmi.solve(key[0], key[1], mu, solver_options=solver_options)
        solves += len(todo)
        if pieces is not None:
            break
        bad = [k for k, (p, _) in done.items() if p.bound < target]
        if not bad:
            break
        if len(done) + len(bad) > max_pieces:
            bound = min(p.bound for p, _ in done.values())
            raise SolverFailure(
                f"the certificate of J_e over gamma_e in [{lo:g}, {hi:g}] at mu = {mu:.6g} is "
                f"{bound:.6g}, below the true worst case {W:.6g} by {(W - bound) / abs(W):.2g} "
                f"relative after {len(done)} pieces (tolerance {rtol:g}, at most {max_pieces} "
                "pieces): it could not be made tight; narrow the gamma_e interval")
        todo = []
        for k in bad:
            del done[k]
            mid = 0.5 * (k[0] + k[1])
            todo += [(k[0], mid), (mid, k[1])]
    ordered = sorted(done.items())
    crit = min(ordered, key=lambda kv: kv[1][0].bound)[1]
    bound = crit[0].bound
    check_positive(bound, W, lo, hi, mu)
    return EavesPieces(pieces=tuple(p for _, (p, _) in ordered), bound=bound, worst_case=W,
                       gamma_e=g_w, rtol=rtol, gap=(W - bound) / abs(W), mu=float(mu),
                       solves=solves, solve=crit[1])


def check_positive(bound: float, worst: float, lo: float, hi: float, mu: float) -> None:
    """Refuse a certified lower bound on ``J_e`` that is not positive (no certificate).

    Raises
    ------
    SolverFailure
        With the bound, the true worst case and the interval.
    """
    if not bound > 0:
        raise SolverFailure(f"the certified lower bound on J_e over gamma_e in [{lo:g}, {hi:g}] "
                            f"at mu = {mu:.6g} came out {bound:.6g} (not positive; true worst "
                            f"case {worst:.6g}): no certificate")
