"""Designs against a scheme-aware eavesdropper (docs/theory.md §5, *Design*)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from eavesguard.design.against.design import design_certified, design_mmse
from eavesguard.models.base.errors import InfeasibleDesignError

from conftest import run_cli
from reference import ref_J


def test_certified_is_the_brute_force_optimum(paper_ss):
    """Against an independent scipy evaluation of J for K = 1 .. 60 (tests/reference.py)."""
    d = design_certified(paper_ss, gamma_bar=0.5, legit_budget=0.9)
    tr, tb = paper_ss.trace_P_open_loop, paper_ss.trace_P_bar
    best, arg = -np.inf, None
    for K in range(1, 61):
        mu = K / (K + 1)
        J = ref_J(paper_ss.plant.A, paper_ss.plant.Q, paper_ss.P_bar, 0.5, mu)
        L = tb + mu * (tr - tb)
        if J <= 0.9 * tr and L - J > best:
            best, arg = L - J, K
    assert d.decoys == arg and d.encoding == f"decoy:{arg}"
    assert d.mu == pytest.approx(arg / (arg + 1), abs=1e-15)
    assert d.objective == pytest.approx(best, rel=1e-9, abs=1e-14)
    assert d.J <= 0.9 * tr
    assert d.certified_eaves_error == pytest.approx(tb + d.mu * (tr - tb), rel=1e-12)
    assert "every eavesdropper without the key" in d.guarantee


def test_certified_infeasible_budget(paper_ss):
    with pytest.raises(InfeasibleDesignError, match="one decoy .* raise design.legit_budget"):
        design_certified(paper_ss, gamma_bar=0.5, legit_budget=0.6)


RUN = dict(gamma_e=0.3, gamma_bar=0.5, legit_budget=0.9, paths=600, steps=90, burn_in=30,
           seed=4, key=bytes(16), grid=3)


def test_mmse_design_picks_the_best_feasible_candidate(paper_ss):
    d = design_mmse(paper_ss, eaves_epsilon=0.1, **RUN)
    tr = paper_ss.trace_P_open_loop
    feas = [c for c in d.candidates if c["feasible"]]
    assert d.objective == pytest.approx(max(c["eaves_error"] - c["J"] for c in feas))
    assert d.J <= 0.9 * tr and d.eaves_error_ci[0] >= 0.9 * tr
    assert d.eaves_error_ci[0] <= d.eaves_error <= d.eaves_error_ci[1]
    assert {c["encoding"].split(":")[0] for c in d.candidates} == {"matched", "decoy"}
    assert "measured by Monte Carlo" in d.guarantee


def test_mmse_design_infeasible_target(paper_ss):
    """The MMSE eavesdropper never does worse than open loop: epsilon = 0 cannot be met."""
    with pytest.raises(InfeasibleDesignError, match="no encoding meets J_e"):
        design_mmse(paper_ss, eaves_epsilon=0.0, **{**RUN, "grid": 2})


def test_cli_design_certified_json(capsys):
    code, out, err = run_cli(capsys, "design", "--against", "certified", "--json")
    assert code == 0, err
    d = json.loads(out)
    for key in ("decoys", "mu", "certified_eaves_error", "J"):
        assert key in d
    assert d["mu"] == pytest.approx(d["decoys"] / (d["decoys"] + 1))


def test_cli_design_certified_text(capsys):
    code, out, err = run_cli(capsys, "design", "--against", "certified")
    assert code == 0, err
    assert "design against: certified" in out and "floor for every eavesdropper" in out
