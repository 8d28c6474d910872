"""Traces of coupled Stein solutions with exact coefficients and a proven error bound.

``d X_s = e_s A (sum_r P[r, s] X_r) A' + F_s`` for ``s = 1 .. S`` (``S = 1``: the
Stein equation ``X = (e / d) A X A' + F / d``), with the scalars ``d``, ``e_s``,
``P[r, s]`` and the matrices ``F_s`` given in double-double, so that ratios such
as ``(K + gamma) / (K + 1)`` enter exactly (docs/numerics.md, "The labelled floor, proven").
The solution is kept in double-double, its residual ``Res = F + e A(.)A' - d X``
formed to about ``eps^2`` (:mod:`models.linalg.doubled`) with a generous bound
``rho`` on that rounding, and the correction solved in double (the decoupled Schur
solve of :mod:`models.linalg.coupled`).  The error ``E = X_true - X`` solves the
same equations with ``Res_exact``, and the operator is positive, so

* through ``F``: ``-r F_s <= Res_exact_s <= r F_s`` gives ``-r X_true <= E <= r X_true``;
* through ``I``: ``-eta I <= Res_exact_s <= eta I`` gives ``|E| <= eta G_true``,
  ``G`` the solution for ``F_s = I`` (itself solved and bounded through ``I``).

A weight ``W`` enters as ``W + delta I >= 0`` (``delta`` the proven lowest eigenvalue's
deficit), so ``|tr(W E)| <= r (tr(W X) + 2 delta tr X) / (1 - r)`` (docs/theory.md §5.3).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.linalg

from eavesguard.models.linalg.doubled import EPS, dd_add, dd_matmul, two_prod
from eavesguard.models.linalg.stein import solve_triangular_stein

__all__ = ["DD", "DDScalar", "ProvenTrace", "dd_pair", "dd_mul", "proven_coupled_trace"]

DD = tuple[np.ndarray, np.ndarray]
DDScalar = tuple[float, float]
#: Refinement steps (each kept only while the residual shrinks).
REFINE_STEPS = 6
#: Stop refining once the proven relative error is below this (a residual in plain double
#: proving it skips the double-double work: the well-conditioned case stays fast).
_DONE_RTOL = 1e-13
#: Absolute floor of the rounding bounds (underflow of Dekker's products on scaled data).
_UNDERFLOW = 2.0 ** -960


class ProvenTrace(NamedTuple):
    """``tr(W sum_s X_s)`` rounded, and ``err`` with ``|tr(W sum_s X_true_s) - value| <= err``."""

    value: float
    err: float


def dd_pair(x) -> DD:
    """A double (array) as a double-double pair."""
    x = np.asarray(x, dtype=float)
    return x, np.zeros_like(x)


def dd_mul(a: DD | DDScalar, M: DD) -> DD:
    """``a M`` of double-double (broadcast) arrays, renormalised (``lo lo`` dropped)."""
    p, e = two_prod(a[0], M[0])
    low = e + a[0] * M[1] + a[1] * M[0]
    hi = p + low
    return hi, low - (hi - p)


def _neg(M: DD) -> DD:
    return -M[0], -M[1]


class _Problem:
    """The equations, their Schur data and the residual (module docstring)."""

    def __init__(self, A: np.ndarray, d: DDScalar, e: DD, P: DD, schur: tuple):
        self.A, self.d, self.e, self.P = A, d, e, P
        self.S, self.n = e[0].size, A.shape[0]
        self.T, self.Z = schur
        c = e[0] / d[0]
        k, G = np.linalg.eig(np.diag(c) @ P[0].T)  # decoupled corrections
        self.k, self.G, self.Ginv = k, G, np.linalg.inv(G)
        self.na = float(np.linalg.norm(A))
        self.F_err = 0.0  # |F_exact - F|_2, charged in every residual

    def correct(self, R: np.ndarray) -> np.ndarray:
        """An approximate solution of ``d C = e A(.)A' + R`` in double."""
        Z = self.Z
        Ut = Z.conj().T @ np.einsum("ts,sij->tij", self.Ginv, R / self.d[0]) @ Z
        Y = solve_triangular_stein(self.T, self.k.astype(complex), Ut)
        X = np.real(np.einsum("st,tij->sij", self.G, Z @ Y @ Z.conj().T))
        return 0.5 * (X + np.swapaxes(X, 1, 2))

    def residual(self, F: DD, X: DD) -> tuple[np.ndarray, float]:
        """``F + e A (sum_r P[r, s] X_r) A' - d X`` rounded, and ``rho`` bounding its error.

        ``rho = 1.01 eps^2 (c_n S |e| |P| |A|^2 |X| + f_S (|F| + |d| |X|)) + 2 eps |Res|``
        (Frobenius norms, ``| |A| |X| |A'| |_F <= |A|_F^2 |X|_F``), ``f_S = 16 (S + 2)``,
        ``c_n = 2 (n^2 + 5 n + 10) + f_S``.  A ``dd_matmul`` of inner dimension ``n`` is
        off by at most ``(n^2 + 5 n + 10) eps^2 |A| |B|`` entrywise: Dekker's products
        are exact; the ``two_sum`` errors (``sum |t| <= n eps sum |p|``) are summed in
        double (``n^2``), and so are the products' errors and the cross terms with the
        low parts (``gamma_n`` of sizes ``eps |A| |B|``); ``A X A'`` counts it twice.  Each
        ``dd_mul`` adds at most ``9 eps^2`` of its operands, each ``dd_add`` ``6 eps^2``.
        """
        P, S = self.P, self.S

        def term(r: int) -> DD:
            return dd_mul((P[0][r][:, None, None], P[1][r][:, None, None]),
                          (X[0][r][None], X[1][r][None]))

        mixed = term(0)
        for r in range(1, S):
            mixed = dd_add(mixed, term(r))
        AM = dd_matmul(dd_matmul(dd_pair(self.A), mixed), dd_pair(self.A.T))
        eM = dd_mul((self.e[0][:, None, None], self.e[1][:, None, None]), AM)
        acc = dd_add(dd_add(F, eM), _neg(dd_mul(self.d, X)))
        res = acc[0] + acc[1]
        nx = float(np.linalg.norm(X[0]))
        n, few = self.n, 16 * (S + 2)
        big = (S * float(np.max(np.abs(self.e[0]))) * float(np.max(np.abs(P[0])))
               * self.na ** 2 * nx)
        small = float(np.linalg.norm(F[0])) + abs(self.d[0]) * nx
        rho = (1.01 * EPS * EPS * ((2 * (n * n + 5 * n + 10) + few) * big + few * small)
               + 2 * EPS * float(np.linalg.norm(res)) + _UNDERFLOW * (n + S) ** 3 + self.F_err)
        return 0.5 * (res + np.swapaxes(res, 1, 2)), rho

    def residual_double(self, F: DD, X: np.ndarray) -> tuple[np.ndarray, float]:
        """The residual in plain double, and ``rho`` bounding its error (cheap first check).

        ``2 k eps`` times the size of the terms (``k = n + S + 4``: the standard ``gamma_k``
        bound of the products and sums, doubled), plus the dropped low parts of ``e``,
        ``P`` and ``d`` and the rounding of ``F`` to double.
        """
        mixed = np.einsum("rs,rij->sij", self.P[0], X)
        res = (F[0] + F[1]) + self.e[0][:, None, None] * (self.A @ mixed @ self.A.T) - self.d[0] * X
        S, k = self.S, self.n + self.S + 4
        nx, ax = float(np.linalg.norm(X)), self.na ** 2 * float(np.linalg.norm(X))
        e_max, p_max = float(np.max(np.abs(self.e[0]))), float(np.max(np.abs(self.P[0])))
        size = float(np.linalg.norm(F[0])) + abs(self.d[0]) * nx + S * e_max * p_max * ax
        rho = (2 * k * EPS * size + abs(self.d[1]) * nx + self.F_err
               + S * ax * (float(np.max(np.abs(self.e[1]))) * p_max
                           + e_max * float(np.max(np.abs(self.P[1])))))
        return 0.5 * (res + np.swapaxes(res, 1, 2)), rho

    def solve(self, F: DD, X0: np.ndarray | None, lam: np.ndarray
              ) -> tuple[DD, np.ndarray, float]:
        """Refined solution ``X`` (double-double), its residual and ``rho``.

        ``lam`` (proven lowest eigenvalues of ``F_s``) lets the loop stop as soon as the
        Loewner bound through ``F`` proves :data:`_DONE_RTOL`.
        """
        X = dd_pair(self.correct(F[0]) if X0 is None else X0)
        res, rho = self.residual_double(F, X[0])
        if _ratio(res, rho, lam) <= _DONE_RTOL:
            return X, res, rho
        res, rho = self.residual(F, X)
        for _ in range(REFINE_STEPS):
            norm = float(np.linalg.norm(res))
            if not np.isfinite(norm) or norm <= rho or _ratio(res, rho, lam) <= _DONE_RTOL:
                break
            nxt = dd_add(X, dd_pair(self.correct(res)))
            nres, nrho = self.residual(F, nxt)
            if not float(np.linalg.norm(nres)) < norm:
                break
            X, res, rho = nxt, nres, nrho
        return X, res, rho


