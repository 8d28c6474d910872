"""Designs against a scheme-aware eavesdropper (docs/theory.md §5.4, §5.5).

The certified design is checked against a brute force over every decoy count
``K`` with independent references: ``J`` by a Kronecker solve of Lemma 2's fixed
point (tests/reference.py), the labelled floor by a Kronecker solve of
``V = (1 - p) A V A' + p (P_OP - P_bar)`` (docs/theory.md §5.3).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from eavesguard.design.against.certified import MAX_DECOYS, certified_search, floor_worst
from eavesguard.design.against.design import design_certified, design_mmse
from eavesguard.models.base.errors import InfeasibleDesignError, SpecError
from eavesguard.models.eavesdroppers.labelled import labelled_floor
from eavesguard.models.expectations.coupled import markov_legit_covariances
from eavesguard.models.expectations.steady import steady_state
from eavesguard.models.system.channels import ChannelSpec
from eavesguard.models.system.gilbert_elliott import GilbertElliott
from eavesguard.models.system.interval import Interval
from eavesguard.models.system.plant import PlantSpec
from eavesguard.models.system.spec import DesignSpec, load_spec

from conftest import run_cli
from reference import kron_lyapunov, ref_J


def ref_floor(ss, K, gamma_e):
    """``L_lab = tr P_OP - tr V / (K + 1)`` by a Kronecker solve (docs/theory.md §5.3)."""
    p = (1.0 - gamma_e) / (K + 1.0)
    V = kron_lyapunov(np.sqrt(1.0 - p) * ss.plant.A, p * (ss.P_open_loop - ss.P_bar))
    return ss.trace_P_open_loop - float(np.trace(V)) / (K + 1.0)


def brute_force(states, J_of, floor_of, budget, objective="difference", how="min",
                share=None, k_top=200):
    """Every ``K`` up to ``k_top``: ``(best K, its objective)`` under budget and share bound."""
    best = (-np.inf, None)
    for K in range(1, k_top + 1):
        Js = np.array([J_of(i, K) for i in range(len(states))])
        trs = np.array([ss.trace_P_open_loop for ss in states])
        if np.any(Js > budget * trs):
            continue
        Ls = np.array([floor_of(i, K) for i in range(len(states))])
        if share is not None and np.max((trs - Ls) / (trs - Js)) > share:
            continue
        per = Ls - Js if objective == "difference" else Ls / Js
        v = per.min() if how == "min" else per.sum()
        if v > best[0]:
            best = (v, K)
    return best[1], best[0]


@pytest.mark.parametrize("objective", ["difference", "ratio"])
@pytest.mark.parametrize("budget, share", [(0.9, None), (0.95, None), (0.9, 0.3), (0.99, 0.15)])
def test_certified_is_the_brute_force_nominal(paper_ss, objective, budget, share):
    """Point channels: the search equals every K evaluated with the references."""
    ch = ChannelSpec(0.2, 0.5, 0.3)
    d = design_certified(paper_ss, ch, legit_budget=budget, objective=objective,
                         eaves_share=share)
    K, best = brute_force([paper_ss], lambda i, K: ref_J(paper_ss.plant.A, paper_ss.plant.Q,
                                                          paper_ss.P_bar, 0.5, K / (K + 1)),
                          lambda i, K: ref_floor(paper_ss, K, 0.3), budget, objective,
                          share=share)
    assert d.decoys == K and d.encoding == f"decoy:{K}" and d.certificate == "labelled"
    assert d.mu == pytest.approx(K / (K + 1), abs=1e-15)
    assert d.objective == pytest.approx(best, rel=1e-9, abs=1e-14)
    assert d.J <= budget * paper_ss.trace_P_open_loop
    if share is not None:
        assert d.eaves_share_bound <= share
    full = certified_search([paper_ss], gamma_bar=0.5, gamma_e=0.3, legit_budget=budget,
                            objective=objective, eaves_share=share, exhaustive=True)
    assert full.decoys == d.decoys and full.scanned >= d.plants[0]["decoys"]


def test_the_paper_example_numbers(paper_ss):
    """docs/theory.md §5.4: K = 2, floor 0.904 tr P_OP, J = 0.781 tr P_OP, gap 0.124."""
    spec = load_spec(None)
    d = design_certified(steady_state(spec.plant), spec.channel, legit_budget=0.9)
    tr = d.trace_P_open_loop
    assert (d.decoys, round(d.certified_eaves_error / tr, 3), round(d.J / tr, 3)) == \
        (2, 0.904, 0.781)
    assert round((d.certified_eaves_error - d.J) / tr, 3) == 0.124
    assert d.certified_eaves_error == pytest.approx(ref_floor(paper_ss, 2, 0.3), rel=1e-10)
    assert d.full_information_floor < d.certified_eaves_error  # L_K is the weaker floor
    assert d.eaves_share_bound == pytest.approx(
        (tr - d.certified_eaves_error) / (tr - d.J), rel=1e-12)


@pytest.mark.slow
def test_certified_interval_is_the_brute_force_over_a_dense_box():
    """Robust: K from the brute force over K x a dense grid of (gamma_bar, gamma_e)."""
    spec = load_spec("examples/robust.toml")
    ss = steady_state(spec.plant)
    gb = np.linspace(0.4, 0.6, 201)
    ge = np.linspace(0.2, 0.6, 401)
    A, Q, P = ss.plant.A, ss.plant.Q, ss.P_bar
    J_of = lambda i, K: max(ref_J(A, Q, P, g, K / (K + 1)) for g in gb)  # noqa: E731
    floor_of = lambda i, K: min(ref_floor(ss, K, g) for g in ge)  # noqa: E731
    d = design_certified(ss, spec.channel, legit_budget=0.9)
    K, best = brute_force([ss], J_of, floor_of, 0.9, k_top=12)
    assert d.decoys == K and d.gamma_bar_at == 0.6
    assert d.objective == pytest.approx(best, rel=1e-6)
    assert d.certified_eaves_error <= floor_of(0, K) + 1e-12  # the computed worst is lower


@pytest.mark.slow
@pytest.mark.parametrize("path, budget", [("examples/robust.toml", 0.9),
                                          ("examples/robust.toml", 0.85)])
def test_every_interval_design_meets_its_budget_on_the_whole_box(path, budget):
    """Dense grid of gamma_bar (2001 points): J <= budget everywhere, at the design's K."""
    spec = load_spec(path)
    ss = steady_state(spec.plant)
    d = design_certified(ss, spec.channel, legit_budget=budget)
    iv = spec.channel.gamma_bar
    worst = max(ref_J(ss.plant.A, ss.plant.Q, ss.P_bar, g, d.mu)
                for g in np.linspace(iv.lo, iv.hi, 2001))
    assert worst <= budget * ss.trace_P_open_loop
    assert worst == pytest.approx(d.J, rel=1e-10)  # the worst point is the upper end
    ge = spec.channel.gamma_e
    dense = min(ref_floor(ss, d.decoys, g) for g in np.linspace(ge.lo, ge.hi, 801))
    assert d.certified_eaves_error <= dense + 1e-12


