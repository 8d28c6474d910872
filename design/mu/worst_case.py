"""The true worst case of ``J_e`` over a ``gamma_e`` interval (docs/theory.md §2, fact 4).

At each ``gamma_e = g`` the eavesdropper's trace is affine in ``mu`` (Lemma 3),

    J_e(g, mu) = c0(g) + mu s(g),   c0 = g t_Q + (1 - g) t_Pbar,   s = (1 - g) t_D,

with ``t_U(g) = tr L(sqrt(g) A, U)`` and ``D = P_n - P_bar`` (``s > 0``: ``P_n >=
P_OP >= P_bar``).  The worst case over ``g in [lo, hi]``,

    W(mu) = min_g J_e(g, mu),

is a minimum of affine functions of ``mu``, hence **concave** and increasing in
``mu``, with supergradient ``s(g*(mu))`` at a minimiser ``g*``.  ``J_e(., mu)``
is smooth but not monotone nor convex in ``g`` (docs/theory.md §2 note): the
minimum is found *exactly*, by a dense grid of ``GAMMA_E_POINTS`` values (exact
lines ``c0_i + mu s_i``) and safeguarded Newton steps on ``d J_e / d g = 0`` in
the bracket of the best grid point, with exact first and second derivatives
in ``g``; the grid point and both ends compete, so the returned value is never
above any of them.  The threshold ``min {mu : W(mu) >= level}`` is found by
Newton on the concave ``W`` (every iterate after the first lies at or below
the root, and they increase to it).

The derivatives come from the eigen form ``t_U(g) = sum_ik G_ik / (1 - g
l_ik)`` (``l_ik = d_i conj(d_k)``, :class:`models.linalg.lyapunov.ScaledLyapunovTraces`)
when ``A`` has well-conditioned eigenvectors, else from a Chebyshev
interpolant of the exact (Schur-based, refined in double-double) traces on
``[lo, hi]`` checked to ``1e-10`` between its nodes (docs/numerics.md); when that
fails the message names the cause (a pole near the interval, or digits lost).
"""

from __future__ import annotations

import numpy as np
from numpy.polynomial import chebyshev as npcheb

from eavesguard.design.settings import GAMMA_E_POINTS
from eavesguard.models.base.errors import SolverFailure
from eavesguard.models.expectations.steady import SteadyState

__all__ = ["EavesWorstCase"]

#: Newton steps after the grid (quadratic convergence from within one grid spacing).
_NEWTON_STEPS = 12
#: Chebyshev degrees tried for a plant without a trusted eigen form.
_CHEB_DEGREES = (16, 32, 64, 128, 256)


def _cause(a_max: float, hi: float) -> str:
    """Why the traces are not smooth to 1e-10: a pole near ``hi``, or digits lost in the solves."""
    if hi >= 0.9 * a_max:  # the nearest pole 1 / rho^2 within 10 % of the interval's end
        return f"the interval reaches too close to 1/rho(A)^2 = {a_max:.6g}"
    return (f"1/rho(A)^2 = {a_max:.6g} is far, so the cause is the accuracy of the Lyapunov "
            "solves: A's eigenvectors are so nearly parallel that its traces lose digits in "
            "double precision; rescale or balance the state")


