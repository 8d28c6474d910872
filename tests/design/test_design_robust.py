"""Robust design over channel intervals: certificates vs dense evaluation, worst cases.

References: ``scipy.linalg.solve_discrete_lyapunov`` on the fixed points of
docs/theory.md §2 at 201 points per interval, and an eavesdropper LMI written
out again here in plain cvxpy.
"""

from __future__ import annotations

from pathlib import Path

import cvxpy as cp
import numpy as np
import pytest
import scipy.linalg
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from eavesguard.design import certify_mu, design_mu
from eavesguard.models.base.errors import InfeasibleDesignError
from eavesguard.models.expectations.steady import steady_state
from eavesguard.models.system.channels import ChannelSpec
from eavesguard.models.system.spec import DesignSpec, load_spec

from conftest import random_stable_plant

DATA = Path(__file__).resolve().parents[2] / "examples"


def lyap_J(ss, gamma_bar, mu):
    a = gamma_bar + (1 - gamma_bar) * mu
    return float(np.trace(scipy.linalg.solve_discrete_lyapunov(
        np.sqrt(a) * ss.plant.A, a * ss.plant.Q + (1 - a) * ss.P_bar)))


def lyap_Je(ss, gamma_e, mu):
    U = gamma_e * ss.plant.Q + (1 - gamma_e) * ((1 - mu) * ss.P_bar + mu * ss.P_noise)
    return float(np.trace(scipy.linalg.solve_discrete_lyapunov(np.sqrt(gamma_e) * ss.plant.A, U)))


def dense(ss, lo, hi, mu, fn, points=201):
    return np.array([fn(ss, g, mu) for g in np.linspace(lo, hi, points)])


def test_robust_certificates_hold_and_constraints_met_at_true_worst_case():
    rng = np.random.default_rng(99)
    done = tried = 0
    while done < 3 and tried < 30:
        tried += 1
        plant = random_stable_plant(rng, 2)
        ss = steady_state(plant)
        gb = np.sort(rng.uniform(0.2, 0.8, 2))
        ge = np.sort(rng.uniform(0.1, 0.7, 2))
        design = DesignSpec(legit_budget=0.97)
        try:
            d = design_mu(plant, ChannelSpec(0.1, list(gb), list(ge)), design)
        except InfeasibleDesignError:
            continue
        tr = ss.trace_P_open_loop
        Js = dense(ss, gb[0], gb[1], d.mu, lyap_J)
        Jes = dense(ss, ge[0], ge[1], d.mu, lyap_Je)
        c, w = d.certificate, d.worst_case
        assert c.valid and d.robust
        assert c.J_upper >= Js.max() * (1 - 1e-9)  # certified bound holds densely
        assert c.J_e_lower <= Jes.min() * (1 + 1e-9)
        assert Js.max() <= 0.97 * tr * (1 + 1e-9)  # constraints at the true worst case
        assert Jes.min() >= tr * (1 - 1e-9)
        assert_allclose([w.J, w.J_e], [Js.max(), Jes.min()], rtol=1e-9, atol=0)
        assert w.budget_met and w.confidentiality_met
        assert w.J_gap >= -1e-9 * tr and w.J_e_gap >= -1e-9 * tr
        done += 1
    assert done == 3


def independent_eaves_bound(ss, ge, mu):
    """max tr Y s.t. Y <= g (A Y A' + Q) + (1 - g)((1 - mu) P_bar + mu P_n) at both ends."""
    n = ss.plant.n
    s = ss.trace_P_open_loop
    A, Q, P, Pn = ss.plant.A, ss.plant.Q / s, ss.P_bar / s, ss.P_noise / s
    Y = cp.Variable((n, n), symmetric=True)
    cons = []
    for g in ge:
        S = g * (A @ Y @ A.T + Q) + (1 - g) * ((1 - mu) * P + mu * Pn) - Y
        cons.append((S + S.T) / 2 >> 0)
    cp.Problem(cp.Maximize(cp.trace(Y)), cons).solve(solver=cp.CLARABEL)
    return float(np.trace(Y.value)) * s


