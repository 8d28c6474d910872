"""Exact transient expectations (models/transient*.py) against Monte Carlo of the whole loop.

The references are independent: the Monte Carlo engine (models/montecarlo/: simulated
plant, filter, channels, Shiryaev detector on the simulated arrivals, keyed indicator and
both estimators), the recursion of models/expectations/trajectory.py (mixed over alarm
times by hand, and its special cases), and the alarm-time law of design/threshold/exact.py.
Per-step comparisons use a Bonferroni band over all steps (family-wise level 1 %); window
averages and counts use 4.5 standard errors, as tests/models/test_montecarlo.py.  Seeds are fixed,
so a pass is reproducible; the independence shortcut is rejected by the same runs.
"""

import numpy as np
import pytest
from scipy.stats import norm

from eavesguard.design.threshold.exact import first_passage
from eavesguard.models.base.errors import SpecError
from eavesguard.models.detection.shiryaev import DetectorParameters
from eavesguard.models.expectations.steady import steady_state
from eavesguard.models.expectations.trajectory import expected_covariance_trajectory
from eavesguard.models.expectations.transient import alarm_stream, eaves_traces, legit_traces
from eavesguard.models.expectations.transient_window import transient_expectation
from eavesguard.models.montecarlo.engine import simulate
from eavesguard.models.system.plant import PlantSpec

KEY = "5a" * 32
Z = 4.5
PAPER = PlantSpec(A=[[0.5, 0.1], [0.4, 0.6]], C=np.eye(2), Q=0.01, R=0.01, name="paper")
#: A 3-state plant with a slow mode (0.9) and two outputs.
THREE = PlantSpec(A=[[0.9, 0.2, 0.0], [0.0, 0.7, 0.1], [0.1, 0.0, 0.5]],
                  C=[[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]], Q=0.01, R=0.02, name="three")
PAPER_DETECTION = {"gamma": 0.2, "gamma_bar": 0.3, "gamma_e": 0.3, "mu": 0.8}
THREE_CHANNEL = {"gamma": 0.1, "gamma_bar": 0.4, "gamma_e": 0.3, "mu": 0.7}
#: name: (plant, channels and mu, kappa, h, attack_time, steps).  The paper's detection
#: example (sec:examples: h = 3e-3, kappa = 5e-6, attack 700, horizon 2000) and variants
#: with an earlier attack and a 3-state plant, sized so that the alarm comes within the
#: horizon on almost every path (survival below 0.2 %).
CASES = {
    "paper-700": (PAPER, PAPER_DETECTION, 5e-6, 3e-3, 700, 2000),
    "paper-200": (PAPER, PAPER_DETECTION, 1e-4, 1e-2, 200, 1200),
    "three-700": (THREE, THREE_CHANNEL, 1e-5, 1e-2, 700, 1000),
    "three-200": (THREE, THREE_CHANNEL, 1e-4, 5e-2, 200, 500),
}
PATHS = 8192


def _kw(case):
    plant, channel, kappa, h, attack, steps = CASES[case]
    return plant, {**channel, "kappa": kappa, "h": h, "attack_time": attack}, steps


@pytest.fixture(scope="module")
def runs():
    """Exact expectation and Monte Carlo of every case, computed once."""
    out = {}
    for case in CASES:
        plant, kw, steps = _kw(case)
        ss = steady_state(plant, "paper")
        exact = transient_expectation(ss, **kw, steps=steps, window=steps - kw["attack_time"])
        mc = simulate(ss, **kw, paths=PATHS, steps=steps, seed=17, detector="shiryaev",
                      key=KEY, burn_in=kw["attack_time"])  # J_mc: the window average
        out[case] = (exact, mc)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES)
def test_per_step_means_match_monte_carlo(runs, case):
    exact, mc = runs[case]
    z = norm.ppf(1 - 0.01 / (2 * 2 * exact.steps))  # Bonferroni: 2 x steps comparisons
    for est, se, ref in ((mc.mse_legit, mc.mse_legit_se, exact.trace_legit),
                         (mc.mse_eaves, mc.mse_eaves_se, exact.trace_eaves)):
        dev = np.abs(est - ref) / se
        assert dev.max() <= z, (case, int(dev.argmax()), dev.max())
    assert 1.0 - exact.alarm_pmf.sum() < 2e-3  # the alarm comes within the horizon


