"""Non-sampling false-alarm and delay distributions of the Shiryaev rule (method "exact").

The log-odds ``L_k = log(M_k / (1 - M_k))`` of the no-change posterior is a
Markov chain (:mod:`models.detection.shiryaev`)::

    L_k = g(L_{k-1}) + log f0(lambda_k)/f1(lambda_k),   g(L) = log(1-kappa) - log(e^{-L} + kappa)

with two successors per value.  Its exact support has up to ``2^k`` points
that do not collapse onto a lattice, so its probability mass is propagated on
a fine grid with absorption at the threshold ``c = log(h / (1 - h))``
(eq:stop), by :class:`models.detection.log_odds_grid.LogOddsGrid` (the grid, the exact
map of each cell centre and the linear split between neighbouring cells are
described there); one step is a sparse matrix-vector product, with the
matrices before (``f0``) and after (``f1``) the change built once.

The discretisation error is stated by repeating the computation with
``N / 2`` and ``N / 4`` cells: the largest deviation from the ``N``-cell
result is reported as its error estimate.  Convergence in ``N`` is not
regular (the exact law of ``L_k`` is discrete, with atoms that move relative
to the cells as ``N`` changes), so this is an empirical estimate, not a
bound: for the paper's example with ``N = 8192`` the deviations from a
``2^16``-cell run were within it (about 5e-6 absolute at ``PFA = 0.01``, 1e-9
at ``PFA = 3e-6``, 0.001 steps in the mean delay), and far below the
sampling error of 10^5 paths.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from eavesguard.models.detection.log_odds_grid import DEFAULT_GRID
from eavesguard.models.detection.log_odds_grid import LogOddsGrid as _Grid
from eavesguard.models.detection.shiryaev import DetectorParameters

__all__ = ["ExactPassage", "ExactBayes", "LogOddsDistribution", "first_passage",
           "bayes_passage", "log_odds_distribution", "DEFAULT_GRID"]


@dataclass(frozen=True)
class ExactPassage:
    """Distribution of the alarm time on one grid.

    Attributes
    ----------
    alarm_pmf : (steps,) ndarray
        ``P(tau = k)`` for ``k = 1 .. steps`` (index ``k - 1``).
    survival : float
        ``P(tau > steps)``.
    grid : int
        Number of cells.
    """

    alarm_pmf: np.ndarray
    survival: float
    grid: int


def first_passage(params: DetectorParameters, c: float, *, change_time: int, steps: int,
                  grid: int = DEFAULT_GRID) -> ExactPassage:
    """Distribution of ``tau = inf{k >= 1 : L_k <= c}`` up to ``steps``, change at ``change_time``.

    Parameters
    ----------
    params : DetectorParameters
        ``gamma``, ``gamma_bar``, ``kappa`` and the recursion constants.
    c : float
        Log-odds threshold ``log(h / (1 - h))``.
    change_time : int
        ``Lambda``: ``lambda_k ~ f0`` for ``k < Lambda``, ``f1`` from ``k = Lambda``
        (give ``steps + 1`` for no change).
    steps : int
        Number of observations ``k = 1 .. steps``.
    grid : int
        Number of cells ``N`` (at least 4).

    Returns
    -------
    ExactPassage
    """
    g = _Grid(params, c, max(int(grid), 4))
    pmf = np.zeros(steps)
    if g.dx == 0.0:
        pmf[0] = 1.0
        return ExactPassage(pmf, 0.0, g.N)
    pre, post = 1.0 - params.gamma, 1.0 - params.gamma_bar
    pmf[0], v = g.first_step(pre if change_time > 1 else post)
    T_pre, T_post = g.matrix(pre), g.matrix(post)
    for k in range(2, steps + 1):
        out = (T_pre if k < change_time else T_post) @ v
        pmf[k - 1] = out[0]                                    # alarms at step k
        v = out[1:]                                            # surviving mass
    return ExactPassage(pmf, float(v.sum()), g.N)


@dataclass(frozen=True)
class LogOddsDistribution:
    """Distribution of ``L_k`` after ``steps`` observations, on one grid.

    Attributes
    ----------
    x, mass : (N,) ndarray
        Cell centres on ``(lower, L_max]`` and the probability mass of each.
    below : float
        Mass that fell to ``lower`` or below (not followed further).
    steps, grid : int
    """

    x: np.ndarray
    mass: np.ndarray
    below: float
    steps: int
    grid: int

    def quantile(self, level: float) -> float:
        """Smallest cell centre whose CDF (of the mass above ``lower``) reaches ``level``."""
        cdf = np.cumsum(self.mass) / self.mass.sum()
        return float(self.x[min(int(np.searchsorted(cdf, level)), self.x.size - 1)])


def log_odds_distribution(params: DetectorParameters, steps: int, *, lower: float,
                          change_time: int | None = None,
                          grid: int = DEFAULT_GRID) -> LogOddsDistribution:
    """Law of the log-odds ``L_steps`` (no stopping), by the grid propagation above.

    Parameters
    ----------
    params : DetectorParameters
    steps : int
        Observations ``k = 1 .. steps``.
    lower : float
        Lower edge of the grid; mass reaching it is counted in ``below`` (choose it
        low enough for ``below`` to be negligible).
    change_time : int, optional
        ``Lambda`` as in :func:`first_passage`; default: no change.
    grid : int
        Cells; the resolution is ``(L_max - lower) / grid``.
    """
    change_time = steps + 1 if change_time is None else change_time
    g = _Grid(params, lower, max(int(grid), 4))
    pre, post = 1.0 - params.gamma, 1.0 - params.gamma_bar
    below, v = g.first_step(pre if change_time > 1 else post)
    T_pre, T_post = g.matrix(pre), g.matrix(post)
    for k in range(2, steps + 1):
        out = (T_pre if k < change_time else T_post) @ v
        below += out[0]
        v = out[1:]
    return LogOddsDistribution(g.x, v, float(below), steps, g.N)


@dataclass(frozen=True)
class ExactBayes:
    """False alarms and delay under the geometric prior on ``Lambda``, on one grid.

    Attributes
    ----------
    pfa : float
        ``P(tau < Lambda, tau <= horizon)``.
    mean_delay : float
        ``E[(tau - Lambda)^+]`` counted up to ``horizon`` (``sum_k P(Lambda <= k < tau)``).
    unknown, undetected : float
        ``P(tau > horizon, Lambda > horizon)`` and ``P(Lambda <= horizon < tau)``.
    grid : int
    """

    pfa: float
    mean_delay: float
    unknown: float
    undetected: float
    grid: int


def bayes_passage(params: DetectorParameters, c: float, *, horizon: int,
                  grid: int = DEFAULT_GRID) -> ExactBayes:
    """Propagate the (not yet changed, changed) masses of ``L_k`` under the prior.

    Before step ``k`` the unchanged mass changes with probability ``kappa``
    (``Lambda = k``: ``lambda_k ~ f1``); absorption of unchanged mass is a false
    alarm, every surviving changed mass adds one step of delay.
    """
    g = _Grid(params, c, max(int(grid), 4))
    if g.dx == 0.0:
        return ExactBayes(1.0 - params.kappa, 0.0, 0.0, 0.0, g.N)
    kp = params.kappa
    pre, post = 1.0 - params.gamma, 1.0 - params.gamma_bar
    a0, v0 = g.first_step(pre)
    a1, v1 = g.first_step(post)
    fa, v0 = (1.0 - kp) * a0, (1.0 - kp) * v0                 # Lambda > 1
    v1 = kp * v1                                               # Lambda = 1
    delay = float(v1.sum())
    T0, T1 = g.matrix(pre), g.matrix(post)
    for _ in range(2, horizon + 1):
        out0 = T0 @ ((1.0 - kp) * v0)                          # still unchanged: f0
        out1 = T1 @ (v1 + kp * v0)                             # changed before or now: f1
        fa += out0[0]
        v0, v1 = out0[1:], out1[1:]
        delay += float(v1.sum())                               # P(Lambda <= k < tau)
    return ExactBayes(float(fa), delay, float(v0.sum()), float(v1.sum()), g.N)
