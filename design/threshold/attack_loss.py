"""Exact delay law of a detector when the attack's loss rate is not the designed one.

A detector is designed for the attack's loss rate ``gamma_bar`` (the Shiryaev
detector) or for an interval of them (the robust detectors of
:mod:`eavesguard.models.detection.robust`); the jammer chooses the user's loss
rate ``g`` itself (docs/theory.md §12).  The detector's statistic does not
depend on ``g``: only the law of its observations does.  So the grid
propagation of the exact method (:mod:`eavesguard.design.threshold.exact`)
gives the alarm-time law at any true ``g`` by weighting the grid's two
per-outcome moves ``S_1`` (arrival) and ``S_0`` (loss) with ``1 - g`` and
``g``::

    v_k = ((1 - g) S_1 + g S_0) v_{k-1}          from k = attack_time on

(``1 - gamma`` before).  The pre-change part, and with it the false-alarm
probability ``P(tau < attack_time)``, is the same for every ``g``; it is
propagated once, and the post-change steps of all ``g`` run together as one
sparse-times-dense product per outcome and step.

The delays are conditional on no false alarm (as in
:mod:`eavesguard.design.threshold.design`): mean and quantiles over the
detected mass, and the undetected share by ``k = horizon - 1``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy.special import logit

from eavesguard.design.threshold.exact import DEFAULT_GRID
from eavesguard.design.threshold.sampled import NO_FALSE_ALARM_MIN, DelayStats, delay_from_pmf
from eavesguard.models.base.errors import SpecError
from eavesguard.models.base.validation import as_positive_int, as_probability
from eavesguard.models.detection.drift import critical_loss
from eavesguard.models.detection.log_odds_grid import LogOddsGrid
from eavesguard.models.detection.shiryaev import DetectorParameters

__all__ = ["LossSweep", "loss_sweep", "shiryaev_loss_sweep", "parse_attack_loss",
           "check_attack_losses", "MAX_ATTACK_LOSSES"]

#: Surviving mass below which a loss rate's propagation stops (as the transient's).
SURVIVAL_FLOOR = 1e-18
#: Most loss rates one sweep accepts (``LO:HI:N``).
MAX_ATTACK_LOSSES = 1000


@dataclass(frozen=True)
class LossSweep:
    """Exact false alarms and delays of one detector against the attack's true loss rate.

    Attributes
    ----------
    detector : {"shiryaev", "mixture", "glr"}
    threshold_name : {"h", "b"}
        ``h``: alarm when the no-change posterior ``M_k <= h``; ``b``: when the log GLR
        reaches ``b``.
    threshold : float
    losses : (G,) ndarray
        True attack loss rates ``g``.
    delay : tuple of DelayStats
        Per ``g``, the delay ``tau - attack_time`` given no false alarm.
    false_alarm_probability : float
        ``P(tau < attack_time)`` (the same for every ``g``).
    critical_loss : float
        The loss rate below which the detector's statistic drifts away from an alarm
        (docs/theory.md §12.1; for a robust detector, that of its lower grid value).
    attack_time, horizon, grid : int
        ``Lambda``, the last observation ``k = horizon - 1``, grid cells (per axis for a
        pair of recursions).
    mean_delay_error : (G,) ndarray or None
        Largest deviation of the mean delay computed on half the cells (per axis).
    timings : dict
    """

    detector: str
    threshold_name: str
    threshold: float
    losses: np.ndarray
    delay: tuple[DelayStats, ...]
    false_alarm_probability: float
    critical_loss: float
    attack_time: int
    horizon: int
    grid: int
    mean_delay_error: np.ndarray | None = None
    timings: dict = field(default_factory=dict)

    @property
    def mean_delay(self) -> np.ndarray:
        """Mean delay over the detected mass per ``g`` (``nan`` where nothing is detected)."""
        return np.array([math.nan if d.mean is None else d.mean for d in self.delay])

    @property
    def never(self) -> np.ndarray:
        """Share not detected by ``k = horizon - 1`` per ``g``, given no false alarm."""
        return np.array([math.nan if d.never is None else d.never for d in self.delay])

    def rows(self) -> list[dict[str, Any]]:
        """One JSON-ready row per ``g``."""
        return [{"detector": self.detector, "loss": float(g), "mean_delay": d.mean,
                 "median_delay": d.median, "p90_delay": d.p90, "never_detected": d.never,
                 "false_alarm_probability": self.false_alarm_probability,
                 "mean_delay_error": (None if self.mean_delay_error is None
                                      else float(self.mean_delay_error[i]))}
                for i, (g, d) in enumerate(zip(self.losses, self.delay, strict=True))]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return {"detector": self.detector, "threshold_name": self.threshold_name,
                "threshold": self.threshold, "critical_loss": self.critical_loss,
                "false_alarm_probability": self.false_alarm_probability,
                "attack_time": self.attack_time, "horizon": self.horizon, "grid": self.grid,
                "conditioning": "no false alarm; mean and quantiles over the detected mass",
                "rows": self.rows()}

    def __str__(self) -> str:
        parts = ", ".join(f"{g:.3g}: {m:.4g}"
                          for g, m in zip(self.losses, self.mean_delay, strict=True))
        return (f"LossSweep({self.detector}, {self.threshold_name}={self.threshold:.4g}, "
                f"g* = {self.critical_loss:.4g}; mean delay {parts})")


def parse_attack_loss(text: str | float | tuple | list | np.ndarray, name: str = "--attack-loss"
                      ) -> np.ndarray:
    """``"LO:HI:N"`` (``N`` evenly spaced rates from ``LO`` to ``HI``), one rate, or a sequence.

    Raises
    ------
    SpecError
        A malformed range, ``LO >= HI``, ``N < 2`` or above :data:`MAX_ATTACK_LOSSES`.
    """
    if isinstance(text, str) and ":" in text:
        parts = text.split(":")
        try:
            lo, hi, n = float(parts[0]), float(parts[1]), int(parts[2])
            if len(parts) != 3:
                raise ValueError
        except (ValueError, IndexError):
            raise SpecError(f"{name} must be LO:HI:N (two loss rates and a count, e.g. "
                            f"0.25:0.5:11) or one rate; got {text!r}") from None
        if not lo < hi:
            raise SpecError(f"{name} LO:HI:N needs LO < HI; got LO = {lo:g}, HI = {hi:g}")
        if not 2 <= n <= MAX_ATTACK_LOSSES:
            raise SpecError(f"{name} LO:HI:N needs 2 <= N <= {MAX_ATTACK_LOSSES}; got N = {n}")
        return np.linspace(lo, hi, n)
    if isinstance(text, str):
        try:
            return np.array([float(text)])
        except ValueError:
            raise SpecError(f"{name} must be LO:HI:N or one loss rate; got {text!r}") from None
    arr = np.atleast_1d(np.asarray(text, dtype=float))
    if arr.ndim != 1 or arr.size == 0 or arr.size > MAX_ATTACK_LOSSES:
        raise SpecError(f"{name} must hold 1 to {MAX_ATTACK_LOSSES} loss rates; got "
                        f"{arr.size}")
    return arr


def check_attack_losses(losses: np.ndarray, gamma: float, name: str = "attack loss"
                        ) -> np.ndarray:
    """Refuse rates outside ``(gamma, 1)``: an attack raises the user's loss rate."""
    out = np.asarray(losses, dtype=float)
    bad = out[~((out > gamma) & (out < 1.0))]
    if bad.size:
        raise SpecError(f"{name} rates must be in (gamma, 1) = ({gamma:g}, 1): an attack raises "
                        f"the user's loss rate above channel.gamma; got {bad[0]:g}")
    return out


