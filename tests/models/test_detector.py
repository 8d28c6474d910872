"""Tests of models/detection/shiryaev.py: the Shiryaev posterior against direct Bayes, its
log-odds stability, stopping times, the moving-average baseline and the sampler."""

from __future__ import annotations

import itertools
import math
from decimal import Decimal, localcontext
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from eavesguard.models.base.errors import SpecError
from eavesguard.models.detection.shiryaev import (
    ShiryaevRecursion,
    channel_outcomes,
    log_odds_stopping_times,
    moving_average,
    moving_average_stopping_times,
    shiryaev_log_odds,
    shiryaev_posterior,
    stopping_times,
)


def bayes_no_change(lam, gamma, gamma_bar, kappa) -> Fraction:
    """P(k < Lambda | lambda_1..k) by enumerating Lambda = 1..k and 'Lambda > k', exactly."""
    g, gb, kp = Fraction(gamma), Fraction(gamma_bar), Fraction(kappa)
    k = len(lam)

    def f(obs, drop):
        return 1 - drop if obs else drop

    weights = []
    for change in range(1, k + 2):        # change = k + 1 stands for "Lambda > k"
        prior = (1 - kp) ** (change - 1) * kp if change <= k else (1 - kp) ** k
        like = Fraction(1)
        for i, obs in enumerate(lam, start=1):
            like *= f(obs, g) if i < change else f(obs, gb)
        weights.append(prior * like)
    return weights[-1] / sum(weights)


@pytest.mark.parametrize("gamma, gamma_bar, kappa", [
    (0.2, 0.3, 0.05),     # the paper's channel, a large prior rate
    (0.2, 0.5, 0.2),      # sec:relative's gamma_bar
    (0.01, 0.9, 1e-3),    # very informative observations
])
def test_posterior_matches_direct_bayes_on_all_short_sequences(gamma, gamma_bar, kappa):
    k = 8
    seqs = np.array(list(itertools.product([0, 1], repeat=k)))   # all 256 sequences
    M = shiryaev_posterior(seqs, gamma=gamma, gamma_bar=gamma_bar, kappa=kappa)
    ref = np.array([[float(bayes_no_change(s[:j + 1], gamma, gamma_bar, kappa))
                     for j in range(k)] for s in seqs[::17]])
    assert_allclose(M[::17], ref, rtol=1e-12, atol=1e-15)
    # The single-path code path agrees with the vectorised one.
    for s in seqs[::51]:
        assert_allclose(shiryaev_posterior(s, gamma=gamma, gamma_bar=gamma_bar, kappa=kappa),
                        M[np.flatnonzero((seqs == s).all(axis=1))[0]], rtol=1e-13, atol=0)


@settings(max_examples=60, deadline=None)
@given(gamma=st.floats(0.01, 0.9), gap=st.floats(0.01, 0.98), kappa=st.floats(1e-6, 0.5),
       lam=st.lists(st.integers(0, 1), min_size=1, max_size=10))
def test_posterior_matches_direct_bayes_property(gamma, gap, kappa, lam):
    gamma_bar = gamma + gap * (0.99 - gamma)          # gamma < gamma_bar < 1
    M = shiryaev_posterior(np.array(lam), gamma=gamma, gamma_bar=gamma_bar, kappa=kappa)
    ref = [float(bayes_no_change(lam[:j + 1], gamma, gamma_bar, kappa)) for j in range(len(lam))]
    assert_allclose(M, ref, rtol=1e-11, atol=1e-15)
    assert np.all((M >= 0) & (M <= 1))


