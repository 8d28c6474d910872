"""The error weight ``W`` of ``[plant]`` (docs/theory.md §11.3): every ``J``, ``J_e``,
``tr P_OP``, certificate and design is ``tr(W P)``, against numpy and the Monte Carlo."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
from numpy.testing import assert_allclose

import eavesguard as eg
from eavesguard.models.base.errors import SpecError

from conftest import assert_one_line_error, run_cli

A2 = np.array([[0.5, 0.1], [0.4, 0.6]])  # the paper's plant
JORDAN = np.array([[0.6, 1.0], [0.0, 0.6]])  # defective: the Schur path of the traces
C2, Q2, R2 = np.eye(2), 0.01 * np.eye(2), 0.01 * np.eye(2)
GAMMA_BAR, GAMMA_E, MU = 0.5, 0.3, 0.8
W_PSD = np.outer([1.0, 2.0], [1.0, 2.0])  # rank one: the error of x1 + 2 x2
W_PD = np.array([[2.0, 0.3], [0.3, 0.5]])


def _doc(A, W, **plant):
    return {"plant": {"A": A.tolist(), "C": C2.tolist(), "Q": 0.01, "R": 0.01,
                      "states": ["pos", "vel"], "W": W, **plant},
            "channel": {"gamma": 0.2, "gamma_bar": GAMMA_BAR, "gamma_e": GAMMA_E},
            "encoding": {"mu": MU}, "design": {"legit_budget": 0.95},
            "simulation": {"paths": 4000, "steps": 300, "burn_in": 100, "seed": 7}}


@functools.cache
def _pieces(A_bytes):
    """``(P_bar, P_OP)`` by scipy's DARE and a Kronecker solve."""
    A = np.frombuffer(A_bytes).reshape(2, 2)
    M = scipy.linalg.solve_discrete_are(A.T, C2.T, Q2, R2)
    P_bar = M - M @ C2.T @ np.linalg.solve(C2 @ M @ C2.T + R2, C2 @ M)
    return P_bar, _lyap(A, 1.0, Q2)


def _lyap(A, a, U):
    return np.linalg.solve(np.eye(4) - a * np.kron(A, A), U.reshape(-1)).reshape(2, 2)


def _reference(A, W, mu, gamma_bar=GAMMA_BAR, gamma_e=GAMMA_E):
    """``tr(W M)`` of ``P_bar``, ``P_OP``, ``E[P]`` (Lemma 2) and ``E[P^e]`` (Lemma 3)."""
    P_bar, P_op = _pieces(A.tobytes())
    a = gamma_bar + (1 - gamma_bar) * mu
    X = _lyap(A, a, a * Q2 + (1 - a) * P_bar)
    Y = _lyap(A, gamma_e, gamma_e * Q2 + (1 - gamma_e) * ((1 - mu) * P_bar
                                                           + mu * (P_op + P_bar)))
    return tuple(float(np.trace(W @ M)) for M in (P_bar, P_op, X, Y))


CASES = [
    pytest.param(A2, ["pos"], np.diag([1.0, 0.0]), id="keep-pos"),
    pytest.param(A2, W_PSD.tolist(), W_PSD, id="psd-rank-one"),
    pytest.param(A2, W_PD.tolist(), W_PD, id="definite"),
    pytest.param(JORDAN, ["vel"], np.diag([0.0, 1.0]), id="jordan-schur-path"),
    pytest.param(JORDAN, W_PSD.tolist(), W_PSD, id="jordan-psd"),
]


@pytest.mark.parametrize("A, W, Wm", CASES)
def test_analytic_traces_are_tr_W_P(A, W, Wm):
    spec = eg.Spec.from_dict(_doc(A, W))
    r = eg.analyse(spec).plants[0]
    tb, top, J, Je = _reference(A, Wm, MU)
    assert_allclose([r.trace_P_bar, r.trace_P_open_loop, r.J, r.J_e], [tb, top, J, Je],
                    rtol=1e-9, atol=0)
    assert_allclose(r.mu_open_loop, _mu_op_reference(A, Wm), rtol=1e-9, atol=0)


def _mu_op_reference(A, W):
    """``mu`` with ``tr(W E[P^e]) = tr(W P_OP)``: ``J_e`` is affine in ``mu``."""
    _, top, _, je0 = _reference(A, W, 0.0)
    je1 = _reference(A, W, 1.0)[3]
    return (top - je0) / (je1 - je0)


def test_the_schur_path_is_the_one_tested():
    from eavesguard.models.expectations.steady import steady_state

    ss = steady_state(eg.Spec.from_dict(_doc(JORDAN, ["vel"])).plant)
    assert ss.traces.method == "schur"


