"""Summaries of sampled detection times: delays of the Shiryaev rule and the moving-average test.

The reports (``eavesguard report``, ``eavesguard reproduce``) sample packet
outcomes and run the detector of sec:Eavesdropper Detection on them; this
module turns the stopping times into the numbers they print, so that the
reports only lay them out.

Time line (:mod:`models.expectations.trajectory`, :mod:`models.detection.shiryaev`): stopping times
are 1-based (``k >= 1``), ``-1`` for never; the attack starts at
``k = attack_time`` (``Lambda`` of eq:stop), so an alarm at ``k < attack_time``
is a false alarm and an alarm at ``k >= attack_time`` a detection with delay
``k - attack_time``.

Quantiles are numpy's default (linear interpolation between order
statistics), as the reports have always printed them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from eavesguard.models.base.errors import SpecError
from eavesguard.models.detection.shiryaev import moving_average_stopping_times

__all__ = ["DetectionSummary", "detection_summary", "MovingAverageStats",
           "moving_average_statistics"]


def _q(x: np.ndarray, p: float) -> float | None:
    return float(np.quantile(x, p)) if x.size else None


@dataclass(frozen=True)
class DetectionSummary:
    """Counts and delay statistics of sampled stopping times (eq:stop).

    Attributes
    ----------
    paths : int
        Sampled paths.
    attack_time : int
        ``Lambda``: alarms before it are false.
    false_alarms, missed, detections : int
        Paths alarming before ``attack_time``, never, and at or after it.
    delay_mean, delay_median, delay_p10, delay_p90 : float or None
        Of ``tau - attack_time`` over the detected paths (``None`` if none).
    delays : ndarray
        The delays of the detected paths (not in :meth:`to_dict` unless asked).
    """

    paths: int
    attack_time: int
    false_alarms: int
    missed: int
    detections: int
    delay_mean: float | None
    delay_median: float | None
    delay_p10: float | None
    delay_p90: float | None
    delays: np.ndarray = field(repr=False, compare=False)

    @property
    def alarm_p10(self) -> float | None:
        """Lower decile of the alarm time ``k`` over the detected paths."""
        return None if self.delay_p10 is None else self.attack_time + self.delay_p10

    @property
    def alarm_p90(self) -> float | None:
        """Upper decile of the alarm time ``k`` over the detected paths."""
        return None if self.delay_p90 is None else self.attack_time + self.delay_p90

    def within(self, delay: float) -> tuple[int, int]:
        """``(count, detections)``: detected paths with a delay of at most ``delay``."""
        return int(np.sum(self.delays <= delay)), self.detections

    def to_dict(self, *, with_delays: bool = False) -> dict[str, Any]:
        """JSON-ready dict (the delays themselves only with ``with_delays``)."""
        d: dict[str, Any]
        d = {"paths": self.paths, "attack_time": self.attack_time,
             "false_alarms": self.false_alarms, "missed": self.missed,
             "detections": self.detections, "delay_mean": self.delay_mean,
             "delay_median": self.delay_median, "delay_p10": self.delay_p10,
             "delay_p90": self.delay_p90, "alarm_p10": self.alarm_p10,
             "alarm_p90": self.alarm_p90,
             "method": "sampled stopping times; quantiles by linear interpolation"}
        if with_delays:
            d["delays"] = self.delays
        return d


def detection_summary(tau: Any, attack_time: int) -> DetectionSummary:
    """Summarise stopping times ``tau`` (1-based, ``-1`` never) against ``attack_time``.

    Parameters
    ----------
    tau : (paths,) array_like of int
        Stopping times, e.g. :func:`models.detection.shiryaev.stopping_times`.
    attack_time : int
        ``Lambda >= 1``.

    Returns
    -------
    DetectionSummary
    """
    tau = np.asarray(tau).ravel()
    if tau.size == 0:
        raise SpecError("detection_summary needs at least one stopping time; got none")
    if attack_time < 1:
        raise SpecError(f"attack_time must be >= 1; got {attack_time}")
    delays = (tau[tau >= attack_time] - attack_time).astype(np.int64)
    return DetectionSummary(
        paths=int(tau.size), attack_time=int(attack_time),
        false_alarms=int(np.sum((tau >= 1) & (tau < attack_time))),
        missed=int(np.sum(tau < 0)), detections=int(delays.size),
        delay_mean=float(delays.mean()) if delays.size else None,
        delay_median=_q(delays, 0.5), delay_p10=_q(delays, 0.1), delay_p90=_q(delays, 0.9),
        delays=delays)


@dataclass(frozen=True)
class MovingAverageStats:
    """The naive moving-average test of fig:movav on sampled packet outcomes.

    Attributes
    ----------
    window : int
        Samples averaged.
    level : float
        Alarm level: the midpoint ``1 - (gamma + gamma_bar) / 2`` of the two
        means (the paper does not state its level).
    mean_before, mean_after : float
        Empirical packet arrival rate before and from ``attack_time`` (the
        paper's ``1 - gamma`` and ``1 - gamma_bar``).
    summary : DetectionSummary
        Of the test's first alarms.
    first_false_alarm_median : float or None
        Median first alarm time over the paths whose first alarm is false.
    warm_up : int
        The first ``window - 1`` averages are over partial windows
        (:func:`models.detection.shiryaev.moving_average`); the test ignores them (its first
        possible alarm is at ``k = window``).
    """

    window: int
    level: float
    mean_before: float
    mean_after: float
    summary: DetectionSummary
    first_false_alarm_median: float | None
    warm_up: int

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {"window": self.window, "level": self.level, "mean_before": self.mean_before,
                "mean_after": self.mean_after, **self.summary.to_dict(),
                "first_false_alarm_median": self.first_false_alarm_median,
                "warm_up": self.warm_up,
                "level_rule": "midpoint of the means before and under attack"}


def moving_average_statistics(lam: Any, *, window: int, gamma: float, gamma_bar: float,
                              attack_time: int) -> MovingAverageStats:
    """False alarms and delays of the moving-average test (fig:movav) on sampled outcomes.

    Parameters
    ----------
    lam : (paths, steps) array_like of 0/1
        Packet outcomes ``lambda_1 .. lambda_T`` (column ``j`` is ``k = j + 1``).
    window : int
        Averaging window.
    gamma, gamma_bar : float
        Dropout probabilities before and under attack (they set the level).
    attack_time : int
        ``Lambda``.

    Returns
    -------
    MovingAverageStats
    """
    lam = np.atleast_2d(np.asarray(lam))
    if not 1 <= attack_time - 1 < lam.shape[1]:
        raise SpecError(f"attack_time must leave samples before and after it (1 < attack_time "
                        f"<= {lam.shape[1]}); got {attack_time}")
    level = 1.0 - 0.5 * (gamma + gamma_bar)
    tau = moving_average_stopping_times(lam, window, level)
    false = tau[(tau >= 1) & (tau < attack_time)]
    return MovingAverageStats(
        window=int(window), level=float(level),
        mean_before=float(lam[:, : attack_time - 1].mean()),
        mean_after=float(lam[:, attack_time - 1:].mean()),
        summary=detection_summary(tau, attack_time),
        first_false_alarm_median=float(np.median(false)) if false.size else None,
        warm_up=int(window) - 1)
