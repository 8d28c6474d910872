"""Detectors robust to the attack's unknown loss rate ``g`` in ``[lo, hi]`` (docs/theory.md §12.3).

Both keep one recursion per loss rate of a two-point grid ``g_1 = lo``,
``g_2 = hi`` (the ends of ``channel.gamma_bar = [lo, hi]``), driven by the same
observations, with the per-step log-likelihood ratios
``l_j(lambda) = log f_{g_j}(lambda) / f0(lambda)``
(``log(g_j / gamma)`` for a loss, ``log((1 - g_j)/(1 - gamma))`` for an arrival):

* :class:`MixtureShiryaev`: the Shiryaev posterior under the prior that the
  change comes at a geometric time (rate ``kappa``) with the loss rate ``g_j``
  drawn with probability ``w_j``.  With ``R_j = log(pi_j / pi_0)`` (changed
  with ``g_j`` against not changed, both unnormalised)::

      R_j,k = log(exp(R_j,k-1) + kappa w_j) - log(1 - kappa) + l_j(lambda_k),  R_j,0 = -inf
      M_k = P(Lambda > k | F_k) = 1 / (1 + exp(R_1,k) + exp(R_2,k))

  one Shiryaev recursion per grid value, combined exactly; alarm when
  ``M_k <= h``, i.e. ``log(exp(R_1) + exp(R_2)) >= log((1 - h)/h)``.  For one
  grid value it is the Shiryaev detector (``R = -L``).
* :class:`GridGLR`: the generalised likelihood ratio over the change time and
  the grid, ``max_j max_nu sum_{i = nu..k} l_j(lambda_i)``, computed
  recursively as one CUSUM per grid value (Lorden 1971; Page)::

      W_j,k = max(0, W_j,k-1 + l_j(lambda_k)),  W_j,0 = 0,   alarm when max_j W_j,k >= b

  The window over the change time is unlimited (the recursion makes it
  free); Lai (1998) limits it when the GLR has no recursive form.

Neither statistic depends on its threshold, so one simulation serves every
threshold (:func:`running_max`), and both are pairs of scalar Markov
recursions whose exact law comes from
:class:`~eavesguard.models.detection.pair_grid.PairGrid`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from eavesguard.models.base.errors import SpecError
from eavesguard.models.base.validation import as_positive_int, as_probability

__all__ = ["MixtureShiryaev", "GridGLR", "running_max", "alarm_times", "robust_detector"]


def _llrs(gamma: float, losses: tuple[float, float]) -> tuple[tuple[float, float], ...]:
    """``(l_j(1), l_j(0))`` per grid value: ``log f_g/f0`` for an arrival and for a loss."""
    return tuple((math.log1p(-g) - math.log1p(-gamma), math.log(g) - math.log(gamma))
                 for g in losses)


def _grid(gamma: float, losses: tuple[float, float]) -> tuple[float, tuple[float, float]]:
    gamma = as_probability(gamma, "channel.gamma")
    try:
        lo, hi = (float(v) for v in losses)
    except (TypeError, ValueError):
        raise SpecError(f"the robust detectors need two loss rates [lo, hi]; got {losses!r}") \
            from None
    lo = as_probability(lo, "channel.gamma_bar lower end")
    hi = as_probability(hi, "channel.gamma_bar upper end")
    if not gamma < lo < hi:
        raise SpecError(f"the robust detectors need gamma < lo < hi for the attack's loss "
                        f"rates [lo, hi]; got gamma = {gamma:g}, [lo, hi] = [{lo:g}, {hi:g}]")
    return gamma, (lo, hi)


@dataclass(frozen=True)
class MixtureShiryaev:
    """Shiryaev posterior under a two-point prior on the attack's loss rate (module docstring).

    Parameters
    ----------
    gamma : float
        The user's dropout probability before the attack.
    losses : (float, float)
        The grid ``(lo, hi)`` of attack loss rates, ``gamma < lo < hi < 1``.
    kappa : float
        Rate of the geometric prior of the attack time.
    weight : float
        Prior probability ``w_1`` of ``lo`` (``w_2 = 1 - w_1``); default 1/2.
    h : float
        Threshold on the no-change posterior: alarm when ``M_k <= h``.
    """

    gamma: float
    losses: tuple[float, float]
    kappa: float
    weight: float = 0.5
    h: float = 0.5

    name = "mixture"
    threshold_name = "h"

    def __post_init__(self) -> None:
        gamma, losses = _grid(self.gamma, self.losses)
        object.__setattr__(self, "gamma", gamma)
        object.__setattr__(self, "losses", losses)
        object.__setattr__(self, "kappa", as_probability(self.kappa, "detector.kappa"))
        object.__setattr__(self, "weight", as_probability(self.weight, "mixture weight"))
        object.__setattr__(self, "h", as_probability(self.h, "h"))

    @property
    def start(self) -> tuple[float, float]:
        """``R_0 = (-inf, -inf)``: no change before the first observation."""
        return (-math.inf, -math.inf)

    @property
    def level(self) -> float:
        """``log((1 - h)/h)``: alarm when ``log(exp(R_1) + exp(R_2))`` reaches it."""
        return math.log1p(-self.h) - math.log(self.h)

    def with_threshold(self, h: float) -> MixtureShiryaev:
        """The same statistic with another threshold ``h``."""
        return replace(self, h=h)

    def step(self, x1: np.ndarray, x2: np.ndarray, lam: bool | np.ndarray
             ) -> tuple[np.ndarray, np.ndarray]:
        """``R_j,k`` from ``R_j,k-1`` and ``lambda_k`` (module docstring)."""
        keep = math.log1p(-self.kappa)
        out = []
        for x, (rec, lost), w in zip((x1, x2), _llrs(self.gamma, self.losses),
                                     (self.weight, 1.0 - self.weight), strict=True):
            # R' = log(e^R + kappa w) - log(1 - kappa) + log f_g/f0(lambda)
            out.append(np.logaddexp(x, math.log(self.kappa * w)) - keep
                       + np.where(lam, rec, lost))
        return out[0], out[1]

    def statistic(self, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
        """``log((1 - M_k)/M_k) = log(exp(R_1) + exp(R_2))``."""
        return np.logaddexp(x1, x2)

    def alarmed(self, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
        """``M_k <= h``."""
        return self.statistic(x1, x2) >= self.level

    def box(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """The box of the unalarmed points.

        ``R_j >= log(kappa w_j) - log(1 - kappa) + min l_j`` always, ``R_j < level``
        while unalarmed.
        """
        keep = math.log1p(-self.kappa)
        lo = tuple(math.log(self.kappa * w) - keep + min(rec, lost)
                   for (rec, lost), w in zip(_llrs(self.gamma, self.losses),
                                             (self.weight, 1.0 - self.weight), strict=True))
        return (lo[0], lo[1]), (self.level, self.level)


@dataclass(frozen=True)
class GridGLR:
    """GLR over the change time and a two-point grid of loss rates, as two CUSUMs.

    Parameters
    ----------
    gamma : float
        The user's dropout probability before the attack.
    losses : (float, float)
        The grid ``(lo, hi)``, ``gamma < lo < hi < 1``.
    b : float
        Threshold on the log-likelihood ratio: alarm when ``max_j W_j,k >= b``.
    """

    gamma: float
    losses: tuple[float, float]
    b: float = 5.0

    name = "glr"
    threshold_name = "b"

    def __post_init__(self) -> None:
        gamma, losses = _grid(self.gamma, self.losses)
        object.__setattr__(self, "gamma", gamma)
        object.__setattr__(self, "losses", losses)
        b = float(self.b)
        if not (math.isfinite(b) and b > 0):
            raise SpecError(f"the GLR threshold b must be a positive number; got {self.b!r}")
        object.__setattr__(self, "b", b)

    @property
    def start(self) -> tuple[float, float]:
        """``W_0 = (0, 0)``."""
        return (0.0, 0.0)

    @property
    def level(self) -> float:
        """The threshold ``b``."""
        return self.b

    def with_threshold(self, b: float) -> GridGLR:
        """The same statistic with another threshold ``b``."""
        return replace(self, b=b)

    def step(self, x1: np.ndarray, x2: np.ndarray, lam: bool | np.ndarray
             ) -> tuple[np.ndarray, np.ndarray]:
        """``W_j,k = max(0, W_j,k-1 + l_j(lambda_k))``."""
        out = [np.maximum(0.0, x + np.where(lam, rec, lost))
               for x, (rec, lost) in zip((x1, x2), _llrs(self.gamma, self.losses), strict=True)]
        return out[0], out[1]

    def statistic(self, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
        """``max_j W_j``: the log GLR over the grid and the change time."""
        return np.maximum(x1, x2)

    def alarmed(self, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
        """``max_j W_j >= b``."""
        return self.statistic(x1, x2) >= self.b

    def box(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """``0 <= W_j < b`` while unalarmed (the top centre just below ``b``)."""
        top = self.b * (1.0 - 1e-12)
        return (0.0, 0.0), (top, top)


def robust_detector(kind: str, *, gamma: float, losses: tuple[float, float], kappa: float,
                    threshold: float | None = None) -> MixtureShiryaev | GridGLR:
    """A robust detector by name: ``"mixture"`` or ``"glr"``."""
    d: MixtureShiryaev | GridGLR
    if kind == "mixture":
        d = MixtureShiryaev(gamma, losses, kappa)
    elif kind == "glr":
        d = GridGLR(gamma, losses)
    else:
        raise SpecError(f"robust detector must be 'mixture' or 'glr'; got {kind!r}")
    return d if threshold is None else d.with_threshold(threshold)


def _observations(rng: np.random.Generator, received: float, paths: int) -> np.ndarray:
    return rng.random(paths) < received


def running_max(detector: MixtureShiryaev | GridGLR, *, gamma: float, paths: int, steps: int,
                rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pre-change paths: each path's running maximum of the statistic and its last state.

    ``P(tau <= steps) = P(max_k statistic_k >= level)`` for every threshold at once.

    Returns
    -------
    peak : (paths,) ndarray
        ``max_{k <= steps}`` of the statistic.
    x1, x2 : (paths,) ndarray
        The two recursions after ``steps`` observations.
    """
    paths = as_positive_int(paths, "paths")
    x1 = np.full(paths, detector.start[0])
    x2 = np.full(paths, detector.start[1])
    peak = np.full(paths, -np.inf)
    for _ in range(as_positive_int(steps, "steps")):
        lam = _observations(rng, 1.0 - gamma, paths)        # lambda_k ~ f0
        x1, x2 = detector.step(x1, x2, lam)
        np.maximum(peak, detector.statistic(x1, x2), out=peak)
    return peak, x1, x2


def alarm_times(detector: MixtureShiryaev | GridGLR, *, gamma: float, attack_loss: float,
                attack_time: int, steps: int, paths: int, rng: np.random.Generator
                ) -> np.ndarray:
    """Simulated alarm times ``tau`` (``k = 1 ..``; ``-1``: none by ``steps``).

    ``lambda_k ~ Bernoulli(1 - gamma)`` for ``k < attack_time`` and
    ``Bernoulli(1 - attack_loss)`` from ``attack_time`` on.
    """
    paths = as_positive_int(paths, "paths")
    x1 = np.full(paths, detector.start[0])
    x2 = np.full(paths, detector.start[1])
    tau = np.full(paths, -1, dtype=np.int64)
    alive = np.ones(paths, dtype=bool)
    for k in range(1, as_positive_int(steps, "steps") + 1):
        q = 1.0 - (gamma if k < attack_time else attack_loss)
        x1, x2 = detector.step(x1, x2, _observations(rng, q, paths))
        hit = alive & detector.alarmed(x1, x2)
        tau[hit] = k
        alive &= ~hit
    return tau
