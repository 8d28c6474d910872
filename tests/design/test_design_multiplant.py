"""Several plants sharing one mu: optimality vs brute force, per-plant constraints, errors.

Reference: a brute-force search over a fine grid of mu with
``scipy.linalg.solve_discrete_lyapunov`` for every plant (each with its own
steady-state Kalman filter), keeping the best mu that meets every plant's
constraints.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from eavesguard.design import design_mu
from eavesguard.models.base.errors import InfeasibleDesignError
from eavesguard.models.expectations.steady import steady_state
from eavesguard.models.system.channels import ChannelSpec
from eavesguard.models.system.spec import DesignSpec, load_spec

from reference import scipy_traces

DATA = Path(__file__).resolve().parents[2] / "examples"


traces = scipy_traces  # J, J_e by scipy, one solve per mu (tests/reference.py)


def brute_force(states, gamma_bar, gamma_e, design, lo, hi, points):
    mus = np.linspace(lo, hi, points)
    total = np.zeros(points) if design.aggregate == "sum" else np.full(points, np.inf)
    ok = np.ones(points, dtype=bool)
    for ss in states:
        tr = ss.trace_P_open_loop
        J, Je = traces(ss, gamma_bar, gamma_e, mus)
        ok &= (J <= design.legit_budget * tr) & (Je >= (1 + design.eaves_margin) * tr)
        f = Je - J if design.objective == "difference" else (Je - J) / J
        total = total + f if design.aggregate == "sum" else np.minimum(total, f)
    total = np.where(ok, total, -np.inf)
    i = int(np.argmax(total))
    return mus[i], float(total[i])


@pytest.fixture(scope="module")
def spec():
    return load_spec(DATA / "multiplant.toml")


@pytest.mark.slow
@pytest.mark.parametrize("objective, aggregate, budget", [
    # budget binds; interior optimum of the worst plant; budget 1 binds at mu = 1 - 1e-9;
    # interior (pseudo-concave min); interior of the possibly multimodal relative sum
    ("difference", "min", 0.95), ("difference", "min", 1.0), ("difference", "sum", 1.0),
    ("relative", "min", 1.0), ("relative", "sum", 1.0)])
def test_shared_mu_is_optimal_against_brute_force(spec, objective, aggregate, budget):
    design = DesignSpec(legit_budget=budget, objective=objective, aggregate=aggregate)
    d = design_mu(spec.plants, spec.channel, design)
    states = [steady_state(p) for p in spec.plants]
    # coarse over [0, 1), then fine around the coarse optimum
    m0, _ = brute_force(states, 0.5, 0.4, design, 0.0, 1 - 1e-9, 401)
    mu_ref, f_ref = brute_force(states, 0.5, 0.4, design, max(0.0, m0 - 5e-3),
                                min(1 - 1e-9, m0 + 5e-3), 501)
    assert abs(d.mu - mu_ref) < 1e-4
    assert d.objective >= f_ref - 1e-10 * abs(f_ref)
    assert len(d.plants) == 3 and [p.name for p in d.plants] == ["paper", "slow", "scalar-like"]
    for p, ss in zip(d.plants, states, strict=True):  # every plant's constraints hold
        J, Je = traces(ss, 0.5, 0.4, [d.mu])
        tr = ss.trace_P_open_loop
        assert J[0] <= budget * tr * (1 + 1e-9) and Je[0] >= tr * (1 - 1e-9)
        assert p.certificate.valid
        assert p.J == pytest.approx(J[0], rel=1e-10)


def test_binding_plant_and_critical_plant(spec):
    d = design_mu(spec.plants, spec.channel, spec.design)
    assert d.binding == "budget" and d.binding_plant == "scalar-like"
    p = {x.name: x for x in d.plants}
    assert p["scalar-like"].J / p["scalar-like"].trace_P_open_loop == pytest.approx(0.95,
                                                                                   rel=1e-9)
    assert d.critical_plant == min(d.plants, key=lambda x: x.objective).name
    assert d.mu_open_loop == max(x.mu_open_loop for x in d.plants)


def test_incompatible_plants_raise_naming_both(spec):
    # the budget of 'scalar-like' ends below the confidentiality threshold of 'paper'
    with pytest.raises(InfeasibleDesignError,
                       match=r"legit_budget 0.9 is below J\(mu_open_loop\)/tr P_OP = .* for "
                             r"plant 'scalar-like'.* of plant 'paper'"):
        design_mu(spec.plants, spec.channel, DesignSpec(legit_budget=0.9))


def test_robust_multiplant_certificates(spec):
    ch = ChannelSpec(0.2, [0.45, 0.55], [0.35, 0.45])
    d = design_mu(spec.plants, ch, DesignSpec(legit_budget=0.97))
    for p, plant in zip(d.plants, spec.plants, strict=True):
        ss = steady_state(plant)
        tr = ss.trace_P_open_loop
        Js = [traces(ss, g, 0.4, [d.mu])[0][0] for g in np.linspace(0.45, 0.55, 21)]
        Jes = [traces(ss, 0.5, g, [d.mu])[1][0] for g in np.linspace(0.35, 0.45, 21)]
        assert p.certificate.J_upper >= max(Js) * (1 - 1e-9)
        assert p.certificate.J_e_lower <= min(Jes) * (1 + 1e-9)
        assert max(Js) <= 0.97 * tr * (1 + 1e-9) and min(Jes) >= tr * (1 - 1e-9)
        assert p.worst_case is not None and p.worst_case.confidentiality_met


def test_robust_multiplant_thresholds_are_the_largest_over_plants(spec):
    ch = ChannelSpec(0.2, [0.45, 0.55], [0.35, 0.45])
    d = design_mu(spec.plants, ch, DesignSpec(legit_budget=0.97))
    truths = []
    for plant in spec.plants:  # independent: Theorem 1 at 201 gamma_e per plant, by scipy
        ss = steady_state(plant)
        tr = ss.trace_P_open_loop
        ge = np.linspace(0.35, 0.45, d.worst_case.points)
        J0 = np.array([traces(ss, 0.5, g, [0.0])[1][0] for g in ge])
        J1 = np.array([traces(ss, 0.5, g, [1.0])[1][0] for g in ge])
        truths.append(float(np.max((tr - J0) / (J1 - J0))))
    w = d.worst_case
    assert w.mu_open_loop == pytest.approx(max(truths), rel=1e-8)
    assert [p.worst_case.mu_open_loop for p in d.plants] == pytest.approx(truths, rel=1e-8)
    assert d.mu_open_loop == w.mu_open_loop  # the design uses the true threshold
    assert w.mu_open_loop_certified >= w.mu_open_loop
    assert w.mu_open_loop_gap == pytest.approx(w.mu_open_loop_certified - max(truths), rel=1e-6,
                                               abs=1e-12)


@pytest.mark.parametrize("objective, aggregate, plants, grid", [
    ("relative", "sum", 3, True), ("relative", "min", 3, False), ("difference", "sum", 3, False),
    ("relative", "sum", 1, False)])
def test_method_says_when_the_dense_grid_fallback_is_used(spec, objective, aggregate, plants,
                                                         grid):
    design = DesignSpec(legit_budget=1.0, objective=objective, aggregate=aggregate)
    d = design_mu(spec.plants[:plants], spec.channel, design)
    if grid:
        assert d.method.startswith("dense grid of 2049 mu values, then bisection in the best "
                                   "bracket (objective 'relative' summed over 3 plants")
    else:
        assert d.method.startswith("bisection on the slope sign (unimodal objective: "
                                   + ("pseudo-concave" if objective == "relative"
                                      else "concave") + "; no grid)")


def test_dense_grid_fallback_with_a_gamma_e_interval_uses_the_true_worst_case(spec):
    ch = ChannelSpec(0.2, 0.5, [0.38, 0.42])
    design = DesignSpec(legit_budget=1.0, objective="relative", aggregate="sum")
    d = design_mu(spec.plants[:2], ch, design)
    assert d.method.startswith("dense grid of 2049 mu values")
    assert "true worst case of J_e over the gamma_e interval" in d.method
    assert d.verification["points"] == 1025 and d.verification["passed"]
