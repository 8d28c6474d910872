"""The jammer's gain: exact window metrics against the loss rate it chooses (docs/theory.md §12.2).

For a given encoding ``mu`` and detector (any :class:`DesignedDetector`), the
jammer choosing the user's loss rate ``g`` under attack changes two things:
the law of the alarm time (the detector sees losses at rate ``g``, not the
rate it was designed for) and its own loss ``gamma_e(g)``
(:class:`~eavesguard.models.system.jamming.EavesLossCurve`).  For each ``g``
the exact transient of docs/theory.md §9 is run with the user's loss ``g``
from the attack on (:func:`~eavesguard.models.expectations.transient.alarm_stream`
with ``attack_loss = g`` on the detector's grid) and the eavesdropper's loss
``gamma_e(g)``, giving the window metrics of
:class:`~eavesguard.models.expectations.transient_window.WindowMetrics`:
leakage, exposed steps, and both errors (the user's and the naive
eavesdropper's window means).  The jammer's best ``g`` maximises its leakage
``sum_k max(0, tr P_OP - E tr P^e_k)`` over the window (the privacy number of
the naive eavesdropper of eq:esteavesdropper, which trusts every packet).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from eavesguard.design.threshold.attack_loss import LossSweep, check_attack_losses
from eavesguard.design.threshold.detectors import DesignedDetector
from eavesguard.models.base.validation import as_positive_int, as_probability
from eavesguard.models.expectations.steady import SteadyState
from eavesguard.models.expectations.transient import alarm_stream
from eavesguard.models.expectations.transient_window import METRIC_NAMES, WindowMetrics
from eavesguard.models.system.jamming import EavesLossCurve

__all__ = ["JammerResponse", "jammer_response", "window_metrics_against_loss"]


@dataclass(frozen=True)
class JammerResponse:
    """Window metrics of one ``(mu, detector)`` against the jammer's loss rate ``g``.

    Attributes
    ----------
    detector : DesignedDetector
    mu : float
    window, attack_time : int
    losses, gamma_e : (G,) ndarray
        The user's loss rates ``g`` and the eavesdropper's ``gamma_e(g)``.
    metrics : dict of (G,) ndarray
        :data:`~eavesguard.models.expectations.transient_window.METRIC_NAMES` and
        ``"objective"`` (eavesdropper minus user window mean) per ``g``.
    best_loss : float
        The ``g`` of largest leakage (the jammer's best response on the grid).
    sweep : LossSweep
        Exact delays against ``g`` up to the detector's horizon.
    curve : EavesLossCurve
    trace_P_open_loop : float
    grid : int
        Cells (per axis) of the transient's grid.
    eavesdropper : str
        Which eavesdropper the privacy numbers hold against.
    """

    detector: DesignedDetector
    mu: float
    window: int
    attack_time: int
    losses: np.ndarray
    gamma_e: np.ndarray
    metrics: dict[str, np.ndarray]
    best_loss: float
    sweep: LossSweep
    curve: EavesLossCurve
    trace_P_open_loop: float
    grid: int
    eavesdropper: str = "naive (eq:esteavesdropper, trusts every packet)"
    timings: dict = field(default_factory=dict)

    @property
    def critical_loss(self) -> float:
        """The detector's critical loss rate (docs/theory.md §12.1)."""
        return self.detector.critical_loss

    def rows(self) -> list[dict[str, Any]]:
        """One JSON-ready row per ``g``."""
        out = []
        for i, (g, d) in enumerate(zip(self.losses, self.sweep.delay, strict=True)):
            row = {"detector": self.detector.kind, "loss": float(g),
                   "gamma_e": float(self.gamma_e[i]), "mean_delay": d.mean,
                   "never_detected": d.never,
                   "false_alarm_probability": self.sweep.false_alarm_probability}
            row.update({k: float(self.metrics[k][i]) for k in METRIC_NAMES
                        if k != "false_alarm_probability"})
            row["objective"] = float(self.metrics["objective"][i])
            out.append(row)
        return out

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return {"detector": self.detector.to_dict(), "mu": self.mu, "window": self.window,
                "attack_time": self.attack_time, "critical_loss": self.critical_loss,
                "best_loss": self.best_loss, "eavesdropper": self.eavesdropper,
                "gamma_e_curve": self.curve.to_dict(), "grid": self.grid,
                "trace_P_open_loop": self.trace_P_open_loop, "rows": self.rows(),
                "timings": self.timings}


def window_metrics_against_loss(ss: SteadyState, detector: DesignedDetector, losses: np.ndarray,
                                gamma_e: np.ndarray, *, attack_time: int, window: int,
                                grid: int | None = None) -> list[WindowMetrics]:
    """``mu -> window metrics`` at each true loss rate (one grid pass per rate)."""
    cells = detector.transient_grid if grid is None else grid
    made = detector.grid(cells)
    out = []
    for g, ge in zip(losses, gamma_e, strict=True):
        stream = alarm_stream(ss, gamma=detector.gamma, gamma_bar=detector.losses[-1],
                              kappa=detector.kappa if np.isfinite(detector.kappa) else 0.5,
                              h=0.5 if detector.kind == "glr" else detector.threshold,
                              attack_time=attack_time, steps=attack_time + window,
                              attack_loss=float(g), detector_grid=made)
        out.append(WindowMetrics(stream, ss, gamma_e=float(ge), window=window))
    return out


def jammer_response(ss: SteadyState, detector: DesignedDetector, curve: EavesLossCurve, *,
                    mu: float, losses: np.ndarray, attack_time: int, horizon: int, window: int,
                    grid: int | None = None) -> JammerResponse:
    """Exact window metrics and delays of ``(mu, detector)`` against the jammer's ``g``.

    Parameters
    ----------
    ss : SteadyState
        Plant, sensor filter, noise covariance.
    detector : DesignedDetector
        The detector at its threshold.
    curve : EavesLossCurve
        ``gamma_e(g)``.
    mu : float
        Noise probability once the encoding is on.
    losses : (G,) array_like
        The jammer's candidate loss rates, each in ``(gamma, 1)``.
    attack_time, horizon, window : int
        ``Lambda``, the horizon of the delays, the window of the metrics.
    grid : int, optional
        Cells (per axis) of the transient's grid (default: the detector's).

    Returns
    -------
    JammerResponse
    """
    t0 = time.perf_counter()
    mu = as_probability(mu, "mu", low_open=False)
    losses = check_attack_losses(np.atleast_1d(np.asarray(losses, dtype=float)),
                                 detector.gamma)
    window = as_positive_int(window, "design.window")
    gamma_e = np.asarray(curve(losses), dtype=float)
    per_g = window_metrics_against_loss(ss, detector, losses, gamma_e, attack_time=attack_time,
                                        window=window, grid=grid)
    values = [m(mu) for m in per_g]
    metrics = {k: np.array([float(v[k][0]) for v in values])
               for k in (*METRIC_NAMES, "objective")}
    t1 = time.perf_counter()
    sweep = detector.sweep(losses, attack_time=attack_time, horizon=horizon)
    t2 = time.perf_counter()
    best = float(losses[int(np.argmax(metrics["leakage"]))])
    return JammerResponse(detector=detector, mu=mu, window=window, attack_time=attack_time,
                          losses=losses, gamma_e=gamma_e, metrics=metrics, best_loss=best,
                          sweep=sweep, curve=curve,
                          trace_P_open_loop=float(np.trace(ss.P_open_loop)),
                          grid=detector.transient_grid if grid is None else int(grid),
                          timings={"transient_s": t1 - t0, "delays_s": t2 - t1})
