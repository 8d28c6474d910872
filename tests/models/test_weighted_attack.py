"""The error weight ``W`` in the attack table and the scheme-aware designs
(docs/theory.md §11.3, §5.3): every cell is ``tr(W E[e e'])``, the floors are
``tr(W .)`` of the same covariances, and ``W = I`` changes nothing.

References are independent numpy computations: ``P_bar`` by scipy's DARE, every
Lyapunov solution by a Kronecker solve, the floors' recursions written out; the
Monte Carlo cells are checked against the per-state errors of the same paths
(common random numbers: ``e' W e = sum_ij W_ij e_i e_j``).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
from numpy.testing import assert_allclose

import eavesguard as eg
from eavesguard.models.eavesdroppers.estimators import LABELLED

from conftest import run_cli
from reference import kron_lyapunov

A2 = np.array([[0.5, 0.1], [0.4, 0.6]])  # the paper's plant
Q2 = R2 = 0.01 * np.eye(2)
GAMMA_BAR, GAMMA_E, MU = 0.5, 0.3, 0.8
W_PD = np.array([[2.0, 0.3], [0.3, 0.5]])
E1, E2 = np.diag([1.0, 0.0]), np.diag([0.0, 1.0])
E12 = np.ones((2, 2))  # (e1 + e2)(e1 + e2)': the cross term
ROWS = ("naive", "open-loop", "oracle", "gpb1", "mmse", "tracks", "full")  # no gates: their
# threshold is chosen on the (weighted) pilot, so it may differ between weights
NOISES = ("paper", "matched", "decoy:2")
RUN = dict(noises=NOISES, eavesdroppers=ROWS, paths=300, steps=60, burn_in=20, window=8,
           hypotheses=8, seed=11, key="ab" * 16)


def _doc(W, **channel):
    return {"plant": {"A": A2.tolist(), "C": 1.0, "Q": 0.01, "R": 0.01,
                      "states": ["pos", "vel"], "W": W},
            "channel": {"gamma": 0.2, "gamma_bar": GAMMA_BAR, "gamma_e": GAMMA_E, **channel},
            "encoding": {"mu": MU}, "design": {"legit_budget": 0.9},
            "simulation": {"paths": 300, "steps": 60, "burn_in": 20, "seed": 11}}


def _spec(W):
    return eg.Spec.from_dict(_doc(None if W is None else np.asarray(W).tolist()))


def _pieces():
    M = scipy.linalg.solve_discrete_are(A2.T, np.eye(2), Q2, R2)
    P_bar = M - M @ np.linalg.solve(M + R2, M)
    return M, P_bar, kron_lyapunov(A2, Q2)


def _ref_floors(W, K, gamma_e, steps):
    """``L^W_lab`` (steady), ``L^W_lab(s)`` and ``L^W_K(s)``, ``s = 0 .. steps-1`` (§5.3)."""
    M, P_bar, P_op = _pieces()
    U = M - P_bar  # K_f S K_f'
    p = (1 - gamma_e) / (K + 1)
    V = kron_lyapunov(np.sqrt(1 - p) * A2, p * (P_op - P_bar))
    steady = np.trace(W @ P_op) - np.trace(W @ V) / (K + 1)
    Pi, Sig, Vb = P_bar.copy(), np.zeros((2, 2)), np.zeros((2, 2))
    lab, full = [], []
    for _ in range(steps):
        lab.append(np.trace(W @ Pi) - np.trace(W @ Vb) / (K + 1))
        full.append(np.trace(W @ P_bar) + K / (K + 1) * np.trace(W @ Sig))
        Sig_next = A2 @ Sig @ A2.T + U
        Vb = (1 - p) * A2 @ Vb @ A2.T + p * Sig_next
        Sig, Pi = Sig_next, A2 @ Pi @ A2.T + Q2
    return steady, np.array(lab), np.array(full)


def _ref_lemma2(W, gamma, mu):
    _, P_bar, _ = _pieces()
    a = gamma + (1 - gamma) * mu
    return float(np.trace(W @ kron_lyapunov(np.sqrt(a) * A2, a * Q2 + (1 - a) * P_bar)))


@pytest.mark.parametrize("W", [E1, E2, W_PD, np.outer([1.0, 2.0], [1.0, 2.0])],
                         ids=["pos", "vel", "definite", "rank-one"])
def test_the_analytic_columns_are_tr_W_of_numpy(W):
    """J, the oracle, tr P_OP, tr P_bar, L_lab (steady and per step) and L_K per step."""
    tab = eg.attack(_spec(W), **{**RUN, "eavesdroppers": ("open-loop",)}).table
    _, P_bar, P_op = _pieces()
    assert_allclose([tab.trace_P_bar, tab.trace_P_open_loop],
                    [np.trace(W @ P_bar), np.trace(W @ P_op)], rtol=1e-9, atol=0)
    for nz, mu in (("paper", MU), ("decoy:2", 2 / 3)):
        assert_allclose(tab.J[nz], _ref_lemma2(W, GAMMA_BAR, mu), rtol=1e-9, atol=0)
        assert_allclose(tab.oracle[nz], _ref_lemma2(W, GAMMA_E, mu), rtol=1e-9, atol=0)
    steady, lab, full = _ref_floors(W, 2, GAMMA_E, RUN["steps"] + 1)
    assert_allclose(tab.certificate["decoy:2"]["labelled"], steady, rtol=1e-9, atol=0)
    assert_allclose(tab.labelled_steps["decoy:2"], lab[1:], rtol=1e-9, atol=0)
    assert_allclose(tab.certificate_steps["decoy:2"], full[1:], rtol=1e-9, atol=0)
    assert_allclose(tab.floor_window["decoy:2"], lab[1:][RUN["burn_in"]:].mean(), rtol=1e-9)


@pytest.fixture(scope="module")
def per_state_tables():
    """The same paths under W = e1 e1', e2 e2', (e1 + e2)(e1 + e2)', W_PD and none."""
    return {k: eg.attack(_spec(W), **RUN).table
            for k, W in (("11", E1), ("22", E2), ("12", E12), ("W", W_PD), ("I", None))}