def test_the_identity_weight_is_the_unweighted_analysis_bit_for_bit():
    plain = eg.analyse(eg.Spec.from_dict(_doc(A2, None))).plants[0]
    eye = eg.analyse(eg.Spec.from_dict(_doc(A2, 1.0))).plants[0]
    assert (plain.J, plain.J_e, plain.mu_open_loop) == (eye.J, eye.J_e, eye.mu_open_loop)
    assert eye.weight is None


@pytest.mark.parametrize("outer", ["analytic", "lmi"])
@pytest.mark.parametrize("A, W, Wm", CASES[:3])
def test_design_meets_the_weighted_budgets_and_is_optimal(A, W, Wm, outer):
    d = eg.design_scheme(eg.Spec.from_dict(_doc(A, W)), threshold=False, outer=outer).design
    _, top, J, Je = _reference(A, Wm, d.mu)
    assert J <= 0.95 * top * (1 + 1e-9) and Je >= top * (1 - 1e-9)
    assert_allclose([d.J, d.J_e], [J, Je], rtol=1e-8, atol=0)
    c = d.certificate
    assert c.valid and c.J_upper >= J * (1 - 1e-9) and c.J_e_lower <= Je * (1 + 1e-9)
    best = max((je - j) for j, je, t in ((r[2], r[3], r[1]) for r in
               (_reference(A, Wm, m) for m in np.linspace(0, 1 - 1e-9, 801)))
               if j <= 0.95 * t and je >= t)
    assert Je - J >= best - 1e-9 * top


@pytest.mark.slow
def test_robust_design_certificate_bounds_the_weighted_truth_at_the_corners():
    doc = _doc(A2, ["pos"])
    doc["channel"] = {"gamma": 0.2, "gamma_bar": [0.45, 0.55], "gamma_e": [0.25, 0.35]}
    d = eg.design_scheme(eg.Spec.from_dict(doc), threshold=False).design
    for gb in (0.45, 0.55):
        for ge in (0.25, 0.35):
            _, top, J, Je = _reference(A2, np.diag([1.0, 0.0]), d.mu, gb, ge)
            assert J <= 0.95 * top * (1 + 1e-7) and Je >= top * (1 - 1e-7)


@pytest.mark.parametrize("form", ["direct", "innovation"])
@pytest.mark.parametrize("A, W, Wm", CASES[:3])
def test_monte_carlo_weights_the_squared_errors(A, W, Wm, form):
    """4,000 paths x 300 steps (seed 7): the weighted errors within 4.5 standard errors of
    the weighted analytic values of this run."""
    r = eg.simulate(eg.Spec.from_dict(_doc(A, W)), form=form)
    _, _, J, Je = _reference(A, Wm, MU)
    assert_allclose([r.J, r.J_e], [J, Je], rtol=1e-9, atol=0)
    assert abs(r.J_z) < 4.5 and abs(r.J_e_z) < 4.5
    assert_allclose(r.J_run_expected, J, rtol=2e-2, atol=0)  # the run starts stationary


@pytest.mark.parametrize("W, match", [
    ([[1.0, 0.0], [0.0, -1.0]], "plant.W must be positive semidefinite"),
    ([[1.0, 0.0, 0.0]], r"plant.W must have shape \(2, 2\)"),
    (["pos", "speed"], "plant.W names unknown state.s. 'speed'; the states are pos, vel"),
    ([[0.0, 0.0], [0.0, 0.0]], "plant.W is zero"),
    ([[1.0, 0.5], [0.0, 1.0]], "plant.W must be symmetric"),
])
def test_bad_weights_are_refused_by_name(W, match):
    with pytest.raises(SpecError, match=match):
        eg.Spec.from_dict(_doc(A2, W))


@pytest.mark.parametrize("W, match", [
    ("[[1.0, 0.0], [0.0, -1.0]]", "plant.W must be positive semidefinite"),
    ("[[1.0]]", "plant.W must have shape (2, 2)"),
    ('["speed"]', "plant.W names unknown state(s) 'speed'"),
])
def test_bad_weights_on_the_command_line_are_one_line(tmp_path, capsys, W, match):
    f = tmp_path / "w.toml"
    f.write_text('[plant]\nA = [[0.5, 0.1], [0.4, 0.6]]\nC = 1.0\nQ = 0.01\nR = 0.01\n'
                 f'states = ["pos", "vel"]\nW = {W}\n[channel]\ngamma = 0.2\ngamma_bar = 0.5\n'
                 'gamma_e = 0.3\n[encoding]\nmu = 0.8\n')
    code, _, err = run_cli(capsys, "analyse", str(f))
    assert_one_line_error(code, err, match)