def _lowest(F: DD) -> np.ndarray:
    """Proven lower bounds of ``lambda_min(F_s)`` (``eigvalsh``'s ``2 n eps |F|_2``, ``F_lo``)."""
    w = np.linalg.eigvalsh(F[0])
    n = F[0].shape[1]
    return (w[:, 0] - 2 * n * EPS * np.max(np.abs(w), axis=1)
            - np.linalg.norm(F[1], axis=(1, 2)))


def _ratio(res: np.ndarray, rho: float, lam: np.ndarray) -> float:
    """``r`` with ``-r F_s <= Res_exact_s <= r F_s`` (``inf``: some ``F_s`` not proven PD)."""
    if not np.all(lam > 0) or not np.all(np.isfinite(res)):
        return np.inf
    eta = np.linalg.norm(res, axis=(1, 2)) * (1 + 1e-12) + rho  # |.|_2 <= |.|_F
    return float(np.max(eta / lam))


def _traces(W: np.ndarray | None, X: DD) -> tuple[float, float, float]:
    """``(tr(W sum X), tr(sum X), err)``: both rounded, ``err`` bounds the rounding of both."""
    Xs = (X[0].sum(axis=0), X[1].sum(axis=0))
    S, n = X[0].shape[0], X[0].shape[1]
    t1 = float(np.trace(Xs[0]) + np.trace(Xs[1]))
    mag1 = float(np.sum(np.abs(X[0])) + np.sum(np.abs(X[1])))
    if W is None:
        tw, magw = t1, mag1
    else:
        tw = float(np.sum(W * Xs[0].T) + np.sum(W * Xs[1].T))
        magw = float(np.sum(np.abs(W) * np.abs(X[0]).sum(axis=0).T)
                     + np.sum(np.abs(W) * np.abs(X[1]).sum(axis=0).T))
    gamma = 2 * (n * n + S + 2) * EPS
    return tw, t1, gamma * max(magw, mag1)


