"""Designs over whole decoy counts: ``mu = K / (K + 1)`` (docs/theory.md §5.4).

A spec with ``noise = "decoy"`` sends one of ``K + 1`` exchangeable tracks each
step, so only the shares ``mu = K / (K + 1)`` exist (docs/theory.md §5); any
other share lets an eavesdropper find the real track by its frequency.  The
designs of ``mu`` (nominal, robust, Gilbert-Elliott, transient) search a
continuous ``mu`` and then call :func:`best_decoy_count` on their objective.

For a unimodal objective the best admissible share is one of the two
neighbours of the continuous optimum (the objective falls on each side of
it); otherwise every admissible ``K`` is evaluated, up to
:data:`MAX_DECOY_SCAN` of them.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from eavesguard.models.base.errors import InfeasibleDesignError

__all__ = ["MAX_DECOY_SCAN", "decoy_range", "best_decoy_count"]

#: Most decoy counts evaluated one by one when the objective may be multimodal.
MAX_DECOY_SCAN = 100_000


def _count_at(mu: float) -> float:
    """The real ``K`` with ``K / (K + 1) = mu`` (``mu < 1``)."""
    return mu / (1.0 - mu)


def decoy_range(lo: float, hi: float) -> tuple[int, int]:
    """The decoy counts ``K >= 1`` with ``lo <= K / (K + 1) <= hi`` as ``(k_lo, k_hi)``.

    The ends are checked on the shares themselves, so a ``K`` whose share
    lies a rounding error above ``hi`` (the budget end) is never admitted.

    Raises
    ------
    InfeasibleDesignError
        No whole ``K`` has its share in ``[lo, hi]``.
    """
    k_lo = max(1, math.floor(_count_at(max(lo, 0.0))))
    while k_lo / (k_lo + 1.0) < lo:
        k_lo += 1
    k_hi = math.floor(_count_at(hi)) if hi < 1.0 - 1e-15 else 2**53
    while k_hi >= 1 and k_hi / (k_hi + 1.0) > hi:
        k_hi -= 1
    while (k_hi + 1) / (k_hi + 2.0) <= hi and k_hi < 2**53:
        k_hi += 1
    if k_lo > k_hi:
        k = max(k_hi, 1)
        raise InfeasibleDesignError(
            f"no whole decoy count fits the feasible interval of mu [{lo:.6g}, {hi:.6g}]: "
            f"noise = 'decoy' only has the shares mu = K/(K+1) (K = {k}: {k / (k + 1):.6g}, "
            f"K = {k + 1}: {(k + 1) / (k + 2):.6g}); widen the interval (raise "
            "design.legit_budget or lower design.eaves_margin)")
    return k_lo, k_hi


def best_decoy_count(value: Callable[[np.ndarray], np.ndarray | float], mu_star: float,
                     lo: float, hi: float, *, unimodal: bool = True) -> int:
    """The decoy count ``K`` whose share ``K / (K + 1)`` maximises ``value`` on ``[lo, hi]``.

    Parameters
    ----------
    value : callable
        The (aggregated) objective at an array of shares ``mu`` (a float for one share).
    mu_star : float
        The continuous optimum in ``[lo, hi]``.
    lo, hi : float
        The feasible interval of ``mu``.
    unimodal : bool
        Whether ``value`` is unimodal on ``[lo, hi]``: then only the two
        neighbours of ``mu_star`` are evaluated.

    Returns
    -------
    int
        ``K >= 1``.
    """
    k_lo, k_hi = decoy_range(lo, hi)
    if unimodal or k_hi - k_lo + 1 > MAX_DECOY_SCAN:
        below = min(max(math.floor(_count_at(mu_star)), k_lo), k_hi)
        ks = np.unique([below, min(below + 1, k_hi)])
    else:
        ks = np.arange(k_lo, k_hi + 1)
    vals = np.atleast_1d(np.asarray(value(ks / (ks + 1.0)), dtype=float))
    return int(ks[int(np.argmax(vals))])
