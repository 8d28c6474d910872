"""The labelled eavesdropper's exact error ``L_lab(s)`` (docs/theory.md §5.3).

References: the values of the issue's table (SPEC section 5.3, an independent
computation), a plain-numpy Monte Carlo of the full loop
(tests/labelled_reference.py: state, measurements, its own Riccati
iteration, a random relabelling of the tracks) at fixed seeds, the
full-information floor ``L_K(s)`` (a finite sum), and closed forms at the
ends (``gamma_e = 1``: the prediction; i.i.d. as a Gilbert-Elliott chain).
Monte Carlo checks use ``+- 3.5`` standard errors over paths (several steps
and a window average are checked at once).
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from eavesguard.models.base.errors import SpecError
from eavesguard.models.eavesdroppers.decoys import certificate_bound, certificate_steady
from eavesguard.models.eavesdroppers.labelled import (
    full_information_floor,
    full_information_floor_series,
    labelled_floor,
    labelled_floor_series,
    settling_steps,
    worst_labelled_floor,
)
from eavesguard.models.expectations.steady import steady_state
from eavesguard.models.system.gilbert_elliott import GilbertElliott
from eavesguard.models.system.interval import Interval
from eavesguard.models.system.plant import PlantSpec

from conftest import random_stable_plant
from labelled_reference import labelled_errors

Z_STEP = 3.5
BURSTY = GilbertElliott(0.1, 0.8, 0.1, 0.25)  # mean loss 0.3, mean burst 4 steps


def _slow_plant() -> PlantSpec:
    """A lightly damped oscillator, rho(A) = 0.995 (settles in hundreds of steps)."""
    w = 0.05
    A = 0.995 * np.array([[np.cos(w), -np.sin(w)], [np.sin(w), np.cos(w)]])
    return PlantSpec(A=A, C=[[1.0, 0.0]], Q=0.01, R=[[0.01]], name="slow")


@pytest.fixture(scope="module")
def random3_ss():
    return steady_state(random_stable_plant(np.random.default_rng(7), 3, 1, rho=0.85))


# -- closed forms ---------------------------------------------------------------------------------

#: SPEC section 5.3, "my computation" (the issue's author): L_lab / tr P_OP, paper plant,
#: gamma_e = 0.3; expected to match to its printed 4 digits.
PAPER_TABLE = [(1, 0.8067), (2, 0.9043), (3, 0.9429), (4, 0.9621), (5, 0.9730), (6, 0.9798)]
#: L_K / tr P_OP of the same table (3 digits).
PAPER_FULL = [0.641, 0.761, 0.821, 0.856, 0.880, 0.897]


@pytest.mark.parametrize(("K", "ratio"), PAPER_TABLE)
def test_paper_table(paper_ss, K, ratio):
    tr = paper_ss.trace_P_open_loop
    assert round(labelled_floor(paper_ss, K, 0.3) / tr, 4) == ratio
    assert round(full_information_floor(paper_ss, K) / tr, 3) == PAPER_FULL[K - 1]


def test_full_information_floor_is_the_decoys_certificate_with_s_shifted(paper_ss):
    """L_K(s) counts from the branch point here (s = k - tau + 1), from the switch there."""
    f = full_information_floor_series(paper_ss, 3, 60)
    assert f[0] == pytest.approx(paper_ss.trace_P_bar, rel=1e-14)
    assert_allclose(f[1:], certificate_bound(paper_ss, 3, np.arange(59)), rtol=1e-13, atol=0)
    assert full_information_floor(paper_ss, 3) == certificate_steady(paper_ss, 3)


@pytest.mark.parametrize("K", [1, 4])
def test_labelled_floor_between_full_information_and_open_loop(paper_ss, K):
    lab = labelled_floor_series(paper_ss, K, 0.3, 80)
    full = full_information_floor_series(paper_ss, K, 80)
    assert lab[0] == pytest.approx(paper_ss.trace_P_bar, rel=1e-14)  # the branch point
    assert np.all(lab[1:] > full[1:]) and np.all(lab < paper_ss.trace_P_open_loop)
    assert lab[-1] == pytest.approx(labelled_floor(paper_ss, K, 0.3), rel=1e-12)


def test_nothing_received_is_the_prediction(paper_ss):
    """gamma_e = 1: Vbar = 0, L_lab(s) = tr Pi_s (prediction from P_bar), limit tr P_OP."""
    A, Q = paper_ss.plant.A, paper_ss.plant.Q
    Pi, ref = paper_ss.P_bar.copy(), []
    for _ in range(30):
        ref.append(np.trace(Pi))
        Pi = A @ Pi @ A.T + Q
    assert_allclose(labelled_floor_series(paper_ss, 2, 1.0, 30), ref, rtol=1e-13, atol=0)
    # a proven floor (tr L(A, Q) lowered by its proven error, issue 24), so not bit-equal
    assert labelled_floor(paper_ss, 2, 1.0) == pytest.approx(paper_ss.trace_P_open_loop,
                                                             rel=1e-13)


def test_switch_step_closed_form(paper_ss):
    """s = 1: L = tr M - (1 - gamma_e) tr(K_f S K_f') / (K + 1)^2 (case by case, §5.3)."""
    kf = paper_ss.filter
    U = kf.K @ kf.innovation_cov @ kf.K.T
    M = paper_ss.plant.A @ paper_ss.P_bar @ paper_ss.plant.A.T + paper_ss.plant.Q
    for K, ge in ((1, 0.3), (3, 0.6)):
        ref = np.trace(M) - (1 - ge) * np.trace(U) / (K + 1) ** 2
        assert labelled_floor_series(paper_ss, K, ge, 2)[1] == pytest.approx(ref, rel=1e-13)


def test_iid_chain_equals_iid(paper_ss, random3_ss):
    for ss in (paper_ss, random3_ss):
        chain = GilbertElliott.iid(0.3, p_gb=0.2, p_bg=0.6)
        assert labelled_floor(ss, 3, chain) == pytest.approx(labelled_floor(ss, 3, 0.3),
                                                              rel=1e-11)
        assert_allclose(labelled_floor_series(ss, 3, chain, 50),
                        labelled_floor_series(ss, 3, 0.3, 50), rtol=1e-12, atol=0)


def test_gilbert_elliott_steady_is_the_limit_of_its_series(paper_ss, random3_ss):
    """The coupled solve (one Kronecker system) against the coupled recursion, run long."""
    for ss in (paper_ss, random3_ss):
        ser = labelled_floor_series(ss, 2, BURSTY, 400)
        assert ser[-1] == pytest.approx(labelled_floor(ss, 2, BURSTY), rel=1e-10)
        # bursts at the same mean loss: a different floor than i.i.d. losses 0.3
        gap = abs(labelled_floor(ss, 2, BURSTY) - labelled_floor(ss, 2, 0.3))
        assert gap > 1e-6 * ss.trace_P_open_loop


# -- Monte Carlo of the labelled eavesdropper (exact, not only a bound) ---------------------------

def _check_mc(ss, K, channel, *, steps, paths, seed, at, window):
    pl = ss.plant
    kw = ({"chain": (channel.losses, channel.transition_matrix)}
          if isinstance(channel, GilbertElliott) else {"gamma_e": channel})
    err = labelled_errors(pl.A, pl.C, pl.Q, pl.R, K, steps, paths, np.random.default_rng(seed),
                          **kw)
    ref = labelled_floor_series(ss, K, channel, steps)
    mean = err.mean(axis=1)
    se = err.std(axis=1, ddof=1) / np.sqrt(paths)
    for s in at:
        assert abs(mean[s] - ref[s]) <= Z_STEP * se[s], (K, s, mean[s], ref[s], se[s])
    per_path = err[window:].mean(axis=0)
    m, se_w = per_path.mean(), per_path.std(ddof=1) / np.sqrt(paths)
    floor = float(ref[window:].mean())
    assert abs(m - floor) <= Z_STEP * se_w, (K, m, se_w, floor)
    # the window is settled: its average is the steady floor to much better than the band
    steady = labelled_floor(ss, K, channel)
    assert abs(floor - steady) < 0.1 * se_w


@pytest.mark.slow
@pytest.mark.parametrize(("K", "channel", "seed"),
                         [(1, 0.3, 1), (3, 0.3, 2), (2, BURSTY, 3)])
def test_monte_carlo_paper_plant(paper_ss, K, channel, seed):
    _check_mc(paper_ss, K, channel, steps=70, paths=6000, seed=seed, at=(0, 1, 2, 4, 8, 20),
              window=40)


@pytest.mark.slow
@pytest.mark.parametrize(("K", "channel", "seed"), [(2, 0.2, 4), (2, BURSTY, 5)])
def test_monte_carlo_random_3_state_plant(random3_ss, K, channel, seed):
    _check_mc(random3_ss, K, channel, steps=90, paths=6000, seed=seed,
              at=(0, 1, 3, 6, 12, 30), window=60)


# -- settling time --------------------------------------------------------------------------------

@pytest.mark.parametrize("channel", [0.3, BURSTY])
def test_settling_steps_is_the_first_step_inside_the_band(channel):
    ss = steady_state(_slow_plant())
    s_set = settling_steps(ss, 4, channel)
    ser = labelled_floor_series(ss, 4, channel, 6 * s_set)
    limit = labelled_floor(ss, 4, channel)
    inside = np.abs(ser - limit) <= 0.01 * limit
    assert s_set > 200  # the slow plant: hundreds of steps
    assert inside[s_set:].all() and not inside[s_set - 1]


def test_settling_steps_paper_plant_and_rtol(paper_ss):
    s1, s2 = settling_steps(paper_ss, 4, 0.3), settling_steps(paper_ss, 4, 0.3, rtol=1e-4)
    assert 1 <= s1 < s2 < 100
    ser = labelled_floor_series(paper_ss, 4, 0.3, s2 + 50)
    lim = labelled_floor(paper_ss, 4, 0.3)
    assert np.all(np.abs(ser[s2:] - lim) <= 1e-4 * lim)
    assert abs(ser[s2 - 1] - lim) > 1e-4 * lim


# -- the worst case over a channel interval -------------------------------------------------------

@pytest.mark.slow
def test_worst_over_interval_equals_a_dense_grid(random3_ss):
    box = Interval(0.05, 0.6)
    value, at = worst_labelled_floor(random3_ss, 2, box)
    grid = np.linspace(box.lo, box.hi, 2001)
    brute = np.array([labelled_floor(random3_ss, 2, g) for g in grid])
    assert value <= brute.min() * (1 + 1e-12)
    assert value == pytest.approx(labelled_floor(random3_ss, 2, at), rel=1e-14)
    assert box.lo <= at <= box.hi
    # L_lab is non-decreasing in gamma_e (docs/theory.md §5.3): found at the better end
    assert np.all(np.diff(brute) >= -1e-15 * brute[0]) and at == pytest.approx(box.lo)


@pytest.mark.slow
def test_worst_over_a_gilbert_elliott_box_equals_a_dense_grid(paper_ss):
    box = GilbertElliott([0.05, 0.3], 0.8, [0.05, 0.3], 0.25)
    value, at = worst_labelled_floor(paper_ss, 3, box)
    brute = min(labelled_floor(paper_ss, 3, GilbertElliott(lg, 0.8, pgb, 0.25))
                for lg in np.linspace(0.05, 0.3, 41) for pgb in np.linspace(0.05, 0.3, 41))
    assert value <= brute * (1 + 1e-12)
    assert value == pytest.approx(labelled_floor(paper_ss, 3, at), rel=1e-14)
    assert not at.is_interval


def test_worst_of_a_point_is_the_point(paper_ss):
    assert worst_labelled_floor(paper_ss, 2, 0.3) == (labelled_floor(paper_ss, 2, 0.3), 0.3)


# -- bad input ------------------------------------------------------------------------------------

@pytest.mark.parametrize(("call", "match"), [
    (lambda ss: labelled_floor(ss, 2, 1.5), r"gamma_e must be in \[0, 1\]; got 1.5"),
    (lambda ss: labelled_floor(ss, 0, 0.3), "decoys must be an integer number of decoy tracks"),
    (lambda ss: labelled_floor(ss, 2, Interval(0.1, 0.2)), "use worst_labelled_floor"),
    (lambda ss: labelled_floor(ss, 2, GilbertElliott([0.1, 0.2], 0.5, 0.1, 0.2)),
     "use worst_labelled_floor"),
    (lambda ss: labelled_floor_series(ss, 2, 0.3, 0), "steps must be"),
    (lambda ss: settling_steps(ss, 2, 0.3, rtol=0.0), r"rtol must be in \(0, 1\)"),
    (lambda ss: settling_steps(ss, 2, 0.3, max_steps=3), "not within 0.01 of its limit"),
])
def test_bad_input(paper_ss, call, match):
    with pytest.raises(SpecError, match=match):
        call(paper_ss)
