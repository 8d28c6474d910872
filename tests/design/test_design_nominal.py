"""Nominal design of mu: optimum vs brute force, binding constraints, errors, grid design.

The brute-force reference evaluates J and J_e on fine grids of mu with
``scipy.linalg.solve_discrete_lyapunov`` on the fixed points of docs/theory.md
§2 (independent of design/), and keeps the best feasible point.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from eavesguard.design import design_mu, design_mu_grid
from eavesguard.models.base.errors import InfeasibleDesignError
from eavesguard.models.expectations.steady import steady_state
from eavesguard.models.system.channels import ChannelSpec
from eavesguard.models.system.plant import PlantSpec
from eavesguard.models.system.spec import DesignSpec
from eavesguard.reports.cli.output import to_jsonable

from conftest import random_stable_plant
from reference import scipy_traces

lyap_traces = scipy_traces  # J, J_e by scipy, one solve per mu (tests/reference.py)


def brute_force(ss, gamma_bar, gamma_e, design, lo=0.0, hi=1 - 1e-9):
    """Best feasible mu on a 2e-5 grid, refined on a 1e-6 grid around it."""
    tr = ss.trace_P_open_loop

    def best(mus):
        J, Je = lyap_traces(ss, gamma_bar, gamma_e, mus)
        ok = (J <= design.legit_budget * tr) & (Je >= (1 + design.eaves_margin) * tr)
        f = Je - J if design.objective == "difference" else (Je - J) / J
        f = np.where(ok, f, -np.inf)
        return mus[int(np.argmax(f))], float(np.max(f))

    # coarse grid over [lo, hi] (constraints: J_e affine, J increasing -> an interval)
    coarse = np.linspace(lo, hi, 1001)
    m0, _ = best(coarse)
    step = coarse[1] - coarse[0]
    fine = np.linspace(max(lo, m0 - 2 * step), min(hi, m0 + 2 * step), 801)
    return best(fine)


PAPER_CASES = [  # (gamma_e, objective, budget): the paper plant, gamma_bar = 0.5
    (0.7, "difference", 0.9), (0.5, "difference", 0.9), (0.3, "difference", 0.9),
    (0.7, "relative", 1.0), (0.5, "relative", 0.9), (0.3, "relative", 1.0),
]


@pytest.mark.slow
@pytest.mark.parametrize("gamma_e, objective, budget", PAPER_CASES)
def test_paper_plant_optimum_equals_brute_force(paper_plant, paper_ss, gamma_e, objective,
                                                budget):
    design = DesignSpec(legit_budget=budget, objective=objective)
    d = design_mu(paper_plant, ChannelSpec(0.2, 0.5, gamma_e), design)
    mu_ref, f_ref = brute_force(paper_ss, 0.5, gamma_e, design)
    assert abs(d.mu - mu_ref) < 1e-4
    assert d.objective >= f_ref - 1e-12  # no grid point does better
    J, Je = lyap_traces(paper_ss, 0.5, gamma_e, [d.mu])
    assert_allclose([d.J, d.J_e], [J[0], Je[0]], rtol=1e-10, atol=0)
    assert d.verification["passed"]


@pytest.mark.slow
def test_random_plants_optimum_equals_brute_force():
    rng = np.random.default_rng(2024)
    done = 0
    while done < 4:
        plant = random_stable_plant(rng, int(rng.integers(2, 5)))
        ss = steady_state(plant)
        gb, ge = rng.uniform(0.2, 0.8, 2)
        design = DesignSpec(legit_budget=float(rng.uniform(0.8, 1.0)),
                            objective=("difference", "relative")[done % 2])
        try:
            d = design_mu(plant, ChannelSpec(0.1, gb, ge), design)
        except InfeasibleDesignError:
            continue  # the brute force must agree that nothing is feasible
        mu_ref, f_ref = brute_force(ss, gb, ge, design, lo=d.feasible[0] - 1e-3,
                                    hi=min(d.feasible[1] + 1e-3, 1 - 1e-9))
        assert abs(d.mu - mu_ref) < 1e-4
        assert d.objective >= f_ref - 1e-10 * abs(f_ref)
        done += 1


def test_infeasible_random_case_has_no_feasible_grid_point():
    # a budget below J(0): the brute force finds no feasible mu either
    rng = np.random.default_rng(7)
    plant = random_stable_plant(rng, 3)
    ss = steady_state(plant)
    J, Je = lyap_traces(ss, 0.6, 0.4, np.linspace(0, 1 - 1e-9, 201))
    budget = 0.98 * J[0] / ss.trace_P_open_loop
    with pytest.raises(InfeasibleDesignError, match=r"legit_budget .* is below J\(0\)/tr P_OP"):
        design_mu(plant, ChannelSpec(0.1, 0.6, 0.4), DesignSpec(legit_budget=budget))
    assert not np.any(J <= budget * ss.trace_P_open_loop)


def test_certificate_matches_the_analytic_values(paper_plant, paper_spec):
    d = design_mu(paper_plant, paper_spec.channel, paper_spec.design)
    c = d.certificate
    assert c.valid and d.status == "optimal" and d.solver == "CLARABEL"
    assert_allclose(c.J_upper, d.J, rtol=1e-8, atol=0)
    assert_allclose(c.J_e_lower, d.J_e, rtol=1e-8, atol=0)
    assert c.J_upper >= d.J * (1 - 1e-12) and c.J_e_lower <= d.J_e * (1 + 1e-12)
    assert min(c.min_eig_X) > -1e-9  # balanced slack, relative to P_OP (design.balance)
    assert d.worst_case is None and not d.robust
    text = json.dumps(to_jsonable(d.to_dict()), allow_nan=False)
    assert '"J_upper"' in text


# Constructed binding cases, paper plant, gamma_bar = 0.5 (checked independently below):
# gamma_e = 0.3, difference: J_e rises faster than J up to the budget -> budget;
# gamma_e = 0.7, difference: J rises faster than J_e from mu_OP on -> confidentiality;
# gamma_e = 0.5, difference: the slopes cross inside -> interior.
@pytest.mark.parametrize("gamma_e, binding", [(0.3, "budget"), (0.7, "confidentiality"),
                                              (0.5, "none")])
def test_binding_constraint_is_reported(paper_plant, paper_ss, gamma_e, binding):
    d = design_mu(paper_plant, ChannelSpec(0.2, 0.5, gamma_e), DesignSpec(legit_budget=0.9))
    assert d.binding == binding
    tr = paper_ss.trace_P_open_loop
    J, Je = lyap_traces(paper_ss, 0.5, gamma_e, [d.mu - 1e-5, d.mu, d.mu + 1e-5])
    f = Je - J
    if binding == "budget":
        assert_allclose(J[1], 0.9 * tr, rtol=1e-9, atol=0)
        assert f[1] > f[0]  # still increasing where the budget stops it
    elif binding == "confidentiality":
        assert_allclose(Je[1], tr, rtol=1e-9, atol=0)
        assert f[2] < f[1]  # already decreasing at mu_OP
    else:
        assert J[1] < 0.9 * tr * (1 - 1e-3) and Je[1] > tr * (1 + 1e-3)
        assert f[1] >= f[0] and f[1] >= f[2]  # a local (hence the) maximum
    assert d.binding_plant == (None if binding == "none" else "paper")


def test_budget_one_binds_at_the_strict_upper_end(paper_plant):
    d = design_mu(paper_plant, ChannelSpec(0.2, 0.5, 0.3), DesignSpec(legit_budget=1.0))
    assert d.binding == "budget" and d.mu == pytest.approx(1 - 1e-9, abs=1e-12)
    assert any("strict mu < 1" in n for n in d.notes)


def test_infeasible_messages(paper_plant, paper_ss):
    ch = ChannelSpec(0.2, 0.5, 0.3)
    with pytest.raises(InfeasibleDesignError,
                       match=r"legit_budget 0.3 is below J\(0\)/tr P_OP = 0.51.*raise the budget"):
        design_mu(paper_plant, ch, DesignSpec(legit_budget=0.3))
    with pytest.raises(InfeasibleDesignError,
                       match=r"legit_budget 0.6 is below J\(mu_open_loop\)/tr P_OP = 0.812.*"
                             r"lower eaves_margin or raise the budget"):
        design_mu(paper_plant, ch, DesignSpec(legit_budget=0.6))
    # with a margin: mu_lo from the affine J_e, then J(mu_lo), both by scipy
    J, Je = lyap_traces(paper_ss, 0.5, 0.3, [0.0, 1.0])
    tr = paper_ss.trace_P_open_loop
    mu_lo = (1.15 * tr - Je[0]) / (Je[1] - Je[0])
    r = lyap_traces(paper_ss, 0.5, 0.3, [mu_lo])[0][0] / tr
    with pytest.raises(InfeasibleDesignError,
                       match=rf"legit_budget 0.8 is below J\(mu_lo\)/tr P_OP = {r:.6g} .*"
                             rf"mu_lo = {mu_lo:.6g} "):
        design_mu(paper_plant, ch, DesignSpec(legit_budget=0.8, eaves_margin=0.15))
    with pytest.raises(InfeasibleDesignError,
                       match=r"eaves_margin 0.5 cannot be met .* J_e/tr P_OP = 1.22.*"
                             r"lower eaves_margin to at most 0.22"):
        design_mu(paper_plant, ch, DesignSpec(eaves_margin=0.5))


@pytest.mark.slow
def test_relative_objective_is_pseudo_concave_on_random_plants():
    # design/mu/outer.py: sign of d/dmu (J_e / J) changes at most once (from + to -)
    rng = np.random.default_rng(3)
    for _ in range(5):
        ss = steady_state(random_stable_plant(rng, 3))
        gb, ge = rng.uniform(0.05, 0.95, 2)
        mus = np.linspace(0, 1 - 1e-6, 400)
        J, Je = lyap_traces(ss, gb, ge, mus)
        s = np.sign(np.diff(Je / J))
        s = s[s != 0]
        assert np.count_nonzero(np.diff(s)) <= 1
        if s.size and np.any(np.diff(s)):
            assert s[0] > 0


@pytest.mark.slow
def test_jordan_block_plant_uses_the_fallback_and_matches_brute_force():
    plant = PlantSpec(A=[[0.7, 1.0], [0.0, 0.7]], C=np.eye(2), Q=0.01, R=0.01, name="jordan")
    ss = steady_state(plant)
    design = DesignSpec(legit_budget=0.95)
    d = design_mu(plant, ChannelSpec(0.2, 0.4, 0.4), design)
    mu_ref, _ = brute_force(ss, 0.4, 0.4, design)
    assert abs(d.mu - mu_ref) < 1e-4 and d.certificate.valid


@pytest.mark.slow
def test_matched_noise_design(paper_plant):
    ss = steady_state(paper_plant, "matched")
    design = DesignSpec(legit_budget=0.95)
    d = design_mu(paper_plant, ChannelSpec(0.2, 0.5, 0.3), design, noise="matched")
    mu_ref, _ = brute_force(ss, 0.5, 0.3, design)
    assert d.noise == "matched" and abs(d.mu - mu_ref) < 1e-4


def test_grid_design_equals_design_mu_cell_by_cell(paper_plant):
    gb = np.array([0.3, 0.5, 0.7])
    ge = np.array([0.1, 0.3, 0.5, 0.7])
    for objective in ("difference", "relative"):
        design = DesignSpec(legit_budget=0.9, objective=objective)
        g = design_mu_grid(paper_plant, gamma_bar=gb, gamma_e=ge, design=design)
        assert g.mu.shape == (3, 4) and g.binding.shape == (3, 4)
        for i, j in [(0, 0), (1, 1), (1, 2), (2, 3), (0, 3)]:
            try:
                d = design_mu(paper_plant, ChannelSpec(0.05, gb[i], ge[j]), design)
            except InfeasibleDesignError:
                assert np.isnan(g.mu[i, j]) and g.binding[i, j] == "infeasible"
                continue
            assert abs(g.mu[i, j] - d.mu) < 1e-6
            assert g.binding[i, j] == d.binding
            assert_allclose([g.J[i, j], g.J_e[i, j]], [d.J, d.J_e], rtol=1e-9, atol=0)
            assert_allclose(g.mu_open_loop[i, j], d.mu_open_loop, rtol=1e-9, atol=1e-12)


def test_grid_design_marks_infeasible_cells(paper_plant):
    g = design_mu_grid(paper_plant, gamma_bar=[0.5, 0.9], gamma_e=[0.3],
                       design=DesignSpec(legit_budget=0.6))
    # budget 0.6 < J(mu_OP)/tr P_OP at gamma_bar = 0.5 (see test_infeasible_messages)
    assert g.binding[0, 0] == "infeasible" and np.isnan(g.mu[0, 0]) and np.isnan(g.J[0, 0])
    assert np.isfinite(g.mu_open_loop[0, 0])


def test_detector_without_target_designs_no_threshold(paper_plant):
    from eavesguard.models.system.spec import DetectorSpec

    d = design_mu(paper_plant, ChannelSpec(0.2, 0.5, 0.3), detector=DetectorSpec())
    assert d.threshold is None
    assert d.notes == ("detector threshold not designed: [detector] gives neither pfa (a "
                       "false-alarm target) nor h (a fixed threshold)",)


# ---- the LMI-driven outer search (design_mu(..., outer="lmi")) ----------------------------

@pytest.mark.slow
@pytest.mark.parametrize("gamma_e, objective", [(0.7, "difference"), (0.5, "difference"),
                                                (0.3, "difference"), (0.3, "relative")])
def test_lmi_outer_search_agrees_with_analytic_and_brute_force(paper_plant, paper_ss, gamma_e,
                                                               objective):
    design = DesignSpec(legit_budget=0.9, objective=objective)
    ch = ChannelSpec(0.2, 0.5, gamma_e)
    a = design_mu(paper_plant, ch, design)
    d = design_mu(paper_plant, ch, design, outer="lmi")
    mu_ref, f_ref = brute_force(paper_ss, 0.5, gamma_e, design)
    assert d.outer == "lmi" and a.outer == "analytic"
    assert abs(d.mu - a.mu) < 1e-6 and abs(d.mu - mu_ref) < 1e-4
    assert d.binding == a.binding
    assert_allclose(d.feasible, a.feasible, rtol=0, atol=1e-6)
    assert_allclose(d.mu_open_loop, a.mu_open_loop, rtol=0, atol=1e-6)
    assert d.objective >= f_ref - 1e-9 * abs(f_ref)
    assert d.certificate.valid and d.verification["passed"]
    c = d.lmi_counts  # every outer step re-solved, never recompiled
    assert c["outer_compilations"] == 0
    assert c["outer_solves"] <= 2 * c["outer_evaluations"]
    assert c["solves"] > c["compilations"]
    assert any("LMI outer search" in n for n in d.notes)


@pytest.mark.slow
def test_lmi_outer_search_random_plant_and_counts_one_compilation_per_problem():
    from eavesguard.design.lmi import problems as lmi_mod

    rng = np.random.default_rng(41)
    while True:
        plant = random_stable_plant(rng, 3)
        design = DesignSpec(legit_budget=0.97)
        try:
            a = design_mu(plant, ChannelSpec(0.1, 0.45, 0.35), design)
        except InfeasibleDesignError:
            continue
        if a.binding == "none":  # an interior optimum: the outer search really iterates
            break
    ss = steady_state(plant)
    lmi_mod._LOCAL.cache.clear()  # nothing compiled for this plant yet
    d = design_mu(plant, ChannelSpec(0.1, 0.45, 0.35), design, outer="lmi")
    mu_ref, _ = brute_force(ss, 0.45, 0.35, design)
    assert abs(d.mu - a.mu) < 1e-6 and abs(d.mu - mu_ref) < 1e-4 and d.binding == "none"
    c = d.lmi_counts
    # three problems (X LMI, Y LMI, joint (Y, mu) SDP), each compiled exactly once
    assert c["compilations"] == 3 and c["outer_compilations"] == 0
    assert c["outer_evaluations"] >= 3 and c["outer_solves"] >= c["outer_evaluations"]
    assert c["solves"] >= c["outer_solves"] + 3
    d2 = design_mu(plant, ChannelSpec(0.1, 0.5, 0.3), design, outer="lmi")  # same plant again
    assert d2.lmi_counts["compilations"] == 0 and d2.lmi_counts["solves"] > 0


def test_lmi_outer_search_budget_one_and_multiplant_min(paper_plant):
    d = design_mu(paper_plant, ChannelSpec(0.2, 0.5, 0.3), DesignSpec(legit_budget=1.0),
                  outer="lmi")
    assert d.binding == "budget" and abs(d.mu - (1 - 1e-9)) < 1e-6
    slow = PlantSpec(A=[[0.9, 0.0], [0.1, 0.8]], C=np.eye(2), Q=0.01, R=0.01, name="slow")
    design = DesignSpec(legit_budget=0.99)
    a = design_mu([paper_plant, slow], ChannelSpec(0.2, 0.5, 0.4), design)
    m = design_mu([paper_plant, slow], ChannelSpec(0.2, 0.5, 0.4), design, outer="lmi")
    assert abs(m.mu - a.mu) < 1e-6 and m.binding == a.binding


def test_lmi_outer_search_refuses_what_it_does_not_cover(paper_plant):
    from eavesguard.models.base.errors import SpecError

    with pytest.raises(SpecError, match=r"outer='lmi' is the nominal search .* got an interval "
                                        r"channel .* use outer='analytic'"):
        design_mu(paper_plant, ChannelSpec(0.2, [0.4, 0.6], 0.3), outer="lmi")
    with pytest.raises(SpecError, match=r"outer='lmi' needs a unimodal objective.*'relative' "
                                        r"with aggregate 'sum'"):
        design_mu([paper_plant, PlantSpec(A=[[0.8]], C=[[1.0]], Q=0.01, R=0.01, name="s")],
                  ChannelSpec(0.2, 0.5, 0.3),
                  DesignSpec(objective="relative", aggregate="sum"), outer="lmi")
    with pytest.raises(SpecError, match=r"outer must be one of 'analytic', 'lmi'; got 'golden'"):
        design_mu(paper_plant, ChannelSpec(0.2, 0.5, 0.3), outer="golden")


def test_secant_bracket_and_convex_level_bracket_closed_forms():
    from eavesguard.design.mu.outer import convex_level_bracket, secant_bracket

    # F(mu) = -(mu - r)^4 / 4 - (mu - r)^2 / 2: F' = -(mu - r)^3 - (mu - r), root r
    for r in (0.1234567, 0.5, 0.987654):
        mu, bind, _, evals = secant_bracket(lambda m, r=r: -(m - r) ** 3 - (m - r), 0.0, 1.0,
                                            tol=1e-8)
        assert abs(mu - r) <= 5e-9 and bind == "none" and evals < 40
    assert secant_bracket(lambda m: 1.0 - m, 0.0, 0.5)[1] == "budget"
    assert secant_bracket(lambda m: -1.0, 0.0, 0.5)[:2] == (0.0, "confidentiality")
    # exp(3 x) <= e^1.5 for x <= 0.5 exactly
    x, _ = convex_level_bracket(lambda v: (np.exp(3 * v), 3 * np.exp(3 * v)), 0.0, 1.0,
                                np.exp(1.5), tol=1e-9)
    assert 0.5 - 1e-9 <= x <= 0.5 + 1e-15
