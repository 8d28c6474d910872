"""Shiryaev quickest change detection on packet arrivals (sec:Eavesdropper Detection).

The legitimate user observes ``lambda_k`` (1: packet received) for
``k = 1, 2, ...``.  Before the attack time ``Lambda`` the observations are
i.i.d. ``f0 = Bernoulli(1 - gamma)``, from ``k = Lambda`` on they are
``f1 = Bernoulli(1 - gamma_bar)`` (eq:legitchannel).  With the geometric prior
``P(Lambda = k) = (1 - kappa)^(k-1) kappa`` the no-change posterior
``M_k = P(k < Lambda | F_k)``, ``M_0 = 1``, obeys (docs/theory.md §3)::

    M_k = (1 - kappa) f0(lambda_k) M_{k-1}
          / [(1 - kappa) f0(lambda_k) M_{k-1} + (1 - (1 - kappa) M_{k-1}) f1(lambda_k)]

The paper prints only the ``lambda_k = 1`` case ("Efficient Calculation of the
No-Change Posterior"); both outcomes are implemented here.  The recursion is
computed on the log-odds ``L_k = log(M_k / (1 - M_k))``::

    L_k = log(1 - kappa) - log(exp(-L_{k-1}) + kappa) + log(f0(lambda_k) / f1(lambda_k))

with ``L_0 = +inf``, using ``log1p`` and ``logaddexp``.  No ``1 - M`` is ever
formed, so ``1 - M_k`` keeps full relative precision for a tiny ``kappa``
(``1e-9``) and the recursion is stable over any number of steps (it is a
contraction in ``L``; ``L_k <= log(1 - kappa) - log(kappa) + log f0(1)/f1(1)``).

The stopping rule is eq:stop, ``tau = inf{k >= 1 : M_k <= h}``; the
moving-average test of fig:movav is the baseline.  Everything is vectorised
across paths; time runs along the last axis, column ``j`` being ``k = j + 1``
(the time line of :mod:`models.expectations.trajectory`: the attack starts at
``k = attack_time``, so ``Lambda = attack_time``).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import expit, logit

from eavesguard.models.base.errors import SpecError
from eavesguard.models.base.validation import as_positive_int, as_probability

__all__ = [
    "DetectorParameters",
    "detector_parameters",
    "ShiryaevRecursion",
    "shiryaev_log_odds",
    "shiryaev_posterior",
    "stopping_times",
    "log_odds_stopping_times",
    "moving_average",
    "moving_average_stopping_times",
    "channel_outcomes",
    "log_odds_threshold",
]


class DetectorParameters:
    """Validated constants of the log-odds recursion.

    Parameters
    ----------
    gamma : float
        Legitimate dropout probability before the attack, in ``(0, 1)``.
    gamma_bar : float
        Dropout probability under attack, ``gamma < gamma_bar < 1``.
    kappa : float
        Per-step attack probability of the geometric prior, in ``(0, 1)``.

    Attributes
    ----------
    log_keep : float
        ``log(1 - kappa)``.
    log_kappa : float
        ``log(kappa)``.
    llr_received, llr_lost : float
        ``log f0(1) / f1(1) = log((1 - gamma) / (1 - gamma_bar)) > 0`` and
        ``log f0(0) / f1(0) = log(gamma / gamma_bar) < 0``.
    log_odds_max : float
        Upper bound of ``L_k`` (reached at ``k = 1`` when ``lambda_1 = 1``).
    """

    __slots__ = ("gamma", "gamma_bar", "kappa", "log_keep", "log_kappa", "llr_received",
                 "llr_lost", "log_odds_max")

    def __init__(self, gamma: float, gamma_bar: float, kappa: float) -> None:
        g = as_probability(gamma, "channel.gamma")
        gb = as_probability(gamma_bar, "channel.gamma_bar")
        if not gb > g:
            raise SpecError("channel.gamma_bar must be greater than channel.gamma (the attack "
                            f"degrades the channel, eq:legitchannel); got gamma = {g:g}, "
                            f"gamma_bar = {gb:g}")
        kp = as_probability(kappa, "detector.kappa")
        self.gamma, self.gamma_bar, self.kappa = g, gb, kp
        self.log_keep = math.log1p(-kp)                       # log(1 - kappa)
        self.log_kappa = math.log(kp)
        self.llr_received = math.log1p(-g) - math.log1p(-gb)  # log f0(1)/f1(1)
        self.llr_lost = math.log(g) - math.log(gb)            # log f0(0)/f1(0)
        self.log_odds_max = self.log_keep - self.log_kappa + self.llr_received

    def prior_map(self, L: np.ndarray) -> np.ndarray:
        """Log-odds after the prior step, ``log((1-kappa) M / (1 - (1-kappa) M))``."""
        return self.log_keep - np.logaddexp(-L, self.log_kappa)

    def llr(self, lam: np.ndarray) -> np.ndarray:
        """``log f0(lambda) / f1(lambda)`` for 0/1 observations."""
        return np.where(np.asarray(lam) != 0, self.llr_received, self.llr_lost)


def detector_parameters(*, gamma: float, gamma_bar: float, kappa: float) -> DetectorParameters:
    """Validate ``gamma``, ``gamma_bar``, ``kappa`` and precompute the recursion constants."""
    return DetectorParameters(gamma, gamma_bar, kappa)


class ShiryaevRecursion:
    """Streaming no-change posterior for many paths at once (log-odds inside).

    Parameters
    ----------
    gamma, gamma_bar, kappa : float
        Pre-change and post-change dropout probabilities and the prior rate.
    paths : int
        Number of independent paths.

    Attributes
    ----------
    log_odds : (paths,) ndarray
        ``L_k = log(M_k / (1 - M_k))`` after the last step (``+inf`` at ``k = 0``).
    k : int
        Number of observations consumed.

    Examples
    --------
    >>> rec = ShiryaevRecursion(gamma=0.2, gamma_bar=0.3, kappa=5e-6, paths=3)
    >>> M1 = rec.step(np.array([1, 0, 1]))
    """

    def __init__(self, *, gamma: float, gamma_bar: float, kappa: float, paths: int) -> None:
        self.params = DetectorParameters(gamma, gamma_bar, kappa)
        self.paths = as_positive_int(paths, "paths")
        self.reset()

    def reset(self) -> None:
        """Back to ``M_0 = 1`` on every path."""
        self.log_odds = np.full(self.paths, np.inf)
        self.k = 0

    def step(self, lam_k: np.ndarray) -> np.ndarray:
        """Consume ``lambda_k`` on every path and return ``M_k``.

        Parameters
        ----------
        lam_k : (paths,) array_like of 0/1
            Packet received (1) or lost (0) at step ``k``.

        Returns
        -------
        M_k : (paths,) ndarray
            The no-change posterior, in ``[0, 1]``.
        """
        lam_k = np.asarray(lam_k)
        if lam_k.shape != (self.paths,):
            raise SpecError(f"lam_k must have shape ({self.paths},); got {lam_k.shape}")
        p = self.params
        # L_k = log(1-kappa) - log(e^{-L_{k-1}} + kappa) + log f0/f1   (docs/theory.md §3)
        self.log_odds = p.prior_map(self.log_odds) + np.where(lam_k != 0, p.llr_received,
                                                              p.llr_lost)
        self.k += 1
        return expit(self.log_odds)

    @property
    def posterior(self) -> np.ndarray:
        """``M_k`` on every path."""
        return expit(self.log_odds)


def _as_observations(lam: object) -> np.ndarray:
    arr = np.asarray(lam)
    if arr.ndim not in (1, 2) or arr.shape[-1] == 0:
        raise SpecError(f"lam must be a non-empty (steps,) or (paths, steps) array of 0/1; "
                        f"got shape {arr.shape}")
    if arr.dtype != bool and not np.all((arr == 0) | (arr == 1)):
        raise SpecError("lam must contain only 0 (packet lost) and 1 (packet received)")
    return arr


def shiryaev_log_odds(lam: object, *, gamma: float, gamma_bar: float,
                      kappa: float) -> np.ndarray:
    """Log-odds ``L_k = log(M_k / (1 - M_k))`` of the no-change posterior.

    Parameters
    ----------
    lam : (steps,) or (paths, steps) array_like of 0/1
        Observations ``lambda_1 .. lambda_T`` (column ``j`` is ``k = j + 1``).
    gamma, gamma_bar, kappa : float
        Channel dropout probabilities before/after the change, prior rate.

    Returns
    -------
    L : ndarray, same shape as ``lam``
    """
    arr = _as_observations(lam)
    p = DetectorParameters(gamma, gamma_bar, kappa)
    if arr.ndim == 1:
        # One path: a scalar loop with math functions is faster than numpy here.
        out: np.ndarray = np.empty(arr.shape[0])
        L, lk, lkp = math.inf, p.log_keep, p.log_kappa
        for j, obs in enumerate(arr.tolist()):
            e = -L
            # log(e^{-L} + kappa) computed as a stable logaddexp
            m = max(e, lkp)
            lse = m + math.log1p(math.exp(-abs(e - lkp)))
            L = lk - lse + (p.llr_received if obs else p.llr_lost)
            out[j] = L
        return out
    out = np.empty(arr.shape)
    L_paths = np.full(arr.shape[0], np.inf)
    for j in range(arr.shape[1]):
        L_paths = p.prior_map(L_paths) + np.where(arr[:, j] != 0, p.llr_received, p.llr_lost)
        out[:, j] = L_paths
    return out


def shiryaev_posterior(lam: object, *, gamma: float, gamma_bar: float,
                       kappa: float) -> np.ndarray:
    """No-change posterior ``M_k = P(k < Lambda | F_k)`` (the paper's ``M^1_k``).

    Parameters
    ----------
    lam : (steps,) or (paths, steps) array_like of 0/1
        Observations ``lambda_1 .. lambda_T`` (column ``j`` is ``k = j + 1``);
        ``M_0 = 1`` is implicit.
    gamma, gamma_bar, kappa : float
        Dropout probability before (``f0 = Bernoulli(1 - gamma)``) and after
        (``f1 = Bernoulli(1 - gamma_bar)``) the change, and the geometric
        prior's rate.

    Returns
    -------
    M : ndarray, same shape as ``lam``
        In ``[0, 1]``; computed from the log-odds (see the module docstring).
    """
    return expit(shiryaev_log_odds(lam, gamma=gamma, gamma_bar=gamma_bar, kappa=kappa))


def log_odds_threshold(h: float) -> float:
    """``log(h / (1 - h))``: ``M_k <= h`` if and only if ``L_k <= log_odds_threshold(h)``."""
    return float(logit(as_probability(h, "h")))


def _first_true(hit: np.ndarray) -> np.ndarray:
    hit = np.atleast_2d(hit)
    first = np.argmax(hit, axis=1)
    return np.where(hit[np.arange(hit.shape[0]), first], first + 1, -1).astype(np.int64)


def stopping_times(M: np.ndarray, h: float) -> np.ndarray:
    """First ``k >= 1`` with ``M_k <= h`` (eq:stop), or ``-1`` if never.

    Parameters
    ----------
    M : (steps,) or (paths, steps) ndarray
        Posterior along each path, column ``j`` being ``k = j + 1``.
    h : float
        Threshold in ``(0, 1)``.

    Returns
    -------
    tau : (paths,) int ndarray
        One-based alarm times (``(1,)`` for a single path).
    """
    h = as_probability(h, "h")
    return _first_true(np.asarray(M) <= h)


def log_odds_stopping_times(L: np.ndarray, h: float) -> np.ndarray:
    """As :func:`stopping_times`, from the log-odds (exact near ``M = 1``)."""
    return _first_true(np.asarray(L) <= log_odds_threshold(h))


def moving_average(lam: object, window: int) -> np.ndarray:
    """Trailing moving average of the observations (the baseline of fig:movav).

    Parameters
    ----------
    lam : (steps,) or (paths, steps) array_like of 0/1
        Observations ``lambda_1 .. lambda_T``.
    window : int
        Window length ``N`` (the paper: 100).

    Returns
    -------
    avg : ndarray, same shape as ``lam``
        ``mean(lambda_{k-N+1} .. lambda_k)``; for ``k < N`` the mean of the
        ``k`` observations so far (the window is still filling).
    """
    arr = _as_observations(lam).astype(float)
    window = as_positive_int(window, "detector.window")
    c = np.cumsum(arr, axis=-1)
    out = c.copy()
    if arr.shape[-1] > window:
        out[..., window:] = c[..., window:] - c[..., :-window]
    counts = np.minimum(np.arange(1, arr.shape[-1] + 1), window)
    return out / counts


def moving_average_stopping_times(lam: object, window: int, level: float) -> np.ndarray:
    """First ``k >= window`` at which the moving average is ``<= level``, or ``-1``.

    The naive test the paper contrasts with QCD (fig:movav); a natural level
    is the midpoint ``1 - (gamma + gamma_bar) / 2`` of the two means.
    """
    avg = moving_average(lam, window)
    hit = avg <= float(level)
    hit[..., : min(window, avg.shape[-1]) - 1] = False
    return _first_true(hit)


def channel_outcomes(rng: np.random.Generator, *, gamma: float, gamma_bar: float, paths: int,
                     steps: int, change_time: int | np.ndarray | None = None,
                     first_time: int = 1) -> np.ndarray:
    """Sample packet arrivals ``lambda_k`` before and after a change (eq:legitchannel).

    Parameters
    ----------
    rng : numpy.random.Generator
    gamma, gamma_bar : float
        Dropout probability for ``k < change_time`` and for ``k >= change_time``.
    paths, steps : int
        Output shape.
    change_time : int or (paths,) int array, optional
        ``Lambda`` per path (a number for all); ``None``: no change (pre-change only).
    first_time : int, optional
        Time index of column 0 (default 1: the detector's ``lambda_1``).

    Returns
    -------
    lam : (paths, steps) bool ndarray
        ``True`` where the packet arrives.
    """
    paths = as_positive_int(paths, "paths")
    steps = as_positive_int(steps, "steps")
    gamma = as_probability(gamma, "channel.gamma")
    gamma_bar = as_probability(gamma_bar, "channel.gamma_bar")
    u = rng.random((paths, steps))
    if change_time is None:
        return u < 1.0 - gamma
    k = np.arange(first_time, first_time + steps)
    after = k[None, :] >= np.reshape(np.asarray(change_time), (-1, 1))
    return u < np.where(after, 1.0 - gamma_bar, 1.0 - gamma)