@pytest.mark.parametrize("case", CASES)
def test_window_averages_match_and_the_independence_shortcut_does_not(runs, case):
    exact, mc = runs[case]
    assert abs(mc.J_mc - exact.user_window_mean) <= Z * mc.J_mc_se
    assert abs(mc.J_e_mc - exact.eaves_window_mean) <= Z * mc.J_e_mc_se
    shortcut = exact.trace_legit_independent[exact.attack_time:].mean()
    assert abs(mc.J_mc - shortcut) > Z * mc.J_mc_se, (case, (mc.J_mc - shortcut) / mc.J_mc_se)
    # the shortcut misses the correlation: alarms follow loss bursts, when P_k is large
    assert shortcut < exact.user_window_mean


@pytest.mark.parametrize("case", CASES)
def test_exposed_steps_and_false_alarms_match_the_simulated_alarms(runs, case):
    exact, mc = runs[case]
    tau, Lam, W = mc.detection_times, exact.attack_time, exact.window
    # window steps k = Lam .. Lam + W - 1 with the encoding off (tau >= k, or no alarm)
    exposed = np.where(tau < 0, W, np.clip(tau - Lam + 1, 0, W))
    assert abs(exposed.mean() - exact.exposed_steps) <= Z * exposed.std(ddof=1) / np.sqrt(
        tau.size)
    false = (tau >= 1) & (tau < Lam)
    p = exact.false_alarm_probability
    assert abs(false.mean() - p) <= Z * np.sqrt(max(p, 1.0 / tau.size) / tau.size)


@pytest.mark.slow
def test_false_alarm_cost_matches_monte_carlo_with_and_without_encoding():
    """Many false alarms (large h): the user's extra pre-attack error, paired paths."""
    kw = {**PAPER_DETECTION, "kappa": 1e-2, "h": 0.2, "attack_time": 150}
    ss = steady_state(PAPER, "paper")
    exact = transient_expectation(ss, **kw, steps=300, window=100)
    assert exact.false_alarm_probability > 0.2
    sims = [simulate(ss, **{**kw, "mu": mu}, paths=4096, steps=150, seed=23,
                     detector="shiryaev", key=KEY, keep_paths=4096) for mu in (kw["mu"], 0.0)]
    extra = (sims[0].samples.sq_err_legit - sims[1].samples.sq_err_legit).sum(axis=1)
    se = extra.std(ddof=1) / np.sqrt(extra.size)
    assert abs(extra.mean() - exact.false_alarm_cost) <= Z * se
    assert exact.false_alarm_cost > 10 * se  # a cost the simulation resolves


def test_alarm_law_is_the_threshold_designs_grid_law():
    params = DetectorParameters(0.2, 0.3, 1e-4)
    c = float(np.log(1e-2 / (1 - 1e-2)))
    stream = alarm_stream(steady_state(PAPER, "paper"), gamma=0.2, gamma_bar=0.3, kappa=1e-4,
                          h=1e-2, attack_time=200, steps=600, grid=1024)
    ref = first_passage(params, c, change_time=200, steps=599, grid=1024)
    np.testing.assert_allclose(stream.alarm_pmf[1:], ref.alarm_pmf, rtol=1e-10, atol=1e-15)
    assert stream.alarm_pmf[0] == 0.0


def test_eavesdropper_is_the_trajectory_mixed_over_alarm_times():
    """sum_t P(tau = t) E[P^e_k | encoding on from t + 1], term by term (docs/theory.md §9)."""
    ss = steady_state(THREE, "paper")
    kw = {"gamma": 0.1, "gamma_bar": 0.4, "kappa": 1e-3, "h": 0.05, "attack_time": 40}
    steps, mu, ge = 120, 0.7, 0.3
    stream = alarm_stream(ss, **kw, steps=steps, grid=512)
    mix = np.zeros(steps)
    for t in range(steps):  # tau = t; the encoding is on from t + 1 (never if t = steps - 1)
        weight = stream.alarm_pmf[t] if t < steps - 1 else stream.survival[steps - 2]
        if weight > 0:
            traj = expected_covariance_trajectory(
                ss, gamma=0.1, gamma_bar=0.4, gamma_e=ge, mu=mu, steps=steps,
                attack_time=40, detection_time=t + 1)
            mix += weight * traj.trace_eaves
    np.testing.assert_allclose(eaves_traces(stream, ss, mu, gamma_e=ge)[0], mix, rtol=1e-12,
                               atol=1e-15)


