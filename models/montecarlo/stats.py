"""Statistics of the Monte Carlo engine: confidence intervals, detection summary, samples.

Kept apart from the loop (:mod:`models.montecarlo.loop`) and the public
entry points (:mod:`models.montecarlo.engine`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from eavesguard.models.expectations.steady import SteadyState
from eavesguard.models.expectations.trajectory import sensor_covariances
from eavesguard.models.system.indicator import KeyedIndicator

__all__ = ["DetectionStats", "SimulationSamples", "per_step", "mean_ci", "t_quantile",
           "detection_stats", "build_samples"]


def per_step(sums: np.ndarray, sq_sums: np.ndarray, paths: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-step means and standard errors from per-block sums ``(blocks, steps)``.

    The blocks are added in their fixed order, so the result does not depend
    on how blocks were grouped into chunks.
    """
    total, total_sq = sums.sum(axis=0), sq_sums.sum(axis=0)
    mean = total / paths
    if paths < 2:
        return mean, np.full_like(mean, np.nan)
    var = np.clip(total_sq / paths - mean**2, 0.0, None) * paths / (paths - 1)  # unbiased
    return mean, np.sqrt(var / paths)


def t_quantile(count: int, confidence: float = 0.95) -> float | None:
    """Two-sided Student t quantile ``t_{(1 + confidence) / 2, count - 1}`` (``None`` if < 2).

    The interval ``mean +- t se`` of ``count`` i.i.d. normal values covers
    their mean with probability ``confidence`` exactly; the normal quantile
    1.96 would cover only about 88 % with 5 values.
    """
    if count < 2:
        return None
    # scipy.stats.t.ppf evaluates this same function; scipy.special is already
    # loaded, while importing scipy.stats costs about 0.4 s
    from scipy.special import stdtrit

    return float(stdtrit(count - 1, 0.5 + 0.5 * confidence))


def mean_ci(values: np.ndarray, confidence: float = 0.95) -> tuple[
        float, float | None, tuple[float, float] | None]:
    """Mean, standard error and ``mean +- t se`` of i.i.d. values (``None`` for one value).

    ``t`` is :func:`t_quantile` with ``values.size - 1`` degrees of freedom.
    """
    mean = float(np.mean(values))
    q = t_quantile(values.size, confidence)
    if q is None:
        return mean, None, None
    se = float(np.std(values, ddof=1) / np.sqrt(values.size))
    return mean, se, (mean - q * se, mean + q * se)


@dataclass(frozen=True)
class DetectionStats:
    """Alarm times of the Shiryaev detector over the simulated paths.

    Attributes
    ----------
    paths : int
        Simulated paths.
    alarms : int
        Paths with an alarm ``tau`` within the horizon.
    false_alarms : int
        Alarms before the attack (``tau < attack_time``).
    never : int
        Paths without an alarm.
    detected : int
        Alarms at or after the attack.
    delay_mean, delay_median, delay_p10, delay_p90 : float or None
        Detection delay ``tau - attack_time`` over the detected paths.
    """

    paths: int
    alarms: int
    false_alarms: int
    never: int
    detected: int
    delay_mean: float | None
    delay_median: float | None
    delay_p10: float | None
    delay_p90: float | None

    @property
    def false_alarm_rate(self) -> float:
        """``false_alarms / paths``."""
        return self.false_alarms / self.paths

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {"paths": self.paths, "alarms": self.alarms, "false_alarms": self.false_alarms,
                "false_alarm_rate": self.false_alarm_rate, "never": self.never,
                "detected": self.detected, "delay_mean": self.delay_mean,
                "delay_median": self.delay_median, "delay_p10": self.delay_p10,
                "delay_p90": self.delay_p90}


def detection_stats(tau: np.ndarray, attack_time: int, steps: int) -> DetectionStats:
    """Summarise alarm steps ``tau`` (-1: no alarm within ``steps``)."""
    hit = tau >= 0
    late = tau >= attack_time
    delays = (tau[late] - attack_time).astype(float)
    q = (lambda p: float(np.quantile(delays, p))) if delays.size else (lambda p: None)
    return DetectionStats(paths=int(tau.size), alarms=int(hit.sum()),
                          false_alarms=int((hit & ~late).sum()), never=int((~hit).sum()),
                          detected=int(late.sum()),
                          delay_mean=float(delays.mean()) if delays.size else None,
                          delay_median=q(0.5), delay_p10=q(0.1), delay_p90=q(0.9))