@pytest.mark.slow
@pytest.mark.parametrize("objective", ["difference", "relative"])
def test_robust_mu_maximises_the_certified_worst_case(objective):
    spec = load_spec(DATA / "robust.toml")
    design = DesignSpec(legit_budget=0.95, objective=objective)
    d = design_mu(spec.plant, spec.channel, design)
    ss = steady_state(spec.plant)
    lo, hi = d.feasible
    best = -np.inf
    for mu in np.linspace(lo, hi, 21):
        J = lyap_J(ss, 0.6, mu)  # worst gamma_bar: the upper end
        Je = independent_eaves_bound(ss, (0.2, 0.6), mu)
        best = max(best, Je - J if objective == "difference" else (Je - J) / J)
    assert d.objective >= best - 1e-8 * abs(best)


def test_gamma_bar_interval_alone_equals_the_nominal_design_at_its_upper_end(paper_plant):
    # J increases with gamma_bar, and the vertex LMI bound is exactly J(gamma_bar_hi)
    robust = design_mu(paper_plant, ChannelSpec(0.2, [0.4, 0.6], 0.5), DesignSpec())
    nominal = design_mu(paper_plant, ChannelSpec(0.2, 0.6, 0.5), DesignSpec())
    assert abs(robust.mu - nominal.mu) < 1e-6
    assert_allclose(robust.certificate.J_upper, nominal.J, rtol=1e-7, atol=0)
    assert robust.worst_case.gamma_bar == pytest.approx(0.6)
    assert abs(robust.worst_case.J_gap) < 1e-7 * nominal.J


def test_dense_worst_case_finds_an_interior_minimum_of_J_e():
    # docs/theory.md §2 note: J_e is not monotone in gamma_e; here the minimum is interior
    rng = np.random.default_rng(1)
    for _ in range(4):
        plant = random_stable_plant(rng, 3)
    ss = steady_state(plant)
    (p,) = certify_mu(plant, ChannelSpec(0.1, [0.3, 0.5], [0.2, 0.6]), 0.7)
    w = p.worst_case
    assert 0.2 < w.gamma_e < 0.6
    ends = [lyap_Je(ss, 0.2, 0.7), lyap_Je(ss, 0.6, 0.7)]
    assert w.J_e < min(ends) * (1 - 1e-4)  # an end would have overstated the worst case
    assert_allclose(w.J_e, lyap_Je(ss, w.gamma_e, 0.7), rtol=1e-10, atol=0)
    assert p.certificate.J_e_lower <= w.J_e
    assert p.certificate.valid


def test_robust_mu_open_loop_dominates_both_ends(paper_plant, paper_ss):
    d = design_mu(paper_plant, ChannelSpec(0.2, 0.5, [0.2, 0.6]), DesignSpec())
    tr = paper_ss.trace_P_open_loop
    for g in (0.2, 0.6):
        j0, j1 = lyap_Je(paper_ss, g, 0.0), lyap_Je(paper_ss, g, 1.0)
        assert d.mu_open_loop >= (tr - j0) / (j1 - j0) - 1e-9
    assert d.certificate.J_e_lower >= tr * (1 - 1e-9)


def test_robust_infeasible_margin_names_the_interval(paper_plant):
    with pytest.raises(InfeasibleDesignError,
                       match=r"eaves_margin 0.2 cannot be met for plant 'paper': even mu = 1 .*"
                             r"at the worst gamma_e = 0.9 of \[0.2, 0.9\]"):
        design_mu(paper_plant, ChannelSpec(0.2, 0.5, [0.2, 0.9]), DesignSpec(eaves_margin=0.2))


@pytest.mark.slow
@settings(max_examples=12, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 3),
       ends=st.lists(st.floats(0.05, 0.95), min_size=4, max_size=4),
       mu=st.floats(0.0, 0.999))
