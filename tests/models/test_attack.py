"""Eavesdroppers who know the scheme, decoys and the certificate (docs/theory.md §5).

Monte Carlo at fixed seeds with 95 % t intervals over paths (per-step values:
``+- 3.5`` standard errors, since several steps are checked at once).
References: the oracle's analytic error (a Lyapunov fixed point), the
certificate ``L_K(s)`` (a finite sum), and paired differences on common
random numbers between estimators of the same paths.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import binom

from eavesguard.models.base.errors import SpecError
from eavesguard.models.eavesdroppers.decoys import (
    KeyedTrackChoice,
    certificate_bound,
    certificate_steady,
    innovation_sum_covariance,
    oracle_error,
    parse_encoding_name,
)
from eavesguard.models.eavesdroppers.estimators import LABELLED
from eavesguard.models.eavesdroppers.table import choose_window, simulate_attack
from eavesguard.models.expectations.steady import steady_state

from conftest import random_stable_plant

KEY = "0f" * 16
Z_STEP = 3.5  # per-step checks at several steps: a wide, fixed band


@pytest.fixture(scope="module")
def table(paper_ss):
    """All eavesdroppers, paper plant, gamma_e = 0.3, mu = 0.8, four encodings."""
    return simulate_attack(paper_ss, gamma_e=0.3, gamma_bar=0.5, mu=0.8,
                           noises=("paper", "matched", "decoy:1", "decoy:3"), paths=2048,
                           steps=260, burn_in=60, seed=11, key=KEY, window=16, hypotheses=16)


@pytest.mark.slow
def test_oracle_matches_analytic(table, paper_ss):
    for nz in table.noises:
        c = table.cell(nz, "oracle")
        ref = oracle_error(paper_ss, 0.3, table.mu[nz])
        assert c.mse_ci[0] <= ref <= c.mse_ci[1], (nz, c.mse_ci, ref)
        assert table.oracle[nz] == pytest.approx(ref, rel=1e-12)


def _window_mean(table, nz):
    return float(np.mean(table.certificate_steps[nz][table.burn_in:]))


@pytest.mark.parametrize("steps_after", [0, 1, 3, 10, 40])
def test_full_information_equals_certificate_per_step(table, steps_after):
    for nz in ("decoy:1", "decoy:3"):
        c = table.cell(nz, "full")
        ref = table.certificate_steps[nz][steps_after]
        assert abs(c.step_mean[steps_after] - ref) <= Z_STEP * c.step_se[steps_after], nz


def test_full_information_equals_certificate_steady(table, paper_ss):
    for nz, K in (("decoy:1", 1), ("decoy:3", 3)):
        c = table.cell(nz, "full")
        assert c.mse_ci[0] <= _window_mean(table, nz) <= c.mse_ci[1]
        assert table.certificate[nz]["full"] == pytest.approx(certificate_steady(paper_ss, K))
        # the window average of L_K(s) is L_K up to A^60 on this plant
        assert _window_mean(table, nz) == pytest.approx(table.certificate[nz]["full"],
                                                        rel=1e-9)


def test_random_plant_certificate():
    plant = random_stable_plant(np.random.default_rng(5), 3, 2, rho=0.8)
    ss = steady_state(plant)
    tab = simulate_attack(ss, gamma_e=0.2, gamma_bar=0.5, mu=0.5,
                          noises=("decoy:1", "decoy:2"), eavesdroppers=("full", "tracks"),
                          paths=2048, steps=120, burn_in=40, seed=3, key=KEY)
    for nz in tab.noises:
        full, tracks = tab.cell(nz, "full"), tab.cell(nz, "tracks")
        ref = tab.certificate_steps[nz]
        for s in (0, 2, 5, 30):
            assert abs(full.step_mean[s] - ref[s]) <= Z_STEP * full.step_se[s], (nz, s)
            assert tracks.step_mean[s] + Z_STEP * tracks.step_se[s] >= ref[s], (nz, s)
        assert full.mse_ci[0] <= _window_mean(tab, nz) <= full.mse_ci[1]


def test_every_eavesdropper_above_the_floors(table):
    """Above the oracle; on decoys above L_K (all but the oracle, which has the key) and
    above the labelled floor L_lab, per step and over the window (all but the oracle and
    the full-information row, which are told more than the labelled eavesdropper)."""
    for c in table.cells:
        assert c.mse_ci[1] >= table.oracle[c.noise], (c.noise, c.eavesdropper)
        if c.noise.startswith("decoy") and c.eavesdropper != "oracle":  # oracle: has the key
            ref = table.certificate_steps[c.noise]
            assert c.mse_ci[1] >= _window_mean(table, c.noise), (c.noise, c.eavesdropper)
            for s in (0, 1, 5, 20, 200):
                assert c.step_mean[s] + Z_STEP * c.step_se[s] >= ref[s], (c.eavesdropper, s)
        if c.noise.startswith("decoy") and c.eavesdropper not in ("oracle", "full"):
            lab = table.labelled_steps[c.noise]
            assert c.mse_ci[1] >= table.floor_window[c.noise], (c.noise, c.eavesdropper)
            for s in (0, 1, 5, 20, 200):
                assert c.step_mean[s] + Z_STEP * c.step_se[s] >= lab[s], (c.eavesdropper, s)


@pytest.mark.parametrize("noise", ["paper", "matched", "decoy:1", "decoy:3"])
def test_mmse_is_best(table, noise):
    """Paired on the same paths: no eavesdropper without labels is significantly better
    than mmse (the exact mixture for i.i.d. noise, over track assignments for decoys)."""
    for c in table.cells:
        if c.noise == noise and c.eavesdropper not in LABELLED:
            assert c.diff_mmse[2] >= 0.0, (c.eavesdropper, c.diff_mmse)


def test_mmse_beats_open_loop_on_paper_encoding(table):
    d = table.cell("paper", "open-loop").diff_mmse
    assert d[1] > 0.0  # open-loop error minus mmse error, interval above 0
    assert table.cell("paper", "mmse").mse_ci[1] < table.trace_P_open_loop


def test_mmse_window_grows_until_stable(paper_ss):
    W, change = choose_window(paper_ss, "paper", mu=0.8, gamma_e=0.3, key=bytes(16), seed=1,
                              steps=160, burn_in=60)
    assert W >= 8 and change <= 1e-5


def test_track_choice_uniform():
    K = 4
    tr = KeyedTrackChoice(bytes.fromhex(KEY), K).tracks(np.arange(300), 5, 400)
    assert tr.min() == 0 and tr.max() == K
    n = tr.size
    lo, hi = binom.interval(0.999, n, 1.0 / (K + 1))
    counts = np.bincount(tr.ravel(), minlength=K + 1)
    assert np.all((counts >= lo) & (counts <= hi)), counts
    again = KeyedTrackChoice(bytes.fromhex(KEY), K).tracks(np.arange(300), 5, 400)
    assert np.array_equal(tr, again)
    other = KeyedTrackChoice(bytes(16), K).tracks(np.arange(300), 5, 400)
    assert not np.array_equal(tr, other)


def _small(ss, **kw):
    args = dict(gamma_e=0.3, gamma_bar=0.5, mu=0.8, noises=("paper", "decoy:2"),
                eavesdroppers=("naive", "gated", "mmse", "tracks"), paths=2 * 2048 + 7,
                steps=24, burn_in=4, seed=9, key=KEY, window=8, hypotheses=8)
    args.update(kw)
    return simulate_attack(ss, **args)


@pytest.mark.slow
def test_same_seed_same_table_any_chunking(paper_ss):
    a = _small(paper_ss, blocks_per_task=1)
    b = _small(paper_ss, blocks_per_task=3, processes=2)
    assert a.to_dict(series=True) == b.to_dict(series=True)
    c = _small(paper_ss, seed=10, blocks_per_task=3)
    assert c.cell("paper", "naive").mse != a.cell("paper", "naive").mse


def test_in_process_and_a_dask_local_cluster_give_the_same_table(paper_ss, cluster):
    from eavesguard.design.distributed import dask_mapper

    a = _small(paper_ss, blocks_per_task=1)
    calls = []
    with dask_mapper(client=cluster[1]) as mapper:
        b = _small(paper_ss, blocks_per_task=1, mapper=mapper,
                   progress=lambda d, t, part: calls.append((d, t, part)))
    assert a.to_dict(series=True) == b.to_dict(series=True)
    # tasks end in any order on a cluster; the count still climbs to the total known from
    # the start (the paths and the pilots), once per task (3 tasks) after the first call
    ends = [(d, t) for d, t, part in calls if part == "paths"]
    total = ends[0][1]
    assert total >= 4103 and len(ends) == 1 + 3 and ends[-1] == (total, total)
    assert all(x[0] < y[0] for x, y in zip(ends, ends[1:], strict=False))
    assert {t for _, t, _ in calls} == {total}


@pytest.mark.slow
def test_a_row_does_not_depend_on_the_other_rows(paper_ss):
    """The gates' table is their own (not the mmse window): asking for mmse or not, and
    for another window, leaves the gated rows as they were."""
    rows = [_small(paper_ss, eavesdroppers=e, window=w) for e, w in
            ((("gated", "lr-gated"), 8), (("gated", "lr-gated", "mmse"), 8),
             (("gated", "lr-gated", "mmse"), 16))]
    for nm in ("gated", "lr-gated"):
        vals = {t.cell("paper", nm).mse for t in rows}
        assert len(vals) == 1, (nm, vals)


@pytest.mark.slow
@pytest.mark.parametrize("noise", ["paper", "decoy:2"])
def test_gate_level_is_the_best_on_the_pilot(paper_ss, noise):
    """The threshold the table runs is the argmin of the pilot errors, each level computed
    here on its own (a one-level gate per run), and the table measures it on every path."""
    from dataclasses import replace

    from eavesguard.models.eavesdroppers.table import _column, _pilot_chunk, choose_gate_levels

    pilot = dict(gamma_e=0.3, key=bytes.fromhex(KEY), seed=4, steps=700, burn_in=60,
                 paths=600)
    chosen = choose_gate_levels(paper_ss, noise, ("gated", "lr-gated"), mu=0.8, **pilot)
    col = _column(paper_ss, noise, 0.8, 0.3, ("gated", "lr-gated"), 8)
    for nm, field in (("gated", "gated_level"), ("lr-gated", "lr_level")):
        errs = []
        for level in col.model.gate_levels(nm):
            one = replace(col, eavesdroppers=(nm,), model=replace(col.model, **{field: level}))
            errs.append(float(_pilot_chunk(paper_ss, one, **pilot).path_mean[0][0].mean()))
        assert chosen[nm] == col.model.gate_levels(nm)[int(np.argmin(errs))]
        assert len(set(errs)) > 1  # the levels differ: the choice means something
        tab = simulate_attack(paper_ss, gamma_e=0.3, gamma_bar=0.5, mu=0.8, noises=(noise,),
                              eavesdroppers=(nm,), paths=600, steps=500, burn_in=60, seed=4,
                              key=KEY)  # its pilot: the same 600 paths x 460 steps
        assert tab.cell(noise, nm).level == chosen[nm]


def test_certificate_closed_forms(paper_ss):
    Sig = innovation_sum_covariance(paper_ss, 500)
    np.testing.assert_allclose(Sig, paper_ss.P_open_loop - paper_ss.P_bar, rtol=1e-10,
                               atol=1e-14)
    kf = paper_ss.filter
    np.testing.assert_allclose(innovation_sum_covariance(paper_ss, 0),
                               kf.K @ kf.innovation_cov @ kf.K.T, rtol=1e-12, atol=1e-15)
    L = certificate_bound(paper_ss, 3, np.arange(50))
    assert np.all(np.diff(L) > 0) and L[-1] < certificate_steady(paper_ss, 3)


@pytest.mark.parametrize("bad, match", [
    ("decoy:0", "decoys must be an integer number of decoy tracks >= 1"),
    ("decoy:1.5", "must be an integer >= 1"),
    ("decoy", "unknown noise 'decoy'"),
    ("white", "unknown noise 'white'; valid: paper, matched, decoy:K"),
])
def test_bad_noise_names(bad, match):
    with pytest.raises(SpecError, match=match):
        parse_encoding_name(bad)


def test_bad_eavesdropper_name(paper_ss):
    with pytest.raises(SpecError, match="unknown eavesdropper 'psychic'; valid: naive"):
        _small(paper_ss, eavesdroppers=("naive", "psychic"))


def test_bad_decoys_count():
    with pytest.raises(SpecError, match="decoys must be an integer number"):
        KeyedTrackChoice(bytes(16), 0)
    with pytest.raises(SpecError, match="decoys must be an integer number"):
        KeyedTrackChoice(bytes(16), 2.5)
