"""The labelled floor is a proven floor: never above the 60-digit truth (issue 24, certificates).

``labelled_floor`` (docs/theory.md §5.3, docs/numerics.md "The labelled floor, proven")
must return a value at or below the exact ``L_lab = tr(W P_OP) - tr(W V) / (K + 1)`` of
the double matrices the steady state holds (``A``, ``Q``, ``P_bar``, the weight ``W``),
with ``P_OP = L(A, Q)`` exact.  The truth is tests/hp_reference.py's
``labelled_floor_reference``: ``P_OP`` and ``V`` from their definitions (not the
``Y`` form the toolkit uses), each as its Kronecker system solved by LU in 60 digits.
The plants are the ill-conditioned ones of the two certificate test files (6-state,
eigenvector condition above 1e13, tr P_OP 3e5 to 7e15; 2- to 4-state, condition 1e6
to 1e10), with i.i.d. and Gilbert-Elliott eavesdropper channels and several ``K``.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hp_reference import labelled_floor_reference
from test_certificates_ill_conditioned import state as six_state
from test_coupled_certificates_ill_conditioned import EAVES, PLANTS
from test_coupled_certificates_ill_conditioned import state as small_state

from eavesguard.models.base.errors import InaccurateSolutionWarning
from eavesguard.models.eavesdroppers.labelled import labelled_floor
from eavesguard.models.expectations.steady import steady_state
from eavesguard.models.system.gilbert_elliott import GilbertElliott
from eavesguard.models.system.plant import PlantSpec

#: How far below the truth the floor may be: 2e-9 relative (the worst plant, seed 1 of the
#: 6-state ones, tr P_OP = 3e15, is 7e-10 below; the others 4e-15 to 3e-11).
RTOL = 2e-9
#: A second chain, one state losing everything (a track received only in the good state).
BURSTY = GilbertElliott(0.0, 1.0, 0.3, 0.05)


def truth(ss, K: int, channel, P_OP=None) -> float:
    if isinstance(channel, GilbertElliott):
        return labelled_floor_reference(ss.plant.A, ss.plant.Q, ss.P_bar, K, channel.losses,
                                        channel.p_gb, channel.p_bg, W=ss.plant.W, P_OP=P_OP)
    return labelled_floor_reference(ss.plant.A, ss.plant.Q, ss.P_bar, K, [channel],
                                    W=ss.plant.W, P_OP=P_OP)


def floor(ss, K: int, channel) -> float:
    with warnings.catch_warnings():
        warnings.simplefilter("error", InaccurateSolutionWarning)  # no loss above 1e-8
        return labelled_floor(ss, K, channel)


def check(ss, K: int, channel, rtol: float = RTOL) -> None:
    L, ref = floor(ss, K, channel), truth(ss, K, channel)
    assert L <= ref, (L, ref, (L - ref) / ref)
    assert L >= ref * (1 - rtol), (L, ref, (ref - L) / ref)


def test_the_reference_reduces_to_the_iid_one_when_both_states_lose_alike():
    # the two-state reference with l_g = l_b = 0.3 is the i.i.d. one whatever the chain,
    # and a different pair of losses moves it (the chain is really there)
    ss = small_state(*PLANTS[0])
    iid = truth(ss, 3, 0.3)
    assert truth(ss, 3, GilbertElliott(0.3, 0.3, 0.1, 0.4)) == pytest.approx(iid, rel=1e-14)
    assert truth(ss, 3, GilbertElliott(0.1, 0.5, 0.1, 0.4)) != pytest.approx(iid, rel=1e-6)


def test_the_paper_value_is_proven_and_unchanged(paper_ss):
    ref = truth(paper_ss, 4, 0.3)
    L = labelled_floor(paper_ss, 4, 0.3)
    assert L <= ref
    assert L >= ref * (1 - 1e-12)
    assert round(L / paper_ss.trace_P_open_loop, 4) == 0.9621  # the paper table's value
    ge = GilbertElliott(0.1, 0.9, 0.1, 0.3)
    L_ge, ref_ge = labelled_floor(paper_ss, 4, ge), truth(paper_ss, 4, ge)
    assert ref_ge * (1 - 1e-12) <= L_ge <= ref_ge


@pytest.mark.parametrize("K, ge", [(1, 0.0), (4, 0.3), (50, 0.9)])
def test_iid_floor_on_a_six_state_plant_bounds_the_60_digit_truth(K, ge):
    check(six_state(2), K, ge)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 3])
@pytest.mark.parametrize("K, ge", [(1, 0.0), (1, 0.9), (4, 0.3), (50, 0.3), (50, 1.0)])
def test_iid_floor_on_the_six_state_plants_bounds_the_60_digit_truth(seed, K, ge):
    check(six_state(seed), K, ge)


@pytest.mark.parametrize("plant", PLANTS, ids=[f"n{p[0]}-s{p[1]}" for p in PLANTS])
def test_gilbert_elliott_floor_bounds_the_60_digit_truth(plant):
    ss = small_state(*plant)
    check(ss, 1, EAVES)
    check(ss, 4, BURSTY)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_gilbert_elliott_floor_on_six_state_plants_bounds_the_60_digit_truth(seed):
    check(six_state(seed), 50, EAVES)
    check(six_state(seed), 1, BURSTY)


def test_a_weighted_floor_bounds_the_weighted_truth(paper_plant):
    # W = diag(2, 0): tr(W .) weights the first state only (docs/theory.md §11.3); the
    # truth uses the same W, and the weighted floor differs from the unweighted one
    W = np.diag([2.0, 0.0])
    ss = steady_state(PlantSpec(A=paper_plant.A, C=paper_plant.C, Q=paper_plant.Q,
                                R=paper_plant.R, W=W, name="weighted"), "paper")
    for channel in (0.3, GilbertElliott(0.1, 0.9, 0.1, 0.3)):
        check(ss, 4, channel, rtol=1e-12)
    assert labelled_floor(ss, 4, 0.3) != pytest.approx(labelled_floor(
        steady_state(paper_plant, "paper"), 4, 0.3), rel=1e-3)


def test_a_weighted_floor_on_an_ill_conditioned_plant_bounds_its_truth():
    base = small_state(*PLANTS[4]).plant  # n = 4, eigenvector condition 1e10
    W = np.diag([1.0, 0.0, 3.0, 0.5])
    ss = steady_state(PlantSpec(A=base.A, C=base.C, Q=base.Q, R=base.R, W=W, name="w"),
                      "matched")
    check(ss, 4, 0.3)
    check(ss, 4, EAVES)


@pytest.mark.slow
def test_the_stored_p_op_formula_is_not_a_floor():
    # why the floor is proven for P_OP = L(A, Q) and not for the stored P_OP: the same
    # formula with the stored (rounded) P_OP, in 60 digits, is above the exact floor on
    # seed 0 (5e-10, so a floor of the stored matrices would overstate the truth) and
    # below it by 5e-4 on seed 1 (the rounding of P_OP, amplified by the conditioning)
    s0, s1 = six_state(0), six_state(1)
    assert truth(s0, 1, 0.9, P_OP=s0.P_open_loop) > truth(s0, 1, 0.9) * (1 + 1e-10)
    assert truth(s1, 1, 0.9, P_OP=s1.P_open_loop) < truth(s1, 1, 0.9) * (1 - 1e-4)


def test_a_singular_process_noise_takes_the_bound_through_the_identity(paper_plant):
    # Q = diag(0.01, 0) (noise through one input, docs/theory.md §11.2): the bound on
    # tr P_OP cannot go through Q, nor that of Y where nothing is received (gamma_e = 1,
    # or the bad state of BURSTY, F = (K + 1) Q); it goes through I and L(I) instead
    ss = steady_state(PlantSpec(A=paper_plant.A, C=paper_plant.C, Q=np.diag([0.01, 0.0]),
                                R=paper_plant.R, name="singular"), "paper")
    for channel in (0.3, 1.0, BURSTY):
        check(ss, 4, channel, rtol=1e-12)


def test_the_proven_trace_bounds_its_error_even_unrefined(monkeypatch):
    # models/linalg/proven.py with no refinement and a start 1e-3 off: the stated error
    # must still cover the distance to the 60-digit trace (a bound, not a guess), and
    # refined from the same start it is tight
    from hp_reference import lyapunov_trace

    import eavesguard.models.linalg.proven as proven

    ss = small_state(*PLANTS[3])  # n = 3, eigenvector condition 1e8
    A, Q = ss.plant.A, ss.plant.Q
    one = proven.dd_pair(np.ones(1))
    # 2 X = A X A' + Q: X = L(sqrt(1/2) A, Q / 2), 2 and 1 exact
    args = (A, (2.0, 0.0), one, proven.dd_pair(np.ones((1, 1))), proven.dd_pair(Q[None]))
    ref = lyapunov_trace(A, Q / 2.0, a=0.5)
    X0 = 1.001 * np.linalg.solve(np.eye(9) - 0.5 * np.kron(A, A), Q.ravel() / 2).reshape(3, 3)
    refined = proven.proven_coupled_trace(*args, X0=X0)
    assert abs(refined.value - ref) <= refined.err <= 1e-12 * ref
    monkeypatch.setattr(proven, "REFINE_STEPS", 0)
    raw = proven.proven_coupled_trace(*args, X0=X0)
    assert abs(raw.value - ref) <= raw.err
    assert abs(raw.value - ref) > 1e-4 * ref  # the start really was off