def test_property_certificates_bound_the_dense_truth(seed, n, ends, mu):
    # for any stable plant, intervals and mu: J <= J_upper and J_e >= J_e_lower everywhere
    plant = random_stable_plant(np.random.default_rng(seed), n)
    ss = steady_state(plant)
    gb, ge = sorted(ends[:2]), sorted(ends[2:])
    (p,) = certify_mu(plant, ChannelSpec(0.01, gb, ge), mu)
    Js = dense(ss, gb[0], gb[1], mu, lyap_J, points=41)
    Jes = dense(ss, ge[0], ge[1], mu, lyap_Je, points=41)
    assert p.certificate.J_upper >= Js.max() * (1 - 1e-8)
    assert p.certificate.J_e_lower <= Jes.min() * (1 + 1e-8)
    assert p.certificate.valid


def dense_threshold(ss, lo, hi, level, points):
    """max over gamma_e of Theorem 1's mu at that gamma_e, by scipy (J_e affine in mu)."""
    best, where = -np.inf, None
    for g in np.linspace(lo, hi, points):
        j0, j1 = lyap_Je(ss, g, 0.0), lyap_Je(ss, g, 1.0)
        m = (level - j0) / (j1 - j0)
        if m > best:
            best, where = m, g
    return best, where


def test_robust_example_reports_certified_and_true_thresholds_and_their_gap():
    # the design uses the true threshold 0.73169 (a single shared Y certified only
    # 0.74885); the subdivided certificate proves it to within its tolerance
    spec = load_spec(DATA / "robust.toml")
    d = design_mu(spec.plant, spec.channel, spec.design)
    ss = steady_state(spec.plant)
    w = d.worst_case
    ref, g_ref = dense_threshold(ss, 0.2, 0.6, ss.trace_P_open_loop, w.points)
    assert_allclose([w.mu_open_loop, d.mu_open_loop], ref, rtol=1e-9, atol=0)
    assert w.gamma_e_threshold == pytest.approx(g_ref)
    assert_allclose(w.mu_open_loop, 0.73169, atol=1e-5, rtol=0)
    assert 0 <= w.mu_open_loop_gap < 1e-5  # the certificate reaches it just above the truth
    assert_allclose(w.mu_open_loop_gap, w.mu_open_loop_certified - ref, rtol=1e-7, atol=1e-15)
    assert d.feasible[0] == w.feasible_lo == d.mu_open_loop  # margin 0: the threshold
    # the certificate at mu_open_loop_certified holds over the whole gamma_e interval
    (p,) = certify_mu(spec.plant, spec.channel, w.mu_open_loop_certified, spec.design)
    assert p.certificate.J_e_lower >= ss.trace_P_open_loop * (1 - 1e-12)
    # the truth is tight: a little below it some gamma_e in the interval sees J_e < tr P_OP
    Jes = dense(ss, 0.2, 0.6, ref - 1e-4, lyap_Je, points=w.points)
    assert Jes.min() < ss.trace_P_open_loop and dense(
        ss, 0.2, 0.6, ref, lyap_Je, points=w.points).min() >= ss.trace_P_open_loop * (1 - 1e-9)


def test_robust_feasible_lower_end_with_margin_random_plant():
    rng = np.random.default_rng(8)
    for _ in range(40):
        plant = random_stable_plant(rng, 2)
        try:
            d = design_mu(plant, ChannelSpec(0.1, 0.5, [0.2, 0.5]),
                          DesignSpec(legit_budget=0.99, eaves_margin=0.02))
        except InfeasibleDesignError:
            continue
        break
    else:
        pytest.fail("no feasible random plant")
    ss = steady_state(plant)
    w = d.worst_case
    tr = ss.trace_P_open_loop
    ref_lo, _ = dense_threshold(ss, 0.2, 0.5, 1.02 * tr, w.points)
    ref_op, _ = dense_threshold(ss, 0.2, 0.5, tr, w.points)
    assert_allclose([w.feasible_lo, w.mu_open_loop], [max(ref_lo, 0), max(ref_op, 0)],
                    rtol=1e-8, atol=1e-12)
    assert d.feasible[0] == w.feasible_lo  # the design's lower end is the true one
    assert 0 <= w.feasible_lo_gap < 1e-5  # and the certificate proves it just above
    assert_allclose(w.feasible_lo_gap, w.feasible_lo_certified - w.feasible_lo, rtol=1e-9,
                    atol=1e-15)
    assert w.feasible_lo > w.mu_open_loop  # the margin asks for more noise