def _weight_deficit(W: np.ndarray | None) -> float:
    """``delta >= 0`` with ``W + delta I >= 0`` proven (``0`` for the identity)."""
    if W is None:
        return 0.0
    w = np.linalg.eigvalsh(0.5 * (W + W.T))
    return max(0.0, -(float(w[0]) - 2 * W.shape[0] * EPS * float(np.max(np.abs(w)))))


def _through_identity(prob: _Problem, W, delta: float, eta: float) -> float:
    """``eta (tr(W G) + 2 delta tr G) / (1 - r_G)``: the bound through ``I`` (module docstring)."""
    eye = np.broadcast_to(np.eye(prob.n), (prob.S, prob.n, prob.n)).copy()
    F = dd_pair(eye)
    lam = np.ones(prob.S)
    G, gres, grho = prob.solve(F, None, lam)
    rg = _ratio(gres, grho, lam)
    if not rg < 1.0:
        return np.inf
    tw, t1, terr = _traces(W, G)
    return eta * (tw + terr + 2 * delta * (t1 + terr)) / (1.0 - rg)


def proven_coupled_trace(A: np.ndarray, d: DDScalar, e: DD, P: DD, F: DD,
                         W: np.ndarray | None = None, *, F_err: float = 0.0,
                         schur: tuple | None = None, X0: np.ndarray | None = None
                         ) -> ProvenTrace:
    """``tr(W sum_s X_s)`` for ``d X_s = e_s A (sum_r P[r, s] X_r) A' + F_s``, proven.

    Parameters
    ----------
    A : (n, n) ndarray
        Plant matrix (the operator must be stable: ``rho(diag(e/d) P') rho(A)^2 < 1``).
    d : (float, float)
        Double-double scalar.
    e : ((S,), (S,)) ndarrays
        Double-double per-state factors.
    P : ((S, S), (S, S)) ndarrays
        Double-double transition matrix ``P[r, s]``.
    F : ((S, n, n), (S, n, n)) ndarrays
        Double-double symmetric right-hand sides.
    W : (n, n) ndarray, optional
        Trace weight (positive semidefinite; ``None``: ``I``).
    F_err : float, optional
        A bound on ``|F_exact_s - F_s|_2`` (the rounding that formed ``F``), added to ``rho``.
    schur : (T, Z), optional
        The complex Schur form of ``A`` (reused between calls).
    X0 : (S, n, n) or (n, n) ndarray, optional
        A starting solution (e.g. a stored one); default the Schur solve.

    Returns
    -------
    ProvenTrace
        ``value`` and ``err`` with ``|tr(W sum_s X_true_s) - value| <= err`` (``inf``:
        nothing proven).  The bound is the smaller of the two of the module docstring,
        plus the rounding of the trace.

    Examples
    --------
    >>> import numpy as np
    >>> one, P = dd_pair(np.ones(1)), dd_pair(np.ones((1, 1)))
    >>> t = proven_coupled_trace(np.array([[0.5]]), (1.0, 0.0), one, P,
    ...                          dd_pair(np.ones((1, 1, 1))))  # X = X / 4 + 1: 4 / 3
    >>> round(t.value, 12), bool(abs(t.value - 4 / 3) <= t.err < 1e-13)
    (1.333333333333, True)
    """
    A = np.asarray(A, dtype=float)
    # by 2^-k (exact): Dekker's splitting multiplies by 2^27 + 1 and must not overflow
    top = float(np.max(np.abs(F[0])))
    scale = 2.0 ** np.floor(np.log2(top)) if np.isfinite(top) and top > 1e-290 else 1.0
    F = (F[0] / scale, F[1] / scale)
    X0 = None if X0 is None else np.asarray(X0, dtype=float).reshape((-1,) + A.shape) / scale
    out = _proven(A, d, e, P, F, W, F_err / scale, schur, X0)
    return ProvenTrace(float(out.value * scale), float(out.err * scale))


def _proven(A, d, e, P, F, W, F_err, schur, X0) -> ProvenTrace:
    schur = schur if schur is not None else scipy.linalg.schur(A.astype(complex),
                                                               output="complex")
    prob = _Problem(A, d, e, P, schur)
    prob.F_err = F_err
    lam = _lowest(F) - F_err  # of the exact F: F_err bounds |F_exact - F|_2
    X, res, rho = prob.solve(F, X0, lam)
    tw, t1, terr = _traces(W, X)
    delta = _weight_deficit(W)
    r = _ratio(res, rho, lam)
    err = r * (abs(tw) + terr + 2 * delta * (t1 + terr)) / (1.0 - r) if r < 1.0 else np.inf
    if not err <= _DONE_RTOL * abs(tw) and np.all(np.isfinite(res)):
        eta = float(np.max(np.linalg.norm(res, axis=(1, 2)))) * (1 + 1e-12) + rho
        err = min(err, _through_identity(prob, W, delta, eta))
    return ProvenTrace(tw, float(err + terr) * (1 + 1e-10) if np.isfinite(err) else np.inf)
