"""Design of mu on Gilbert-Elliott channels with coupled-Lyapunov LMIs (docs/theory.md §10.4):
brute force over mu with the exact expectations, vertex certificates on dense grids."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from eavesguard.design.lmi.coupled import (
    MarkovEavesLowerLMI,
    MarkovLegitUpperLMI,
    check_markov_bound,
)
from eavesguard.design.mu.design import design_mu
from eavesguard.models.base.errors import InfeasibleDesignError
from eavesguard.models.expectations.coupled import (
    markov_eaves_error_trace,
    markov_legit_error_trace,
)
from eavesguard.models.system.channels import ChannelSpec
from eavesguard.models.system.gilbert_elliott import GilbertElliott
from eavesguard.models.system.plant import PlantSpec
from eavesguard.models.system.spec import DesignSpec

from conftest import run_cli

USER = {"model": "gilbert-elliott", "loss": [0.375, 1.0], "p_gb": 0.05, "p_bg": 0.2}
EAVES = {"model": "gilbert-elliott", "loss": [0.1, 0.9], "p_gb": 0.1, "p_bg": 0.3}
PRE = {"model": "gilbert-elliott", "loss": [0.05, 0.8], "p_gb": 0.05, "p_bg": 0.2}


def brute_force(ss_list, channel, design, points=10_000):
    """argmax over a 10^4-point grid of mu of the exact objective, inside the constraints."""
    user, eav = channel.user_chains()[1], channel.eaves_chain()
    mus = np.linspace(0, 1 - 1e-9, points)
    best = (-np.inf, None)
    J = [markov_legit_error_trace(ss, user, mus) for ss in ss_list]
    Je = [markov_eaves_error_trace(ss, eav, mus) for ss in ss_list]
    ok = np.ones(points, dtype=bool)
    vals = []
    for ss, j, je in zip(ss_list, J, Je, strict=True):
        tr = ss.trace_P_open_loop
        ok &= (j <= design.legit_budget * tr) & (je >= (1 + design.eaves_margin) * tr)
        vals.append(je - j if design.objective == "difference" else (je - j) / j)
    agg = np.min(vals, axis=0) if design.aggregate == "min" else np.sum(vals, axis=0)
    agg = np.where(ok, agg, -np.inf)
    k = int(np.argmax(agg))
    best = (agg[k], mus[k])
    return best, mus[1] - mus[0]


@pytest.mark.parametrize("objective, budget", [("difference", 0.9), ("relative", 1.0),
                                               ("difference", 1.0)])
def test_design_equals_brute_force_with_exact_expectations(paper_plant, paper_ss, objective,
                                                           budget):
    channel = ChannelSpec(PRE, USER, EAVES)
    design = DesignSpec(legit_budget=budget, objective=objective)
    d = design_mu(paper_plant, channel, design)
    (value, mu), step = brute_force([paper_ss], channel, design)
    assert d.value >= value - 1e-12  # never worse than the grid
    assert abs(d.mu - mu) <= step
    p = d.plants[0]
    assert p.J_upper == pytest.approx(p.J, rel=1e-7) and p.J_e_lower == pytest.approx(p.J_e,
                                                                                      rel=1e-7)
    assert p.J <= budget * p.trace_P_open_loop * (1 + 1e-9)
    assert p.legit.min_slack > -1e-8 and p.eaves.min_slack > -1e-8


def test_two_plants_worst_case_equals_brute_force(paper_plant, paper_ss):
    from eavesguard.models.expectations.steady import steady_state
    other = PlantSpec(A=[[0.8, 0.2], [-0.2, 0.7]], C=[[1.0, 0.0]], Q=0.02, R=0.05, name="other")
    channel = ChannelSpec(PRE, USER, EAVES)
    design = DesignSpec(legit_budget=1.0, objective="relative", aggregate="min")
    d = design_mu([paper_plant, other], channel, design, noise="matched")
    (value, mu), step = brute_force([steady_state(paper_plant, "matched"),
                                     steady_state(other, "matched")], channel, design)
    assert d.value >= value - 1e-12 and abs(d.mu - mu) <= step


def _grid_chains(box, points):
    axes = [np.linspace(*(getattr(box, k).lo, getattr(box, k).hi), points)
            if hasattr(getattr(box, k), "lo") else [getattr(box, k)]
            for k in ("loss_good", "loss_bad", "p_gb", "p_bg")]
    return [GilbertElliott(*v) for v in itertools.product(*axes)]


@pytest.mark.slow
def test_vertex_certificates_hold_on_a_dense_grid_of_the_intervals(paper_ss):
    user = GilbertElliott([0.3, 0.45], 1.0, [0.02, 0.1], [0.1, 0.4])
    eav = GilbertElliott(0.1, [0.7, 0.95], [0.05, 0.2], [0.2, 0.5])
    mu = 0.8
    legit = MarkovLegitUpperLMI(paper_ss, user).solve(mu)
    eaves = MarkovEavesLowerLMI(paper_ss, eav).solve(mu)
    assert len(user.vertices()) == 8 and len(eav.vertices()) == 8
    for chain in _grid_chains(user, 7):
        slack, _ = check_markov_bound(legit.Z, paper_ss, chain, mu, kind="legit upper")
        assert slack > -1e-8  # the LMI holds at every grid point, not only the vertices
        assert markov_legit_error_trace(paper_ss, chain, mu) <= legit.bound * (1 + 1e-9)
    for chain in _grid_chains(eav, 7):
        slack, _ = check_markov_bound(eaves.Z, paper_ss, chain, mu, kind="eaves lower")
        assert slack > -1e-8
        assert markov_eaves_error_trace(paper_ss, chain, mu) >= eaves.bound * (1 - 1e-9)
    # a certificate of the nominal chain alone fails somewhere in the box: the vertices matter
    nominal = MarkovLegitUpperLMI(paper_ss, user.nominal()).solve(mu)
    worst = min(check_markov_bound(nominal.Z, paper_ss, c, mu, kind="legit upper")[0]
                for c in user.vertices())
    assert worst < -1e-4


@pytest.mark.slow
def test_robust_design_meets_the_constraints_over_the_box(paper_plant, paper_ss):
    user = {**USER, "loss": [[0.3, 0.45], 1.0], "p_bg": [0.15, 0.25]}
    eav = {**EAVES, "loss": [0.1, [0.85, 0.95]]}
    channel = ChannelSpec(PRE, user, eav)
    d = design_mu(paper_plant, channel, DesignSpec(legit_budget=0.95))
    p = d.plants[0]
    tr = paper_ss.trace_P_open_loop
    assert d.robust and p.J_upper <= 0.95 * tr * (1 + 1e-7) and p.J_e_lower >= tr * (1 - 1e-7)
    dense_j = max(markov_legit_error_trace(paper_ss, c, d.mu)
                  for c in _grid_chains(channel.user_chains()[1], 5))
    dense_e = min(markov_eaves_error_trace(paper_ss, c, d.mu)
                  for c in _grid_chains(channel.eaves_chain(), 5))
    assert dense_j <= p.J_upper * (1 + 1e-9) and dense_e >= p.J_e_lower * (1 - 1e-9)


def test_infeasible_budget_says_which_constraint(paper_plant):
    with pytest.raises(InfeasibleDesignError, match=r"legit_budget 0.5 is below J\(0\)/tr P_OP"):
        design_mu(paper_plant, ChannelSpec(PRE, USER, EAVES), DesignSpec(legit_budget=0.5))


@pytest.mark.slow
def test_design_command_on_the_bursty_example(capsys):
    import json
    code, out, _ = run_cli(capsys, "design", "examples/bursty.toml", "--json", "--no-threshold")
    assert code == 0
    res = json.loads(out)
    assert res["method"] == "coupled-lyapunov" and 0.72 < res["mu"] < 0.9
    assert res["plants"][0]["J_upper"] <= 0.9 * res["plants"][0]["trace_P_open_loop"] * (1 + 1e-7)
