"""The drift of the Shiryaev log-odds at the true loss rate and the critical rate (theory §12.1)."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.optimize import brentq

from eavesguard.models.base.errors import SpecError
from eavesguard.models.detection.drift import critical_loss, log_odds_drift


def _mean_llr(gamma, gamma_bar, g):
    """E[log f0(lambda)/f1(lambda)] under P(lambda = 0) = g, summed over the two outcomes."""
    received = math.log((1 - gamma) / (1 - gamma_bar))
    lost = math.log(gamma / gamma_bar)
    return (1 - g) * received + g * lost


@pytest.mark.parametrize("gamma, gamma_bar, expected", [
    (0.2, 0.5, 0.339),   # the paper example, SPEC section 12 (printed to 3 digits)
    (0.2, 0.3, None),    # the detection example of sec:examples
    (0.01, 0.9, None),
    (0.6, 0.61, None),
])
def test_critical_loss_is_the_root_of_the_drift(gamma, gamma_bar, expected):
    g_star = critical_loss(gamma, gamma_bar)
    # independent: the root of the mean log-likelihood step, found numerically
    root = brentq(lambda g: _mean_llr(gamma, gamma_bar, g), gamma, gamma_bar, xtol=1e-14)
    assert_allclose(g_star, root, rtol=1e-12, atol=1e-14)
    assert gamma < g_star < gamma_bar
    if expected is not None:
        assert round(g_star, 3) == expected


def test_drift_is_minus_the_mean_log_likelihood_step_and_the_kl_divergences():
    gamma, gamma_bar = 0.2, 0.5
    g = np.linspace(0.0, 1.0, 11)
    assert_allclose(log_odds_drift(gamma, gamma_bar, g),
                    [-_mean_llr(gamma, gamma_bar, x) for x in g], rtol=1e-12, atol=1e-15)
    kl01 = gamma * math.log(gamma / gamma_bar) + (1 - gamma) * math.log(
        (1 - gamma) / (1 - gamma_bar))
    kl10 = gamma_bar * math.log(gamma_bar / gamma) + (1 - gamma_bar) * math.log(
        (1 - gamma_bar) / (1 - gamma))
    assert_allclose(log_odds_drift(gamma, gamma_bar, gamma), -kl01, rtol=1e-12)
    assert_allclose(log_odds_drift(gamma, gamma_bar, gamma_bar), kl10, rtol=1e-12)


def test_drift_refuses_bad_rates():
    with pytest.raises(SpecError, match="gamma_bar must be greater"):
        critical_loss(0.5, 0.2)
    with pytest.raises(SpecError, match=r"loss rate must be in \[0, 1\]"):
        log_odds_drift(0.2, 0.5, 1.5)