@pytest.mark.slow
def test_the_transient_is_weighted_linearly_and_tends_to_the_weighted_steady_state():
    """The exact transient (docs/theory.md §9) with W = e1 e1' and W = e2 e2': the two add up
    to the unweighted traces at every step, and each ends at its weighted steady J, J_e."""
    import dataclasses

    base = eg.Spec.from_toml(eg.example_path("paper_detection.toml"))
    runs = {}
    for key, W in (("I", None), ("x1", np.diag([1.0, 0.0])), ("x2", np.diag([0.0, 1.0]))):
        spec = dataclasses.replace(base, plants=(dataclasses.replace(base.plant, W=W),))
        t = eg.transient(spec)
        a = eg.analyse(spec, mu=t.mu).plants[0]
        e = t.expectation
        assert_allclose([e.trace_legit[-1], e.trace_eaves[-1]], [a.J, a.J_e], rtol=2e-3, atol=0)
        assert e.trace_P_open_loop == a.trace_P_open_loop
        runs[key] = (e.trace_legit, e.trace_eaves)
    for i in (0, 1):
        assert_allclose(runs["x1"][i] + runs["x2"][i], runs["I"][i], rtol=1e-12, atol=0)


def test_an_unstable_plant_with_a_weight_is_refused_by_attack_in_one_line(capsys, tmp_path):
    """Weights reach the attack table of stable plants (tests/models/test_weighted_attack.py);
    an unstable plant's errors are still tr P (docs/theory.md §11.3, §13)."""
    text = (Path(__file__).resolve().parents[2] / "examples" / "unstable.toml").read_text()
    f = tmp_path / "u.toml"
    f.write_text(text.replace("R = [[0.2, 0.0], [0.0, 0.2]]",
                              "R = [[0.2, 0.0], [0.0, 0.2]]\nW = [[1.0, 0.0], [0.0, 0.0]]"))
    code, _, err = run_cli(capsys, "attack", str(f), "--paths", "10")
    assert_one_line_error(code, err, "(an error weight) is not supported for an unstable plant")


def _bursty(W):
    import dataclasses

    spec = eg.Spec.from_toml(Path(__file__).resolve().parents[2] / "examples" / "bursty.toml")
    return dataclasses.replace(spec, plants=(dataclasses.replace(spec.plants[0], W=W),))


@pytest.mark.slow
def test_bursty_channels_weight_linearly_and_their_certificates_bound_the_weighted_truth():
    """Gilbert-Elliott channels (coupled Lyapunov equations and LMIs, §10): the weights
    e1 e1' and e2 e2' add up to the unweighted J, J_e and tr P_OP; each weighted design's
    certificate bounds its weighted J and J_e, recomputed by analyse at the designed mu."""
    runs = {}
    for key, W in (("I", None), ("x1", np.diag([1.0, 0.0])), ("x2", np.diag([0.0, 1.0]))):
        spec = _bursty(W)
        a = eg.analyse(spec).plants[0]
        runs[key] = np.array([a.J, a.J_e, a.trace_P_open_loop])
        d = eg.design_scheme(spec, threshold=False).design
        at = eg.analyse(spec, mu=d.mu).plants[0]
        p = d.plants[0]
        assert p.J_upper >= at.J * (1 - 1e-9) and p.J_e_lower <= at.J_e * (1 + 1e-9)
    assert_allclose(runs["x1"] + runs["x2"], runs["I"], rtol=1e-12, atol=0)


def test_bursty_monte_carlo_weights_the_squared_errors():
    r = eg.simulate(_bursty(np.diag([1.0, 0.0])), paths=3000, steps=300, seed=5)
    assert abs(r.J_z) < 4.5 and abs(r.J_e_z) < 4.5
    assert r.J_inside_ci is not None


@pytest.mark.slow
def test_the_report_is_weighted_and_its_attack_table_too(tmp_path):
    import json

    spec = eg.Spec.from_dict(_doc(A2, ["pos"]))
    eg.report(spec, tmp_path / "r", paths=200, threshold_paths=500)
    data = json.loads((tmp_path / "r" / "data.json").read_text())
    steady = data["steady_state"]["plants"][0]
    _, top, J, Je = _reference(A2, np.diag([1.0, 0.0]), MU)
    assert_allclose([steady["trace_P_open_loop"], steady["J"], steady["J_e"]], [top, J, Je],
                    rtol=1e-9, atol=0)
    assert data["spec"]["plants"][0]["W"] == [[1.0, 0.0], [0.0, 0.0]]
    table = data["attack"]["table"]
    assert data["attack"]["available"]
    assert_allclose(table["trace_P_open_loop"], top, rtol=1e-9, atol=0)
    md = (tmp_path / "r" / "report.md").read_text()
    assert "does not weight the errors yet" not in md and "every error, J, oracle" in md
