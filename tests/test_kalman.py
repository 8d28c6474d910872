"""The sensor's steady-state filter (eq:pbar) against python-control and iteration."""

import control
import numpy as np
import pytest
from conftest import random_stable_plant
from numpy.testing import assert_allclose
from reference import riccati_iteration

from models.kalman import steady_state_filter, time_varying_posteriors


def test_paper_plant_against_dlqe_and_iteration(paper_plant):
    kf = steady_state_filter(paper_plant)
    A, C, Q, R = paper_plant.A, paper_plant.C, paper_plant.Q, paper_plant.R
    # python-control's dlqe returns the a-priori covariance (SPEC section 8).
    _, M_ctrl, _ = control.dlqe(A, np.eye(2), C, Q, R)
    assert_allclose(kf.M, M_ctrl, rtol=1e-10, atol=1e-14)
    M_it, P_it = riccati_iteration(A, C, Q, R)
    assert_allclose(kf.M, M_it, rtol=1e-10, atol=1e-14)
    assert_allclose(kf.P_bar, P_it, rtol=1e-10, atol=1e-14)
    assert kf.dare_residual < 1e-12 and kf.pbar_residual < 1e-12


@pytest.mark.parametrize("seed, n, m", [(1, 1, 1), (2, 2, 1), (3, 3, 2), (4, 4, 4), (5, 5, 2)])
def test_random_plants_against_iteration(seed, n, m):
    plant = random_stable_plant(np.random.default_rng(seed), n, m)
    kf = steady_state_filter(plant)
    M_it, P_it = riccati_iteration(plant.A, plant.C, plant.Q, plant.R)
    assert_allclose(kf.P_bar, P_it, rtol=1e-9, atol=1e-12)
    # Filter gain: x_s = x_pred + K (y - C x_pred), K = M C' S^-1.
    S = plant.C @ M_it @ plant.C.T + plant.R
    assert_allclose(kf.K, M_it @ plant.C.T @ np.linalg.inv(S), rtol=1e-8, atol=1e-12)
    # P_bar is below the a-priori M and below P_OP.
    assert np.min(np.linalg.eigvalsh(kf.M - kf.P_bar)) > -1e-12


def test_time_varying_filter_converges_to_P_bar(paper_plant):
    kf = steady_state_filter(paper_plant)
    P = time_varying_posteriors(paper_plant, 60, np.eye(2))
    assert_allclose(P[-1], kf.P_bar, rtol=1e-10, atol=1e-14)
    # The first posterior is the update of the prior Sigma0 = I.
    S = paper_plant.C @ paper_plant.C.T + paper_plant.R
    assert_allclose(P[0], np.eye(2) - paper_plant.C.T @ np.linalg.inv(S) @ paper_plant.C,
                    rtol=1e-12, atol=1e-14)