def test_weighted_cells_are_sums_of_the_per_state_errors_of_the_same_paths(per_state_tables):
    """``E[e' W e] = W11 E[e1^2] + W22 E[e2^2] + 2 W12 E[e1 e2]`` per cell and per step."""
    t = per_state_tables
    for nz in NOISES:
        for row in t["W"].eavesdroppers:
            if row in ("tracks", "full") and not nz.startswith("decoy"):
                continue
            c = {k: t[k].cell(nz, row) for k in t}
            cross = c["12"].mse - c["11"].mse - c["22"].mse  # 2 E[e1 e2]
            want = W_PD[0, 0] * c["11"].mse + W_PD[1, 1] * c["22"].mse + W_PD[0, 1] * cross
            assert_allclose(c["W"].mse, want, rtol=1e-9, atol=0)
            assert_allclose(c["I"].mse, c["11"].mse + c["22"].mse, rtol=1e-9, atol=0)
            steps = {k: c[k].step_mean for k in c}
            x = steps["12"] - steps["11"] - steps["22"]
            assert_allclose(steps["W"], W_PD[0, 0] * steps["11"] + W_PD[1, 1] * steps["22"]
                            + W_PD[0, 1] * x, rtol=1e-6, atol=0)  # fixed-point step sums
    assert t["W"].cell("paper", "mmse").mse != t["I"].cell("paper", "mmse").mse


def test_the_weighted_floor_is_below_every_weighted_eavesdropper(per_state_tables):
    """``tracks`` (the labelled eavesdropper) sits on ``L^W_lab`` within its interval; every
    eavesdropper without the key is above it; open loop is ``tr(W P_OP)``."""
    for key in ("11", "22", "W"):
        tab = per_state_tables[key]
        floor = tab.floor_window["decoy:2"]
        lo, hi = tab.cell("decoy:2", "tracks").mse_ci
        assert lo <= floor <= hi
        for row in tab.eavesdroppers:
            if row not in LABELLED:
                assert tab.cell("decoy:2", row).mse_ci[1] >= floor, row
        for nz in NOISES:
            lo, hi = tab.cell(nz, "open-loop").mse_ci
            assert lo <= tab.trace_P_open_loop <= hi


def test_a_weight_of_four_scales_every_cell_exactly():
    """``W = 4 I`` (``F = 2 I``, powers of two): every measured number is four times the
    unweighted one, bit for bit, and every ratio is the same."""
    plain = eg.attack(_spec(None), **RUN).table
    four = eg.attack(_spec(4.0), **RUN).table
    for a, b in zip(plain.cells, four.cells, strict=True):
        assert (b.mse, *b.mse_ci) == (4 * a.mse, *(4 * v for v in a.mse_ci))
        assert np.array_equal(b.step_mean, 4 * a.step_mean)
        assert_allclose(b.ratio, a.ratio, rtol=1e-12, atol=0)


def test_the_identity_weight_is_todays_table_bit_for_bit():
    eye = eg.attack(_spec(np.eye(2)), **RUN).table
    plain = eg.attack(_spec(None), **RUN).table
    assert json.dumps(eye.to_dict(series=True)) == json.dumps(plain.to_dict(series=True))


