"""The design against the worst jammer (theory §12.5): no worse than a brute-force grid over
(mu, h) at its worst g; the always-on encoding on the same window metric."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from eavesguard.design.threshold.detectors import shiryaev_detector
from eavesguard.design.transient.against_jammer import always_on_stream, design_against_jammer
from eavesguard.design.transient.jammer import window_metrics_against_loss
from eavesguard.models.expectations.steady import steady_state
from eavesguard.models.expectations.trajectory import expected_covariance_trajectory
from eavesguard.models.expectations.transient_window import WindowMetrics
from eavesguard.models.system.spec import Spec

DOC = {"plant": {"A": [[0.5, 0.1], [0.4, 0.6]], "C": 1.0, "Q": 0.01, "R": 0.01},
       "channel": {"gamma": 0.2, "gamma_bar": 0.5, "gamma_e": 0.3, "gamma_e_passive": 0.6},
       "encoding": {"mu": 0.8}, "design": {"window": 60, "legit_budget": 0.95},
       "detector": {"kappa": 1e-3, "attack_time": 150, "horizon": 500, "pfa": 0.05,
                    "paths": 4000}}
LOSSES = np.array([0.3, 0.4, 0.5])


@pytest.fixture(scope="module")
def spec():
    return Spec.from_dict(DOC)


@pytest.fixture(scope="module")
def result(spec):
    return design_against_jammer(spec.plant, spec.channel, spec.design, detector=spec.detector,
                                 losses=LOSSES, detectors=("shiryaev",), grid=512)


@pytest.mark.slow
def test_minimax_design_is_no_worse_than_a_brute_force_grid(spec, result):
    ss = steady_state(spec.plant, "paper")
    lo, hi = result.feasible_mu
    mus = np.linspace(lo, hi, 41)
    curve = spec.channel.eaves_loss_curve()
    best = -np.inf
    for h in result.scanned_h[::4]:                  # every fourth threshold evaluated
        d = shiryaev_detector(gamma=0.2, gamma_bar=0.5, kappa=1e-3, h=float(h))
        per_g = [m(mus) for m in window_metrics_against_loss(
            ss, d, LOSSES, curve(LOSSES), attack_time=150, window=60, grid=512)]
        worst = np.min([p["objective"] for p in per_g], axis=0)
        ok = np.max([p["user_window_mean"] for p in per_g], axis=0) <= result.budget
        if ok.any():
            best = max(best, float(worst[ok].max()))
    assert best > -np.inf
    assert result.best.worst_objective >= best - 1e-12
    assert result.best.threshold <= result.h_max * (1 + 1e-12)
    # the reported worst g is where the objective is smallest, and the budget holds there
    b = result.best
    assert b.worst_loss == LOSSES[int(np.argmin(b.objective))]
    assert np.all(b.user_window_mean <= result.budget * (1 + 1e-12))


def test_always_on_stream_is_the_encoding_from_step_one(spec):
    ss = steady_state(spec.plant, "paper")
    for g, ge in ((0.3, 0.5), (0.5, 0.3)):
        m = WindowMetrics(always_on_stream(ss, gamma=0.2, attack_loss=g, attack_time=150,
                                           steps=210), ss, gamma_e=ge, window=60)(0.8)
        tr = expected_covariance_trajectory(ss, gamma=0.2, gamma_bar=g, gamma_e=ge, mu=0.8,
                                            steps=210, attack_time=150, detection_time=1)
        assert_allclose(m["user_window_mean"][0], tr.trace_legit[150:210].mean(), rtol=1e-10)
        assert_allclose(m["eaves_window_mean"][0], tr.trace_eaves[150:210].mean(), rtol=1e-10)
        assert m["exposed_steps"][0] == 0.0


@pytest.mark.slow
def test_always_on_and_detection_compared_on_the_same_window_metric(result):
    a, b = result.always_on, result.best
    assert a.objective.shape == b.objective.shape == LOSSES.shape
    assert_allclose(result.gain_over_always_on, b.worst_objective - a.worst_objective)
    # the covert limit: always-on exposes nothing in the window, but pays before the attack
    assert np.all(a.exposed_steps == 0) and np.all(b.exposed_steps > 0)
    assert np.all(a.false_alarm_cost > b.false_alarm_cost)