class _TraceDerivatives:
    """``t_U^(k)(g)`` for ``U in (Q, P_bar, P_n - P_bar)`` and ``k = 0, 1, 2`` (``t_D`` as
    ``t_Pn - t_Pbar``)."""

    def __init__(self, ss: SteadyState, lo: float, hi: float):
        tr = ss.traces
        # t_D = t_Pn - t_Pbar, not the trace of the rounded D = P_n - P_bar: for nearly
        # parallel eigenvectors that rounding (eps |P_n|) is amplified to 1e-5 of J_e
        Us = (ss.plant.Q, ss.P_bar, ss.P_noise)
        if tr.method == "eigen":
            Vi = tr._Vinv
            self._G = np.array([((Vi @ U @ Vi.conj().T) * tr._gram_T).ravel() for U in Us])
            self._l = tr._denominator
            self.method = "eigen"
            return
        self.method = "chebyshev"
        self._mid, self._half = 0.5 * (lo + hi), max(0.5 * (hi - lo), 1e-300)
        for N in _CHEB_DEGREES:
            nodes = self._mid + self._half * np.cos(np.pi * np.arange(N + 1) / N)
            check = self._mid + self._half * np.cos(np.pi * (np.arange(N) + 0.5) / N)
            vals = np.array([tr.exact_traces(np.concatenate([nodes, check]), U) for U in Us])
            coef = npcheb.chebfit(np.cos(np.pi * np.arange(N + 1) / N), vals[:, :N + 1].T, N)
            approx = npcheb.chebval((check - self._mid) / self._half, coef)
            err = np.max(np.abs(approx - vals[:, N + 1:]) / np.abs(vals[:, N + 1:]))
            if err <= 1e-10:
                self._coef = [coef, npcheb.chebder(coef) / self._half,
                              npcheb.chebder(coef, 2) / self._half**2]
                return
        raise SolverFailure(f"the eavesdropper's traces over gamma_e in [{lo:g}, {hi:g}] could "
                            f"not be interpolated to 1e-10 (relative error {err:.2g} at degree "
                            f"{N}); {_cause(tr.a_max, hi)}")

    def at(self, g: np.ndarray) -> np.ndarray:
        """Array ``(3 orders, 3 right-hand sides Q, P_bar, D = P_n - P_bar, g.size)``."""
        g = np.asarray(g, dtype=float).ravel()
        if self.method == "eigen":
            inv = 1.0 / (1.0 - g[:, None] * self._l[None, :])  # 1 / (1 - g l_ik)
            lin = self._l[None, :] * inv
            terms = (inv, lin * inv, 2.0 * lin * lin * inv)  # d^k/dg^k of 1 / (1 - g l)
            out = np.real(np.stack([t @ self._G.T for t in terms])).transpose(0, 2, 1)
        else:
            x = (g - self._mid) / self._half
            out = np.stack([npcheb.chebval(x, c) for c in self._coef])
        out[:, 2] -= out[:, 1]  # t_D = t_Pn - t_Pbar
        return out


