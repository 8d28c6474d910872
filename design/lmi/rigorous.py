"""The numpy check of an LMI certificate, with the balanced data made exact (docs/numerics.md).

The LMIs are posed in balanced coordinates (:mod:`design.lmi.balance`): ``x = L z``,
``L L' = P_OP`` (the double Cholesky factor).  A certificate is a balanced
matrix ``X~``; it stands for ``X = L X~ L'`` exactly, and ``X >= E[P]`` holds when
the balanced slack ``S~ = X~ - a (A~ X~ A~' + Q~) - (1 - a) P~`` is PSD, with the
EXACT congruences ``A~ = L^-1 A L``, ``Q~ = L^-1 Q L^-T``, ``P~ = L^-1 P_bar L^-T``
of the plant's own double matrices.  Formed in double, ``A~`` carries an error
of ``kappa(L) eps`` (6e-8 relative for eigenvectors with condition 1e13), and
``X = L X~ L'`` rounded to double has a slack that is off by far more than the
certificate's margin, so neither the old check (rounded balanced data) nor a
check in the original coordinates proves anything for such plants.  Here:

1. ``A~``, ``Q~``, ``P~``, ``P_n~`` and the trace weight ``L' W L`` are computed in
   double-double by refined triangular solves (:func:`exact_balanced`), each with a
   proven error bound ``|L^-1|_2 (|residual| + rounding)``;
2. the slack is formed in double-double from them, with the scalars
   (``1 - a``, ``(1 - g)(1 - mu)``) in double-double too, and rounded once; its
   error bound collects the double-double rounding and the data errors of step 1;
3. ``lambda_min(S~) >= -d`` (``d`` the computed deficit plus that bound and
   ``eigvalsh``'s ``n eps |S~|``) gives ``S >= -d L L' >= -d (P_OP + E)`` with
   ``|E|_2 <= 2 n eps |P_OP|_2`` (the Cholesky factor's backward error), so the
   bound moves by at most ``d (tr L(sqrt(a) A, P_OP) + 2 n eps |P_OP|_2 tr L(sqrt(a)
   A, I))`` (:func:`deficit_cost`, with the plant's weight), evaluated with the
   refined traces and raised by 1e-6.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg

from eavesguard.models.expectations.steady import SteadyState
from eavesguard.models.linalg.doubled import EPS, dd_add, dd_matmul, two_prod, two_sum

__all__ = ["DD", "ExactBalanced", "exact_balanced", "dd_const", "dd_scalar", "dd_sub_scalar",
           "dd_scalar_mul", "dd_times", "congruence", "rounded", "proven_min_eig",
           "deficit_cost", "inner"]

DD = tuple[np.ndarray, np.ndarray]
_TRI_STEPS = 3


def dd_const(M: np.ndarray) -> DD:
    """A double matrix as double-double."""
    M = np.asarray(M, dtype=float)
    return M, np.zeros_like(M)


def dd_scalar(x: float) -> tuple[float, float]:
    """A double scalar as double-double."""
    return float(x), 0.0


def dd_sub_scalar(x: tuple[float, float], y: tuple[float, float]) -> tuple[float, float]:
    """``x - y`` of double-double scalars."""
    s, t = two_sum(np.float64(x[0]), np.float64(-y[0]))
    low = t + x[1] - y[1]
    hi = s + low
    return float(hi), float(low - (hi - s))


def dd_scalar_mul(x: tuple[float, float], y: tuple[float, float]) -> tuple[float, float]:
    """``x y`` of double-double scalars."""
    p, e = two_prod(np.float64(x[0]), np.float64(y[0]))
    low = e + x[0] * y[1] + x[1] * y[0]
    hi = p + low
    return float(hi), float(low - (hi - p))


def dd_times(c: tuple[float, float], M: DD) -> DD:
    """``c M`` for a double-double scalar and matrix."""
    p, e = two_prod(np.float64(c[0]), M[0])
    low = e + c[0] * M[1] + c[1] * M[0]
    hi = p + low
    return hi, low - (hi - p)


def _transpose(M: DD) -> DD:
    return M[0].T, M[1].T


def congruence(A: DD, X: DD) -> DD:
    """``A X A'`` in double-double."""
    return dd_matmul(dd_matmul(A, X), _transpose(A))


def rounded(terms: list[tuple[float, DD]]) -> tuple[np.ndarray, float]:
    """``sum_i s_i T_i`` (signs ``s_i = +-1``) rounded to double, and a 2-norm error bound.

    The bound is ``8 (n + 2) eps^2 sum_i |T_i|_F`` (the double-double products and
    sums that built the terms, :func:`congruence` included) plus ``eps |S|_F``.
    """
    acc: DD | None = None
    size = 0.0
    for sign, T in terms:
        T = T if sign > 0 else (-T[0], -T[1])
        acc = T if acc is None else dd_add(acc, T)
        size += float(np.linalg.norm(T[0]))
    if acc is None:
        raise ValueError("rounded() needs at least one term")
    S = acc[0] + acc[1]
    n = S.shape[0]
    S = 0.5 * (S + S.T)
    return S, 8 * (n + 2) * EPS * EPS * size + EPS * float(np.linalg.norm(S))


