"""Finite-horizon expected covariances against exhaustive enumeration of outcomes."""

import itertools

import numpy as np
import pytest
from numpy.testing import assert_allclose

from eavesguard.models.base.errors import SpecError
from eavesguard.models.expectations.steady import (
    expected_eaves_covariance,
    expected_legit_covariance,
)
from eavesguard.models.expectations.trajectory import expected_covariance_trajectory

from reference import kron_lyapunov


def enumerate_expectations(A, Q, Pi, Ps, Sigma_n, gamma, gamma_bar, gamma_e, mu, attack, detect):
    """E[P_k] and E[P^e_k] by summing eq:estlegitimate / eq:esteavesdropper over every
    sequence of per-step outcomes, weighted by its probability (independent of the recursion)."""
    steps = len(Pi)
    legit = np.zeros_like(Pi)
    eaves = np.zeros_like(Pi)
    # Every horizon k_end is enumerated on its own (2^(k+1) and 3^(k+1) sequences).
    for k_end in range(steps):
        legit[k_end] = 0
        for outcome in itertools.product((0, 1), repeat=k_end + 1):
            prob, P = 1.0, None
            for k, got in enumerate(outcome):
                drop = gamma_bar if k >= attack else gamma
                noise = mu if k >= detect else 0.0
                p_est = (1 - drop) * (1 - noise)
                prob *= p_est if got else 1 - p_est
                P = Ps[k] if got else (Pi[0] if k == 0 else A @ P @ A.T + Q)
            legit[k_end] += prob * P
        eaves[k_end] = 0
        for outcome in itertools.product((0, 1, 2), repeat=k_end + 1):  # 0 drop, 1 est, 2 noise
            prob, P = 1.0, None
            for k, o in enumerate(outcome):
                if k < attack:
                    prob *= 1.0 if o == 0 else 0.0
                else:
                    noise = mu if k >= detect else 0.0
                    prob *= (gamma_e, (1 - gamma_e) * (1 - noise), (1 - gamma_e) * noise)[o]
                pred = Pi[0] if k == 0 else A @ P @ A.T + Q
                P = (pred, Ps[k], Pi[k] + Sigma_n)[o]
            eaves[k_end] += prob * P
    return legit, eaves


@pytest.mark.parametrize("attack, detect, use_sigma0", [(0, 0, False), (2, 3, False),
                                                        (1, 4, True)])
def test_recursion_matches_enumeration(paper_ss, attack, detect, use_sigma0):
    A, Q, C, R = paper_ss.plant.A, paper_ss.plant.Q, paper_ss.plant.C, paper_ss.plant.R
    steps = 6
    Sigma0 = np.diag([0.05, 0.02]) if use_sigma0 else None
    Pi = [kron_lyapunov(A, Q) if Sigma0 is None else Sigma0]
    for _ in range(steps - 1):
        Pi.append(A @ Pi[-1] @ A.T + Q)
    Pi = np.array(Pi)
    if Sigma0 is None:
        Ps = np.array([paper_ss.P_bar] * steps)
        sensor = "steady"
    else:  # time-varying Kalman filter from the prior Sigma0
        Ps, M = [], Sigma0
        for _ in range(steps):
            P = M - M @ C.T @ np.linalg.inv(C @ M @ C.T + R) @ C @ M
            Ps.append(P)
            M = A @ P @ A.T + Q
        Ps = np.array(Ps)
        sensor = "time-varying"
    kw = dict(gamma=0.2, gamma_bar=0.5, gamma_e=0.3, mu=0.8)
    traj = expected_covariance_trajectory(paper_ss, steps=steps, attack_time=attack,
                                          detection_time=detect, Sigma0=Sigma0, sensor=sensor,
                                          **kw)
    legit, eaves = enumerate_expectations(A, Q, Pi, Ps, paper_ss.Sigma_noise, 0.2, 0.5, 0.3, 0.8,
                                          attack, detect)
    assert_allclose(traj.legit, legit, rtol=1e-12, atol=1e-15)
    assert_allclose(traj.eaves, eaves, rtol=1e-12, atol=1e-15)
    assert_allclose(traj.trace_legit, np.trace(legit, axis1=1, axis2=2), rtol=1e-12)