def test_certified_gilbert_elliott_is_the_brute_force():
    """Markov user channel: J by the residual-checked coupled solve, for every K."""
    spec = load_spec("examples/bursty.toml")
    ss = steady_state(spec.plant)
    after = spec.channel.user_chains()[1]
    d = design_certified(ss, spec.channel, legit_budget=0.9)
    K, best = brute_force([ss], lambda i, K: markov_legit_covariances(ss, after, K / (K + 1)).trace,
                          lambda i, K: labelled_floor(ss, K, spec.channel.gamma_e), 0.9,
                          k_top=30)
    assert d.decoys == K and d.objective == pytest.approx(best, rel=1e-9)
    assert d.gamma_bar_at is None and d.gamma_e_at is None


def test_certified_gilbert_elliott_interval_user_chain_is_refused():
    ch = ChannelSpec(0.2, GilbertElliott(Interval(0.3, 0.4), 1.0, 0.05, 0.2), 0.3)
    with pytest.raises(SpecError, match="interval probabilities inside a gilbert-elliott"):
        design_certified(steady_state(load_spec(None).plant), ch, legit_budget=0.9)


@pytest.mark.parametrize("objective, how", [("difference", "min"), ("difference", "sum"),
                                            ("ratio", "min"), ("ratio", "sum")])
def test_certified_multiplant_is_the_brute_force(objective, how):
    spec = load_spec("examples/multiplant.toml")
    states = [steady_state(p) for p in spec.plants]
    d = design_certified(states, spec.channel, legit_budget=0.95, objective=objective,
                         aggregate=how)
    K, best = brute_force(states, lambda i, K: ref_J(states[i].plant.A, states[i].plant.Q,
                                                     states[i].P_bar, 0.5, K / (K + 1)),
                          lambda i, K: ref_floor(states[i], K, 0.4), 0.95, objective, how)
    assert d.decoys == K and d.objective == pytest.approx(best, rel=1e-9)
    assert len(d.plants) == 3 and d.plants[0]["objective"] == min(p["objective"]
                                                                  for p in d.plants)


