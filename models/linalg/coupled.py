"""The coupled Lyapunov solve of docs/theory.md §10.2, refined in double-double.

``X_s = c_s A (sum_r P[r, s] X_r) A' + R_s`` is linear in the tuple ``X``; its
Kronecker form ``(I - K kron A kron A) vec X = vec R`` (``K = diag(c) P'``)
loses about ``cond(eigenvectors of A)^2 eps`` on ill-conditioned plants (issue 24).
As for the i.i.d. solve (:mod:`models.linalg.lyapunov`), the solution is kept in
double-double, its residual ``R + T(X) - X`` formed to about ``eps^2``
(:mod:`models.linalg.doubled`) and the correction solved in double by the
decoupled Schur solve: with ``K = G diag(d) G^-1`` the tuple ``Y = G^-1 X``
solves ``d_t`` scaled Stein equations ``Y_t = d_t A Y_t A' + (G^-1 R)_t``, each by
the triangular Stein solve in the complex Schur form of ``A``.  The bound on the
result is proven from the residual: ``T`` is a positive map, so with
``-r R_s <= R_exact_s <= r R_s`` every state's error ``E_s`` satisfies
``-r X_true_s <= E_s <= r X_true_s`` (docs/theory.md §10.2).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from eavesguard.models.linalg.doubled import EPS, dd_add, dd_matmul, dd_scale, two_sum
from eavesguard.models.linalg.stein import solve_triangular_stein

__all__ = ["coupled_residual", "refined_coupled"]

#: Steps of refinement (each kept only while the residual shrinks).
REFINE_STEPS = 6
#: A first residual proving this relative accuracy skips the refinement.
_SKIP_RTOL = 1e-12
#: Above this condition of the chain's eigenvectors, corrections use the Kronecker LU.
_CHAIN_COND_MAX = 1e6


def coupled_residual(A: np.ndarray, c: np.ndarray, P: np.ndarray, R: tuple,
                     X: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, float]:
    """``R + T(X) - X`` for double-double ``R`` and ``X (S, n, n)``, and a bound on its error.

    ``T(X)_s = c_s A (sum_r P[r, s] X_r) A'``.  Returns the residual rounded to
    double and ``rho`` with ``|R_exact_s - R_s|_2 <= rho`` for every state:
    ``8 (n + S + 4) eps^2 (S |c|_max |A|_F^2 |X|_F + |X|_F + |R|_F) + 2 eps |Res|_F``.
    """
    S, n = len(c), A.shape[0]
    mixed = dd_scale(P[0][:, None, None], (X[0][0][None], X[1][0][None]))
    for r in range(1, S):
        mixed = dd_add(mixed, dd_scale(P[r][:, None, None], (X[0][r][None], X[1][r][None])))
    zero = np.zeros_like(A)
    M = dd_scale(c[:, None, None], dd_matmul(dd_matmul((A, zero), mixed), (A.T, zero)))
    s, t = two_sum(M[0], R[0])
    s2, t2 = two_sum(s, -X[0])
    res = s2 + ((t + t2) + (M[1] - X[1] + R[1]))
    na, nx = float(np.linalg.norm(A)), float(np.linalg.norm(X[0]))
    rho = (8 * (n + S + 4) * EPS * EPS
           * (S * float(np.max(np.abs(c))) * na * na * nx + nx + float(np.linalg.norm(R[0])))
           + 2 * EPS * float(np.linalg.norm(res)))
    return 0.5 * (res + np.swapaxes(res, 1, 2)), rho


def _double_residual(A: np.ndarray, c: np.ndarray, P: np.ndarray, R: tuple, X: np.ndarray
                     ) -> tuple[np.ndarray, float]:
    """``R + T(X) - X`` in plain double, and ``rho`` bounding its error with ``R_lo``.

    The rounding of the ``k = n + S + 4`` operations per entry is at most
    ``2 k eps (|R|_F + S |c|_max |A|_F^2 |X|_F + |X|_F)`` in Frobenius norm (the
    standard ``gamma_k`` bound, doubled); the dropped ``R_lo`` adds ``|R_lo|_F``.
    Cheap: the well-conditioned case is proven from it without double-double.
    """
    mixed = np.einsum("rs,rij->sij", P, X)
    res = R[0] + c[:, None, None] * (A @ mixed @ A.T) - X
    S, n = len(c), A.shape[0]
    na, nx = float(np.linalg.norm(A)), float(np.linalg.norm(X))
    rho = (2 * (n + S + 4) * EPS
           * (float(np.linalg.norm(R[0])) + S * float(np.max(np.abs(c))) * na * na * nx + nx)
           + float(np.linalg.norm(R[1])))
    return 0.5 * (res + np.swapaxes(res, 1, 2)), rho


class _Corrector:
    """Solve ``X = T(X) + R`` in double: decoupled Schur solves, or the Kronecker LU."""

    def __init__(self, A: np.ndarray, c: np.ndarray, P: np.ndarray, lu=None):
        self.A, self.c, self.P, self._lu = A, c, P, lu
        # decomposed on first use (the well-conditioned case never needs it)
        self._schur: bool | None = None
        self.d = self.G = self.Ginv = self.T = self.Z = np.empty(0)

    @property
    def schur(self) -> bool:
        """Whether corrections use the decoupled Schur solve (chain eigenvectors well-posed)."""
        if self._schur is None:
            d, G = np.linalg.eig(np.diag(self.c) @ self.P.T)
            cond = np.linalg.cond(G)
            schur = bool(np.isfinite(cond) and cond <= _CHAIN_COND_MAX)
            self._schur = schur
            if schur:
                self.d, self.G, self.Ginv = d, G, np.linalg.inv(G)
                self.T, self.Z = scipy.linalg.schur(self.A.astype(complex), output="complex")
            return schur
        return self._schur

    def __call__(self, R: np.ndarray) -> np.ndarray:
        if not self.schur:
            return self.kron(R)
        Z = self.Z
        Ut = Z.conj().T @ np.einsum("ts,sij->tij", self.Ginv, R) @ Z
        Y = solve_triangular_stein(self.T, self.d.astype(complex), Ut)
        X = np.real(np.einsum("st,tij->sij", self.G, Z @ Y @ Z.conj().T))
        return 0.5 * (X + np.swapaxes(X, 1, 2))

    def kron(self, R: np.ndarray) -> np.ndarray:
        """The Kronecker LU solve (factorised once)."""
        if self._lu is None:
            S, n = len(self.c), self.A.shape[0]
            M = np.eye(S * n * n) - np.kron(np.diag(self.c) @ self.P.T, np.kron(self.A, self.A))
            self._lu = scipy.linalg.lu_factor(M)
        X = scipy.linalg.lu_solve(self._lu, R.reshape(-1)).reshape(R.shape)
        return 0.5 * (X + np.swapaxes(X, 1, 2))


def _refine(A, c, P, R, X0, solve: _Corrector):
    V = (X0, np.zeros_like(X0))
    res, rho = coupled_residual(A, c, P, R, V)
    for _ in range(REFINE_STEPS):
        norm = float(np.linalg.norm(res))
        if not np.all(np.isfinite(res)) or norm <= rho:
            break
        C = solve(res)
        if float(np.linalg.norm(C)) <= 4 * EPS * float(np.linalg.norm(V[0])):
            break  # below the rounding of X: nothing left to refine
        nxt = dd_add(V, (C, np.zeros_like(C)))
        nres, nrho = coupled_residual(A, c, P, R, nxt)
        if not float(np.linalg.norm(nres)) < norm:
            break
        V, res, rho = nxt, nres, nrho
    return V, res, rho


def _bound(R: np.ndarray, res: np.ndarray, rho: float) -> float:
    """``r / (1 - r)`` with ``-r R_s <= R_exact_s <= r R_s`` for all ``s`` (inf: none).

    ``R_exact_s <= (|res_s|_F + rho) I <= r R_s`` with ``lambda_min(R_s)`` lowered by
    ``eigvalsh``'s backward error ``n eps |R_s|_2`` (as ``lyapunov._loewner_factor``).
    """
    if not np.all(np.isfinite(res)):
        return np.inf
    w = np.linalg.eigvalsh(0.5 * (R + np.swapaxes(R, 1, 2)))
    low = w[:, 0] - R.shape[1] * 2 * EPS * np.max(np.abs(w), axis=1)
    if not np.all(low > 0):
        return np.inf
    r = float(np.max((np.linalg.norm(res, axis=(1, 2)) + rho) / low))
    return r / (1.0 - r) if r < 1.0 else np.inf


def _identity_bound(A, c, P, X: np.ndarray, res, rho, solve: _Corrector) -> float:
    """Bound on ``tr sum_s X_s`` when some ``R_s`` is singular: ``R_exact_s <= eta I``.

    ``|tr E| <= eta tr L((I)_s)``, with ``L((I)_s)`` solved, refined and bounded
    through :func:`_bound` (``tr G_true <= tr G / (1 - b)``).
    """
    eye = np.broadcast_to(np.eye(A.shape[0]), X.shape).copy()
    Gv, gres, grho = _refine(A, c, P, (eye, np.zeros_like(eye)), solve(eye), solve)
    b = _bound(eye, gres, grho)
    eta = max(float(np.linalg.norm(res[s], 2)) for s in range(len(c))) + rho
    tr = float(np.trace(X.sum(axis=0)))
    if not b < 1.0:
        return np.inf
    e = eta * float(np.trace(Gv[0].sum(axis=0))) / (1.0 - b)
    return e / (tr - e) if tr > e else np.inf


def refined_coupled(A: np.ndarray, c: np.ndarray, P: np.ndarray, R: tuple,
                    X0: np.ndarray, lu=None) -> tuple[np.ndarray, float, float]:
    """Refine a solution ``X0`` of ``X = T(X) + R``; return ``(X, residual, bound)``.

    ``R`` is a double-double pair ``(hi, lo)`` (refined against exactly).

    ``residual`` is ``|R + T(X) - X|_F / |X|_F`` (double-double) and ``bound`` a
    proven bound on the relative error of every ``tr(W sum_s X_s)``, ``W >= 0``
    (through ``R_s``; through ``I`` and only for ``tr sum_s X_s`` when some
    ``R_s`` is singular), plus ``2 n eps`` for rounding to double; ``inf`` when
    nothing is proven.  When the first residual (in double, then in double-double)
    already proves ``_SKIP_RTOL`` no refinement is done (the well-conditioned case
    stays fast).
    """
    solve = _Corrector(A, c, P, lu)
    V = (X0, np.zeros_like(X0))
    res, rho = _double_residual(A, c, P, R, X0)
    bound = _bound(R[0], res, rho)
    if not bound <= _SKIP_RTOL:
        res, rho = coupled_residual(A, c, P, R, V)
        bound = _bound(R[0], res, rho)
    if not bound <= _SKIP_RTOL:
        V, res, rho = _refine(A, c, P, R, X0, solve)
        if solve.schur:  # the Kronecker start can be too far off for the first step to help
            alt = _refine(A, c, P, R, solve(R[0]), solve)
            if float(np.linalg.norm(alt[1])) < float(np.linalg.norm(res)):
                V, res, rho = alt
        bound = _bound(R[0], res, rho)
        if not np.isfinite(bound) and np.all(np.isfinite(res)):
            bound = _identity_bound(A, c, P, V[0], res, rho, solve)
    n = A.shape[0]
    residual = float(np.linalg.norm(res)) / max(float(np.linalg.norm(V[0])), 1e-300)
    return V[0], residual, float(bound + 2 * n * EPS) if np.isfinite(bound) else np.inf
