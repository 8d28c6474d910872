"""The attack table's ``tracks`` row is the labelled eavesdropper (docs/theory.md §5.3).

Told each received packet's track and the branch point, its Monte Carlo error
equals ``L_lab(s)`` (:mod:`eavesguard.models.eavesdroppers.labelled`, a closed
form checked on its own against an independent simulation of the whole loop
in tests/models/test_labelled_floor.py) at every step after the switch and
over the measured window, for the paper plant and a random 3-state plant,
over i.i.d. and Gilbert-Elliott eavesdropper channels.  Per-step checks use
``+- 3.5`` standard errors (several steps at once), window averages the
table's 95 % t interval.
"""

from __future__ import annotations

import numpy as np
import pytest

from eavesguard.models.base.errors import SpecError
from eavesguard.models.eavesdroppers.labelled import (
    full_information_floor_series,
    labelled_floor,
    labelled_floor_series,
    settling_steps,
)
from eavesguard.models.eavesdroppers.table import simulate_attack
from eavesguard.models.expectations.coupled import markov_legit_error_trace
from eavesguard.models.expectations.steady import steady_state
from eavesguard.models.system.gilbert_elliott import GilbertElliott
from eavesguard.models.system.plant import PlantSpec

from conftest import random_stable_plant

KEY = "5a" * 16
Z_STEP = 3.5
BURSTY = GilbertElliott(0.1, 0.8, 0.1, 0.25)  # mean loss 0.3, mean burst 4 steps


def slow_plant() -> PlantSpec:
    """A lightly damped oscillator, rho(A) = 0.995: L_lab(s) settles in hundreds of steps."""
    w = 0.05
    A = 0.995 * np.array([[np.cos(w), -np.sin(w)], [np.sin(w), np.cos(w)]])
    return PlantSpec(A=A, C=[[1.0, 0.0]], Q=0.01, R=[[0.01]], name="slow")


@pytest.fixture(scope="module")
def random3_ss():
    return steady_state(random_stable_plant(np.random.default_rng(7), 3, 1, rho=0.85))


def _check_tracks(tab, ss, channel, steps_at):
    for nz in tab.noises:
        K = int(nz.split(":")[1])
        lab = labelled_floor_series(ss, K, channel, tab.steps + 1)[1:]  # step k: s = k + 1
        np.testing.assert_allclose(tab.labelled_steps[nz], lab, rtol=1e-13, atol=0)
        tracks, full = tab.cell(nz, "tracks"), tab.cell(nz, "full")
        for k in steps_at:
            assert abs(tracks.step_mean[k] - lab[k]) <= Z_STEP * tracks.step_se[k], (nz, k)
            ref = full_information_floor_series(ss, K, tab.steps + 1)[1 + k]
            assert abs(full.step_mean[k] - ref) <= Z_STEP * full.step_se[k], (nz, k)
        # over the measured window: the table's interval holds the window-averaged floor
        assert tracks.mse_ci[0] <= tab.floor_window[nz] <= tracks.mse_ci[1], nz
        assert tab.floor_window[nz] == pytest.approx(np.mean(lab[tab.burn_in:]), rel=1e-13)
        assert tab.certificate[nz]["labelled"] == labelled_floor(ss, K, channel)


@pytest.mark.slow
@pytest.mark.parametrize("channel", [0.3, BURSTY], ids=["iid", "gilbert-elliott"])
def test_tracks_is_the_labelled_floor_paper_plant(paper_ss, channel):
    tab = simulate_attack(paper_ss, gamma_e=channel, gamma_bar=0.5, mu=0.8,
                          noises=("decoy:1", "decoy:3"), eavesdroppers=("tracks", "full"),
                          paths=4096, steps=160, seed=21, key=KEY)
    _check_tracks(tab, paper_ss, channel, (0, 1, 2, 5, 20, 100))
    # the default burn-in: the settling time of the labelled floor
    assert tab.burn_in == tab.settling_burn_in == max(
        settling_steps(paper_ss, K, channel) for K in (1, 3))


