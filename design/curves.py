"""Fast analytic ``J(mu)``, ``dJ/dmu`` and the affine ``J_e(mu)`` of one plant.

The design layer searches ``mu`` with the analytic traces and certifies the
result with LMIs (:mod:`design.lmi`).  With ``a = gamma_bar + (1 - gamma_bar) mu``
(Lemma 2, as a fixed point, SPEC section 2)

    X(a)  = a A X A' + a Q + (1 - a) P_bar,        J = tr X,
    X'(a) = a A X' A' + (A X A' + Q - P_bar),       dJ/da = tr X',

so ``dJ/dmu = (1 - gamma_bar) tr X'``.  With ``A = V diag(d) V^-1`` both are
``O(n^2)`` per value of ``a`` after one ``O(n^3)`` decomposition:
in eigen coordinates ``X~_ik = U~_ik / (1 - a d_i conj(d_k))``.  A defective
or nearly defective ``A`` (a Jordan block, SPEC section 8) uses a batched
Kronecker solve instead (``n <= KRONECKER_MAX_N``) or one Schur-based Lyapunov
solve per value.

``J_e`` is affine in ``mu`` (Lemma 3, SPEC section 2 fact 1):
``J_e(mu) = J_e(0) + mu (J_e(1) - J_e(0))``, with the two ends from
:func:`models.expectations.eaves_error_trace` (vectorised over ``gamma_e``).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from models.errors import SpecError
from models.expectations import SteadyState, eaves_error_trace
from models.tolerances import EIGVEC_COND_MAX, KRONECKER_MAX_N

from .settings import MU_UPPER_MARGIN

__all__ = ["LegitCurve", "EavesLine", "PlantCurves", "budget_mu", "MU_MAX"]

MU_MAX = 1.0 - MU_UPPER_MARGIN


class LegitCurve:
    """``J(a) = tr E[P]`` and ``dJ/da`` for arrays of ``a`` (Lemma 2, eq:tracelegitimate).

    Parameters
    ----------
    A : (n, n) ndarray
        Schur-stable plant matrix.
    Q : (n, n) ndarray
        Process noise covariance.
    P_bar : (n, n) ndarray
        Sensor's a-posteriori steady-state covariance (eq:pbar).

    Attributes
    ----------
    method : {"eigen", "kronecker", "loop"}
        Evaluation in use (eigen unless ``A`` is nearly defective).
    """

    def __init__(self, A: np.ndarray, Q: np.ndarray, P_bar: np.ndarray):
        self.A = np.asarray(A, dtype=float)
        self.Q = np.asarray(Q, dtype=float)
        self.P_bar = np.asarray(P_bar, dtype=float)
        n = self.A.shape[0]
        self.n = n
        d, V = np.linalg.eig(self.A)
        rho = float(np.max(np.abs(d)))
        self.a_max = np.inf if rho == 0 else 1.0 / rho**2
        cond = np.linalg.cond(V)
        if np.isfinite(cond) and cond <= EIGVEC_COND_MAX:
            self.method = "eigen"
            Vinv = np.linalg.inv(V)
            self._Qt = (Vinv @ self.Q @ Vinv.conj().T).ravel()  # Q~ = V^-1 Q V^-H
            self._Pt = (Vinv @ self.P_bar @ Vinv.conj().T).ravel()  # P_bar~
            self._W = ((V.conj().T @ V).T).ravel()  # trace weights: tr V Z V^H = sum W_ik Z_ik
            self._lam = np.outer(d, d.conj()).ravel()  # d_i conj(d_k)
        elif n <= KRONECKER_MAX_N:
            self.method = "kronecker"
            self._kron = np.kron(self.A, self.A)  # row-major vec(A X A') = (A kron A) vec X
        else:
            self.method = "loop"

    def _check(self, a: np.ndarray) -> None:
        if np.any(~np.isfinite(a)) or np.any(a < 0) or np.any(a >= self.a_max):
            raise SpecError(f"J(a) needs 0 <= a < 1/rho(A)^2 = {self.a_max:.6g}; got a in "
                            f"[{np.min(a):.6g}, {np.max(a):.6g}]")

    def values(self, a: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(J(a), dJ/da)``, each shaped like ``a``."""
        a_arr = np.asarray(a, dtype=float)
        flat = a_arr.ravel()
        self._check(flat)
        if self.method == "eigen":
            J, dJ = self._eigen(flat)
        elif self.method == "kronecker":
            J, dJ = self._kronecker(flat)
        else:
            J, dJ = self._loop(flat)
        return J.reshape(a_arr.shape), dJ.reshape(a_arr.shape)

    def _eigen(self, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        out_J = np.empty(a.size)
        out_dJ = np.empty(a.size)
        chunk = 32768
        for s in range(0, a.size, chunk):
            aa = a[s:s + chunk, None]
            den = 1.0 - aa * self._lam[None, :]  # 1 - a d_i conj(d_k)
            Xt = (aa * self._Qt + (1.0 - aa) * self._Pt) / den  # X = a A X A' + a Q + (1-a) P_bar
            Xpt = (self._lam * Xt + (self._Qt - self._Pt)) / den  # X' = a A X' A' + AXA' + Q - P
            out_J[s:s + chunk] = np.real(Xt @ self._W)
            out_dJ[s:s + chunk] = np.real(Xpt @ self._W)
        return out_J, out_dJ

    def _kronecker(self, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n2 = self.n * self.n
        eye = np.eye(n2)
        q, p = self.Q.ravel(), self.P_bar.ravel()
        K = eye[None] - a[:, None, None] * self._kron[None]  # I - a (A kron A)
        U = a[:, None] * q + (1.0 - a[:, None]) * p
        X = np.linalg.solve(K, U[..., None])[..., 0]
        rhs = X @ self._kron.T + (q - p)  # vec(A X A' + Q - P_bar)
        Xp = np.linalg.solve(K, rhs[..., None])[..., 0]
        diag = np.arange(self.n) * (self.n + 1)
        return X[:, diag].sum(axis=1), Xp[:, diag].sum(axis=1)

    def _loop(self, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        J = np.empty(a.size)
        dJ = np.empty(a.size)
        for i, ai in enumerate(a):
            T = np.sqrt(ai) * self.A
            X = scipy.linalg.solve_discrete_lyapunov(T, ai * self.Q + (1 - ai) * self.P_bar)
            Xp = scipy.linalg.solve_discrete_lyapunov(T, self.A @ X @ self.A.T + self.Q
                                                      - self.P_bar)
            J[i], dJ[i] = np.trace(X), np.trace(Xp)
        return J, dJ


class EavesLine:
    """``J_e(mu) = c0 + slope * mu`` for an array of eavesdropper channels (Lemma 3).

    Parameters
    ----------
    ss : SteadyState
        Plant matrices.
    gamma_e : float or ndarray
        Eavesdropper's dropout probabilities.
    """

    def __init__(self, ss: SteadyState, gamma_e: float | np.ndarray):
        ge = np.asarray(gamma_e, dtype=float)
        self.c0 = np.asarray(eaves_error_trace(ss, ge, np.zeros_like(ge)), dtype=float)  # J_e(0)
        c1 = np.asarray(eaves_error_trace(ss, ge, np.ones_like(ge)), dtype=float)  # J_e(1)
        self.slope = c1 - self.c0  # affine in mu (SPEC section 2, fact 1)

    def value(self, mu: np.ndarray | float) -> np.ndarray:
        """``J_e(mu)``."""
        return self.c0 + self.slope * np.asarray(mu, dtype=float)

    def mu_at(self, level: np.ndarray | float) -> np.ndarray:
        """The ``mu`` with ``J_e(mu) = level`` (``mu_OP`` for ``level = tr P_OP``, Theorem 1)."""
        return (np.asarray(level, dtype=float) - self.c0) / self.slope


class PlantCurves:
    """Everything the analytic outer search needs for one plant.

    Parameters
    ----------
    ss : SteadyState
        The plant's steady state (its own matched Kalman filter).
    """

    def __init__(self, ss: SteadyState):
        self.ss = ss
        self.name = ss.plant.name
        self.trace_P_open_loop = ss.trace_P_open_loop
        self.legit_curve = LegitCurve(ss.plant.A, ss.plant.Q, ss.P_bar)

    def J(self, gamma_bar: np.ndarray | float, mu: np.ndarray | float
          ) -> tuple[np.ndarray, np.ndarray]:
        """``(J(mu), dJ/dmu)`` at ``a = gamma_bar + (1 - gamma_bar) mu`` (Lemma 2)."""
        gb = np.asarray(gamma_bar, dtype=float)
        a = gb + (1.0 - gb) * np.asarray(mu, dtype=float)  # a = gamma_bar + (1-gamma_bar) mu
        J, dJda = self.legit_curve.values(np.minimum(a, 1.0))
        return J, (1.0 - gb) * dJda  # chain rule: da/dmu = 1 - gamma_bar


def budget_mu(curves: PlantCurves, gamma_bar: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Largest ``mu`` in ``[0, MU_MAX]`` with ``J(mu) <= target``, batched over cells.

    ``J`` increases with ``mu`` (SPEC section 2, fact 2), so bisection to rounding.
    Cells with ``J(0) > target`` get ``-inf``; cells with ``J(MU_MAX) <= target`` get
    ``MU_MAX = 1 - MU_UPPER_MARGIN`` (the strict ``mu < 1``; Lemma 4).
    """
    gb = np.asarray(gamma_bar, dtype=float)
    target = np.broadcast_to(np.asarray(target, dtype=float), gb.shape)
    J0, _ = curves.J(gb, np.zeros_like(gb))
    J1, _ = curves.J(gb, np.full_like(gb, MU_MAX))
    a, b = np.zeros_like(gb), np.full_like(gb, MU_MAX)
    todo = (J0 <= target) & (J1 > target)
    for _ in range(60):  # 2^-60 < 1e-18: to rounding
        if not np.any(todo):
            break
        mid = 0.5 * (a + b)
        Jm, _ = curves.J(gb, mid)
        ok = Jm <= target
        a = np.where(todo & ok, mid, a)
        b = np.where(todo & ~ok, mid, b)
    out = np.where(J1 <= target, MU_MAX, a)
    return np.where(J0 > target, -np.inf, out)