def _post_change(grid: Any, v: np.ndarray, losses: np.ndarray, steps: int
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Alarm pmf ``(G, steps)`` and survival ``(G,)`` after the change, every ``g`` at once.

    The two moves are stacked, ``[S_1 | S_0]``, against ``[(1 - g) v; g v]``: one
    sparse-times-dense product per step.  A column whose surviving mass is below
    :data:`SURVIVAL_FLOOR` is dropped (its remaining alarms are below rounding).
    """
    S = sp.hstack([grid.move(True), grid.move(False)], format="csr")
    N = v.size
    recv = 1.0 - losses
    active = np.arange(losses.size)
    V = np.repeat(v[:, None], losses.size, axis=1)          # one column per g
    X = np.empty((2 * N, losses.size))
    pmf = np.zeros((losses.size, steps))
    surv = np.zeros(losses.size)
    for j in range(steps):
        np.multiply(V, recv[active], out=X[:N, :active.size])
        np.multiply(V, 1.0 - recv[active], out=X[N:, :active.size])
        out = S @ X[:, :active.size]                         # ((1-g) S_1 + g S_0) v
        pmf[active, j] = out[0]
        V = out[1:]
        if j % 64 == 63:                                     # drop the columns that are done
            left = V.sum(axis=0)
            done = left < SURVIVAL_FLOOR
            if done.any():
                surv[active[done]] = left[done]
                active, V = active[~done], np.ascontiguousarray(V[:, ~done])
                if active.size == 0:
                    break
    if active.size:
        surv[active] = V.sum(axis=0)
    return pmf, surv


def _run(grid: Any, *, gamma: float, losses: np.ndarray, attack_time: int, horizon: int
         ) -> tuple[float, np.ndarray, np.ndarray]:
    """False alarms, post-change alarm pmf and survival on one grid."""
    pre = 1.0 - gamma
    if np.all(np.asarray(grid.dx) == 0.0):                  # every path alarms at k = 1
        return 1.0, np.zeros((losses.size, horizon - attack_time)), np.zeros(losses.size)
    if attack_time > 1:
        fa, v = grid.first_step(pre)
        T = grid.matrix(pre)
        for _ in range(2, attack_time):                     # k = 2 .. attack_time - 1
            out = T @ v
            fa += out[0]
            v = out[1:]
        pmf, surv = _post_change(grid, v, losses, horizon - attack_time)
    else:
        raise SpecError(f"detector.attack_time must be >= 2; got {attack_time}")
    return float(fa), pmf, surv


def loss_sweep(make_grid: Any, *, detector: str, threshold_name: str, threshold: float,
               gamma: float, losses: np.ndarray, attack_time: int, horizon: int, grid: int,
               critical: float, error_estimate: bool = True) -> LossSweep:
    """Exact false alarms and delays against the true loss rate (module docstring).

    Parameters
    ----------
    make_grid : callable
        ``make_grid(cells)`` builds the detector's grid
        (:class:`~eavesguard.models.detection.log_odds_grid.LogOddsGrid` or
        :class:`~eavesguard.models.detection.pair_grid.PairGrid`).
    detector, threshold_name, threshold : str, str, float
        What the result names.
    gamma : float
        The user's dropout probability before the attack.
    losses : (G,) array_like
        True attack loss rates, each in ``(gamma, 1)``.
    attack_time, horizon : int
        ``Lambda`` (at least 2) and the horizon (observations ``k = 1 .. horizon - 1``).
    grid : int
        Cells (per axis for a pair grid).
    critical : float
        The detector's critical loss rate (reported).
    error_estimate : bool
        Repeat on ``grid // 2`` cells for the mean delay's error estimate.

    Returns
    -------
    LossSweep
    """
    gamma = as_probability(gamma, "channel.gamma")
    losses = check_attack_losses(np.atleast_1d(np.asarray(losses, dtype=float)), gamma)
    attack_time = as_positive_int(attack_time, "detector.attack_time", minimum=2)
    horizon = as_positive_int(horizon, "detector.horizon", minimum=attack_time + 1)
    t0 = time.perf_counter()
    runs = [_run(make_grid(g), gamma=gamma, losses=losses, attack_time=attack_time,
                 horizon=horizon) for g in ((grid, grid // 2) if error_estimate else (grid,))]
    t1 = time.perf_counter()
    stats = []
    for fa, pmf, surv in runs:
        cond = 1.0 - fa
        if cond < NO_FALSE_ALARM_MIN:
            stats.append([delay_from_pmf(None, None, fa)] * losses.size)
        else:
            stats.append([delay_from_pmf(pmf[i] / cond, surv[i] / cond, fa)
                          for i in range(losses.size)])
    err = None
    if error_estimate:
        err = np.array([abs(a.mean - b.mean) if a.mean is not None and b.mean is not None
                        else math.nan for a, b in zip(stats[0], stats[1], strict=True)])
    return LossSweep(detector=detector, threshold_name=threshold_name, threshold=float(threshold),
                     losses=losses, delay=tuple(stats[0]), false_alarm_probability=runs[0][0],
                     critical_loss=float(critical), attack_time=attack_time, horizon=horizon,
                     grid=int(grid), mean_delay_error=err, timings={"propagation_s": t1 - t0})


def shiryaev_loss_sweep(params: DetectorParameters, h: float, losses: np.ndarray, *,
                        attack_time: int, horizon: int, grid: int = DEFAULT_GRID,
                        error_estimate: bool = True) -> LossSweep:
    """:func:`loss_sweep` of the Shiryaev detector designed for ``params.gamma_bar``.

    Parameters
    ----------
    params : DetectorParameters
        ``gamma``, the designed ``gamma_bar``, ``kappa``.
    h : float
        Threshold on the no-change posterior (eq:stop).
    losses : (G,) array_like
        True attack loss rates ``g`` in ``(gamma, 1)``.
    attack_time, horizon, grid, error_estimate
        As :func:`loss_sweep` (``grid``: cells of the log-odds axis).

    Examples
    --------
    >>> p = DetectorParameters(0.2, 0.5, 5e-6)
    >>> s = shiryaev_loss_sweep(p, 0.788, [0.5, 0.3], attack_time=700, horizon=4000, grid=2048)
    >>> bool(s.mean_delay[1] > 10 * s.mean_delay[0])
    True
    """
    c = float(logit(as_probability(h, "h")))
    return loss_sweep(lambda n: LogOddsGrid(params, c, max(int(n), 4)), detector="shiryaev",
                      threshold_name="h", threshold=h, gamma=params.gamma, losses=losses,
                      attack_time=attack_time, horizon=horizon, grid=grid,
                      critical=critical_loss(params.gamma, params.gamma_bar),
                      error_estimate=error_estimate)