@pytest.mark.slow
@pytest.mark.parametrize("channel", [0.3, BURSTY], ids=["iid", "gilbert-elliott"])
def test_tracks_steady_state_is_the_steady_labelled_floor(paper_ss, channel):
    """Past 60 steps L_lab(s) is its limit to 1e-9 on this plant: the steady L_lab itself
    lies in the table's interval."""
    tab = simulate_attack(paper_ss, gamma_e=channel, gamma_bar=0.5, mu=0.8,
                          noises=("decoy:2", "decoy:5"), eavesdroppers=("tracks",),
                          paths=4096, steps=260, burn_in=60, seed=26, key=KEY)
    for nz in tab.noises:
        c, steady = tab.cell(nz, "tracks"), tab.certificate[nz]["labelled"]
        assert tab.floor_window[nz] == pytest.approx(steady, rel=1e-9)
        assert c.mse_ci[0] <= steady <= c.mse_ci[1], (nz, c.mse_ci, steady)


@pytest.mark.parametrize("channel", [0.2, BURSTY], ids=["iid", "gilbert-elliott"])
def test_tracks_is_the_labelled_floor_random_3_state_plant(random3_ss, channel):
    tab = simulate_attack(random3_ss, gamma_e=channel, gamma_bar=0.5, mu=0.5,
                          noises=("decoy:2",), eavesdroppers=("tracks", "full", "oracle"),
                          paths=4096, steps=150, burn_in=60, seed=22, key=KEY)
    _check_tracks(tab, random3_ss, channel, (0, 1, 3, 8, 30, 90))


def test_oracle_over_a_gilbert_elliott_channel(paper_ss):
    """Told u_k, the oracle keeps real packets: Lemma 2's coupled form with the
    eavesdropper's chain (docs/theory.md §10.2)."""
    tab = simulate_attack(paper_ss, gamma_e=BURSTY, gamma_bar=0.5, mu=0.8,
                          noises=("matched", "decoy:2"), eavesdroppers=("oracle",),
                          paths=4096, steps=200, burn_in=40, seed=23, key=KEY)
    for nz in tab.noises:
        ref = float(markov_legit_error_trace(paper_ss, BURSTY, tab.mu[nz]))
        assert tab.oracle[nz] == pytest.approx(ref, rel=1e-12)
        c = tab.cell(nz, "oracle")
        se = (c.mse_ci[1] - c.mse_ci[0]) / (2 * 1.96)  # two columns checked: the wide band
        assert abs(c.mse - ref) <= Z_STEP * se, (nz, c.mse_ci, ref)
    assert tab.to_dict()["gamma_e"] == BURSTY.to_dict()


def test_an_interval_chain_is_refused(paper_ss):
    with pytest.raises(SpecError, match="gamma_e: the attack table needs a point chain"):
        simulate_attack(paper_ss, gamma_e=GilbertElliott([0.1, 0.2], 0.8, 0.1, 0.25),
                        gamma_bar=0.5, mu=0.8, noises=("decoy:2",), eavesdroppers=("tracks",),
                        paths=8, steps=50, key=KEY)


def test_default_burn_in_needs_enough_steps():
    ss = steady_state(slow_plant())
    s_set = settling_steps(ss, 2, 0.3)
    with pytest.raises(SpecError, match=f"settling time of the labelled floor \\({s_set} "):
        simulate_attack(ss, gamma_e=0.3, gamma_bar=0.5, mu=0.8, noises=("decoy:2",),
                        eavesdroppers=("tracks",), paths=8, steps=s_set, key=KEY)


