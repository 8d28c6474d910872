"""The keyed indicator u_k of eq:scheme / eq:muchoice (models/system/indicator.py, theory §6)."""

import hashlib
import pickle
import struct

import numpy as np
import pytest

from eavesguard.models.base.errors import SpecError
from eavesguard.models.system.indicator import (
    KeyedIndicator,
    bernoulli_threshold,
    key_fingerprint,
    parse_key,
    random_key,
)

KEY_A = bytes(range(32))
KEY_B = bytes(range(1, 33))


def binomial_band(p, n, z=5.0):
    """``n p +- z sqrt(n p (1 - p))``: a 5-sigma band for a binomial count."""
    sd = np.sqrt(n * p * (1 - p))
    return n * p - z * sd, n * p + z * sd


@pytest.mark.parametrize("mu, expected", [
    (0.0, 0),                              # mu = 0: never noise, exactly
    (0.5, 1 << 63),                        # exact binary fractions
    (0.25, 1 << 62),
    (0.8125, 13 << 60),                    # 13/16
    (2.0**-70, 0),                         # below the 2^-64 grid: rounds to 0
    (3 * 2.0**-66, 1),                     # 0.75 * 2^-64 rounds up to 1
    (1 - 2.0**-53, (1 << 64) - (1 << 11)),  # largest float below 1
])
def test_threshold_is_exact_round_of_mu_times_2_64(mu, expected):
    assert bernoulli_threshold(mu) == expected


@pytest.mark.parametrize("mu", [1.0, -0.1, float("nan")])
def test_threshold_rejects_mu_outside_unit_interval(mu):
    with pytest.raises(SpecError, match=r"mu must be in \[0, 1\)"):
        bernoulli_threshold(mu)


@pytest.mark.parametrize("mu", [0.1, 0.5, 0.8])
def test_frequency_of_noise_is_mu_within_binomial_band(mu):
    ind = KeyedIndicator(KEY_A, mu)
    mask = ind.noise_mask(range(100), 0, 2000)
    lo, hi = binomial_band(mu, mask.size)
    assert lo <= mask.sum() <= hi
    # and path by path the rate is also mu (each path has its own sequence)
    lo1, hi1 = binomial_band(mu, 2000, z=5.5)
    assert np.all((mask.sum(axis=1) >= lo1) & (mask.sum(axis=1) <= hi1))


def test_mu_zero_never_sends_noise():
    assert not KeyedIndicator(KEY_A, 0.0).noise_mask(range(50), 0, 500).any()


def test_lazy_comparison_equals_full_64_bit_comparison():
    # mu with threshold high byte 0xcc: ties (high byte == 0xcc) occur w.p. 1/256
    mu = 0.8
    ind = KeyedIndicator(KEY_A, mu)
    paths, steps = range(12), 200
    words = ind.words(paths, 0, steps)
    ties = (words >> np.uint64(56)) == np.uint64(ind.threshold >> 56)
    assert ties.sum() >= 3  # the tie branch is exercised
    expected = words < np.uint64(ind.threshold)
    np.testing.assert_array_equal(ind.noise_mask(paths, 0, steps), expected)


