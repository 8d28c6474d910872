"""Double-double (about 106-bit) matrix arithmetic for residuals (docs/numerics.md).

A matrix in double-double is a pair ``(hi, lo)`` of float arrays with
``|lo| <= eps |hi|`` (their exact sum is the value).  Products use Dekker's
error-free ``two_prod`` (Veltkamp splitting) and sums Knuth's ``two_sum``, so a
matrix product ``A B`` is computed with an error of about ``k eps^2 |A| |B|``
(``k`` the inner dimension), not ``k eps |A| |B|``.  This is what lets the
residual of a Lyapunov solution be formed far below the rounding of the
solution itself (:mod:`models.linalg.lyapunov`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["EPS", "two_sum", "two_prod", "dd_matmul", "dd_add", "dd_scale", "stein_residual"]

#: Unit roundoff of IEEE double (``2^-53``).
EPS = float(np.finfo(float).eps) / 2
_SPLIT = 134217729.0  # 2^27 + 1 (Veltkamp)


def two_sum(a: Any, b: Any) -> tuple[Any, Any]:
    """``s + e = a + b`` exactly, ``s = fl(a + b)`` (Knuth)."""
    s = a + b
    bb = s - a
    return s, (a - (s - bb)) + (b - bb)


def _split(a: Any) -> tuple[Any, Any]:
    c = _SPLIT * a
    hi = c - (c - a)
    return hi, a - hi


def two_prod(a: Any, b: Any) -> tuple[Any, Any]:
    """``p + e = a b`` exactly (barring underflow), ``p = fl(a b)`` (Dekker)."""
    p = a * b
    ah, al = _split(a)
    bh, bl = _split(b)
    return p, ((ah * bh - p) + ah * bl + al * bh) + al * bl


def dd_matmul(A: tuple[np.ndarray, np.ndarray], B: tuple[np.ndarray, np.ndarray]
              ) -> tuple[np.ndarray, np.ndarray]:
    """``A B`` of two double-double matrices (or stacks), as double-double (``lo lo`` dropped).

    The exact products ``a_ik b_kj`` (Dekker, both factors split once) are summed over
    ``k`` by a cascade of ``two_sum``; the low parts and the cross terms in plain double.
    """
    Ah, Al = A
    Bh, Bl = B
    ah, al = _split(Ah)
    bh, bl = _split(Bh)
    def outer(u: np.ndarray, v: np.ndarray) -> np.ndarray:
        return u[..., :, :, None] * v[..., None, :, :]  # (..., n, k, m)

    P = outer(Ah, Bh)
    E = ((outer(ah, bh) - P) + outer(ah, bl) + outer(al, bh)) + outer(al, bl)
    low = E.sum(axis=-2) + Ah @ Bl + Al @ Bh
    s = P[..., 0, :]
    c = np.zeros_like(s)
    for k in range(1, P.shape[-2]):
        s, t = two_sum(s, P[..., k, :])
        c += t
    c += low
    hi = s + c
    return hi, c - (hi - s)


def dd_add(A: tuple[np.ndarray, np.ndarray], B: tuple[np.ndarray, np.ndarray]
           ) -> tuple[np.ndarray, np.ndarray]:
    """``A + B`` in double-double, renormalised."""
    s, t = two_sum(A[0], B[0])
    low = t + A[1] + B[1]
    hi = s + low
    return hi, low - (hi - s)


def dd_scale(a: np.ndarray, M: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """``a M`` for doubles ``a`` (broadcast against ``M``) and a double-double ``M``."""
    p, e = two_prod(a, M[0])
    low = e + a * M[1]
    hi = p + low
    return hi, low - (hi - p)


def stein_residual(T: np.ndarray, U: np.ndarray, V: tuple[np.ndarray, np.ndarray]
                   ) -> tuple[np.ndarray, float]:
    """``R = U + T V T' - V`` for a double-double ``V``, and a bound on its error.

    Returns the residual rounded to double and ``rho`` with
    ``|R_exact - R|_2 <= rho``: ``4 (n + 2) eps^2 (|T|_F^2 |V|_F + |V|_F + |U|_F)``
    for the double-double arithmetic plus ``eps |R|_F`` for the final rounding.
    """
    zero = np.zeros_like(T)
    TV = dd_matmul((T, zero), V)
    M = dd_matmul(TV, (T.T, zero))
    s, t = two_sum(M[0], U)
    s2, t2 = two_sum(s, -V[0])
    R = s2 + ((t + t2) + (M[1] - V[1]))
    n = T.shape[0]
    nt, nv = float(np.linalg.norm(T)), float(np.linalg.norm(V[0]))
    rho = (4 * (n + 2) * EPS * EPS * (nt * nt * nv + nv + float(np.linalg.norm(U)))
           + 2 * EPS * float(np.linalg.norm(R)))
    return 0.5 * (R + R.T), rho