@pytest.mark.slow
def test_a_slow_plant_scans_far_and_stops_at_the_bound():
    """rho(A) = 0.995: many K within the budget; the bound stops the scan, same K as all."""
    A = np.array([[0.995, 0.05], [0.0, 0.9]])
    ss = steady_state(PlantSpec(A=A, C=np.array([[1.0, 0.0]]), Q=0.01 * np.eye(2),
                                R=np.array([[0.1]])))
    fast = certified_search([ss], gamma_bar=0.5, gamma_e=0.3, legit_budget=0.97)
    full = certified_search([ss], gamma_bar=0.5, gamma_e=0.3, legit_budget=0.97,
                            exhaustive=True)
    assert fast.decoys == full.decoys and fast.objective == full.objective
    assert fast.scanned < full.scanned == full.decoys_max < MAX_DECOYS


def test_certified_infeasible_budget(paper_ss):
    with pytest.raises(InfeasibleDesignError, match="one decoy .* raise design.legit_budget"):
        design_certified(paper_ss, ChannelSpec(0.2, 0.5, 0.3), legit_budget=0.6)


def test_certified_share_bound_that_no_K_meets(paper_ss):
    with pytest.raises(InfeasibleDesignError, match="eaves_share = 0.01: the smallest"):
        design_certified(paper_ss, ChannelSpec(0.2, 0.5, 0.3), legit_budget=0.9,
                         eaves_share=0.01)


@pytest.mark.parametrize("share", [0.0, -0.1, 1.5, float("nan")])
def test_eaves_share_outside_zero_one_is_refused(share):
    with pytest.raises(SpecError, match="eaves_share"):
        DesignSpec(against="certified", eaves_share=share)


@pytest.mark.parametrize("against, objective", [("certified", "relative"),
                                                ("mmse", "relative"), ("naive", "ratio")])
def test_an_objective_unknown_to_the_eavesdropper_is_refused(against, objective):
    with pytest.raises(SpecError, match=f"'{objective}' is not an objective of against = "
                                        f"'{against}'"):
        DesignSpec(against=against, objective=objective)


@pytest.mark.parametrize("argv, match", [
    (("--against", "certified", "--eaves-share", "1.5"), "eaves_share must be in \\(0, 1\\]"),
    (("--against", "certified", "--eaves-share", "0"), "eaves_share must be in \\(0, 1\\]"),
    (("--against", "certified", "--objective", "relative"), "not an objective of against"),
    (("--transient", "--against", "mmse"), "--transient designs .* against = 'mmse' does "
                                           "not apply"),
])
def test_cli_bad_against_input_is_one_line_exit_2(capsys, argv, match):
    import re

    code, out, err = run_cli(capsys, "design", *argv)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("eavesguard: error: ")
    assert re.search(match, err), err