def test_paper_lambda_one_formula_is_the_received_case():
    # The paper's M_k = N_k (1-kappa)(1-gamma) M_{k-1}, 1/N_k = (1-gamma_bar) +
    # (1-kappa)(gamma_bar-gamma) M_{k-1}, applies when lambda_k = 1.
    g, gb, kp = 0.2, 0.3, 0.01
    lam = np.array([1, 0, 1, 1, 0, 1])
    M = shiryaev_posterior(lam, gamma=g, gamma_bar=gb, kappa=kp)
    prev = np.concatenate([[1.0], M[:-1]])
    for j in np.flatnonzero(lam == 1):
        N = 1.0 / ((1 - gb) + (1 - kp) * (gb - g) * prev[j])
        assert_allclose(M[j], N * (1 - kp) * (1 - g) * prev[j], rtol=1e-13)


def test_streaming_recursion_equals_batch():
    rng = np.random.default_rng(1)
    lam = channel_outcomes(rng, gamma=0.2, gamma_bar=0.3, paths=5, steps=300, change_time=150)
    rec = ShiryaevRecursion(gamma=0.2, gamma_bar=0.3, kappa=1e-3, paths=5)
    assert np.all(np.isinf(rec.log_odds)) and np.all(rec.posterior == 1.0)
    out = np.column_stack([rec.step(lam[:, j]) for j in range(lam.shape[1])])
    assert rec.k == 300
    assert_allclose(out, shiryaev_posterior(lam, gamma=0.2, gamma_bar=0.3, kappa=1e-3),
                    rtol=1e-14, atol=0)
    assert_allclose(rec.log_odds, shiryaev_log_odds(lam, gamma=0.2, gamma_bar=0.3,
                                                    kappa=1e-3)[:, -1], rtol=1e-14)


def _decimal_log_odds(lam, gamma, gamma_bar, kappa, every):
    """High-precision M recursion (50 digits) in plain Python decimal."""
    with localcontext() as ctx:
        ctx.prec = 50
        g, gb, kp = Decimal(repr(gamma)), Decimal(repr(gamma_bar)), Decimal(repr(kappa))
        M, one = Decimal(1), Decimal(1)
        out = {}
        for j, obs in enumerate(lam):
            f0, f1 = (one - g, one - gb) if obs else (g, gb)
            a = (one - kp) * f0 * M
            M = a / (a + (one - (one - kp) * M) * f1)
            if (j + 1) % every == 0:
                out[j] = float((M / (one - M)).ln())
        return out


def test_log_odds_stable_for_tiny_kappa_over_1e5_steps():
    g, gb, kp = 0.2, 0.3, 1e-9
    rng = np.random.default_rng(7)
    lam = channel_outcomes(rng, gamma=g, gamma_bar=gb, paths=1, steps=100_000,
                           change_time=60_000)[0]
    L = shiryaev_log_odds(lam, gamma=g, gamma_bar=gb, kappa=kp)
    M = shiryaev_posterior(lam, gamma=g, gamma_bar=gb, kappa=kp)
    assert np.all(np.isfinite(L)) and np.all((M >= 0) & (M <= 1))
    ref = _decimal_log_odds(lam, g, gb, kp, every=997)
    idx = np.array(sorted(ref))
    assert_allclose(L[idx], [ref[i] for i in idx], rtol=1e-10, atol=1e-9)
    # Pre-change 1 - M stays ~ kappa-sized, resolved to full relative precision,
    # and far below 1 after the change.
    assert L[:60_000].max() <= -math.log(kp) + math.log(0.8 / 0.7) + 1e-12
    assert L[-1] < -500


def test_monotone_on_constant_sequences_and_fixed_point():
    g, gb, kp = 0.2, 0.3, 1e-9
    L1 = shiryaev_log_odds(np.ones(5000, int), gamma=g, gamma_bar=gb, kappa=kp)
    # All received: L_1 is the upper bound, then decreases to the fixed point of
    # r = (r + kappa) ell / (1 - kappa), r = exp(-L), ell = f1(1)/f0(1).
    assert np.all(np.diff(L1) <= 0)
    ell = 0.7 / 0.8
    r_star = kp * ell / (1 - kp - ell)
    assert_allclose(L1[-1], -math.log(r_star), rtol=1e-12)
    L0 = shiryaev_log_odds(np.zeros(2000, int), gamma=g, gamma_bar=gb, kappa=kp)
    assert np.all(np.diff(L0) < 0) and L0[-1] < -700


