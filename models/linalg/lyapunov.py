"""The discrete Lyapunov solution ``L(T, U)`` of eq:lyap, and fast traces.

``L(T, U)`` is the unique solution ``V`` of ``V = T V T' + U`` (eq:lyap),
equal to the series ``sum_j T^j U T'^j`` (eq:lyapsum) when ``rho(T) < 1``.
Every expectation of the paper is such a solution with ``T = sqrt(a) A``, so
:class:`ScaledLyapunovTraces` evaluates ``trace L(sqrt(a) A, U)`` for many
values of ``a`` at once from one decomposition of ``A``.
"""

from __future__ import annotations

import warnings

import numpy as np
import scipy.linalg

from eavesguard.models.base.errors import InaccurateSolutionWarning, SolverFailure, SpecError
from eavesguard.models.base.tolerances import (
    EIGVEC_COND_MAX,
    LYAPUNOV_WARN_RTOL,
    RESIDUAL_RTOL,
    STABILITY_MARGIN,
    TINY,
)
from eavesguard.models.base.validation import spectral_radius
from eavesguard.models.linalg.chebyshev import chebyshev_interpolate
from eavesguard.models.linalg.doubled import EPS, dd_add, stein_residual
from eavesguard.models.linalg.stein import congruence_plus, refined_stein, solve_triangular_stein

__all__ = ["lyapunov_solution", "lyapunov_residual", "ScaledLyapunovTraces"]

#: Up to this many eigen terms ``n^2`` the closed form is evaluated at every value of
#: ``a``; above it, at Chebyshev points only, and a checked interpolant gives the rest
#: (``O(N)`` per value instead of ``O(n^2)``).
_EIGEN_DIRECT_MAX_TERMS = 9


def lyapunov_residual(T: np.ndarray, U: np.ndarray, V: np.ndarray) -> float:
    """Relative residual ``|V - T V T' - U|_F / |V|_F`` of eq:lyap, in extended precision.

    The products are formed in ``numpy.longdouble`` (64-bit mantissa on x86-64
    Linux; plain double where the platform has no wider type), so the residual
    of an accurate solution is not swamped by the rounding of ``T V T'``.
    """
    Tl, Vl = T.astype(np.longdouble), V.astype(np.longdouble)
    R = Vl - Tl @ Vl @ Tl.T - U.astype(np.longdouble)
    return float(np.linalg.norm(R.astype(float)) / max(float(np.linalg.norm(V)), TINY))


def _stein_schur(T: np.ndarray, U: np.ndarray, schur: tuple | None = None) -> np.ndarray:
    """``V = T V T' + U`` through the complex Schur form ``T = Z S Z^H`` (backward stable).

    The triangular Stein equation is solved column by column
    (:func:`_solve_triangular_stein`); unlike the Kronecker solve of
    ``(I - T (x) T) vec V = vec U`` it does not form the (possibly nearly
    singular, badly scaled) ``n^2 x n^2`` matrix.  ``schur`` reuses ``(S, Z)``.
    """
    S, Z = schur if schur is not None else _schur(T)
    Ut = Z.conj().T @ U @ Z
    X = solve_triangular_stein(S, np.ones(1), Ut[None])[0]
    V = np.real(Z @ X @ Z.conj().T)
    return 0.5 * (V + V.T)


