"""The Lyapunov LMIs of design/lmi/problems.py: exactness, vertex property, checks, status, DPP.

References are independent: ``scipy.linalg.solve_discrete_lyapunov`` on the
fixed points of docs/theory.md §2, evaluated densely over channel intervals.
"""

from __future__ import annotations

import warnings

import cvxpy as cp
import numpy as np
import pytest
import scipy.linalg
from numpy.testing import assert_allclose

from eavesguard.design.lmi.problems import (
    EavesLowerLMI,
    LegitUpperLMI,
    RobustConfidentialityLMI,
    check_eaves,
    check_legit,
)
from eavesguard.models.base.errors import InaccurateSolutionWarning, SolverFailure
from eavesguard.models.expectations.steady import steady_state

from conftest import random_stable_plant


def lyap_J(ss, gamma_bar, mu):
    """tr X, X = a A X A' + a Q + (1 - a) P_bar, by scipy (independent of design/)."""
    a = gamma_bar + (1 - gamma_bar) * mu
    A, Q = ss.plant.A, ss.plant.Q
    return float(np.trace(scipy.linalg.solve_discrete_lyapunov(np.sqrt(a) * A,
                                                                a * Q + (1 - a) * ss.P_bar)))


def lyap_Je(ss, gamma_e, mu):
    """tr Y, Y = g A Y A' + g Q + (1 - g)((1 - mu) P_bar + mu P_n), by scipy."""
    A, Q = ss.plant.A, ss.plant.Q
    U = gamma_e * Q + (1 - gamma_e) * ((1 - mu) * ss.P_bar + mu * ss.P_noise)
    return float(np.trace(scipy.linalg.solve_discrete_lyapunov(np.sqrt(gamma_e) * A, U)))


def random_states(seed, count, n):
    rng = np.random.default_rng(seed)
    return [steady_state(random_stable_plant(rng, n)) for _ in range(count)], rng


@pytest.mark.parametrize("gamma_bar, gamma_e, mu", [(0.5, 0.3, 0.8), (0.3, 0.7, 0.75),
                                                     (0.6, 0.5, 0.1)])
def test_nominal_lmis_equal_the_analytic_traces_paper_plant(paper_ss, gamma_bar, gamma_e, mu):
    # docs/theory.md §2 fact 5: for fixed mu the LMI optimum is the analytic value
    bx = LegitUpperLMI(paper_ss).solve((gamma_bar + (1 - gamma_bar) * mu,))
    by = EavesLowerLMI(paper_ss).solve((gamma_e,), mu)
    assert_allclose(bx.J_upper, lyap_J(paper_ss, gamma_bar, mu), rtol=1e-8, atol=0)
    assert_allclose(by.J_e_lower, lyap_Je(paper_ss, gamma_e, mu), rtol=1e-8, atol=0)
    assert bx.J_upper >= lyap_J(paper_ss, gamma_bar, mu) * (1 - 1e-12)
    assert by.J_e_lower <= lyap_Je(paper_ss, gamma_e, mu) * (1 + 1e-12)
    assert min(bx.min_eig) > -1e-9 and min(by.min_eig) > -1e-9  # balanced: relative to P_OP
    assert bx.solve.solver == "CLARABEL" and bx.solve.status == "optimal"


def test_nominal_lmis_equal_the_analytic_traces_random_plants():
    states, rng = random_states(11, 4, 3)
    for ss in states:
        gb, ge, mu = rng.uniform(0.1, 0.9, 3)
        bx = LegitUpperLMI(ss).solve((gb + (1 - gb) * mu,))
        by = EavesLowerLMI(ss).solve((ge,), mu)
        assert_allclose(bx.J_upper, lyap_J(ss, gb, mu), rtol=1e-7, atol=0)
        assert_allclose(by.J_e_lower, lyap_Je(ss, ge, mu), rtol=1e-7, atol=0)


