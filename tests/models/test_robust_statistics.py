"""The robust detectors' statistics (theory §12.3) against brute-force definitions, and the
product grid's exact law against simulation."""

import itertools
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from eavesguard.models.base.errors import SpecError
from eavesguard.models.detection.pair_grid import PairGrid
from eavesguard.models.detection.robust import GridGLR, MixtureShiryaev, alarm_times

GAMMA, LOSSES, KAPPA = 0.2, (0.3, 0.5), 0.05


def _f(g, lam):
    return 1 - g if lam else g


def _posterior_brute_force(lam, weight):
    """P(Lambda > k | lambda_1..k) by summing the joint law over every change time and rate."""
    k = len(lam)
    no_change = (1 - KAPPA) ** k * math.prod(_f(GAMMA, x) for x in lam)
    changed = 0.0
    for nu in range(1, k + 1):          # Lambda = nu <= k
        prior = (1 - KAPPA) ** (nu - 1) * KAPPA
        pre = math.prod(_f(GAMMA, x) for x in lam[:nu - 1])
        for g, w in zip(LOSSES, (weight, 1 - weight), strict=True):
            changed += prior * w * pre * math.prod(_f(g, x) for x in lam[nu - 1:])
    return no_change / (no_change + changed)


def _glr_brute_force(lam):
    """max over the change time and the grid of the summed log-likelihood ratios (and 0)."""
    best = 0.0
    for nu in range(len(lam)):
        for g in LOSSES:
            best = max(best, sum(math.log(_f(g, x) / _f(GAMMA, x)) for x in lam[nu:]))
    return best


@pytest.mark.parametrize("weight", [0.5, 0.2])
def test_mixture_posterior_equals_the_bayes_sum(weight):
    rng = np.random.default_rng(5)
    det = MixtureShiryaev(GAMMA, LOSSES, KAPPA, weight=weight)
    for _ in range(5):
        lam = list(rng.random(25) < 0.6)
        x1, x2 = np.array([-np.inf]), np.array([-np.inf])
        for k in range(len(lam)):
            x1, x2 = det.step(x1, x2, lam[k])
            M = 1.0 / (1.0 + math.exp(float(det.statistic(x1, x2)[0])))
            assert_allclose(M, _posterior_brute_force(lam[:k + 1], weight), rtol=1e-10)


def test_glr_recursion_equals_the_max_over_change_times():
    det = GridGLR(GAMMA, LOSSES)
    for lam in itertools.islice(itertools.product([True, False], repeat=10), 0, 1024, 37):
        x1, x2 = np.array([0.0]), np.array([0.0])
        for k in range(len(lam)):
            x1, x2 = det.step(x1, x2, lam[k])
        assert_allclose(float(det.statistic(x1, x2)[0]), _glr_brute_force(lam), rtol=1e-12,
                        atol=1e-12)


def _passage(grid, attack, steps, post):
    pmf = np.zeros(steps)
    pmf[0], v = grid.first_step(1 - GAMMA)
    T0, T1 = grid.matrix(1 - GAMMA), grid.matrix(1 - post)
    for k in range(2, steps + 1):
        out = (T0 if k < attack else T1) @ v
        pmf[k - 1], v = out[0], out[1:]
    return pmf


@pytest.mark.parametrize("det", [MixtureShiryaev(GAMMA, LOSSES, 1e-3, h=0.6),
                                 GridGLR(GAMMA, LOSSES, b=4.0)], ids=["mixture", "glr"])
def test_product_grid_law_agrees_with_simulation(det):
    attack, steps, post, paths = 150, 300, 0.4, 20_000
    grid = PairGrid(det, 160)
    assert_allclose(grid.matrix(0.8).sum(axis=0), 1.0, rtol=1e-12)  # mass is conserved
    pmf = _passage(grid, attack, steps, post)
    tau = alarm_times(det, gamma=GAMMA, attack_loss=post, attack_time=attack, steps=steps,
                      paths=paths, rng=np.random.default_rng(11))
    fa_exact, fa_mc = pmf[:attack - 1].sum(), np.mean((tau > 0) & (tau < attack))
    se = math.sqrt(fa_exact * (1 - fa_exact) / paths)
    assert abs(fa_mc - fa_exact) < 4 * se + 2e-3, (fa_mc, fa_exact)
    assert 0.02 < fa_exact < 0.5                                      # a non-trivial check
    d = np.arange(steps - attack + 1)
    post_pmf = pmf[attack - 1:]
    mean_exact = d @ post_pmf / post_pmf.sum()
    ok = tau >= attack
    delays = tau[ok] - attack
    assert abs(delays.mean() - mean_exact) < 4 * delays.std() / math.sqrt(ok.sum()) + 0.5


def test_robust_detectors_refuse_bad_grids():
    with pytest.raises(SpecError, match="gamma < lo < hi"):
        GridGLR(0.2, (0.5, 0.3))
    with pytest.raises(SpecError, match="two loss rates"):
        MixtureShiryaev(0.2, (0.3,), 1e-3)
    with pytest.raises(SpecError, match="positive number"):
        GridGLR(0.2, (0.3, 0.5), b=-1.0)