def test_the_attack_notes_say_the_errors_are_weighted():
    r = eg.attack(_spec(E1), **{**RUN, "noises": ("paper",), "eavesdroppers": ("naive",)})
    assert any("error weight W" in n for n in r.notes)
    assert not any("error weight W" in n for n in eg.attack(
        _spec(None), **{**RUN, "noises": ("paper",), "eavesdroppers": ("naive",)}).notes)


def _toml(tmp_path, W):
    f = tmp_path / "w.toml"
    f.write_text('[plant]\nA = [[0.5, 0.1], [0.4, 0.6]]\nC = 1.0\nQ = 0.01\nR = 0.01\n'
                 f'states = ["pos", "vel"]\nW = {W}\n[channel]\ngamma = 0.2\ngamma_bar = 0.5\n'
                 'gamma_e = 0.3\n[encoding]\nmu = 0.8\n[design]\nlegit_budget = 0.9\n'
                 '[simulation]\npaths = 300\nsteps = 60\nburn_in = 20\nseed = 11\n')
    return str(f)


def test_cli_attack_with_a_weight_is_the_api_table(tmp_path, capsys):
    code, out, err = run_cli(capsys, "attack", _toml(tmp_path, '["pos"]'), "--json",
                             "--noise", "paper,decoy:2", "--eavesdroppers", "naive,mmse,tracks",
                             "--window", "8", "--hypotheses", "8", "--burn-in", "20",
                             "--key", "ab" * 16)
    assert code == 0, err
    d = json.loads(out)
    api = eg.attack(_spec(E1), **{**RUN, "noises": ("paper", "decoy:2"),
                                  "eavesdroppers": ("naive", "mmse", "tracks")}).table
    assert [c["mse"] for c in d["cells"]] == [c.mse for c in api.cells]
    assert d["trace_P_open_loop"] == pytest.approx(float(np.trace(E1 @ _pieces()[2])), rel=1e-9)


# -- design --against with a weight ------------------------------------------------------------

def _brute_force_K(W, budget=0.9):
    """The certified difference objective over every K, from the numpy references."""
    top = float(np.trace(W @ _pieces()[2]))
    best = (-np.inf, None)
    for K in range(1, 200):
        J = _ref_lemma2(W, GAMMA_BAR, K / (K + 1))
        if J > budget * top:
            break  # J increases with K
        L = _ref_floors(W, K, GAMMA_E, 1)[0]
        if L - J > best[0]:
            best = (L - J, K)
    return best[1], best[0]


@pytest.mark.parametrize("W", [pytest.param(E1, marks=pytest.mark.slow),
                               pytest.param(E2, marks=pytest.mark.slow), W_PD],
                         ids=["pos", "vel", "definite"])
def test_certified_design_with_a_weight_is_the_weighted_brute_force(W):
    d = eg.design_scheme(_spec(W), against="certified").design
    K, obj = _brute_force_K(W)
    assert d.decoys == K
    assert_allclose([d.objective, d.certified_eaves_error, d.J],
                    [obj, _ref_floors(W, K, GAMMA_E, 1)[0], _ref_lemma2(W, GAMMA_BAR, K / (K + 1))],
                    rtol=1e-8, atol=0)


@pytest.mark.slow
def test_cli_design_against_certified_with_a_weight(tmp_path, capsys):
    code, out, err = run_cli(capsys, "design", _toml(tmp_path, '["vel"]'), "--against",
                             "certified", "--json")
    assert code == 0, err
    d = json.loads(out)
    K, obj = _brute_force_K(E2)
    assert d["decoys"] == K and d["objective"] == pytest.approx(obj, rel=1e-8)
    assert d["trace_P_open_loop"] == pytest.approx(float(np.trace(E2 @ _pieces()[2])),
                                                   rel=1e-9)


@pytest.mark.slow
def test_mmse_design_with_a_weight_measures_weighted_errors():
    """``design --against mmse`` on weighted errors: its J is the weighted Lemma 2 value at
    its mu, its measured error is within the weighted open loop's reach, and a decoy
    candidate's measurement is the weighted attack table's mmse cell on the same paths."""
    doc = _doc(E1.tolist())
    doc["design"]["eaves_epsilon"] = 0.15
    d = eg.design_scheme(eg.Spec.from_dict(doc), against="mmse", paths=200, steps=60).design
    top = float(np.trace(E1 @ _pieces()[2]))
    assert d.trace_P_open_loop == pytest.approx(top, rel=1e-9)
    assert_allclose(d.J, _ref_lemma2(E1, GAMMA_BAR, d.mu), rtol=1e-8, atol=0)
    assert d.J <= 0.9 * top * (1 + 1e-12) and d.eaves_error_ci[0] >= 0.85 * top
    floors = {c["encoding"]: c for c in d.candidates if c["encoding"].startswith("decoy")}
    assert floors
    for name, c in floors.items():  # every measured decoy candidate is above its floor
        K = int(name.split(":")[1])
        lab = _ref_floors(E1, K, GAMMA_E, 61)[1][1:][30:].mean()  # burn-in min(50, 60 // 2)
        assert c["eaves_error_ci"][1] >= lab


