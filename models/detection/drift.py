"""Drift of the Shiryaev log-odds under the true attack loss rate (docs/theory.md §12.1).

The Shiryaev detector of :mod:`eavesguard.models.detection.shiryaev` is designed
for the attack's loss rate ``gamma_bar``; the jammer picks the user's loss rate
``g`` itself.  Away from its ceiling the log-odds ``L_k`` moves by
``log f0(lambda_k) / f1(lambda_k)`` per step, so under a true loss rate ``g``
its mean step toward an alarm (``L_k`` falls toward ``log(h / (1 - h))``) is::

    d(g) = g log(gamma_bar / gamma) + (1 - g) log((1 - gamma_bar) / (1 - gamma))

``d`` is affine and increasing in ``g``; it vanishes at the critical rate::

    g* = log((1 - gamma) / (1 - gamma_bar))
         / (log(gamma_bar / gamma) + log((1 - gamma) / (1 - gamma_bar)))

(0.339 for ``gamma = 0.2``, ``gamma_bar = 0.5``).  ``d(gamma) = -KL(f0 || f1) < 0``
and ``d(gamma_bar) = KL(f1 || f0) > 0``, so ``gamma < g* < gamma_bar``.  Below
``g*`` the statistic drifts back to its ceiling (about ``-log kappa``) and
alarms only through excursions against the drift: the delay grows
exponentially in the distance below ``g*``.
"""

from __future__ import annotations

import math

import numpy as np

from eavesguard.models.base.errors import SpecError
from eavesguard.models.base.validation import as_probability

__all__ = ["log_odds_drift", "critical_loss"]


def _rates(gamma: float, gamma_bar: float) -> tuple[float, float]:
    g = as_probability(gamma, "channel.gamma")
    gb = as_probability(gamma_bar, "channel.gamma_bar")
    if not gb > g:
        raise SpecError("channel.gamma_bar must be greater than channel.gamma (the attack "
                        f"degrades the channel); got gamma = {g:g}, gamma_bar = {gb:g}")
    return g, gb


def log_odds_drift(gamma: float, gamma_bar: float, loss: float | np.ndarray) -> np.ndarray:
    """Mean step of the Shiryaev log-odds toward an alarm under a true loss rate ``loss``.

    Parameters
    ----------
    gamma : float
        The user's dropout probability before the attack, in ``(0, 1)``.
    gamma_bar : float
        The attack's dropout probability the detector was designed for, ``> gamma``.
    loss : float or array_like
        The attack's true dropout probability ``g``, in ``[0, 1]``.

    Returns
    -------
    ndarray
        ``d(g) = g log(gamma_bar / gamma) + (1 - g) log((1 - gamma_bar) / (1 - gamma))``
        (docs/theory.md §12.1): positive when the log-odds drifts toward the alarm.

    Examples
    --------
    >>> float(log_odds_drift(0.2, 0.5, 0.5)) > 0 > float(log_odds_drift(0.2, 0.5, 0.2))
    True
    """
    g, gb = _rates(gamma, gamma_bar)
    x = np.asarray(loss, dtype=float)
    if not np.all((x >= 0.0) & (x <= 1.0)):
        raise SpecError(f"the attack's loss rate must be in [0, 1]; got {loss!r}")
    # -E[log f0(lambda)/f1(lambda)] with P(lambda = 0) = g   (docs/theory.md §12.1)
    return x * math.log(gb / g) + (1.0 - x) * (math.log1p(-gb) - math.log1p(-g))


def critical_loss(gamma: float, gamma_bar: float) -> float:
    """The loss rate ``g*`` at which the Shiryaev log-odds has no drift (docs/theory.md §12.1).

    Parameters
    ----------
    gamma, gamma_bar : float
        Dropout probability before the attack and the one the detector assumes under it.

    Returns
    -------
    float
        ``g* = u / (log(gamma_bar / gamma) + u)``, ``u = log((1 - gamma)/(1 - gamma_bar))``,
        strictly between ``gamma`` and ``gamma_bar``.

    Examples
    --------
    >>> round(critical_loss(0.2, 0.5), 3)
    0.339
    """
    g, gb = _rates(gamma, gamma_bar)
    up = math.log1p(-g) - math.log1p(-gb)                    # log((1 - gamma)/(1 - gamma_bar))
    return up / (math.log(gb / g) + up)
