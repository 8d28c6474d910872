"""``eavesguard design``: JSON keys and values, text summary, overrides, one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
from numpy.testing import assert_allclose

from eavesguard.models.expectations.steady import steady_state
from eavesguard.reports.cli import main

DATA = Path(__file__).resolve().parents[2] / "examples"


def run_cli(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def scipy_traces(ss, gamma_bar, gamma_e, mu):
    a = gamma_bar + (1 - gamma_bar) * mu
    A, Q, P = ss.plant.A, ss.plant.Q, ss.P_bar
    J = np.trace(scipy.linalg.solve_discrete_lyapunov(np.sqrt(a) * A, a * Q + (1 - a) * P))
    U = gamma_e * Q + (1 - gamma_e) * ((1 - mu) * P + mu * ss.P_noise)
    Je = np.trace(scipy.linalg.solve_discrete_lyapunov(np.sqrt(gamma_e) * A, U))
    return J, Je


@pytest.fixture(scope="module")
def default_json():
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(["design", "--json"])
    return code, json.loads(buf.getvalue())


@pytest.mark.slow
def test_default_json_designs_mu_and_h(default_json, paper_spec):
    code, data = default_json
    assert code == 0
    for key in ("mu", "J", "J_e", "mu_open_loop", "objective", "status", "certificate",
                "binding", "feasible", "threshold"):
        assert key in data
    assert data["status"] == "optimal" and data["binding"] == "budget"
    ss = steady_state(paper_spec.plant)
    J, Je = scipy_traces(ss, 0.5, 0.3, data["mu"])
    assert_allclose([data["J"], data["J_e"]], [J, Je], rtol=1e-10)
    assert_allclose(J, 0.9 * ss.trace_P_open_loop, rtol=1e-9)  # the budget binds
    assert_allclose(data["certificate"]["J_upper"], J, rtol=1e-8)
    assert_allclose(data["certificate"]["J_e_lower"], Je, rtol=1e-8)
    th = data["threshold"]  # [detector] pfa = 0.01: h designed too
    assert th is not None and 0 < th["h"] < 1 and th["target_pfa"] == 0.01
    assert data["worst_case"] is None


def test_text_output_names_the_binding_constraint(capsys):
    code, out, err = run_cli(capsys, "design", "--no-threshold")
    assert code == 0 and err == ""
    assert "binding constraint     budget" in out
    assert "certificate J_upper" in out and "detector threshold" not in out


@pytest.mark.slow
def test_robust_spec_reports_worst_case(capsys):
    code, out, _ = run_cli(capsys, "design", str(DATA / "robust.toml"), "--json")
    data = json.loads(out)
    assert code == 0 and data["robust"]
    assert set(data["worst_case"]) >= {"J", "J_e", "gamma_bar", "gamma_e", "J_gap", "J_e_gap"}
    assert data["worst_case"]["J"] <= data["certificate"]["J_upper"] * (1 + 1e-9)
    assert data["worst_case"]["J_e"] >= data["certificate"]["J_e_lower"] * (1 - 1e-9)
    w = data["worst_case"]
    assert data["mu_open_loop"] == w["mu_open_loop"] == pytest.approx(0.73169, abs=1e-5)
    assert w["mu_open_loop_certified"] >= data["mu_open_loop"]
    assert w["mu_open_loop_gap"] == pytest.approx(w["mu_open_loop_certified"] - w["mu_open_loop"],
                                                  rel=1e-9)
    pieces = data["certificate"]["pieces"]
    assert pieces["gap"] <= pieces["rtol"] == 1e-6 and len(pieces["pieces"]) >= 1
    assert w["feasible_lo"] == pytest.approx(w["mu_open_loop"], rel=1e-12)
    code, out, _ = run_cli(capsys, "design", "--wide", str(DATA / "robust.toml"))  # unwrapped
    assert "true worst case (J at the top of the gamma_bar interval" in out
    assert "Theorem 1 threshold" not in out
    assert (f"true worst-case confidentiality threshold over the gamma_e interval (Theorem 1 at "
            f"the worst gamma_e = 0.6; the LMI certificate proves it from mu = "
            f"{w['mu_open_loop_certified']:.6g})") in out
    assert "certified on" in out and "pieces" in out


def test_multiplant_spec_lists_plants(capsys):
    code, out, _ = run_cli(capsys, "design", str(DATA / "multiplant.toml"), "--json",
                           "--aggregate", "sum", "--objective", "relative")
    data = json.loads(out)
    assert code == 0 and data["aggregate"] == "sum" and data["objective_name"] == "relative"
    assert [p["name"] for p in data["plants"]] == ["paper", "slow", "scalar-like"]
    for p in data["plants"]:
        assert {"name", "J", "J_e", "mu_open_loop"} <= set(p)
    assert data["objective"] == pytest.approx(sum(p["objective"] for p in data["plants"]),
                                              rel=1e-12)


def test_infeasible_budget_is_one_line_error(capsys):
    code, out, err = run_cli(capsys, "design", "--legit-budget", "0.6", "--no-threshold")
    assert code == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("eavesguard: error: ")
    assert "legit_budget 0.6 is below J(mu_open_loop)/tr P_OP = 0.81" in lines[0]


def test_bad_override_is_one_line_error(capsys):
    code, _, err = run_cli(capsys, "design", "--legit-budget", "1.5")
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("eavesguard: error: design.legit_budget")


def test_outer_lmi_flag_counts_re_solves(capsys):
    code, out, _ = run_cli(capsys, "design", "--json", "--outer", "lmi", "--no-threshold")
    data = json.loads(out)
    assert code == 0 and data["outer"] == "lmi"
    assert data["method"].startswith("LMI outer search")
    assert data["lmi_counts"]["outer_compilations"] == 0
    assert data["lmi_counts"]["solves"] > data["lmi_counts"]["compilations"]
    code, _, err = run_cli(capsys, "design", str(DATA / "robust.toml"), "--outer", "lmi")
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1
    assert lines[0].startswith("eavesguard: error: outer='lmi' is the nominal search")