@pytest.mark.parametrize("h, attack, detection", [(1e-12, 199, None), (0.999999, 50, 2)])
def test_no_alarm_and_alarm_at_once_reduce_to_the_trajectory(h, attack, detection):
    """Tiny h, no attack in sight: no alarm (P < 1e-20); h above every posterior: tau = 1."""
    ss = steady_state(THREE, "paper")
    steps, mu = 200, 0.6
    stream = alarm_stream(ss, gamma=0.1, gamma_bar=0.4, kappa=1e-3, h=h, attack_time=attack,
                          steps=steps, grid=256)
    traj = expected_covariance_trajectory(ss, gamma=0.1, gamma_bar=0.4, gamma_e=0.3, mu=mu,
                                          steps=steps, attack_time=attack,
                                          detection_time=steps if detection is None
                                          else detection)
    np.testing.assert_allclose(legit_traces(stream, ss, mu)[0], traj.trace_legit, rtol=1e-12)
    np.testing.assert_allclose(eaves_traces(stream, ss, mu, gamma_e=0.3)[0], traj.trace_eaves,
                               rtol=1e-12)


def test_without_noise_the_user_does_not_depend_on_the_alarm():
    """mu = 0: the joint recursion sums back to the unencoded trajectory (bookkeeping check)."""
    ss = steady_state(PAPER, "paper")
    stream = alarm_stream(ss, gamma=0.2, gamma_bar=0.3, kappa=1e-3, h=0.1, attack_time=100,
                          steps=300, grid=512)
    traj = expected_covariance_trajectory(ss, gamma=0.2, gamma_bar=0.3, gamma_e=0.3, mu=0.0,
                                          steps=300, attack_time=100)
    np.testing.assert_allclose(legit_traces(stream, ss, 0.0)[0], traj.trace_legit, rtol=1e-12)


@pytest.mark.slow
def test_grid_error_estimate_covers_a_finer_grid():
    plant, kw, steps = _kw("paper-200")
    ss = steady_state(plant, "paper")
    coarse = transient_expectation(ss, **kw, steps=steps, window=300, grid=1024,
                                   error_estimate=True)
    fine = transient_expectation(ss, **kw, steps=steps, window=300, grid=8192)
    for name, err in coarse.grid_error.items():
        assert abs(getattr(coarse, name) - getattr(fine, name)) <= 10 * err + 1e-12, name


def test_result_dict_and_str():
    ss = steady_state(PAPER, "paper")
    r = transient_expectation(ss, **PAPER_DETECTION, kappa=1e-3, h=0.05, attack_time=100,
                              steps=200, window=50, grid=256)
    d = r.to_dict()
    assert d["objective"] == pytest.approx(r.eaves_window_mean - r.user_window_mean)
    assert "trace_legit" not in d and len(r.to_dict(series=True)["trace_legit"]) == 200
    assert set(r.metrics()) == {"mu", "h", "window", "user_window_mean", "eaves_window_mean",
                                "leakage", "exposed_steps", "false_alarm_cost",
                                "false_alarm_probability"}
    assert "\n" not in str(r) and "mu=0.8" in str(r)


@pytest.mark.parametrize("kw, match", [
    ({"window": 101}, r"design.window = 101 is longer than the horizon after the attack.*"
                      r"use design.window <= 100 or a detector.horizon >= 201"),
    ({"attack_time": 200}, "attack_time must be inside the horizon"),
    ({"mu": 1.0}, "mu"),
    ({"h": 0.0}, "h"),
])
def test_bad_input_names_the_field_and_the_fix(kw, match):
    ss = steady_state(PAPER, "paper")
    args = {**PAPER_DETECTION, "kappa": 1e-3, "h": 0.05, "attack_time": 100, "steps": 200,
            "window": 50, "grid": 64, **kw}
    with pytest.raises(SpecError, match=match):
        transient_expectation(ss, **args)
