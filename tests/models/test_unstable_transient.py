"""The transient through the attack for an unstable plant (docs/theory.md §13,
"Transient"): the exact grid recursion against an independent numpy Monte Carlo of the
whole loop (arrivals, the Shiryaev detector on them, the user's and the naive
eavesdropper's error covariances per path), the window in absolute terms, refusals."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

import eavesguard as eg
from eavesguard.models.base.errors import SpecError

from conftest import assert_one_line_error, run_cli

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "unstable.toml"
DETECTOR = "\n[detector]\nkappa = 1e-3\nattack_time = 40\nhorizon = 80\nh = 0.05\n"


def _toml(tmp_path, encoding='noise = "paper"\nmu = 0.3', extra="window = 30\n"):
    text = EXAMPLE.read_text().replace('noise = "decoy"\ndecoys = 1', encoding)
    text = text.replace("horizon = 30", "horizon = 30\n" + extra) + DETECTOR
    f = tmp_path / "u.toml"
    f.write_text(text)
    return f


def _monte_carlo(spec, r, paths=20000, seed=3):
    """Per path: arrivals, the Shiryaev log-odds (eq:stop), the user's covariance
    (steady before the attack) and the naive eavesdropper's (public branch point at
    attack_time - 1); returns the per-step traces ``(paths, steps)``."""
    p, ch, det = spec.plant, spec.channel, spec.detector
    A, C, Q, R = p.A, p.C, p.Q, p.R
    M = scipy.linalg.solve_discrete_are(A.T, C.T, Q, R)
    P_bar = M - M @ C.T @ np.linalg.solve(C @ M @ C.T + R, C @ M)
    n = A.shape[0]
    g, gb, ge, mu, kap = ch.gamma, ch.gamma_bar, ch.gamma_e, r.mu, det.kappa
    # the user's steady covariance before the attack: X = g (A X A' + Q) + (1 - g) P_bar
    X = np.linalg.solve(np.eye(n * n) - g * np.kron(A, A),
                        (g * Q + (1 - g) * P_bar).reshape(-1)).reshape(n, n)
    rng = np.random.default_rng(seed)
    Lam, steps = det.attack_time, det.horizon
    loss = np.where(np.arange(steps) < Lam, g, gb)
    arrive = rng.random((paths, steps)) >= loss
    noise = rng.random((paths, steps)) < mu
    eaves_rx = rng.random((paths, steps)) >= ge
    L = np.full(paths, np.inf)
    tau = np.full(paths, steps)
    c = np.log(det.h / (1 - det.h))
    for k in range(1, steps):  # the detector starts at k = 1
        f0 = np.where(arrive[:, k], 1 - g, g)
        f1 = np.where(arrive[:, k], 1 - gb, gb)
        L = np.log1p(-kap) - np.log(np.exp(-L) + kap) + np.log(f0 / f1)
        tau = np.where((tau == steps) & (L <= c), k, tau)
    P = np.where(arrive[:, 0, None, None], P_bar, A @ X @ A.T + Q)
    Pi = P_bar.copy()
    Y = np.broadcast_to(P_bar, (paths, n, n)).copy()
    user, eaves = np.empty((paths, steps)), np.empty((paths, steps))
    user[:, 0], eaves[:, 0] = np.trace(P, axis1=1, axis2=2), np.trace(P_bar)
    for k in range(1, steps):
        sent_noise = (k > tau) & noise[:, k]
        est = arrive[:, k] & ~sent_noise
        P = np.where(est[:, None, None], P_bar, A @ P @ A.T + Q)
        user[:, k] = np.trace(P, axis1=1, axis2=2)
        if k >= Lam:
            Pi = A @ Pi @ A.T + Q  # the state given the branch point x_s(Lam - 1)
            rx = np.where(sent_noise[:, None, None], Pi + P_bar, P_bar)  # paper noise
            Y = np.where(eaves_rx[:, k, None, None], rx, A @ Y @ A.T + Q)
        eaves[:, k] = np.trace(Y, axis1=1, axis2=2)
    return user, eaves


@pytest.fixture(scope="module")
def unstable_run(tmp_path_factory):
    spec = eg.Spec.from_toml(_toml(tmp_path_factory.mktemp("u")))
    r = eg.transient(spec)
    return spec, r, _monte_carlo(spec, r.expectation)


def test_the_exact_transient_is_the_monte_carlo_of_the_whole_loop(unstable_run):
    """Every step of E tr P_k and E tr P^e_k within 4.5 standard errors of 20,000
    independent numpy paths (seed 3; the grid error is far smaller).  Steps where every
    path has the same value (the eavesdropper's tr P_bar before the attack) agree to
    rounding."""
    spec, r, (user, eaves) = unstable_run
    e = r.expectation
    for exact, mc in ((e.trace_legit, user), (e.trace_eaves, eaves)):
        se = mc.std(axis=0, ddof=1) / np.sqrt(mc.shape[0])
        z = (mc.mean(axis=0) - exact) / np.maximum(se, 1e-12 * np.abs(exact))
        assert np.all(np.abs(z) <= 4.5), np.max(np.abs(z))
    assert np.max(e.trace_eaves) / e.trace_eaves[e.attack_time] > 100  # it diverges


def test_the_window_of_an_unstable_plant_is_in_absolute_terms(unstable_run):
    spec, r, (user, eaves) = unstable_run
    e = r.expectation
    a = r.absolute
    sl = slice(e.attack_time, e.attack_time + e.window)
    assert r.leakage is None and e.trace_P_open_loop is None
    assert a["user_peak"] == pytest.approx(float(e.trace_legit[sl].max()), rel=1e-12)
    assert a["user_peak"] == pytest.approx(user[:, sl].mean(axis=0).max(), rel=0.03)
    assert a["legit_max"] == 10.0 and a["user_within_budget"] is (a["user_peak"] <= 10.0)
    T = spec.design.horizon
    mc = eaves[:, e.attack_time + T - 1]
    assert a["horizon"] == T
    assert abs(a["eaves_at_horizon"] - mc.mean()) <= 4.5 * mc.std(ddof=1) / np.sqrt(mc.size)
    assert a["growth_rate"] == pytest.approx(spec.plant.spectral_radius ** 2, rel=1e-12)
    assert r.user_window_mean == pytest.approx(float(e.trace_legit[sl].mean()), rel=1e-12)


def test_the_user_starts_in_its_steady_regime(unstable_run):
    """E tr P_0 is Lemma 2's steady value at gamma (mu = 0) exactly; it stays there until
    false alarms (probability about kappa a step) turn the encoding on."""
    from eavesguard.models.expectations.steady import legit_error_trace, steady_state

    spec, r, _ = unstable_run
    e = r.expectation
    ref = float(legit_error_trace(steady_state(spec.plant), spec.channel.gamma, 0.0))
    assert e.trace_legit[0] == pytest.approx(ref, rel=1e-10)
    assert np.allclose(e.trace_legit[:8], ref, rtol=1e-6, atol=0)
    assert e.trace_legit[e.attack_time + 5] > 1.5 * ref  # the attack shows


def test_cli_transient_of_an_unstable_plant(tmp_path, capsys):
    code, out, err = run_cli(capsys, "transient", str(_toml(tmp_path)), "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["leakage"] is None and d["absolute"]["horizon"] == 30
    assert d["absolute"]["eaves_at_horizon"] > 100 * d["user_window_mean"]
    code, out, err = run_cli(capsys, "transient", str(_toml(tmp_path)), "--out",
                             str(tmp_path / "f"))
    assert code == 0, err
    assert "tr P_OP = undefined (unstable plant)" in out and "eaves_at_horizon" in out
    assert (tmp_path / "f" / "transient.png").is_file()


def test_the_unstable_transient_figure_is_on_a_log_axis(unstable_run):
    _, r, _ = unstable_run
    ax = r.plot().axes[0]
    assert ax.get_yscale() == "log"
    e = r.expectation
    pad = max(2, e.window // 5)
    assert ax.get_xlim() == (e.attack_time - pad, e.attack_time + e.window - 1 + pad)


@pytest.mark.parametrize("encoding, extra, match", [
    ('noise = "decoy"\ndecoys = 1', "window = 30\n", "needs i.i.d. noise of a finite"),
    ('noise = "matched"\nmu = 0.3', "window = 30\n", "needs i.i.d. noise of a finite"),
    ('noise = "paper"\nmu = 0.3', "window = 30\n", None),
])
def test_unstable_transient_refusals_are_one_line(tmp_path, capsys, encoding, extra, match):
    code, _, err = run_cli(capsys, "transient", str(_toml(tmp_path, encoding, extra)))
    if match is None:
        assert code == 0, err
    else:
        assert_one_line_error(code, err, match)


def test_an_unstable_transient_with_a_weight_is_refused(tmp_path, capsys):
    text = _toml(tmp_path).read_text().replace("R = [[0.2, 0.0], [0.0, 0.2]]",
                                               "R = [[0.2, 0.0], [0.0, 0.2]]\nW = [\"x\"]")
    text = text.replace('name = "Lucke-Lu-Quevedo"',
                        'name = "Lucke-Lu-Quevedo"\nstates = ["x", "v"]')
    f = tmp_path / "w.toml"
    f.write_text(text)
    code, _, err = run_cli(capsys, "transient", str(f))
    assert_one_line_error(code, err, "(an error weight) is not supported for an unstable plant")


def test_a_horizon_past_the_detector_horizon_is_refused(tmp_path):
    text = _toml(tmp_path).read_text().replace("horizon = 30\n", "horizon = 45\n", 1)
    f = tmp_path / "v.toml"
    f.write_text(text)
    with pytest.raises(SpecError, match="design.horizon = 45 steps after the attack go past"):
        eg.transient(eg.Spec.from_toml(f))


def test_design_transient_of_an_unstable_plant_is_refused_saying_why(tmp_path, capsys):
    code, _, err = run_cli(capsys, "design", "--transient", str(_toml(tmp_path)))
    assert_one_line_error(code, err, "relative to tr P_OP, undefined for an unstable plant")
    with pytest.raises(SpecError, match="use 'eavesguard design' .legit_max, horizon. for mu"):
        eg.design_transient(eg.Spec.from_toml(_toml(tmp_path)))