@pytest.mark.slow
def test_eaves_share_in_a_spec_file(tmp_path, capsys):
    text = open("examples/paper.toml").read().replace(
        'objective = "difference"', 'objective = "difference"\nagainst = "certified"\n'
        'eaves_share = 0.3')
    (tmp_path / "s.toml").write_text(text)
    code, out, err = run_cli(capsys, "design", str(tmp_path / "s.toml"), "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["decoys"] == 4 and d["eaves_share"] == 0.3 and d["eaves_share_bound"] <= 0.3


RUN = dict(gamma_e=0.3, gamma_bar=0.5, legit_budget=0.9, paths=600, steps=90, burn_in=30,
           seed=4, key=bytes(16), grid=3)


@pytest.mark.slow
def test_mmse_design_picks_the_best_feasible_candidate(paper_ss):
    d = design_mmse(paper_ss, eaves_epsilon=0.1, **RUN)
    tr = paper_ss.trace_P_open_loop
    feas = [c for c in d.candidates if c["feasible"]]
    assert d.objective == pytest.approx(max(c["objective"] for c in feas))
    assert d.J <= 0.9 * tr and d.eaves_error_ci[0] >= 0.9 * tr
    assert d.eaves_error_ci[0] <= d.eaves_error <= d.eaves_error_ci[1]
    assert {c["encoding"].split(":")[0] for c in d.candidates} == {"matched", "decoy"}
    decoys = [int(c["encoding"].split(":")[1]) for c in d.candidates if ":" in c["encoding"]]
    assert 2 in decoys and 1 in decoys  # the certified optimum K = 2 and outward
    assert "measured by Monte Carlo" in d.guarantee
    for c in d.candidates:  # an excess above open loop is never counted as a gain
        assert c["objective"] <= tr - c["J"] + 1e-15


def test_mmse_design_infeasible_target(paper_ss):
    """The MMSE eavesdropper never does worse than open loop: epsilon = 0 cannot be met."""
    with pytest.raises(InfeasibleDesignError, match="no encoding meets J_e"):
        design_mmse(paper_ss, eaves_epsilon=0.0, **{**RUN, "grid": 2, "paths": 200,
                                                     "steps": 60})


def test_mmse_design_budget_below_J0_says_so(paper_ss):
    with pytest.raises(InfeasibleDesignError, match="even mu = 0 .* raise design.legit_budget"):
        design_mmse(paper_ss, eaves_epsilon=0.1, **{**RUN, "legit_budget": 0.5})


@pytest.mark.slow
def test_cli_design_certified_json(capsys):
    code, out, err = run_cli(capsys, "design", "--against", "certified", "--json")
    assert code == 0, err
    d = json.loads(out)
    for key in ("decoys", "mu", "certified_eaves_error", "certificate", "J",
                "eaves_share_bound"):
        assert key in d
    assert d["certificate"] == "labelled" and d["decoys"] == 2
    assert d["mu"] == pytest.approx(d["decoys"] / (d["decoys"] + 1))


@pytest.mark.slow
def test_cli_design_certified_text(capsys):
    code, out, err = run_cli(capsys, "design", "--against", "certified")
    assert code == 0, err
    assert "design against: certified" in out and "labelled floor L_lab = 0.9043" in out
    assert "every eavesdropper without the key" in out


def test_a_measured_error_above_open_loop_is_sampling_noise_not_a_gain():
    from eavesguard.design.against.mmse import _counted

    tr = 1.0
    c = _counted({"eaves_error": 1.004, "eaves_error_ci": [0.998, 1.010], "J": 0.8}, tr,
                 "difference")
    assert c["objective"] == pytest.approx(0.2, abs=1e-15) and c["above_open_loop"]
    assert "sampling noise" in c["note"] and "[0.9980, 1.0100]" in c["note"]
    c = _counted({"eaves_error": 0.95, "eaves_error_ci": [0.94, 0.96], "J": 0.8}, tr, "ratio")
    assert c["objective"] == pytest.approx(0.95 / 0.8) and "note" not in c


def test_mmse_decoys_run_from_the_certified_optimum_outward():
    from eavesguard.design.against.mmse import MMSE_MAX_DECOYS_UP, _decoy_order

    assert _decoy_order(2, 6) == [2, 1, 3, 4, 5, 6]
    assert _decoy_order(8, 500)[:5] == [8, 7, 9, 6, 10]
    assert max(_decoy_order(8, 500)) == 8 + MMSE_MAX_DECOYS_UP


def test_certified_gilbert_elliott_eavesdropper_box_takes_its_worst_point():
    """An eavesdropper chain with interval probabilities: the floor is at most every vertex's."""
    box = GilbertElliott(Interval(0.05, 0.2), 0.9, Interval(0.05, 0.2), 0.3)
    ch = ChannelSpec(0.2, 0.5, box)
    ss = steady_state(load_spec(None).plant)
    d = design_certified(ss, ch, legit_budget=0.9)
    vertices = [labelled_floor(ss, d.decoys, v) for v in box.vertices()]
    assert d.certified_eaves_error <= min(vertices) + 1e-12
    K, _ = brute_force([ss], lambda i, K: ref_J(ss.plant.A, ss.plant.Q, ss.P_bar, 0.5,
                                                K / (K + 1)),
                       lambda i, K: floor_worst(ss, K, box)[0],
                       0.9, k_top=20)
    assert d.decoys == K


@pytest.mark.slow
def test_an_mmse_interval_design_meets_its_budget_on_the_whole_box():
    """against = mmse on the robust example: J <= budget on a dense gamma_bar grid."""
    spec = load_spec("examples/robust.toml")
    ss = steady_state(spec.plant)
    d = design_mmse(ss, gamma_e=spec.channel.gamma_e, gamma_bar=spec.channel.gamma_bar,
                    legit_budget=0.9, eaves_epsilon=0.1, seed=3, key=bytes(16), paths=400,
                    steps=120, burn_in=40, grid=3)
    worst = max(ref_J(ss.plant.A, ss.plant.Q, ss.P_bar, g, d.mu)
                for g in np.linspace(0.4, 0.6, 2001))
    assert worst <= 0.9 * ss.trace_P_open_loop and worst == pytest.approx(d.J, rel=1e-10)
    assert d.gamma_bar_at == 0.6
    assert any("gamma_e interval" in n for n in d.notes)  # says what the measurement covers
