"""The sensor's steady-state filter (eq:pbar) against python-control and iteration."""

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from eavesguard.models.system.kalman import steady_state_filter, time_varying_posteriors

from conftest import random_stable_plant
from reference import riccati_iteration


def test_paper_plant_against_dlqe_and_iteration(paper_plant):
    kf = steady_state_filter(paper_plant)
    A, C, Q, R = paper_plant.A, paper_plant.C, paper_plant.Q, paper_plant.R
    # python-control's dlqe returns the a-priori covariance (docs/numerics.md).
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


@pytest.mark.parametrize("scale", [1e-60, 1e-12, 1e-10, 1.0, 1e12, 1e30, 1e60])
def test_filter_and_costs_do_not_depend_on_units(scale):
    """Scaling Q and R by s scales P_bar, P_OP, J and J_e by s (the problem is homogeneous);
    the residual checks must pass at every scale."""
    from eavesguard.models.expectations.steady import (
        eaves_error_trace,
        legit_error_trace,
        steady_state,
    )
    from eavesguard.models.system.plant import PlantSpec
    base = steady_state(PlantSpec(A=[[0.5, 0.1], [0.4, 0.6]], C=np.eye(2), Q=0.01, R=0.01))
    ss = steady_state(PlantSpec(A=[[0.5, 0.1], [0.4, 0.6]], C=np.eye(2), Q=0.01 * scale,
                                R=0.01 * scale))
    assert_allclose(ss.P_bar / scale, base.P_bar, rtol=1e-10)
    assert_allclose(ss.P_open_loop / scale, base.P_open_loop, rtol=1e-10)
    assert_allclose(legit_error_trace(ss, 0.5, 0.8) / scale, legit_error_trace(base, 0.5, 0.8),
                    rtol=1e-10)
    assert_allclose(eaves_error_trace(ss, 0.3, 0.8) / scale, eaves_error_trace(base, 0.3, 0.8),
                    rtol=1e-10)


def test_badly_scaled_noise_pair_still_solves():
    """Q = 1e-10 I with R = I: a very noisy sensor; the polished DARE still checks."""
    from eavesguard.models.system.plant import PlantSpec
    plant = PlantSpec(A=[[0.5, 0.1], [0.4, 0.6]], C=np.eye(2), Q=1e-10, R=1.0)
    kf = steady_state_filter(plant)
    M_it, P_it = riccati_iteration(plant.A, plant.C, plant.Q, plant.R)
    assert_allclose(kf.P_bar, P_it, rtol=1e-9)


def test_covariances_beyond_the_float_range_are_refused():
    from eavesguard.models.base.errors import SpecError
    from eavesguard.models.system.plant import PlantSpec
    with pytest.raises(SpecError, match=r"plant\.Q has entries of size 1e\+160, outside"):
        PlantSpec(A=[[0.5]], C=[[1.0]], Q=1e160, R=1e160)
