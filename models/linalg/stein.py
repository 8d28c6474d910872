"""Batched Stein solves ``X = a A X A' + U`` for many scalars ``a``, refined in double-double.

:class:`models.linalg.lyapunov.ScaledLyapunovTraces` evaluates ``tr L(sqrt(a) A, U)``
at Chebyshev nodes by the triangular Stein equation in the complex Schur form
``A = Z S Z^H``.  For an ``A`` with nearly parallel eigenvectors that solve loses
digits (the Schur form itself carries a backward error ``eps |A|``, amplified by
the eigenvector conditioning: 1e-7 to 1e-3 relative on 6-state plants with
eigenvector condition 1e13, docs/numerics.md).  :func:`refined_stein` refines it
in the ORIGINAL real coordinates: the residual ``U + a (A X A') - X`` is formed in
double-double (:mod:`models.linalg.doubled`, ``a`` applied exactly to the
product), the correction solved by the same Schur solve, for at most
:data:`REFINE_STEPS` steps, each kept per value of ``a`` only where it shrinks the
residual, and none once every correction is below the rounding of ``X``.
"""

from __future__ import annotations

import numpy as np

from eavesguard.models.linalg.doubled import EPS, dd_add, dd_matmul, dd_scale, two_sum

__all__ = ["solve_triangular_stein", "refined_stein", "congruence_plus"]

#: Refinement steps of :func:`refined_stein`.
REFINE_STEPS = 3


def solve_triangular_stein(T: np.ndarray, a: np.ndarray, Ut: np.ndarray) -> np.ndarray:
    """Solve ``X = a T X T^H + Ut`` for upper-triangular ``T``, a batch of ``a``, ``(N, n, n)``."""
    n = T.shape[0]
    N = a.size
    X = np.zeros((N, n, n), dtype=complex)
    eye = np.eye(n)
    for j in range(n - 1, -1, -1):
        # column j: (I - a conj(T_jj) T) x_j = U~_j + a sum_{l>j} conj(T_jl) T x_l
        rhs = np.array(Ut[:, :, j], dtype=complex)
        if j < n - 1:
            tail = X[:, :, j + 1:] @ T[j, j + 1:].conj()  # sum_l conj(T_jl) x_l
            rhs += a[:, None] * (tail @ T.T)
        lhs = eye[None] - (a * np.conj(T[j, j]))[:, None, None] * T[None]
        X[:, :, j] = np.linalg.solve(lhs, rhs[..., None])[..., 0]
    return X


def _schur_solve(S: np.ndarray, Z: np.ndarray, a: np.ndarray, U: np.ndarray) -> np.ndarray:
    """The (unrefined) real solution of ``X = a A X A' + U`` through ``A = Z S Z^H``."""
    X = np.real(Z @ solve_triangular_stein(S, a, Z.conj().T @ U @ Z) @ Z.conj().T)
    return 0.5 * (X + np.swapaxes(X, 1, 2))


def _residual(A: np.ndarray, a: np.ndarray, U: np.ndarray, X: tuple[np.ndarray, np.ndarray]
              ) -> np.ndarray:
    """``U + a (A X A') - X`` per value of ``a`` (double-double, rounded to double)."""
    zero = np.zeros_like(A)
    M = dd_scale(a[:, None, None], dd_matmul(dd_matmul((A, zero), X), (A.T, zero)))
    s, t = two_sum(M[0], U)
    s2, t2 = two_sum(s, -X[0])
    R = s2 + ((t + t2) + (M[1] - X[1]))
    return 0.5 * (R + np.swapaxes(R, 1, 2))


def congruence_plus(A: np.ndarray, X: np.ndarray, U1: np.ndarray, U0: np.ndarray) -> np.ndarray:
    """``A X A' + U1 - U0`` per stack entry of ``X``, in double-double, rounded once.

    The right-hand side of the derivative equation of
    :meth:`models.linalg.lyapunov.ScaledLyapunovTraces.affine_traces`: formed in
    double it would carry ``eps |A|^2 |X|``, which the ill-conditioned solve amplifies.
    """
    zero = np.zeros_like(A)
    M = dd_matmul(dd_matmul((A, zero), (X, np.zeros_like(X))), (A.T, zero))
    s, t = two_sum(M[0], U1)
    s2, t2 = two_sum(s, -U0)
    R = s2 + ((t + t2) + M[1])
    return 0.5 * (R + np.swapaxes(R, 1, 2))


def refined_stein(A: np.ndarray, S: np.ndarray, Z: np.ndarray, a: np.ndarray, U: np.ndarray
                  ) -> np.ndarray:
    """``X = L(sqrt(a) A, U)`` for a batch of ``a`` and real right-hand sides ``U (N, n, n)``.

    Schur solve, then :data:`REFINE_STEPS` steps of refinement with the
    residual in double-double (module docstring).  Returns real ``(N, n, n)``.
    """
    U = np.broadcast_to(U, (a.size,) + A.shape)
    hi = _schur_solve(S, Z, a, U)
    X = (hi, np.zeros_like(hi))
    R = _residual(A, a, U, X)
    norm = np.linalg.norm(R, axis=(1, 2))
    size = np.linalg.norm(hi, axis=(1, 2))
    for _ in range(REFINE_STEPS):
        C = _schur_solve(S, Z, a, R)
        if np.all(np.linalg.norm(C, axis=(1, 2)) <= 4 * EPS * size):
            break  # the correction is below the rounding of X: nothing to refine
        nxt = dd_add(X, (C, np.zeros_like(hi)))
        nR = _residual(A, a, U, nxt)
        nnorm = np.linalg.norm(nR, axis=(1, 2))
        keep = (nnorm < norm)[:, None, None]
        if not keep.any():
            break
        X = (np.where(keep, nxt[0], X[0]), np.where(keep, nxt[1], X[1]))
        R, norm = np.where(keep, nR, R), np.where(keep[:, 0, 0], nnorm, norm)
    return X[0]