def inner(W: DD, X: np.ndarray) -> tuple[float, float]:
    """``<W, X>`` in double-double, rounded, and its rounding bound."""
    P, E = two_prod(W[0], X)
    E = E + W[1] * X
    s: Any = 0.0
    c = 0.0
    for p in P.ravel():
        s, t = two_sum(np.float64(s), np.float64(p))
        c += float(t)
    val = float(s + (c + float(np.sum(E))))
    size = float(np.sum(np.abs(P)))
    return val, 4 * X.size * EPS * EPS * size + EPS * abs(val)


def _tri_solve(L: np.ndarray, B: DD, inv_norm: float) -> tuple[DD, float]:
    """``L^-1 B`` in double-double by refined triangular solves, and a 2-norm error bound.

    ``|Y - L^-1 B|_2 <= |L^-1|_2 (|B - L Y|_F + rounding)``, the residual in double-double.
    """
    Y = dd_const(scipy.linalg.solve_triangular(L, B[0], lower=True))
    n = L.shape[0]
    for _ in range(_TRI_STEPS):
        R = rounded([(1, B), (-1, dd_matmul(dd_const(L), Y))])[0]
        Y = dd_add(Y, dd_const(scipy.linalg.solve_triangular(L, R, lower=True)))
    R, rho = rounded([(1, B), (-1, dd_matmul(dd_const(L), Y))])
    rho += 8 * (n + 2) * EPS * EPS * float(np.linalg.norm(L) * np.linalg.norm(Y[0]))
    return Y, inv_norm * (float(np.linalg.norm(R)) + rho)


@dataclass(frozen=True)
class ExactBalanced:
    """Balanced data in double-double with error bounds (module docstring, step 1).

    Attributes
    ----------
    A, Q, P, Pn, W : DD
        ``A~``, ``Q~``, ``P_bar~``, ``P_n~`` and ``L' W L`` (``W = I`` unweighted).
    err : dict of str to float
        2-norm bounds on the error of each (keys ``"A"``, ``"Q"``, ``"P"``, ``"Pn"``, ``"W"``).
    """

    A: DD
    Q: DD
    P: DD
    Pn: DD
    W: DD
    err: dict


def exact_balanced(ss: SteadyState, L: np.ndarray) -> ExactBalanced:
    """The exact congruences of the plant's matrices by ``L``, in double-double."""
    sv = np.linalg.svd(L, compute_uv=False)
    inv_norm = float(1.0 / sv[-1]) if sv[-1] > 0 else np.inf
    l_norm = float(sv[0])

    def cong(M: np.ndarray) -> tuple[DD, float]:
        Y, e1 = _tri_solve(L, dd_const(0.5 * (M + M.T)), inv_norm)
        Z, e2 = _tri_solve(L, _transpose(Y), inv_norm)
        return ((0.5 * (Z[0] + Z[0].T), 0.5 * (Z[1] + Z[1].T)),
                e2 + inv_norm * e1)

    A, eA = _tri_solve(L, dd_matmul(dd_const(ss.plant.A), dd_const(L)), inv_norm)
    (Q, eQ), (P, eP), (Pn, ePn) = cong(ss.plant.Q), cong(ss.P_bar), cong(ss.P_noise)
    Wm = np.eye(ss.plant.n) if ss.plant.W is None else ss.plant.W
    W = dd_matmul(dd_matmul(dd_const(L.T), dd_const(Wm)), dd_const(L))
    eW = 8 * (ss.plant.n + 2) * EPS * EPS * l_norm * l_norm * float(np.linalg.norm(Wm))
    return ExactBalanced(A=A, Q=Q, P=P, Pn=Pn, W=W,
                         err={"A": eA, "Q": eQ, "P": eP, "Pn": ePn, "W": eW})


def proven_min_eig(M: np.ndarray, err: float) -> tuple[float, float]:
    """``(lambda_min(M), d)`` with ``lambda_min(M_exact) >= -d`` (``|M_exact - M|_2 <= err``).

    ``eigvalsh`` is backward stable: its eigenvalues are within ``n eps |M|_2``.
    """
    eigs = np.linalg.eigvalsh(0.5 * (M + M.T))
    slack = err + M.shape[0] * EPS * float(np.max(np.abs(eigs)))
    return float(eigs[0]), max(0.0, slack - float(eigs[0]))


def deficit_cost(ss: SteadyState, a: float, d: float) -> float:
    """What a proven balanced slack ``S~ >= -d I`` costs the bound at ``a`` (module docstring)."""
    if d <= 0:
        return 0.0
    n = ss.plant.n
    P = ss.P_open_loop
    t_p = float(ss.traces.traces(a, P))
    t_i = float(ss.traces.traces(a, np.eye(n)))
    return d * (t_p + 2 * n * EPS * float(np.linalg.norm(P, 2)) * t_i) * (1.0 + 1e-6)
