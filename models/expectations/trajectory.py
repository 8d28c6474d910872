"""Finite-horizon expected error covariances ``E[P_k]`` and ``E[P^e_k]``.

The time line (shared with the Monte Carlo engine) is ``k = 0 .. steps-1``:

* the legitimate channel drops a packet with probability ``gamma`` for
  ``k < attack_time`` and ``gamma_bar`` from ``k = attack_time`` on;
* the eavesdropper receives nothing before ``attack_time`` and drops with
  probability ``gamma_e`` from then on;
* the encoding is active (``nu_k = 0``) from ``k = detection_time`` on; at an
  active step the sensor sends noise with probability ``mu``;
* the state starts with covariance ``Pi_0`` (``P_OP``, stationary, unless
  ``Sigma0`` is given) and ``Pi_{k+1} = A Pi_k A' + Q``;
* the sensor's a-posteriori covariance is ``P_bar`` at every step for the
  steady-state filter from a stationary start, or follows the Riccati
  recursion from ``Sigma0`` (``sensor = "time-varying"``), or the fixed-gain
  error recursion (``sensor = "steady"`` with ``Sigma0``);
* a user or eavesdropper without a usable packet at ``k = 0`` has the prior
  ``Pi_0``; after that it predicts, ``P_k = A P_{k-1} A' + Q`` (eq:estlegitimate);
  a noise packet accepted by the eavesdropper gives ``Pi_k + Sigma_n``
  (eq:covuppereavesdropper with the state's covariance at ``k``).

Taking expectations of eq:estlegitimate and eq:esteavesdropper over the
channel and the indicator gives the linear recursions computed here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from eavesguard.models.base.choices import Sensor
from eavesguard.models.base.validation import as_choice, as_positive_int, as_probability
from eavesguard.models.expectations.steady import SteadyState
from eavesguard.models.system.kalman import time_varying_posteriors

__all__ = ["CovarianceTrajectory", "sensor_covariances", "expected_covariance_trajectory"]


@dataclass(frozen=True)
class CovarianceTrajectory:
    """Expected error covariances over a finite horizon.

    Attributes
    ----------
    legit, eaves : (steps, n, n) ndarray
        ``E[P_k]`` and ``E[P^e_k]``.
    trace_legit, trace_eaves : (steps,) ndarray
        Their traces, the expected squared errors ``E|x_k - x_hat_k|^2``.
    attack_time, detection_time : int
        First step of the attack and of the encoding.
    """

    legit: np.ndarray
    eaves: np.ndarray
    trace_legit: np.ndarray
    trace_eaves: np.ndarray
    attack_time: int
    detection_time: int


def sensor_covariances(ss: SteadyState, steps: int, *, Sigma0: np.ndarray | None = None,
                       sensor: str = "steady") -> tuple[np.ndarray, np.ndarray]:
    """State covariances ``Pi_k`` and sensor error covariances ``P^s_k``, ``k < steps``.

    Returns
    -------
    Pi, Ps : (steps, n, n) ndarray
    """
    sensor = as_choice(sensor, "sensor", Sensor)
    A, C, Q, R = ss.plant.A, ss.plant.C, ss.plant.Q, ss.plant.R
    n = A.shape[0]
    Pi = np.empty((steps, n, n))
    Pi[0] = ss.P_open_loop if Sigma0 is None else Sigma0
    for k in range(1, steps):
        Pi[k] = A @ Pi[k - 1] @ A.T + Q  # state covariance
        if _settled(Pi, k):
            break
    if sensor is Sensor.TIME_VARYING:
        prior = ss.P_open_loop if Sigma0 is None else Sigma0
        return Pi, time_varying_posteriors(ss.plant, steps, prior)
    if Sigma0 is None:
        return Pi, np.broadcast_to(ss.P_bar, (steps, n, n)).copy()
    IKC = np.eye(n) - ss.filter.K @ C
    KRK = ss.filter.K @ R @ ss.filter.K.T
    Ps = np.empty((steps, n, n))
    prior = np.asarray(Sigma0, dtype=float)
    for k in range(steps):
        Ps[k] = IKC @ prior @ IKC.T + KRK  # fixed-gain (Joseph) update
        prior = A @ Ps[k] @ A.T + Q
        if _settled(Ps, k):
            break
    return Pi, Ps


def _settled(X: np.ndarray, k: int) -> bool:
    """If ``X[k]`` equals ``X[k-1]`` to the last bit, fill ``X[k+1:]`` with it and say so.

    Used on recursions whose coefficients no longer change after ``k``: a floating-point
    fixed point repeats exactly, so the filled values are those the loop would compute,
    and long horizons cost only the transient.
    """
    if k < 1 or not np.array_equal(X[k], X[k - 1]):
        return False
    X[k + 1:] = X[k]
    return True


def expected_covariance_trajectory(ss: SteadyState, *, gamma: float, gamma_bar: float,
                                   gamma_e: float, mu: float, steps: int, attack_time: int = 0,
                                   detection_time: int | None = None,
                                   Sigma0: np.ndarray | None = None,
                                   sensor: str = "steady") -> CovarianceTrajectory:
    """Expected covariances ``E[P_k]``, ``E[P^e_k]`` for ``k = 0 .. steps-1``.

    Parameters
    ----------
    ss : SteadyState
        Plant matrices and noise covariance.
    gamma, gamma_bar, gamma_e : float
        Dropout probabilities: user before / after the attack, eavesdropper.
    mu : float
        Noise probability once the encoding is active, in ``[0, 1)``.
    steps : int
        Horizon.
    attack_time : int, optional
        First attacked step ``Lambda`` (default 0: attacked throughout).
    detection_time : int, optional
        First step with the encoding active; default ``attack_time`` (the
        alarm is known at the attack time).
    Sigma0 : (n, n) ndarray, optional
        Initial state covariance; default stationary (``P_OP``).
    sensor : {"steady", "time-varying"}
        Sensor filter, see the module docstring.

    Returns
    -------
    CovarianceTrajectory
    """
    steps = as_positive_int(steps, "steps")
    g = as_probability(gamma, "gamma", low_open=False)
    gb = as_probability(gamma_bar, "gamma_bar", low_open=False, high_open=False)
    ge = as_probability(gamma_e, "gamma_e", low_open=False, high_open=False)
    m = as_probability(mu, "mu", low_open=False)
    attack = as_positive_int(attack_time, "attack_time", minimum=0)
    detect = attack if detection_time is None else as_positive_int(detection_time,
                                                                   "detection_time", minimum=0)
    A, Q = ss.plant.A, ss.plant.Q
    Pi, Ps = sensor_covariances(ss, steps, Sigma0=Sigma0, sensor=sensor)
    n = A.shape[0]
    legit = np.empty((steps, n, n))
    eaves = np.empty((steps, n, n))
    for k in range(steps):
        pred_l = Pi[0] if k == 0 else A @ legit[k - 1] @ A.T + Q  # no usable packet
        pred_e = Pi[0] if k == 0 else A @ eaves[k - 1] @ A.T + Q
        drop = gb if k >= attack else g
        noise = m if k >= detect else 0.0
        p_est = (1.0 - drop) * (1.0 - noise)  # user gets the estimate
        legit[k] = p_est * Ps[k] + (1.0 - p_est) * pred_l  # E of eq:estlegitimate
        if k < attack:
            eaves[k] = pred_e  # no eavesdropper channel before Lambda
        else:
            P_noise_k = Pi[k] + ss.Sigma_noise  # eq:covuppereavesdropper at time k
            recv = (1.0 - noise) * Ps[k] + noise * P_noise_k
            eaves[k] = (1.0 - ge) * recv + ge * pred_e  # E of eq:esteavesdropper
        if (k > max(attack, detect) and np.array_equal(Pi[k], Pi[k - 1])
                and np.array_equal(Ps[k], Ps[k - 1]) and _settled(legit, k)
                and _settled(eaves, k)):
            break  # every input is constant from here on: the rest repeats exactly
    return CovarianceTrajectory(legit=legit, eaves=eaves,
                                trace_legit=_traces(ss.plant.W, legit),
                                trace_eaves=_traces(ss.plant.W, eaves),
                                attack_time=attack, detection_time=detect)


def _traces(W: np.ndarray | None, X: np.ndarray) -> np.ndarray:
    """``tr(W X_k)`` for every step (``tr X_k`` when unweighted, docs/theory.md §11.3)."""
    return np.trace(X, axis1=1, axis2=2) if W is None else np.einsum("ij,kji->k", W, X)
