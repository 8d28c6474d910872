"""Exact delays of the Shiryaev detector when the attack's loss rate g is not gamma_bar
(theory §12.1), against Monte Carlo of the toolkit's own recursion."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from eavesguard.design.threshold.attack_loss import (
    check_attack_losses,
    parse_attack_loss,
    shiryaev_loss_sweep,
)
from eavesguard.design.threshold.exact import first_passage
from eavesguard.models.base.errors import SpecError
from eavesguard.models.detection.drift import critical_loss
from eavesguard.models.detection.shiryaev import (
    DetectorParameters,
    ShiryaevRecursion,
    channel_outcomes,
    log_odds_threshold,
)

PARAMS = DetectorParameters(0.2, 0.5, 5e-6)   # the built-in example's detector
H = 0.788                                       # its sampled design for pfa = 0.01


def _simulated_delays(g, *, attack_time, steps, paths, seed):
    """Alarm delays of the recursion on paths whose loss rate is g from attack_time on."""
    rng = np.random.default_rng(seed)
    lam = channel_outcomes(rng, gamma=0.2, gamma_bar=g, paths=paths, steps=steps,
                           change_time=attack_time)
    rec = ShiryaevRecursion(gamma=0.2, gamma_bar=0.5, kappa=5e-6, paths=paths)
    c = log_odds_threshold(H)
    tau = np.full(paths, -1)
    for k in range(1, steps + 1):
        rec.step(lam[:, k - 1])
        hit = (tau < 0) & (rec.log_odds <= c)
        tau[hit] = k
    return tau


@pytest.mark.slow
@pytest.mark.parametrize("g", [0.4, 0.3])
def test_exact_delay_at_another_loss_rate_agrees_with_simulation(g):
    attack, horizon, paths = 200, 3400, 3000
    sweep = shiryaev_loss_sweep(PARAMS, H, [g], attack_time=attack, horizon=horizon, grid=4096)
    tau = _simulated_delays(g, attack_time=attack, steps=horizon - 1, paths=paths, seed=7)
    fa = (tau > 0) & (tau < attack)
    detected = tau >= attack
    delays = tau[detected] - attack
    d = sweep.delay[0]
    se = delays.std(ddof=1) / math.sqrt(delays.size)
    assert abs(delays.mean() - d.mean) < 4 * se, (delays.mean(), d.mean, se)
    never = 1 - detected.sum() / (~fa).sum()
    assert abs(never - d.never) < 4 * math.sqrt(max(d.never, 1e-4) / paths) + 1e-3
    p = sweep.false_alarm_probability
    assert abs(fa.mean() - p) < 4 * math.sqrt(p * (1 - p) / paths) + 1e-3


def test_designed_rate_reproduces_the_existing_exact_method():
    sweep = shiryaev_loss_sweep(PARAMS, H, [0.5], attack_time=700, horizon=2000, grid=2048,
                                error_estimate=False)
    ref = first_passage(PARAMS, log_odds_threshold(H), change_time=700, steps=1999, grid=2048)
    fa = ref.alarm_pmf[:699].sum()
    assert_allclose(sweep.false_alarm_probability, fa, rtol=1e-12)
    pmf = ref.alarm_pmf[699:] / (1 - fa)
    assert_allclose(sweep.delay[0].mean, np.arange(pmf.size) @ pmf / pmf.sum(), rtol=1e-10)


@pytest.mark.slow
def test_built_in_example_delays_against_the_issue_simulation():
    """Issue 22 (2,000 simulated paths, the toolkit's recursion): about 37, 79, 160 and 534
    steps at g = 0.5, 0.4, 0.35, 0.3; the exact values here are 35.6, 77.2, 157.2, 535.4."""
    sweep = shiryaev_loss_sweep(PARAMS, H, [0.5, 0.4, 0.35, 0.3], attack_time=700,
                                horizon=8000)
    assert_allclose(sweep.mean_delay, [36.7, 79, 160, 534], rtol=0.04)
    assert np.all(np.diff(sweep.mean_delay) > 0)            # slower as the jammer eases off
    assert sweep.never[-1] < 1e-5
    assert sweep.critical_loss == pytest.approx(critical_loss(0.2, 0.5), rel=1e-15)


def test_delays_explode_below_the_critical_rate():
    g_star = critical_loss(0.2, 0.5)
    sweep = shiryaev_loss_sweep(PARAMS, H, [g_star - 0.06, g_star + 0.06], attack_time=700,
                                horizon=3000, grid=2048, error_estimate=False)
    assert sweep.never[0] > 0.05 > 1e-6 > sweep.never[1]
    assert sweep.mean_delay[0] > 5 * sweep.mean_delay[1]


@pytest.mark.parametrize("text, match", [
    ("0.5:0.3:5", "LO < HI"),
    ("0.3:0.3:5", "LO < HI"),
    ("0.3:0.5", "LO:HI:N"),
    ("0.3:0.5:1", "2 <= N"),
    ("a:b:c", "LO:HI:N"),
    ("high", "LO:HI:N or one"),
])
def test_attack_loss_parse_errors(text, match):
    with pytest.raises(SpecError, match=match):
        parse_attack_loss(text)


@pytest.mark.parametrize("rates", [[0.1], [0.2], [1.0], [0.3, 1.2]])
def test_attack_loss_outside_gamma_one_is_refused(rates):
    with pytest.raises(SpecError, match=r"must be in \(gamma, 1\)"):
        check_attack_losses(np.array(rates), 0.2)


def test_attack_loss_range_is_inclusive():
    assert_allclose(parse_attack_loss("0.25:0.5:6"), [0.25, 0.3, 0.35, 0.4, 0.45, 0.5])
    assert_allclose(parse_attack_loss("0.3"), [0.3])