def _schur(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return scipy.linalg.schur(np.asarray(T, dtype=float).astype(complex), output="complex")


#: Steps of iterative refinement after the Schur solve (each kept only if it helps).
_REFINE_STEPS = 6


def _backward_error(T: np.ndarray, U: np.ndarray, V: np.ndarray) -> tuple[float, np.ndarray]:
    """``|R| / (|T|^2 |V| + |U|)`` with ``R = U + T V T' - V`` in extended precision, and ``R``."""
    Tl, Vl = T.astype(np.longdouble), V.astype(np.longdouble)
    R = (U.astype(np.longdouble) + Tl @ Vl @ Tl.T - Vl).astype(float)
    scale = np.linalg.norm(T) ** 2 * np.linalg.norm(V) + np.linalg.norm(U)
    return float(np.linalg.norm(R) / max(float(scale), TINY)), 0.5 * (R + R.T)


def _loewner_factor(U: np.ndarray, R: np.ndarray, rho: float) -> float:
    """``r`` with ``-r U <= R_exact <= r U`` (``|R_exact - R|_2 <= rho``); inf: U singular.

    ``R <= |R|_2 I <= (|R|_2 / lambda_min(U)) U``; ``lambda_min(U)`` is lowered by
    ``eigvalsh``'s backward error ``n eps |U|_2`` first.
    """
    w = np.linalg.eigvalsh(0.5 * (U + U.T))
    low = float(w[0]) - U.shape[0] * 2 * EPS * float(np.max(np.abs(w)))
    if not low > 0 or not np.all(np.isfinite(R)):
        return np.inf
    return (float(np.linalg.norm(R, 2)) + rho) / low


def _solve_dd(T: np.ndarray, U: np.ndarray, schur: tuple
              ) -> tuple[tuple[np.ndarray, np.ndarray], np.ndarray, float]:
    """Schur solve refined in double-double: ``(V, R, rho)``, ``|R_exact - R|_2 <= rho``.

    The solution is kept as a double-double ``V`` (:mod:`models.linalg.doubled`),
    its residual ``R = U + T V T' - V`` formed to about ``eps^2`` and the
    correction ``L(T, R)`` solved in double, kept while the residual shrinks.
    """
    hi = _stein_schur(T, U, schur)
    V = (hi, np.zeros_like(hi))
    R, rho = stein_residual(T, U, V)
    for _ in range(_REFINE_STEPS):
        if not np.all(np.isfinite(R)) or float(np.linalg.norm(R)) <= rho:
            break
        nxt = dd_add(V, (_stein_schur(T, R, schur), np.zeros_like(hi)))
        nR, nrho = stein_residual(T, U, nxt)
        if not float(np.linalg.norm(nR)) < float(np.linalg.norm(R)):
            break
        V, R, rho = nxt, nR, nrho
    return V, R, rho


def _loewner_bound(U: np.ndarray, R: np.ndarray, rho: float) -> float:
    """Relative bound ``r / (1 - r)`` from ``-r U <= R_exact <= r U`` (``inf`` if none).

    ``E = V_true - V = L(T, R_exact)`` and ``L(T, .)`` is a positive map, so
    ``-r V_true <= E <= r V_true``: every ``tr(W V)`` (``W >= 0``) and the 2-norm
    are off by at most ``r / (1 - r)`` relative.
    """
    r = _loewner_factor(U, R, rho)
    return r / (1.0 - r) if r < 1.0 else np.inf


def _adjoint_bound(T: np.ndarray, R: np.ndarray, rho: float, tr: float, schur_t: tuple) -> float:
    """Relative bound on ``tr V`` from ``tr E = <L(T', I), R_exact>`` (exact identity).

    With ``G = L(T', I)`` computed and bounded by :func:`_loewner_bound`
    (``|G_true - G| <= b G_true``): ``|tr E| <= |<G, R>| + (b |R|_2 + rho) tr G_true``
    and ``tr G_true <= tr G / (1 - b)``; tight where ``R`` is small and of either sign.
    """
    n = T.shape[0]
    eye = np.eye(n)
    Gv, GR, grho = _solve_dd(T.T, eye, schur_t)
    b = _loewner_bound(eye, GR, grho) + 2 * n * EPS
    if not b < 1.0:
        return np.inf
    tg = float(np.trace(Gv[0])) / (1.0 - b)
    e = abs(float(np.sum(Gv[0] * R))) + (b * float(np.linalg.norm(R, 2)) + rho) * tg
    return e / (tr - e) if tr > e else np.inf


def _refined(T: np.ndarray, U: np.ndarray) -> tuple[np.ndarray, float]:
    """Schur solve, refinement in double-double, and a bound on the relative error of ``tr V``.

    The bound is rigorous up to the rounding of a few norms and eigenvalues: the
    smaller of :func:`_loewner_bound` (through ``U``, or through ``I`` and
    ``tr L(T, I)`` when ``U`` is singular) and :func:`_adjoint_bound`, plus
    ``2 n eps`` for rounding ``V`` to double.  ``inf`` when neither bounds.
    """
    schur = _schur(T)
    V, R, rho = _solve_dd(T, U, schur)
    n, tr = T.shape[0], float(np.trace(V[0]))
    bound = _loewner_bound(U, R, rho)
    if not np.isfinite(bound):  # singular U: R_exact <= (|R|_2 + rho) I
        Gv, GR, grho = _solve_dd(T, np.eye(n), schur)
        b = _loewner_bound(np.eye(n), GR, grho)
        s = (float(np.linalg.norm(R, 2)) + rho) * float(np.trace(Gv[0])) * (1.0 + b)
        bound = s / (tr - s) if tr > s and b < 1.0 else np.inf
    if not bound <= LYAPUNOV_WARN_RTOL and np.all(np.isfinite(R)):
        bound = min(bound, _adjoint_bound(T, R, rho, tr, _schur(T.T)))
    return V[0], float(bound + 2 * n * EPS) if np.isfinite(bound) else np.inf


def _cause(T: np.ndarray, U: np.ndarray, V: np.ndarray, rho: float, name: str) -> str:
    """Why a Lyapunov solve failed its residual check, in words (for the error message).

    Near instability the sum eq:lyapsum converges slowly; far from it the
    failure comes from the size of the entries (the solution overflows) or
    from eigenvectors far from orthogonal (non-normal ``T``).
    """
    size = float(np.max(np.abs(T)))
    if not np.all(np.isfinite(V)):
        return (f"the solution overflowed double precision (entries of {name} up to "
                f"{size:.3g}, rho({name}) = {rho:.6g}): rescale the state")
    if rho > 0.99:
        return f"{name} is too close to instability (rho = {rho:.6g})"
    return (f"{name} is far from normal (rho = {rho:.6g}, entries up to {size:.3g}): its "
            "eigenvectors are nearly parallel; rescale or balance the state")


def lyapunov_solution(T: np.ndarray, U: np.ndarray, *, name: str = "T") -> np.ndarray:
    """Solve ``V = T V T' + U`` (eq:lyap), the paper's ``L(T, U)`` (eq:lyapsol).

    The existence condition ``rho(T) < 1`` is checked before the solve and the
    relative residual after it (python-control's ``dlyap`` does neither).  The
    solve is a complex Schur (Bartels-Stewart/Kitagawa) solve followed by
    iterative refinement with the residual in double-double, which keeps
    its accuracy for ill-conditioned eigenvectors where the Kronecker solve
    loses many digits (docs/numerics.md).

    Parameters
    ----------
    T : (n, n) ndarray
        Schur-stable matrix.
    U : (n, n) ndarray
        Symmetric right-hand side.
    name : str, optional
        What ``T`` is, for the error message.

    Returns
    -------
    V : (n, n) ndarray
        The symmetric solution.

    Raises
    ------
    SpecError
        If ``rho(T) >= 1`` (no stabilising solution: the series diverges).
    SolverFailure
        If the residual exceeds ``RESIDUAL_RTOL``.

    Warns
    -----
    InaccurateSolutionWarning
        If the proven bound on the relative error of ``tr V`` (:func:`_refined`:
        from the residual in double-double, the positivity of ``L(T, .)`` and the
        adjoint identity ``tr L(T, R) = <L(T', I), R>``) is above
        ``LYAPUNOV_WARN_RTOL``; the bound is in the message (a bound, not a guess).
    """
    rho = spectral_radius(T)
    if not rho < 1.0 - STABILITY_MARGIN:
        raise SpecError(f"L({name}, U) needs rho({name}) < 1 (eq:lyapsum converges only then); "
                        f"got rho = {rho:.6g}")
    T = np.asarray(T, dtype=float)
    U = np.asarray(U, dtype=float)
    V, bound = _refined(T, U)
    res = lyapunov_residual(T, U, V)
    if not res <= RESIDUAL_RTOL:
        raise SolverFailure(f"Lyapunov solve for L({name}, U) has relative residual {res:.3g} "
                            f"> {RESIDUAL_RTOL:g}; {_cause(T, U, V, rho, name)}")
    if not bound <= LYAPUNOV_WARN_RTOL:
        txt = f"{bound:.3g}" if np.isfinite(bound) else "inf (no digit is proven)"
        warnings.warn(f"Lyapunov solve for L({name}, U): relative error at most {txt} "
                      f"(a bound from the residual in double-double; above "
                      f"{LYAPUNOV_WARN_RTOL:g}): {name} is so ill-conditioned (eigenvectors "
                      "nearly parallel) that double precision cannot do better",
                      InaccurateSolutionWarning, stacklevel=2)
    return V


class ScaledLyapunovTraces:
    """Evaluate ``trace L(sqrt(a) A, U)`` for many scalars ``a`` at once.

    With ``A = V diag(d) V^-1`` and ``U~ = V^-1 U V^-H``,
    ``L(sqrt(a) A, U) = V [U~_ik / (1 - a d_i conj(d_k))] V^H``, so its trace is
    ``sum_ik G_ik / (1 - a d_i conj(d_k))`` with ``G = U~ * (V^H V)^T``: one
    ``O(n^3)`` decomposition, then ``O(n^2)`` per value of ``a`` (for ``n > 3``,
    evaluated at Chebyshev points of the range of ``a`` only and interpolated,
    with the accuracy checked, :mod:`models.linalg.chebyshev`).

    For a defective or nearly defective ``A`` (eigenvector condition number
    above ``EIGVEC_COND_MAX``, e.g. a Jordan block) the eigen-based formula
    loses about ``cond(V)^2`` times the machine precision, so a complex Schur
    form ``A = Z T Z^H`` is used instead: the triangular Stein equation is
    solved column by column, batched over ``a``, at Chebyshev points of the
    requested range of ``a``, and an adaptive Chebyshev interpolant (checked
    against exact solves between the nodes, :mod:`models.linalg.chebyshev`) gives the
    other values in ``O(N)`` each.

    Parameters
    ----------
    A : (n, n) ndarray
        Schur-stable plant matrix.
    W : (n, n) ndarray, optional
        Weight: the traces are ``tr(W L(sqrt(a) A, U))`` (docs/theory.md §11.3); with
        ``V^H W V`` in place of ``V^H V`` (eigen) or ``Z^H W Z`` (Schur).  ``None``: ``I``.

    Attributes
    ----------
    method : {"eigen", "schur"}
        Which evaluation is in use.
    a_max : float
        ``1 / rho(A)^2``; values ``a >= a_max`` have no solution.
    """

    def __init__(self, A: np.ndarray, W: np.ndarray | None = None):
        self.A = np.asarray(A, dtype=float)
        self.n = self.A.shape[0]
        self.W = None if W is None else np.asarray(W, dtype=float)  # trace tr(W X)
        d, V = np.linalg.eig(self.A)
        rho = float(np.max(np.abs(d)))
        self.a_max = np.inf if rho * rho == 0 else 1.0 / (rho * rho)  # rho^2 may underflow
        cond = np.linalg.cond(V)
        if np.isfinite(cond) and cond <= EIGVEC_COND_MAX:
            self.method = "eigen"
            self._d, self._V = d, V
            self._Vinv = np.linalg.inv(V)
            gram = V.conj().T @ (V if self.W is None else self.W @ V)  # V^H W V
            self._gram_T = gram.T  # the trace weights: tr(W X) = sum G_ik / (1 - a l_ik)
            self._denominator = np.outer(d, d.conj()).ravel()  # d_i conj(d_k)
        else:
            self.method = "schur"
            T, Z = scipy.linalg.schur(self.A.astype(complex), output="complex")
            self._T, self._Z = T, Z

    def _check_a(self, a: np.ndarray) -> None:
        if np.any(~np.isfinite(a)) or np.any(a < 0) or np.any(a >= self.a_max):
            raise SpecError(f"trace L(sqrt(a) A, U) needs 0 <= a < 1/rho(A)^2 = {self.a_max:.6g}; "
                            f"got a in [{np.min(a):.6g}, {np.max(a):.6g}]")

    def traces(self, a: np.ndarray | float, U: np.ndarray, *, chunk: int = 65536) -> np.ndarray:
        """Return ``trace L(sqrt(a) A, U)`` for every entry of ``a``.

        Parameters
        ----------
        a : float or (N,) array_like
            Scalars in ``[0, 1/rho(A)^2)``.
        U : (n, n) ndarray
            Symmetric right-hand side.
        chunk : int, optional
            Values of ``a`` processed at once (bounds memory at ``chunk * n^2``).

        Returns
        -------
        t : ndarray
            Same shape as ``a``.
        """
        a_arr = np.asarray(a, dtype=float)
        flat = a_arr.ravel()
        self._check_a(flat)
        if self.method == "schur":  # one interpolant for the whole range (chunked inside)
            return self._traces_schur(flat, U).reshape(a_arr.shape)

        def exact(t: np.ndarray) -> np.ndarray:
            out = np.empty(t.shape)
            for start in range(0, t.size, chunk):
                out[start:start + chunk] = self._traces_eigen(t[start:start + chunk], U)
            return out[None, :]

        if self.n * self.n > _EIGEN_DIRECT_MAX_TERMS:  # O(N) per value beats O(n^2)
            return chebyshev_interpolate(exact, flat)[0].reshape(a_arr.shape)
        return exact(flat)[0].reshape(a_arr.shape)

    def _traces_eigen(self, a: np.ndarray, U: np.ndarray) -> np.ndarray:
        Ut = self._Vinv @ U @ self._Vinv.conj().T  # U~ = V^-1 U V^-H
        G = (Ut * self._gram_T).ravel()  # trace weights G_ik
        denom = 1.0 - a[:, None] * self._denominator[None, :]  # 1 - a d_i conj(d_k)
        return np.real((G[None, :] / denom).sum(axis=1))

    def affine_traces(self, a: np.ndarray | float, U0: np.ndarray, U1: np.ndarray, *,
                      chunk: int = 32768) -> tuple[np.ndarray, np.ndarray]:
        """Trace of ``X(a) = L(sqrt(a) A, (1 - a) U0 + a U1)`` and its derivative in ``a``.

        Differentiating ``X = a A X A' + (1 - a) U0 + a U1`` gives
        ``X' = a A X' A' + (A X A' + U1 - U0)``, a second Lyapunov equation
        with the same operator.  With ``U0 = P_bar`` and ``U1 = Q`` this is
        ``J`` of Lemma 2 as a function of ``a`` and ``dJ/da`` (docs/theory.md §2,
        fact 2: ``J`` is convex and increasing in ``a``).

        Parameters
        ----------
        a : float or (N,) array_like
            Scalars in ``[0, 1/rho(A)^2)``.
        U0, U1 : (n, n) ndarray
            Right-hand sides at ``a = 0`` and ``a = 1``.

        Returns
        -------
        trace, derivative : ndarray
            Shaped like ``a``.
        """
        a_arr = np.asarray(a, dtype=float)
        flat = a_arr.ravel()
        self._check_a(flat)
        if self.method == "schur":  # one interpolant for the whole range
            tr, dtr = self._affine_schur(flat, U0, U1)
            return tr.reshape(a_arr.shape), dtr.reshape(a_arr.shape)

        def exact(t: np.ndarray) -> np.ndarray:
            out = np.empty((2, t.size))
            for start in range(0, t.size, chunk):
                out[:, start:start + chunk] = self._affine_eigen(t[start:start + chunk], U0, U1)
            return out

        both = (chebyshev_interpolate(exact, flat) if self.n * self.n > _EIGEN_DIRECT_MAX_TERMS
                else exact(flat))
        return both[0].reshape(a_arr.shape), both[1].reshape(a_arr.shape)

    def _affine_eigen(self, a: np.ndarray, U0: np.ndarray, U1: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
        Vi, Vih = self._Vinv, self._Vinv.conj().T
        t0, t1 = (Vi @ U0 @ Vih).ravel(), (Vi @ U1 @ Vih).ravel()  # eigen coordinates
        w = self._gram_T.ravel()
        den = 1.0 - a[:, None] * self._denominator[None, :]  # 1 - a d_i conj(d_k)
        Xt = ((1.0 - a[:, None]) * t0 + a[:, None] * t1) / den  # X~ of the fixed point
        Xpt = (self._denominator * Xt + (t1 - t0)) / den  # X'~ = (A X A' + U1 - U0)~ / den
        return np.real(Xt @ w), np.real(Xpt @ w)

    def _affine_schur(self, a: np.ndarray, U0: np.ndarray, U1: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
        A = self.A

        def exact(t: np.ndarray) -> np.ndarray:
            X = self._solve_refined(t, (1.0 - t)[:, None, None] * U0 + t[:, None, None] * U1)
            Xp = self._solve_refined(t, congruence_plus(A, X, U1, U0))  # A X A' + U1 - U0
            return np.stack([self._trace(X), self._trace(Xp)])

        both = chebyshev_interpolate(exact, a, rtol=1e-10)
        return both[0], both[1]

    def _traces_schur(self, a: np.ndarray, U: np.ndarray) -> np.ndarray:
        def exact(t: np.ndarray) -> np.ndarray:
            return self._trace(self._solve_refined(t, U))[None, :]

        return chebyshev_interpolate(exact, a, rtol=1e-10)[0]

    def exact_traces(self, a: np.ndarray, U: np.ndarray) -> np.ndarray:
        """``tr(W L(sqrt(a) A, U))`` at every ``a`` without interpolation (for an own interpolant).

        Schur path: the refined solve at each value (:mod:`models.linalg.stein`); eigen
        path: the closed form.
        """
        a = np.asarray(a, dtype=float).ravel()
        self._check_a(a)
        if self.method == "schur":
            return self._trace(self._solve_refined(a, U))
        return self._traces_eigen(a, U)

    def _trace(self, X: np.ndarray) -> np.ndarray:
        """``tr(W X)`` of a stack of real ``X`` (``tr X`` when unweighted)."""
        if self.W is None:
            return np.trace(X, axis1=1, axis2=2)
        return np.einsum("ij,kji->k", self.W, X)

    def _solve_refined(self, a: np.ndarray, U: np.ndarray) -> np.ndarray:
        """``L(sqrt(a) A, U)`` per value of ``a``, refined in double-double (stein module)."""
        return refined_stein(self.A, self._T, self._Z, a, U)