@pytest.mark.slow
def test_slow_plant_every_cell_above_its_window_floor():
    """rho(A) = 0.995: with the default burn-in (the settling time) every cell stays above
    the floor averaged over its window; with a short burn-in the labelled row falls below
    the *steady* floor (the comparison the table used to make) but not below the floor
    averaged over the same steps."""
    ss = steady_state(slow_plant())
    rows = ("naive", "gated", "gpb1", "mmse", "tracks")
    tab = simulate_attack(ss, gamma_e=0.3, gamma_bar=0.5, mu=0.8, noises=("decoy:2",),
                          eavesdroppers=rows, paths=2048, steps=settling_steps(ss, 2, 0.3) + 120,
                          seed=24, key=KEY, window=8, hypotheses=8)
    assert tab.burn_in == settling_steps(ss, 2, 0.3) > 200
    for c in tab.cells:
        assert c.mse_ci[1] >= tab.floor_window["decoy:2"], c.eavesdropper
    lo, hi = tab.bracket["decoy:2"]
    assert lo == tab.floor_window["decoy:2"] and hi == tab.cell("decoy:2", "mmse").mse
    assert lo <= hi
    short = simulate_attack(ss, gamma_e=0.3, gamma_bar=0.5, mu=0.8, noises=("decoy:2",),
                            eavesdroppers=("tracks",), paths=2048, steps=160, burn_in=50,
                            seed=24, key=KEY)
    c = short.cell("decoy:2", "tracks")
    se = (c.mse_ci[1] - c.mse_ci[0]) / (2 * 1.96)  # slow plant: steps strongly correlated
    assert c.mse + Z_STEP * se < short.certificate["decoy:2"]["labelled"]  # below steady
    assert abs(c.mse - short.floor_window["decoy:2"]) <= Z_STEP * se


def test_tracks_kernel_equals_numpy_reference(random3_ss):
    """The compiled row against the element-wise reference, told the branch point."""
    from eavesguard.models.eavesdroppers.estimators import (
        EavesdropperModel,
        Observation,
        make_eavesdropper,
    )

    import eaves_reference as ref

    ss, K, P = random3_ss, 3, 50
    n = ss.plant.A.shape[0]
    model = EavesdropperModel(A=ss.plant.A, U=np.eye(n), P_cond=np.eye(n),
                              Sigma_noise=np.eye(n), mu=0.75, decoys=K)
    fast, slow = make_eavesdropper("tracks", model, P), ref.Tracks(model, P)
    rng = np.random.default_rng(3)
    branch = rng.standard_normal((P, n))
    for k in range(30):
        track = rng.integers(0, K + 1, P)
        obs = Observation(received=rng.random(P) >= 0.4, z=rng.standard_normal((P, n)),
                          real=track == 0, track=track, branch=branch if k == 0 else None)
        np.testing.assert_allclose(fast.step(obs), slow.step(obs), rtol=1e-12, atol=1e-14)
    # the branch point matters: without it the first steps differ
    blind = make_eavesdropper("tracks", model, P)
    obs = Observation(received=np.zeros(P, dtype=bool), z=np.zeros((P, n)),
                      real=np.zeros(P, dtype=bool), track=np.zeros(P, dtype=np.int64))
    told = make_eavesdropper("tracks", model, P)
    told_obs = Observation(**{**obs.__dict__, "branch": branch})
    assert not np.allclose(blind.step(obs), told.step(told_obs))
    np.testing.assert_allclose(told.step(obs)[:, 0], branch @ np.linalg.matrix_power(
        ss.plant.A, 2).T, rtol=1e-12, atol=1e-14)  # A^s x_s(tau - 1), nothing received


@pytest.mark.slow
@pytest.mark.parametrize("channel", [0.2, BURSTY], ids=["iid", "gilbert-elliott"])
def test_every_eavesdropper_above_the_labelled_floor_random_plant(random3_ss, channel):
    """No eavesdropper without the key goes below L_lab, per step or over the window
    (the oracle has the key; the full-information row is told every track)."""
    rows = ("naive", "gated", "lr-gated", "gpb1", "mmse", "tracks")
    tab = simulate_attack(random3_ss, gamma_e=channel, gamma_bar=0.5, mu=0.5,
                          noises=("decoy:2",), eavesdroppers=rows, paths=2048, steps=120,
                          burn_in=40, seed=25, key=KEY, window=8, hypotheses=8)
    lab = tab.labelled_steps["decoy:2"]
    for c in tab.cells:
        assert c.mse_ci[1] >= tab.floor_window["decoy:2"], c.eavesdropper
        for k in (0, 1, 4, 15, 60, 110):
            assert c.step_mean[k] + Z_STEP * c.step_se[k] >= lab[k], (c.eavesdropper, k)
    lo, hi = tab.bracket["decoy:2"]  # [L_lab over the window, the pruned mmse filter]
    assert hi == tab.cell("decoy:2", "mmse").mse and lo <= tab.cell("decoy:2", "mmse").mse_ci[1]