def test_robust_certificates_hold_densely_over_random_intervals():
    # vertex property: one X (one Y) valid at both ends holds on the whole interval
    states, rng = random_states(5, 4, 2)
    for ss in states:
        gb = np.sort(rng.uniform(0.05, 0.95, 2))
        ge = np.sort(rng.uniform(0.05, 0.95, 2))
        mu = rng.uniform(0.0, 0.99)
        bx = LegitUpperLMI(ss, vertices=2).solve(tuple(g + (1 - g) * mu for g in gb))
        by = EavesLowerLMI(ss, vertices=2).solve(tuple(ge), mu)
        dense_J = [lyap_J(ss, g, mu) for g in np.linspace(gb[0], gb[1], 201)]
        dense_Je = [lyap_Je(ss, g, mu) for g in np.linspace(ge[0], ge[1], 201)]
        assert bx.J_upper >= max(dense_J) * (1 - 1e-9)
        assert by.J_e_lower <= min(dense_Je) * (1 + 1e-9)
        # proposition of design/lmi/problems.py: the gamma_bar-robust bound is exactly
        # J(gamma_bar_hi)
        assert_allclose(bx.J_upper, lyap_J(ss, gb[1], mu), rtol=1e-7, atol=0)


def test_certificate_check_corrects_an_infeasible_matrix(paper_ss):
    # a matrix 10 % below E[P] violates the LMI; the corrected bound is still an upper bound
    a = 0.8
    X_true = scipy.linalg.solve_discrete_lyapunov(np.sqrt(a) * paper_ss.plant.A,
                                                  a * paper_ss.plant.Q + (1 - a) * paper_ss.P_bar)
    b = check_legit(0.9 * X_true, paper_ss, (a,), solve=None)
    assert b.min_eig[0] < 0
    assert b.J_upper >= np.trace(X_true)
    assert b.trace_X < np.trace(X_true)
    Y_true = scipy.linalg.solve_discrete_lyapunov(
        np.sqrt(0.3) * paper_ss.plant.A,
        0.3 * paper_ss.plant.Q + 0.7 * (0.2 * paper_ss.P_bar + 0.8 * paper_ss.P_noise))
    e = check_eaves(1.1 * Y_true, paper_ss, (0.3,), 0.8, solve=None)
    assert e.min_eig[0] < 0
    assert e.J_e_lower <= np.trace(Y_true)


def test_dual_slope_matches_finite_differences(paper_ss):
    lmi = EavesLowerLMI(paper_ss, vertices=2)
    mu, h = 0.8, 1e-4
    b0 = lmi.solve((0.2, 0.6), mu)
    bp = lmi.solve((0.2, 0.6), mu + h)
    bm = lmi.solve((0.2, 0.6), mu - h)
    assert_allclose(b0.slope, (bp.J_e_lower - bm.J_e_lower) / (2 * h), rtol=1e-4, atol=0)
    # point channel: J_e is affine with slope J_e(1) - J_e(0)
    b1 = EavesLowerLMI(paper_ss).solve((0.3,), 0.5)
    assert_allclose(b1.slope, lyap_Je(paper_ss, 0.3, 1.0) - lyap_Je(paper_ss, 0.3, 0.0),
                    rtol=1e-6, atol=0)


def test_robust_confidentiality_sdp_finds_the_smallest_mu(paper_ss):
    tr = paper_ss.trace_P_open_loop
    mu_min, info = RobustConfidentialityLMI(paper_ss).solve((0.2, 0.6), tr)
    lmi = EavesLowerLMI(paper_ss, vertices=2)
    assert_allclose(lmi.solve((0.2, 0.6), mu_min).J_e_lower, tr, rtol=1e-6, atol=0)
    assert lmi.solve((0.2, 0.6), mu_min - 1e-3).J_e_lower < tr
    # the certified threshold is at least the nominal one of each end (J_e affine in mu)
    for g in (0.2, 0.6):
        mu_g = (tr - lyap_Je(paper_ss, g, 0.0)) / (lyap_Je(paper_ss, g, 1.0)
                                                   - lyap_Je(paper_ss, g, 0.0))
        assert mu_min >= mu_g - 1e-7
    assert info.status == "optimal"


def test_problems_are_dpp_and_resolves_reuse_the_compilation(paper_ss):
    lmi = LegitUpperLMI(paper_ss)
    assert lmi.problem.is_dpp()
    assert EavesLowerLMI(paper_ss, vertices=2).problem.is_dpp()
    assert RobustConfidentialityLMI(paper_ss).problem.is_dpp()
    first = lmi.solve((0.7,))
    prog = lmi.problem._cache.param_prog
    assert prog is not None
    second = lmi.solve((0.9,))
    assert lmi.problem._cache.param_prog is prog  # cached parametric program: no recompilation
    assert_allclose(second.J_upper, lyap_J(paper_ss, 0.9, 0.0), rtol=1e-8, atol=0)
    assert_allclose(first.J_upper, lyap_J(paper_ss, 0.7, 0.0), rtol=1e-8, atol=0)
    # the re-solve equals a freshly built problem
    assert_allclose(second.J_upper, LegitUpperLMI(paper_ss).solve((0.9,)).J_upper,
                    rtol=1e-10, atol=0)