class EavesWorstCase:
    """``W(mu) = min_{g in [lo, hi]} J_e(g, mu)`` and its threshold (module docstring).

    Parameters
    ----------
    ss : SteadyState
        Plant matrices and noise covariance.
    lo, hi : float
        The ``gamma_e`` interval, ``0 <= lo < hi <= 1``.
    points : int, optional
        Dense grid in ``g`` before the Newton refinement.
    """

    def __init__(self, ss: SteadyState, lo: float, hi: float, *, points: int = GAMMA_E_POINTS):
        self.lo, self.hi = float(lo), float(hi)
        self._t = _TraceDerivatives(ss, self.lo, self.hi)
        self.grid = np.linspace(self.lo, self.hi, points)
        (self._c0, self._s), _, _ = self.lines(self.grid)

    def lines(self, g: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(c0, s)``, their first and their second derivatives in ``g``, each ``(2, g.size)``."""
        g = np.asarray(g, dtype=float).ravel()
        (tq, tp, td), (dq, dp, dd), (hq, hp, hd) = self._t.at(g)
        c0 = g * tq + (1.0 - g) * tp
        c1 = tq - tp + g * dq + (1.0 - g) * dp
        c2 = 2.0 * (dq - dp) + g * hq + (1.0 - g) * hp
        return (np.array([c0, (1.0 - g) * td]), np.array([c1, -td + (1.0 - g) * dd]),
                np.array([c2, -2.0 * dd + (1.0 - g) * hd]))

    def minimum(self, mu: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``W(mu)``, the supergradient ``s(g*)`` and the minimiser ``g*``, shaped like ``mu``.

        Grid argmin and the best interior local minimum of the grid, each refined
        by safeguarded Newton on ``dJ_e/dg = c0' + mu s' = 0`` inside the bracket of
        its grid neighbours (bisection on the sign of the derivative where Newton
        would leave it); the best of the refined points, the grid point and the two
        ends is returned (a near-tie between an end and an interior minimum is not
        decided on the grid).
        """
        m = np.atleast_1d(np.asarray(mu, dtype=float)).ravel()
        vals = self._c0[None, :] + m[:, None] * self._s[None, :]
        k = np.argmin(vals, axis=1)
        # the best interior local minimum of the grid too: near a tie with an end, the end
        # can win on the grid while the true interior minimum lies lower (issue 24)
        inner = np.full(vals.shape, np.inf)
        local = (vals[:, 1:-1] <= vals[:, :-2]) & (vals[:, 1:-1] <= vals[:, 2:])
        inner[:, 1:-1] = np.where(local, vals[:, 1:-1], np.inf)
        k_in = np.where(np.isfinite(inner.min(axis=1)), np.argmin(inner, axis=1), k)
        cands = np.stack([self._newton(m, k), self._newton(m, k_in), self.grid[k],
                          np.full(m.shape, self.lo), np.full(m.shape, self.hi)])
        (c0, s), _, _ = self.lines(cands.ravel())
        v = (c0 + np.tile(m, len(cands)) * s).reshape(len(cands), -1)
        j = np.argmin(v, axis=0)
        cols = np.arange(m.size)
        shape = np.shape(mu)
        return (v[j, cols].reshape(shape), s.reshape(len(cands), -1)[j, cols].reshape(shape),
                cands[j, cols].reshape(shape))

    def _newton(self, m: np.ndarray, k: np.ndarray) -> np.ndarray:
        """Safeguarded Newton on ``dJ_e/dg = 0`` in the bracket of grid point ``k``."""
        a = self.grid[np.maximum(k - 1, 0)]
        b = self.grid[np.minimum(k + 1, self.grid.size - 1)]
        g = self.grid[k].copy()
        for _ in range(_NEWTON_STEPS):
            _, d1, d2 = self.lines(g)
            f1, f2 = d1[0] + m * d1[1], d2[0] + m * d2[1]
            a, b = np.where(f1 < 0, g, a), np.where(f1 > 0, g, b)  # the minimum stays in [a, b]
            with np.errstate(divide="ignore", invalid="ignore"):
                newton = g - f1 / f2
            ok = (f2 > 0) & (newton > a) & (newton < b)
            nxt = np.where(f1 == 0, g, np.where(ok, newton, 0.5 * (a + b)))
            done = np.all(np.abs(nxt - g) <= 1e-15 * (self.hi - self.lo))
            g = nxt
            if done:
                break
        return g

    def threshold(self, level: float) -> tuple[float, float]:
        """Smallest ``mu`` in ``[0, 1]`` with ``W(mu) >= level`` and the ``g`` that decides it.

        ``(0, g*(0))`` when ``W(0) >= level``; ``(nan, g*(1))`` when even
        ``W(1) < level``.  Newton on the concave increasing ``W`` from
        ``mu = 1``: every later iterate lies at or below the root and they
        increase to it; a final step up by the residual over the slope keeps
        ``W(mu) >= level`` to rounding.
        """
        w0, _, g0 = self.minimum(0.0)
        if w0 >= level:
            return 0.0, float(g0)
        w1, s1, g1 = self.minimum(1.0)
        if w1 < level:
            return float("nan"), float(g1)
        mu, w, s, g = 1.0, float(w1), float(s1), float(g1)
        for _ in range(60):
            nxt = min(1.0, max(0.0, mu - (w - level) / s))
            if abs(nxt - mu) <= 1e-15:
                break
            mu = nxt
            w, s, g = (float(x) for x in self.minimum(mu))
        for _ in range(3):  # rounding: step up until the worst case meets the level
            if w >= level or mu >= 1.0:
                break
            mu = min(1.0, mu + (level - w) / s + 1e-16)
            w, s, g = (float(x) for x in self.minimum(mu))
        return mu, g