def test_words_follow_the_prf_definition_of_spec_section_6():
    # independent reference: one hashlib call per word, straight from the definition
    def word(key, p, k):
        hi = hashlib.blake2b(struct.pack("<QQ", p, k // 64), key=key, digest_size=64,
                             person=b"eavesguard:u:hi").digest()[k % 64]
        lo = hashlib.blake2b(struct.pack("<QQ", p, k), key=key, digest_size=8,
                             person=b"eavesguard:u:lo").digest()[:7]
        return (hi << 56) | int.from_bytes(lo, "big")

    ind = KeyedIndicator(KEY_A, 0.8)
    paths, start, count = [0, 3, 1025], 60, 9  # crosses a 64-step block
    ref = np.array([[word(KEY_A, p, start + j) for j in range(count)] for p in paths],
                   dtype=np.uint64)
    np.testing.assert_array_equal(ind.words(paths, start, count), ref)
    np.testing.assert_array_equal(ind.noise_mask(paths, start, count),
                                  ref < np.uint64(ind.threshold))
    # worker processes get the indicator by pickling: same key, same words
    again = pickle.loads(pickle.dumps(ind))
    assert again == ind and again.fingerprint == ind.fingerprint
    np.testing.assert_array_equal(again.words(paths, start, count), ref)


def test_words_are_uniform_64_bit():
    w = KeyedIndicator(KEY_A, 0.5).words(range(4), 0, 250).ravel()
    # each bit is fair: 1000 words, 64 bits -> per-bit counts within 5 sigma of 500
    bits = ((w[:, None] >> np.arange(64, dtype=np.uint64)) & np.uint64(1)).sum(axis=0)
    lo, hi = binomial_band(0.5, w.size)
    assert np.all((bits >= lo) & (bits <= hi))


def test_same_key_same_sequence_and_windows_agree():
    a = KeyedIndicator(KEY_A, 0.3).noise_mask([0, 5, 7], 0, 300)
    b = KeyedIndicator(bytes(KEY_A), 0.3).noise_mask([0, 5, 7], 0, 300)
    np.testing.assert_array_equal(a, b)
    # any step window and any path subset gives the same bits
    part = KeyedIndicator(KEY_A, 0.3).noise_mask([7, 0], 37, 200)
    np.testing.assert_array_equal(part, a[[2, 0], 37:237])


@pytest.mark.parametrize("mu", [0.3, 0.5])
def test_different_keys_and_paths_give_unrelated_sequences(mu):
    n_paths, steps = 50, 2000
    a = KeyedIndicator(KEY_A, mu).noise_mask(range(n_paths), 0, steps)
    b = KeyedIndicator(KEY_B, mu).noise_mask(range(n_paths), 0, steps)
    p_agree = 1 - 2 * mu * (1 - mu)  # independent Bernoulli(mu) pairs
    lo, hi = binomial_band(p_agree, a.size)
    assert lo <= (a == b).sum() <= hi
    # different paths under one key are unrelated too
    c = KeyedIndicator(KEY_A, mu).noise_mask(range(n_paths, 2 * n_paths), 0, steps)
    assert lo <= (a == c).sum() <= hi


def _small_seed_predictions(mu, seeds, count):
    """What an eavesdropper guessing a small integer seed would predict for ``u_k = 0``.

    For each seed, the first ``count`` decisions of four numpy recipes:
    ``Generator.random() < mu``, ``Generator.integers(0, 2)`` (bits),
    ``RandomState.random_sample() < mu`` and ``RandomState.randint(0, 2)``.
    Returns a ``(4, seeds, count)`` bool array.
    """
    out = np.empty((4, seeds, count), dtype=bool)
    rs = np.random.RandomState()
    for s in range(seeds):
        g = np.random.default_rng(s)
        state = g.bit_generator.state
        out[0, s] = g.random(count) < mu
        g.bit_generator.state = state  # the same seed's first draws again
        out[1, s] = g.integers(0, 2, count) == 1
        rs.seed(s)  # legacy seeding, as np.random.seed(s) / RandomState(s)
        out[2, s] = rs.random_sample(count) < mu
        rs.seed(s)
        out[3, s] = rs.randint(0, 2, count) == 1
    return out


def _best_agreement(predictions, bits):
    """Most decisions (of ``count``) any prediction gets right on any path, either polarity."""
    X = predictions.reshape(-1, predictions.shape[-1]).astype(np.float32)
    B = bits.astype(np.float32)
    agree = X @ B.T + (1 - X) @ (1 - B).T  # exact: small integers in float32
    count = bits.shape[1]
    return int(np.maximum(agree, count - agree).max())


@pytest.mark.slow
def test_not_reproducible_from_numpy_seeded_with_small_integers():
    mu, paths, count, seeds = 0.5, 8, 64, 1 << 16
    bits = KeyedIndicator(KEY_A, mu).noise_mask(range(paths), 0, count)
    pred = _small_seed_predictions(mu, seeds, count)
    np.testing.assert_array_equal(pred[0, 7], np.random.default_rng(7).random(count) < mu)
    np.testing.assert_array_equal(pred[2, 7],
                                  np.random.RandomState(7).random_sample(count) < mu)
    # positive control: bits that did come from a small seed are found, all 64 of them
    planted = np.vstack([bits[:-1], np.random.RandomState(40_000).randint(0, 2, count) == 1])
    assert _best_agreement(pred, planted) == count
    # The PRF's bits are independent of every prediction: each of the
    # 4 recipes x 2^16 seeds x 8 paths x 2 polarities = 2^22 comparisons
    # agrees on Binomial(64, 1/2) of the 64 decisions, and
    # P(Bin(64, 1/2) >= 57) = 3.8e-11, so a sound indicator exceeds 56 with
    # probability below 2^22 x 3.8e-11 = 1.6e-4 (union bound); the typical
    # best is about 51 (53 here) and below 40 only if the comparison were broken.
    # With the fixed key the result is deterministic.
    best = _best_agreement(pred, bits)
    assert 40 <= best <= 56, best


def test_key_parsing_and_errors():
    assert parse_key("00" * 16) == bytes(16)
    assert parse_key(KEY_A) == KEY_A
    with pytest.raises(SpecError, match="at least 16 bytes"):
        parse_key("abcd")
    with pytest.raises(SpecError, match="must be a hex string"):
        parse_key("zz" * 16, "--key")
    with pytest.raises(SpecError, match="at most 64 bytes"):
        parse_key("00" * 65)
    with pytest.raises(SpecError, match="hex string or bytes"):
        parse_key(12345)


def test_fingerprint_hides_the_key_and_random_keys_differ():
    ind = KeyedIndicator(KEY_A, 0.5)
    assert ind.fingerprint == key_fingerprint(KEY_A) and len(ind.fingerprint) == 16
    assert KEY_A.hex() not in repr(ind) and KEY_A.hex()[:16] != ind.fingerprint
    assert key_fingerprint(KEY_B) != ind.fingerprint
    k1, k2 = random_key(), random_key()
    assert len(k1) == 32 and k1 != k2
