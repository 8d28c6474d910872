"""Lemmas 2-3: fixed-point, W/S/H and series forms, and the structural facts of
docs/theory.md §2, on the paper plant and on random stable plants (hypothesis)."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from eavesguard.models.base.errors import SpecError
from eavesguard.models.expectations.steady import (
    eaves_covariance_series,
    eaves_error_trace,
    expected_eaves_covariance,
    expected_legit_covariance,
    legit_covariance_series,
    legit_error_trace,
    mu_open_loop,
    paper_eaves_covariance,
    paper_legit_covariance,
    paper_mu_open_loop,
    steady_state,
)

from conftest import random_stable_plant
from reference import kron_lyapunov, ref_J, ref_Je

NOISES = ["paper", "matched"]


def check_three_forms(ss, gamma_bar, gamma_e, mu):
    X = expected_legit_covariance(ss, gamma_bar, mu)
    assert_allclose(paper_legit_covariance(ss, gamma_bar, mu), X, rtol=1e-10, atol=1e-13)
    sx = legit_covariance_series(ss, gamma_bar, mu, rtol=1e-15)
    tol = 1e-12 * np.trace(X)
    assert -tol <= np.trace(X) - np.trace(sx.value) <= sx.trace_bound + tol
    assert_allclose(sx.value, X, rtol=1e-10, atol=1e-12)
    Y = expected_eaves_covariance(ss, gamma_e, mu)
    assert_allclose(paper_eaves_covariance(ss, gamma_e, mu), Y, rtol=1e-10, atol=1e-13)
    sy = eaves_covariance_series(ss, gamma_e, mu, rtol=1e-15)
    tol = 1e-12 * np.trace(Y)
    assert -tol <= np.trace(Y) - np.trace(sy.value) <= sy.trace_bound + tol
    assert_allclose(sy.value, Y, rtol=1e-10, atol=1e-12)
    # Both against the independent Kronecker solve, and the fast traces.
    assert_allclose(np.trace(X), ref_J(ss.plant.A, ss.plant.Q, ss.P_bar, gamma_bar, mu),
                    rtol=1e-10, atol=1e-14)
    assert_allclose(legit_error_trace(ss, gamma_bar, mu), np.trace(X), rtol=1e-10, atol=1e-14)
    assert_allclose(np.trace(Y), ref_Je(ss.plant.A, ss.plant.Q, ss.P_bar, ss.P_noise, gamma_e, mu),
                    rtol=1e-10, atol=1e-14)
    assert_allclose(eaves_error_trace(ss, gamma_e, mu), np.trace(Y), rtol=1e-10, atol=1e-14)


@pytest.mark.parametrize("noise", NOISES)
@pytest.mark.parametrize("gamma_bar, gamma_e, mu", [
    (0.5, 0.7, 0.8), (0.5, 0.5, 0.3), (0.5, 0.3, 0.0), (0.9, 0.05, 0.95), (1.0, 0.0, 0.5),
])
def test_three_forms_agree_on_paper_plant(paper_plant, noise, gamma_bar, gamma_e, mu):
    check_three_forms(steady_state(paper_plant, noise), gamma_bar, gamma_e, mu)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 4), m=st.integers(1, 3),
       gamma_bar=st.floats(0.05, 0.95), gamma_e=st.floats(0.0, 0.95), mu=st.floats(0.0, 0.99),
       noise=st.sampled_from(NOISES))
def test_three_forms_agree_on_random_plants(seed, n, m, gamma_bar, gamma_e, mu, noise):
    plant = random_stable_plant(np.random.default_rng(seed), n, m, rho=None)
    check_three_forms(steady_state(plant, noise), gamma_bar, gamma_e, mu)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 4), gamma_bar=st.floats(0.0, 0.95),
       gamma_e=st.floats(0.0, 0.95), noise=st.sampled_from(NOISES))
def test_structural_facts_on_random_plants(seed, n, gamma_bar, gamma_e, noise):
    plant = random_stable_plant(np.random.default_rng(seed), n)
    ss = steady_state(plant, noise)
    tr_op = np.trace(kron_lyapunov(plant.A, plant.Q))
    mu = np.linspace(0.0, 0.999, 401)
    J = legit_error_trace(ss, gamma_bar, mu)
    Je = eaves_error_trace(ss, gamma_e, mu)
    # Lemma 4: J < tr P_OP for every mu < 1.
    assert np.all(J < tr_op)
    # J convex and increasing in mu (fact 2): first differences > 0, second >= 0.
    d1 = np.diff(J)
    assert np.all(d1 > 0)
    assert np.all(np.diff(d1) >= -1e-12 * tr_op)
    # J_e affine in mu (fact 1): second differences vanish.
    assert_allclose(np.diff(Je, 2), 0.0, atol=1e-12 * tr_op)
    # J_e(mu_OP) = tr P_OP (Theorem 1), mu_OP in [0, 1).
    mu_op = mu_open_loop(ss, gamma_e)
    assert 0 <= mu_op < 1
    assert_allclose(eaves_error_trace(ss, gamma_e, mu_op), tr_op, rtol=1e-10, atol=0)
    # delta_j >= 0 (fact 2): J(mu) - J(0) is a power series in a with >= 0 coefficients.
    A, Q, Pb = plant.A, plant.Q, ss.P_bar
    Aj = np.eye(n)
    for _ in range(5):
        assert np.trace(Aj @ (A @ Pb @ A.T + Q - Pb) @ Aj.T) >= -1e-14
        Aj = A @ Aj


@pytest.mark.parametrize("gamma_e", [0.7, 0.5, 0.3, 0.05])
def test_mu_open_loop_matches_theorem_1_formula(paper_ss, gamma_e):
    assert_allclose(mu_open_loop(paper_ss, gamma_e), paper_mu_open_loop(paper_ss, gamma_e),
                    rtol=1e-12, atol=1e-14)


def test_matched_noise_gives_mu_open_loop_one_half(paper_plant):
    """Closed form: with Sigma_n = P_OP - P_bar, (1 - mu) P_bar + mu P_n = P_OP at mu = 1/2,
    so Y = P_OP there whatever gamma_e."""
    ss = steady_state(paper_plant, "matched")
    for ge in (0.0, 0.3, 0.9):
        assert_allclose(mu_open_loop(ss, ge), 0.5, rtol=1e-12, atol=1e-14)


def test_edge_cases_of_the_paper():
    """gamma_bar = 1 or mu = 1: E[P] = P_OP (sec:markov); gamma_e = 1: E[P^e] = P_OP."""
    from eavesguard.models.system.plant import PlantSpec
    ss = steady_state(PlantSpec(A=[[0.5, 0.1], [0.4, 0.6]], C=np.eye(2), Q=0.01, R=0.01))
    assert_allclose(expected_legit_covariance(ss, 1.0, 0.3), ss.P_open_loop, rtol=1e-12)
    assert_allclose(expected_legit_covariance(ss, 0.4, 1.0), ss.P_open_loop, rtol=1e-12)
    assert_allclose(expected_eaves_covariance(ss, 1.0, 0.7), ss.P_open_loop, rtol=1e-12)


def test_zero_noise_has_no_mu_open_loop(paper_plant):
    ss = steady_state(paper_plant, np.zeros((2, 2)))
    with pytest.raises(SpecError, match=r"noise covariance \(encoding.noise 'matrix', tr Sigma_n = "
                                        r"0\) is too small .* use a larger encoding.noise"):
        mu_open_loop(ss, 0.3)


def test_almost_noiseless_sensor_with_paper_noise_says_why():
    from eavesguard.models.system.plant import PlantSpec
    ss = steady_state(PlantSpec(A=[[0.5]], C=[[1.0]], Q=1.0, R=1e-30), "paper")
    with pytest.raises(SpecError, match=r"'paper' noise Sigma_n = P_bar, which is almost zero"):
        mu_open_loop(ss, 0.3)


def test_probabilities_outside_unit_interval_are_rejected(paper_ss):
    with pytest.raises(SpecError, match=r"mu must be in \[0, 1\]"):
        legit_error_trace(paper_ss, 0.5, 1.5)
    with pytest.raises(SpecError, match=r"gamma_e must be in \[0, 1\]"):
        eaves_error_trace(paper_ss, float("nan"), 0.5)