@dataclass(frozen=True)
class SimulationSamples:
    """Trajectories of the first few paths, for figures.

    Attributes
    ----------
    lam, lam_e : (K, steps) int8 ndarray
        Packet arrivals at the user and at the eavesdropper (0 before the attack).
    u : (K, steps) uint8 ndarray
        The indicator ``u_k`` (1: estimate, 0: noise), used where ``nu_k = 0``.
    nu : (K, steps) int8 ndarray
        Alarm variable of the paper: 1 before detection, 0 once the encoding is on.
    sq_err_legit, sq_err_eaves : (K, steps) ndarray
        Squared errors ``|x_k - x_hat_k|^2``.  In the innovation form these
        are ``tr P_bar + |x_s - x_hat|^2``, the squared errors averaged over
        the sensor's own error (docs/theory.md §2, fact 6).
    trace_P_legit, trace_P_eaves : (K, steps) ndarray
        Traces of the covariance recursions eq:estlegitimate and
        eq:esteavesdropper along each path's realised outcomes.
    form : str
        ``"direct"`` or ``"innovation"``.
    """

    lam: np.ndarray
    lam_e: np.ndarray
    u: np.ndarray
    nu: np.ndarray
    sq_err_legit: np.ndarray
    sq_err_eaves: np.ndarray
    trace_P_legit: np.ndarray
    trace_P_eaves: np.ndarray
    form: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (lists of lists)."""
        return {k: getattr(self, k).tolist() for k in
                ("lam", "lam_e", "u", "nu", "sq_err_legit", "sq_err_eaves", "trace_P_legit",
                 "trace_P_eaves")} | {"form": self.form}


def build_samples(ss: SteadyState, kept: list[dict], indicator: KeyedIndicator, *, steps: int,
                  attack_time: int, Sigma0: np.ndarray | None, sensor: str,
                  form: str) -> SimulationSamples:
    """Assemble the kept paths and run the covariance recursions along their outcomes."""
    arr = {k: np.concatenate([d[k] for d in kept]) for k in kept[0]}
    K = arr["lam"].shape[0]
    u = indicator.u(range(K), 0, steps)
    noise = (arr["nu"] == 0) & (u == 0)  # eq:scheme: noise iff (nu_k, u_k) = (0, 0)
    got = (arr["lam"] == 1) & ~noise
    Pi, Ps = sensor_covariances(ss, steps, Sigma0=Sigma0, sensor=sensor)
    A, Q = ss.plant.A, ss.plant.Q
    n = A.shape[0]
    P_l, P_e = np.empty((K, n, n)), np.empty((K, n, n))
    tl, te = np.empty((K, steps)), np.empty((K, steps))
    for k in range(steps):
        pred_l = np.broadcast_to(Pi[0], (K, n, n)) if k == 0 else A @ P_l @ A.T + Q
        pred_e = np.broadcast_to(Pi[0], (K, n, n)) if k == 0 else A @ P_e @ A.T + Q
        P_l = np.where(got[:, k, None, None], Ps[k], pred_l)  # eq:estlegitimate
        if k >= attack_time:
            recv = arr["lam_e"][:, k] == 1
            got_e = np.where(noise[:, k, None, None], Pi[k] + ss.Sigma_noise, Ps[k])
            P_e = np.where(recv[:, None, None], got_e, pred_e)  # eq:esteavesdropper
        else:
            P_e = np.array(pred_e)
        W = ss.plant.W  # tr(W P) with the plant's weight, docs/theory.md §11.3
        tl[:, k] = np.trace(P_l, axis1=1, axis2=2) if W is None else np.einsum("ij,kji->k", W, P_l)
        te[:, k] = np.trace(P_e, axis1=1, axis2=2) if W is None else np.einsum("ij,kji->k", W, P_e)
    return SimulationSamples(lam=arr["lam"], lam_e=arr["lam_e"], u=u, nu=arr["nu"],
                             sq_err_legit=arr["sq_err_legit"], sq_err_eaves=arr["sq_err_eaves"],
                             trace_P_legit=tl, trace_P_eaves=te, form=form)