def test_solver_limit_raises_solver_failure_with_status_and_name(paper_ss):
    with pytest.raises(SolverFailure, match=r"solver CLARABEL returned status 'user_limit'"):
        LegitUpperLMI(paper_ss).solve((0.8,), solver_options={"max_iter": 1})


def test_inaccurate_solution_warns_and_retries_with_scs(paper_ss):
    loose = {"max_iter": 2, "reduced_tol_gap_abs": 1.0, "reduced_tol_gap_rel": 1.0,
             "reduced_tol_feas": 1.0, "reduced_tol_ktratio": 1.0}
    with pytest.warns(InaccurateSolutionWarning, match="retrying with SCS"):
        b = LegitUpperLMI(paper_ss).solve((0.8,), solver_options=loose)
    assert b.solve.inaccurate
    assert b.solve.attempts[0] == ("CLARABEL", cp.OPTIMAL_INACCURATE)
    assert b.solve.attempts[1][0] == "SCS"
    # whatever the solver returned, the numpy-corrected bound is an upper bound
    assert b.J_upper >= lyap_J(paper_ss, 0.8, 0.0) * (1 - 1e-12)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        LegitUpperLMI(paper_ss).solve((0.8,))  # an accurate solve does not warn


def test_designing_the_same_plant_again_reuses_the_compiled_lmis(paper_plant, paper_ss):
    from eavesguard.design import design_mu
    from eavesguard.design.lmi.problems import cached_lmi
    from eavesguard.models.system.channels import ChannelSpec

    design_mu(paper_plant, ChannelSpec(0.2, 0.5, 0.3))
    lmi = cached_lmi(LegitUpperLMI, paper_ss, vertices=1)
    prog = lmi.problem._cache.param_prog
    assert prog is not None
    d = design_mu(paper_plant, ChannelSpec(0.2, 0.6, 0.5))  # other channel, same plant
    assert cached_lmi(LegitUpperLMI, paper_ss, vertices=1) is lmi
    assert lmi.problem._cache.param_prog is prog
    assert_allclose(d.certificate.J_upper, lyap_J(paper_ss, 0.6, d.mu), rtol=1e-8, atol=0)


def test_infeasible_sdp_raises_solver_failure_naming_status(paper_ss):
    # no mu in [0, 1] brings the certified J_e to twice the open-loop trace
    with pytest.raises(SolverFailure, match=r"robust confidentiality SDP .*solver CLARABEL "
                                            r"returned status 'infeasible'"):
        RobustConfidentialityLMI(paper_ss).solve((0.2, 0.6), 2 * paper_ss.trace_P_open_loop)


def test_legit_dual_slope_matches_the_analytic_derivative(paper_ss):
    # dJ/da = tr X'(a), X' = a A X' A' + (A X A' + Q - P_bar): scipy, independent of the duals
    A, Q, P = paper_ss.plant.A, paper_ss.plant.Q, paper_ss.P_bar
    lmi = LegitUpperLMI(paper_ss)
    for a in (0.3, 0.75, 0.99):
        X = scipy.linalg.solve_discrete_lyapunov(np.sqrt(a) * A, a * Q + (1 - a) * P)
        dX = scipy.linalg.solve_discrete_lyapunov(np.sqrt(a) * A, A @ X @ A.T + Q - P)
        assert_allclose(lmi.solve((a,)).slope[0], np.trace(dX), rtol=1e-6, atol=0)


def test_solve_info_tells_compilation_from_re_solve(paper_ss):
    from eavesguard.design.lmi.problems import solve_counts

    before = dict(solve_counts())
    lmi = EavesLowerLMI(paper_ss)
    first = lmi.solve((0.4,), 0.5)
    second = lmi.solve((0.4,), 0.6)
    third = EavesLowerLMI(paper_ss).solve((0.4,), 0.6)  # a new problem compiles again
    assert (first.solve.compiled, second.solve.compiled, third.solve.compiled) == (True, False,
                                                                                   True)
    after = solve_counts()
    assert after["solves"] - before["solves"] == 3
    assert after["compilations"] - before["compilations"] == 2
    assert_allclose(second.J_e_lower, third.J_e_lower, rtol=1e-10, atol=0)
