"""Adaptive Chebyshev interpolation of smooth scalar functions on an interval.

Used by :class:`models.linalg.lyapunov.ScaledLyapunovTraces` for a defective or
nearly defective ``A``, where the eigen-based closed form cannot be trusted:
``a -> trace L(sqrt(a) A, U)`` is a rational function of ``a`` whose poles
``1 / (d_i conj(d_k))`` all lie beyond ``1 / rho(A)^2``, so it is analytic on
any ``[lo, hi]`` with ``hi < 1 / rho(A)^2`` and its Chebyshev interpolant
converges geometrically.  The exact function is evaluated only at the
Chebyshev points (by a backward-stable Schur solve); the interpolant is then
evaluated everywhere else in ``O(N)`` per value by Clenshaw's recurrence.
Accuracy is *checked*, not assumed: at points between the nodes the
interpolant is compared with the exact function, the degree is doubled until
they agree to ``rtol``, and the interval is split where that does not happen.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["chebyshev_interpolate"]

_DEGREES = (16, 32, 64, 128)
_MAX_DEPTH = 12


def _coefficients(values: np.ndarray) -> np.ndarray:
    """Chebyshev coefficients ``(k, N + 1)`` of the interpolant through values at the
    Chebyshev points ``cos(pi j / N)``, ``j = 0..N`` (a type-I discrete cosine transform)."""
    N = values.shape[1] - 1
    j = np.arange(N + 1)
    Cmat = np.cos(np.pi * np.outer(j, j) / N)  # cos(pi j k / N)
    w = np.ones(N + 1)
    w[0] = w[-1] = 0.5  # the double-primed sum
    c = (2.0 / N) * (values * w) @ Cmat
    c[:, 0] *= 0.5
    c[:, -1] *= 0.5
    return c


def _clenshaw(c: np.ndarray, t: np.ndarray, chunk: int = 4096) -> np.ndarray:
    """``sum_k c[:, k] T_k(t)`` by Clenshaw's recurrence (stable), ``(k, t.size)``.

    In place and in cache-sized chunks: a few passes over ``chunk`` values per degree.
    """
    out = np.empty((c.shape[0], t.size))
    for s in range(0, t.size, chunk):
        ts = t[s:s + chunk]
        t2 = 2.0 * ts
        b1 = np.zeros((c.shape[0], ts.size))
        b2 = np.zeros_like(b1)
        tmp = np.empty_like(b1)
        for k in range(c.shape[1] - 1, 0, -1):
            np.multiply(t2, b1, out=tmp)  # b_k = c_k + 2 t b_{k+1} - b_{k+2}
            tmp -= b2
            tmp += c[:, k:k + 1]
            b1, b2, tmp = tmp, b1, b2
        np.multiply(ts, b1, out=tmp)
        tmp -= b2
        tmp += c[:, :1]
        out[:, s:s + chunk] = tmp
    return out


def chebyshev_interpolate(f: Callable[[np.ndarray], np.ndarray], x: np.ndarray, *,
                          rtol: float = 1e-12, depth: int = 0) -> np.ndarray:
    """Values of a smooth vector function ``f`` at every point of ``x``.

    Parameters
    ----------
    f : callable
        ``f(t)`` for a 1-D array ``t`` returns an array ``(k, t.size)`` (``k``
        functions at once), exactly.
    x : (M,) ndarray
        Evaluation points.
    rtol : float, optional
        Required pointwise relative accuracy, checked at the midpoints (in
        angle) between all the nodes.

    Returns
    -------
    (k, M) ndarray
    """
    lo, hi = float(np.min(x)), float(np.max(x))
    if hi - lo <= 1e-15 * max(abs(hi), 1.0) or x.size <= 2 * _DEGREES[0]:
        return f(x)  # nothing to gain
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    for N in _DEGREES:
        nodes = mid + half * np.cos(np.pi * np.arange(N + 1) / N)  # Chebyshev points
        check = mid + half * np.cos(np.pi * (np.arange(N) + 0.5) / N)  # between all nodes
        vals = f(np.concatenate([nodes, check]))
        node_vals, exact = vals[:, :N + 1], vals[:, N + 1:]
        coef = _coefficients(node_vals)
        approx = _clenshaw(coef, (check - mid) / half)
        scale = max(float(np.max(np.abs(node_vals))), 1e-300)
        # pointwise relative error (the functions here are traces, far from zero)
        err = np.abs(approx - exact) / np.maximum(np.abs(exact), 1e-14 * scale)
        if np.max(err) <= rtol:
            return _clenshaw(coef, (x - mid) / half)
    if depth >= _MAX_DEPTH:
        return f(x)  # give up interpolating: exact everywhere (slow, still correct)
    left = x <= mid
    out = np.empty((node_vals.shape[0], x.size))
    out[:, left] = chebyshev_interpolate(f, x[left], rtol=rtol, depth=depth + 1)
    out[:, ~left] = chebyshev_interpolate(f, x[~left], rtol=rtol, depth=depth + 1)
    return out
