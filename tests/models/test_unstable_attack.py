"""Monte Carlo of an unstable plant (docs/theory.md §13): the attack table and the user.

References: the closed forms of models/expectations/unstable.py (themselves
checked against a plain-numpy simulation in test_unstable_expectations.py),
the labelled floor ``L_lab(s)`` (models/eavesdroppers/labelled.py, checked
there against its own reference simulation), Lemma 2's ``J``.  Intervals:
``+- 4`` standard errors where several steps are checked at once.
"""

from __future__ import annotations

import numpy as np
import pytest

from eavesguard.models.base.errors import SpecError
from eavesguard.models.eavesdroppers.unstable_table import simulate_unstable_attack
from eavesguard.models.expectations.steady import steady_state
from eavesguard.models.expectations.unstable import horizon_limit
from eavesguard.models.montecarlo.unstable import simulate_user_error
from eavesguard.models.system.plant import PlantSpec

KEY = "5a" * 16
Z_OVER_95 = 4.0 / 1.96  # half widths are 95 %; checks at several steps use 4 se


@pytest.fixture(scope="module")
def ss():
    # Lucke-Lu-Quevedo plant, both states measured (so K_f S K_f' is definite: the mmse
    # eavesdropper has a density for every packet)
    p = PlantSpec(A=[[1.2, 0.1], [0.0, 0.5]], C=np.eye(2), Q=[[0.6, 0.2], [0.2, 0.5]],
                  R=0.2 * np.eye(2), name="lucke")
    return steady_state(p, "decoy")


@pytest.fixture(scope="module")
def ss_iid(ss):
    return steady_state(ss.plant, "paper")


@pytest.fixture(scope="module")
def table(ss_iid):
    return simulate_unstable_attack(ss_iid, gamma_e=0.2, mu=0.3, horizon=30, paths=3000,
                                    seed=7, key=KEY)


@pytest.fixture(scope="module")
def decoy_table(ss):
    return simulate_unstable_attack(ss, gamma_e=0.2, mu=0.5, horizon=30, paths=3000, seed=8,
                                    key=KEY, decoys=1, iid=False)


def test_naive_oracle_prior_rows_match_their_closed_forms(table):
    for name in ("naive", "oracle", "prior"):
        r = table.row("iid", name)
        s = np.array([0, 4, 14, 29])
        assert np.all(np.abs(r.mean[s] - r.analytic[s]) <= Z_OVER_95 * r.half_width[s]), name


def test_mmse_against_iid_noise_approaches_the_oracle(table):
    mmse, oracle = table.row("iid", "mmse"), table.row("iid", "oracle")
    # common random numbers: the same paths; the oracle is a floor
    assert np.all(mmse.mean >= oracle.mean * (1 - 1e-9) - oracle.half_width)
    assert mmse.at_horizon == pytest.approx(oracle.at_horizon, rel=0.05)
    # s = 21 .. 30 on the same paths: the mmse eavesdropper within a few percent of the
    # oracle (the per-step errors are heavy tailed, q rho^4 = 0.91, so compare on common
    # random numbers rather than against the closed form)
    late = slice(20, 30)
    excess = np.sum(mmse.mean[late]) / np.sum(oracle.mean[late]) - 1
    assert -0.01 < excess < 0.05
    early = np.sum(mmse.mean[:10]) / np.sum(oracle.mean[:10]) - 1
    assert early > 0.05 and excess < early  # it approaches the oracle as the state grows
    assert mmse.growth_rate < 1.05 < table.row("iid", "naive").growth_rate


def test_labelled_row_is_the_floor_and_every_eavesdropper_stays_above(decoy_table):
    t = decoy_table
    lab = t.row("decoy:1", "labelled")
    assert np.all(np.abs(lab.mean - t.decoy_floor) <= Z_OVER_95 * lab.half_width)
    for name in ("naive", "labelled", "prior"):
        r = t.row("decoy:1", name)
        assert np.all(r.mean + Z_OVER_95 * r.half_width >= t.decoy_floor), name
        assert r.growth_rate == pytest.approx(1.44, rel=0.03)  # diverges at rho(A)^2


def test_horizon_beyond_float_range_refused_one_inside_simulated(ss_iid):
    top = horizon_limit(ss_iid)
    with pytest.raises(SpecError, match=f"the largest horizon that works is {top}"):
        simulate_unstable_attack(ss_iid, gamma_e=0.2, mu=0.3, horizon=top + 1, paths=4,
                                 seed=1, key=KEY, mmse=False)
    t = simulate_unstable_attack(ss_iid, gamma_e=0.2, mu=0.3, horizon=top, paths=200, seed=1,
                                 key=KEY, mmse=False)
    prior = t.row("iid", "prior")
    assert np.all(np.isfinite(prior.mean)) and np.all(np.isfinite(prior.half_width))
    assert prior.at_horizon > 1e270  # it did reach the top of the range
    # relative accuracy is that of the sample, not lost to overflow
    assert abs(prior.mean[-1] / prior.analytic[-1] - 1) < 0.3


def test_user_error_recursion_against_lemma_2(ss_iid):
    r = simulate_user_error(ss_iid, gamma_bar=0.3, mu=0.1, paths=400, steps=1500, burn_in=100,
                            seed=3, key=KEY)
    assert not r.heavy_tail  # a rho^4 = 0.37 * 2.07 < 1
    lo, hi = r.ci
    width = hi - lo
    assert lo - width <= r.analytic <= hi + width  # 95 % interval, doubled for one check
    assert r.se < 0.05 * r.mean
    with pytest.raises(SpecError, match="diverges at mu = 0.7"):
        simulate_user_error(ss_iid, gamma_bar=0.3, mu=0.7, paths=4, steps=10, burn_in=1,
                            seed=3, key=KEY)


@pytest.mark.slow
def test_mmse_at_a_long_horizon_is_finite_and_meets_the_oracle(ss_iid):
    # s up to 400: G_j's spread is ~ 1.44^400 = 1e63, beyond a relative definiteness test;
    # the filter still runs, and late on it tells every noise packet apart (the oracle)
    t = simulate_unstable_attack(ss_iid, gamma_e=0.2, mu=0.3, horizon=400, paths=60, seed=5,
                                 key=KEY)
    mmse, oracle = t.row("iid", "mmse"), t.row("iid", "oracle")
    assert np.all(np.isfinite(mmse.mean))
    late = slice(300, 400)
    assert np.sum(mmse.mean[late]) == pytest.approx(np.sum(oracle.mean[late]), rel=1e-6)
