"""The one-dimensional outer search in ``mu`` (SPEC section 2, facts 1-3).

Every design objective is a function ``F(mu)`` on an interval ``[lo, hi]``:

* ``"difference"``: ``J_e - J`` is concave (``J_e`` affine or, for interval
  channels, the concave certified lower bound; ``J`` convex);
* ``"relative"``: ``(J_e - J) / J = J_e / J - 1`` with ``J_e > 0``
  concave and ``J > 0`` convex is **quasi-concave**: for ``t >= 0`` the set
  ``{J_e / J >= t} = {J_e - t J >= 0}`` is convex, and ``J_e / J > 0`` so
  levels ``t < 0`` are the whole interval.  It is even pseudo-concave: the
  sign of ``F'`` is the sign of ``phi(mu) = J_e' J - J_e J'``, and
  ``phi' = -J_e J'' <= 0`` (nominal ``J_e`` affine), so ``F'`` changes sign
  at most once and the maximiser is unique;
* aggregate ``"min"`` over plants keeps (quasi-)concavity; ``"sum"`` keeps
  concavity of ``"difference"`` but not the quasi-concavity of
  ``"relative"`` (a sum of quasi-concave functions may have several peaks).

For the unimodal cases :func:`bisect_supergradient` bisects on the sign of
a supergradient: if an active piece increases at ``mu`` every maximiser is
``>= mu`` (its superlevel set lies to the right), so the bracket halves each
step, to ``tol`` in ``mu`` after ``log2((hi - lo) / tol)`` steps, vectorised
over many independent cells at once.  Sign-based bisection is accurate to
the rounding of the slope, where a comparison of objective values (golden
section) would stall at ``sqrt(eps)`` relative.  The ``"relative"``/``"sum"``
case uses :func:`grid_then_bisect` (a dense grid, then bisection in the best
bracket), and every design is checked against :func:`verification_grid`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = [
    "objective_and_slope",
    "aggregate",
    "bisect_supergradient",
    "grid_then_bisect",
    "verification_grid",
    "is_unimodal",
    "BINDING",
]

#: Names of the constraint that decides the optimum.
BINDING = ("budget", "confidentiality", "none")

SlopeFn = Callable[[np.ndarray], np.ndarray]


def objective_and_slope(name: str, J: np.ndarray, dJ: np.ndarray, J_e: np.ndarray,
                        dJ_e: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Objective value and derivative (or supergradient) in ``mu``.

    Parameters
    ----------
    name : {"difference", "relative"}
        ``J_e - J`` or ``(J_e - J) / J`` (fig:relperformance).
    J, dJ : ndarray
        User's ``tr E[P]`` and its derivative in ``mu``.
    J_e, dJ_e : ndarray
        Eavesdropper's ``tr E[P^e]`` (or certified lower bound) and its slope.
    """
    if name == "difference":
        return J_e - J, dJ_e - dJ
    return (J_e - J) / J, (dJ_e * J - J_e * dJ) / J**2  # d/dmu (J_e / J)


def aggregate(values: np.ndarray, slopes: np.ndarray, how: str) -> tuple[np.ndarray, np.ndarray]:
    """Combine per-plant objectives, arrays ``(plants, cells)``, into ``(cells,)``.

    ``"min"``: the worst plant and the slope of an active (minimising) plant,
    a supergradient of the minimum; ``"sum"``: sums.
    """
    if how == "sum":
        return values.sum(axis=0), slopes.sum(axis=0)
    k = np.argmin(values, axis=0)
    cols = np.arange(values.shape[1])
    return values[k, cols], slopes[k, cols]


def is_unimodal(objective: str, how: str, plants: int) -> bool:
    """Whether the aggregated objective is known to be unimodal (module docstring)."""
    return not (objective == "relative" and how == "sum" and plants > 1)


def bisect_supergradient(slope: SlopeFn, lo: np.ndarray, hi: np.ndarray, *,
                         tol: float = 1e-12, max_iter: int = 200
                         ) -> tuple[np.ndarray, np.ndarray, int]:
    """Maximise unimodal functions on ``[lo, hi]`` by bisection on the slope sign.

    Parameters
    ----------
    slope : callable
        ``slope(mu)`` for ``mu`` shaped like ``lo``: a supergradient (or any
        number with its sign) of each cell's objective.
    lo, hi : (cells,) ndarray
        Feasible intervals, ``lo <= hi``.
    tol : float
        Final bracket width in ``mu``.

    Returns
    -------
    mu : (cells,) ndarray
        Maximisers.
    binding : (cells,) ndarray of str
        ``"confidentiality"`` where the optimum is ``lo`` (objective not
        increasing there), ``"budget"`` where it is ``hi``, else ``"none"``.
    iterations : int
        Bisection steps taken.
    """
    lo = np.asarray(lo, dtype=float).copy()
    hi = np.asarray(hi, dtype=float).copy()
    s_hi = slope(hi)
    at_hi = s_hi >= 0  # still increasing at the upper end: the upper constraint binds
    s_lo = slope(lo)
    at_lo = (s_lo <= 0) & ~at_hi  # already decreasing at the lower end
    binding = np.where(at_hi, "budget", np.where(at_lo, "confidentiality", "none"))
    a, b = lo.copy(), hi.copy()
    active = ~(at_hi | at_lo)
    it = 0
    while np.any(active & (b - a > tol)) and it < max_iter:
        it += 1
        mid = 0.5 * (a + b)
        s = slope(mid)
        up = active & (s > 0)
        down = active & ~(s > 0)
        a = np.where(up, mid, a)
        b = np.where(down, mid, b)
    mu = np.where(at_hi, hi, np.where(at_lo, lo, 0.5 * (a + b)))
    return mu, binding, it


def grid_then_bisect(value: SlopeFn, slope: SlopeFn, lo: float, hi: float, *,
                     points: int = 2049, tol: float = 1e-12) -> tuple[float, str, int]:
    """Maximise a possibly multimodal 1-D function: dense grid, then bisection.

    The best grid point's bracket ``[mu_{i-1}, mu_{i+1}]`` is refined by
    :func:`bisect_supergradient`; global optimality holds up to peaks
    narrower than the grid spacing ``(hi - lo) / (points - 1)``.

    Returns
    -------
    mu : float
    binding : str
    iterations : int
    """
    grid = np.linspace(lo, hi, points)
    i = int(np.argmax(value(grid)))
    a, b = grid[max(i - 1, 0)], grid[min(i + 1, points - 1)]
    mu, bind, it = bisect_supergradient(slope, np.array([a]), np.array([b]), tol=tol)
    m = float(mu[0])
    binding = "budget" if m >= hi else "confidentiality" if m <= lo else "none"
    return m, binding, it


def verification_grid(value: SlopeFn, lo: float, hi: float, mu: float, *,
                      points: int = 1025) -> dict:
    """Compare ``F(mu)`` with the best of ``points`` evenly spaced values on ``[lo, hi]``.

    Returns
    -------
    dict
        ``points``, ``grid_best`` (the best grid value), ``grid_best_mu``,
        ``value`` (``F(mu)``) and ``passed`` (``F(mu) >= grid_best`` up to
        ``1e-9`` relative).
    """
    grid = np.linspace(lo, hi, points)
    vals = value(grid)
    i = int(np.argmax(vals))
    v = float(value(np.array([mu]))[0])
    best = float(vals[i])
    passed = bool(v >= best - 1e-9 * max(abs(best), 1e-300))
    return {"points": points, "grid_best": best, "grid_best_mu": float(grid[i]), "value": v,
            "passed": passed}
