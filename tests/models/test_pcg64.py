"""The compiled PCG64 (models.montecarlo.pcg64) draws numpy's words, in numpy's order.

The compiled Monte Carlo loop takes every random number from it, so each of its
three fills is checked against the expression of the numpy loop on the same
generators: raw words, arrivals against thresholds (including 0 and 2^64 - 1), and
the float32 Box-Muller uniforms; and a stream continued over several calls.
"""

from __future__ import annotations

import numpy as np
import pytest

from eavesguard.models.montecarlo.pcg64 import (
    fill_received,
    fill_uniforms,
    fill_words,
    states_of,
)
from eavesguard.models.system.indicator import KeyedIndicator

D = np.float32


def _gens(seed, nb):
    return [np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(b,))))
            for b in range(nb)]


@pytest.mark.parametrize("seed", [0, 7, 2**63 + 5])
def test_words_and_arrivals_are_random_raw_over_continued_calls(seed):
    ours, ref = states_of(_gens(seed, 3)), _gens(seed, 3)
    thr = np.array([0, 1, 2**62, 2**63, 3 * 2**62, 2**64 - 2, 2**64 - 1], dtype=np.uint64)
    for _ in range(3):  # each call continues the streams where the last one stopped
        words = np.empty((3, 5, 64), dtype=np.uint64)
        fill_words(ours, words)
        got = np.empty((3, thr.size, 64), dtype=bool)
        fill_received(ours, thr, got)
        for b, g in enumerate(ref):
            np.testing.assert_array_equal(words[b], g.bit_generator.random_raw((5, 64)))
            np.testing.assert_array_equal(
                got[b], g.bit_generator.random_raw((thr.size, 64)) >= thr[:, None])
    assert got[:, 0].all() and not got[:, -1].any()  # threshold 0 always arrives


def test_uniforms_are_the_numpy_loops_float32_uniforms():
    ours, ref = states_of(_gens(11, 2)), _gens(11, 2)
    u1, theta = np.empty((2, 5000), dtype=D), np.empty((2, 5000), dtype=D)
    fill_uniforms(ours, u1, theta)
    for b, g in enumerate(ref):
        u = g.bit_generator.random_raw(5000).view(np.uint32)
        a = u[0::2].astype(D)
        a += D(0.5)
        a *= D(2.0**-32)
        t = u[1::2].astype(D)
        t *= D(2.0 * np.pi * 2.0**-32)
        np.testing.assert_array_equal(u1[b], a)
        np.testing.assert_array_equal(theta[b], t)
    assert 0.0 < u1.min() and u1.max() <= 1.0 and 0.0 <= theta.min() < theta.max() < 2 * np.pi


@pytest.mark.parametrize("mu", [0.8, 0.37, 1 / 256, 0.999])
@pytest.mark.parametrize("start, count", [(0, 64), (61, 70), (5, 3), (100, 200)])
def test_fused_noise_steps_are_the_noise_mask_transposed(mu, start, count):
    ind = KeyedIndicator(bytes(range(32)), mu)
    paths = np.arange(3000, 5000)
    got = ind.noise_steps(paths, start, count, compiled=True)
    np.testing.assert_array_equal(got, ind.noise_mask(paths, start, count).T)
    np.testing.assert_array_equal(ind.noise_steps(paths[::7], start, count),
                                  ind.noise_mask(paths[::7], start, count).T)
    hi = ind._high_bytes(paths, start, count)
    ties = (hi == ind.threshold >> 56).sum()  # 1/256 of the words: the low bits decide
    assert ties > 0.5 * paths.size * count / 256