# -- Gilbert-Elliott ---------------------------------------------------------------------------

def _bursty(W):
    spec = eg.Spec.from_toml(Path(__file__).resolve().parents[2] / "examples" / "bursty.toml")
    return dataclasses.replace(spec, plants=(dataclasses.replace(spec.plants[0], W=W),))


def test_bursty_attack_and_floor_weight_linearly():
    """Over Gilbert-Elliott chains, the per-state tables (same paths) add up to the
    unweighted one: cells, J, oracle and the Markov-modulated floor."""
    run = {**RUN, "noises": ("paper", "decoy:2"), "eavesdroppers": ("naive", "mmse", "tracks")}
    n = _bursty(None).plant.A.shape[0]
    tabs = [eg.attack(_bursty(np.diag(np.eye(n)[i])), **run).table for i in range(n)]
    plain = eg.attack(_bursty(None), **run).table
    for j, c in enumerate(plain.cells):
        assert_allclose(sum(t.cells[j].mse for t in tabs), c.mse, rtol=1e-9, atol=0)
    for f in ("J", "oracle", "floor_window"):
        for nz, v in getattr(plain, f).items():
            assert_allclose(sum(getattr(t, f)[nz] for t in tabs), v, rtol=1e-9, atol=0)
    lab = plain.certificate["decoy:2"]["labelled"]
    assert_allclose(sum(t.certificate["decoy:2"]["labelled"] for t in tabs), lab, rtol=1e-9)
    t0 = tabs[0]
    lo, hi = t0.cell("decoy:2", "tracks").mse_ci
    assert lo <= t0.floor_window["decoy:2"] <= hi


@pytest.mark.slow
def test_bursty_certified_design_with_a_weight_uses_the_weighted_floor():
    from eavesguard.models.eavesdroppers.labelled import labelled_floor
    from eavesguard.models.expectations.steady import steady_state

    spec = _bursty(np.diag([1.0, 0.0]))
    d = eg.design_scheme(spec, against="certified").design
    ss = steady_state(spec.plant)
    ge = spec.channel.nominal().loss_chains()[2]
    assert d.certified_eaves_error == pytest.approx(labelled_floor(ss, d.decoys, ge), rel=1e-9)
    plain = steady_state(_bursty(None).plant)
    other = steady_state(_bursty(np.diag([0.0, 1.0])).plant)
    assert labelled_floor(ss, d.decoys, ge) + labelled_floor(other, d.decoys, ge) == \
        pytest.approx(labelled_floor(plain, d.decoys, ge), rel=1e-12)


def test_the_weighted_error_kernel_is_numpy_e_W_e():
    """``record_weighted_errors`` against ``tr(W P_bar) + (x - x_hat)' W (x - x_hat)``."""
    from eavesguard.models.eavesdroppers.kernels import record_weighted_errors
    from eavesguard.models.linalg.factor import psd_factor

    rng = np.random.default_rng(5)
    x, x_hat = rng.standard_normal((7, 3)), rng.standard_normal((7, 2, 3))
    W = np.outer([1.0, -2.0, 0.5], [1.0, -2.0, 0.5]) + np.diag([0.0, 0.3, 0.0])
    F = np.ascontiguousarray(psd_factor(W).T)
    path_sum = np.zeros((7, 2))
    step_sum, step_sq = np.zeros(2, dtype=np.int64), np.zeros(2, dtype=np.int64)
    record_weighted_errors(x, x_hat, F, 0.25, 0.5, True, path_sum, step_sum, step_sq,
                           2.0**32, 2.0**20)
    d = x[:, None, :] - x_hat
    want = 0.25 + np.einsum("pvi,ij,pvj->pv", d, W, d)
    assert_allclose(path_sum, want, rtol=1e-12, atol=0)
    assert_allclose(step_sum / 2.0**32, (0.5 * want).sum(axis=0), rtol=1e-9, atol=0)
    assert_allclose(step_sq / 2.0**20, ((0.5 * want) ** 2).sum(axis=0), rtol=1e-5, atol=0)