def test_stopping_times_first_crossing_and_never():
    M = np.array([[1.0, 0.5, 0.1, 0.05, 0.2],
                  [0.9, 0.9, 0.9, 0.9, 0.9],
                  [0.01, 0.5, 0.5, 0.5, 0.5]])
    assert stopping_times(M, 0.1).tolist() == [3, -1, 1]
    assert stopping_times(M[0], 0.05).tolist() == [4]
    L = np.log(M / (1 - M + 1e-300))
    assert log_odds_stopping_times(L[1:], 0.1).tolist() == [-1, 1]
    with pytest.raises(SpecError, match=r"h must be in \(0, 1\); got 1.5"):
        stopping_times(M, 1.5)


def test_moving_average_against_direct_means():
    rng = np.random.default_rng(3)
    lam = rng.random((4, 50)) < 0.7
    avg = moving_average(lam, 10)
    for k in (0, 5, 9, 10, 31, 49):
        lo = max(0, k - 9)
        assert_allclose(avg[:, k], lam[:, lo:k + 1].mean(axis=1), rtol=1e-14, atol=1e-15)
    seq = np.array([1] * 10 + [0] * 5 + [1] * 10)
    # Window 4: the average first drops to <= 0.5 at k = 12 (lambda_11, lambda_12 lost).
    assert moving_average_stopping_times(seq, 4, 0.5).tolist() == [12]
    assert moving_average_stopping_times(np.ones(20), 4, 0.5).tolist() == [-1]


def test_channel_outcomes_frequencies():
    rng = np.random.default_rng(11)
    lam = channel_outcomes(rng, gamma=0.2, gamma_bar=0.3, paths=2000, steps=100,
                           change_time=51)
    pre, post = lam[:, :50].mean(), lam[:, 50:].mean()
    sd = math.sqrt(0.25 / 100_000)
    assert abs(pre - 0.8) < 5 * sd and abs(post - 0.7) < 5 * sd
    per_path = channel_outcomes(rng, gamma=0.2, gamma_bar=0.99, paths=2, steps=40,
                                change_time=np.array([1, 1000]))
    assert per_path[0].mean() < 0.3 and per_path[1].mean() > 0.5
    assert channel_outcomes(rng, gamma=0.2, gamma_bar=0.3, paths=3, steps=4).shape == (3, 4)


@pytest.mark.parametrize("kw, match", [
    (dict(gamma=0.3, gamma_bar=0.3, kappa=1e-3), r"gamma_bar must be greater than .*gamma"),
    (dict(gamma=0.2, gamma_bar=0.3, kappa=0.0), r"detector.kappa must be in \(0, 1\); got 0"),
    (dict(gamma=0.2, gamma_bar=0.3, kappa=1.0), r"detector.kappa must be in \(0, 1\); got 1"),
    (dict(gamma=1.2, gamma_bar=0.3, kappa=1e-3), r"channel.gamma must be in \(0, 1\)"),
])
def test_bad_parameters(kw, match):
    with pytest.raises(SpecError, match=match):
        shiryaev_posterior(np.ones(3), **kw)
    with pytest.raises(SpecError, match=match):
        ShiryaevRecursion(paths=2, **kw)


def test_bad_observations():
    with pytest.raises(SpecError, match="only 0 .* and 1"):
        shiryaev_posterior(np.array([0, 2, 1]), gamma=0.2, gamma_bar=0.3, kappa=0.1)
    with pytest.raises(SpecError, match="non-empty"):
        shiryaev_posterior(np.zeros((2, 2, 2)), gamma=0.2, gamma_bar=0.3, kappa=0.1)
    rec = ShiryaevRecursion(gamma=0.2, gamma_bar=0.3, kappa=0.1, paths=2)
    with pytest.raises(SpecError, match=r"lam_k must have shape \(2,\)"):
        rec.step(np.ones(3))