def test_converges_to_steady_state(paper_ss):
    traj = expected_covariance_trajectory(paper_ss, gamma=0.2, gamma_bar=0.5, gamma_e=0.3,
                                          mu=0.8, steps=400)
    assert_allclose(traj.legit[-1], expected_legit_covariance(paper_ss, 0.5, 0.8), rtol=1e-10)
    assert_allclose(traj.eaves[-1], expected_eaves_covariance(paper_ss, 0.3, 0.8), rtol=1e-10)


def test_before_the_attack_the_eavesdropper_is_open_loop(paper_ss):
    traj = expected_covariance_trajectory(paper_ss, gamma=0.2, gamma_bar=0.5, gamma_e=0.3,
                                          mu=0.8, steps=30, attack_time=20)
    assert_allclose(traj.eaves[:20], np.broadcast_to(paper_ss.P_open_loop, (20, 2, 2)),
                    rtol=1e-12)
    assert traj.detection_time == 20


@pytest.mark.parametrize("kwargs, match", [
    (dict(steps=0), r"steps must be an integer >= 1"),
    (dict(mu=1.0), r"mu must be in \[0, 1\)"),
    (dict(attack_time=-1), r"attack_time must be an integer >= 0"),
    (dict(sensor="ideal"), r"sensor must be one of 'steady', 'time-varying'; got 'ideal'"),
])
def test_bad_arguments(paper_ss, kwargs, match):
    base = dict(gamma=0.2, gamma_bar=0.5, gamma_e=0.3, mu=0.8, steps=10)
    base.update(kwargs)
    with pytest.raises(SpecError, match=match):
        expected_covariance_trajectory(paper_ss, **base)


@pytest.mark.parametrize("sigma0", [None, np.diag([0.05, 0.02])])
def test_long_horizon_shortcut_is_exact(paper_ss, sigma0):
    """Once every input is constant the recursion repeats to the last bit; the shortcut
    that fills the rest must give exactly what the step-by-step recursion gives."""
    A, Q = paper_ss.plant.A, paper_ss.plant.Q
    steps, attack, detect = 600, 50, 80
    traj = expected_covariance_trajectory(paper_ss, gamma=0.2, gamma_bar=0.5, gamma_e=0.3,
                                          mu=0.8, steps=steps, attack_time=attack,
                                          detection_time=detect, Sigma0=sigma0)
    Pi = paper_ss.P_open_loop if sigma0 is None else sigma0
    K, C, R = paper_ss.filter.K, paper_ss.plant.C, paper_ss.plant.R
    IKC = np.eye(2) - K @ C
    prior = Pi
    L = E = Pik = None
    for k in range(steps):  # the plain recursion, every step
        Ps = paper_ss.P_bar if sigma0 is None else IKC @ prior @ IKC.T + K @ R @ K.T
        if sigma0 is not None:
            prior = A @ Ps @ A.T + Q
        Pik = Pi if k == 0 else A @ Pik @ A.T + Q
        pl = Pik if k == 0 else A @ L @ A.T + Q
        pe = Pik if k == 0 else A @ E @ A.T + Q
        drop, noise = (0.5 if k >= attack else 0.2), (0.8 if k >= detect else 0.0)
        p = (1 - drop) * (1 - noise)
        L = p * Ps + (1 - p) * pl
        E = pe if k < attack else 0.7 * ((1 - noise) * Ps + noise * (Pik + paper_ss.Sigma_noise)) \
            + 0.3 * pe
        assert_allclose(traj.legit[k], L, rtol=1e-13, atol=0)
        assert_allclose(traj.eaves[k], E, rtol=1e-13, atol=0)
