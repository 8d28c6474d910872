"""Gilbert-Elliott coupled certificates on ill-conditioned plants (issue 24, certificates).

Every coupled-Lyapunov certificate marked ``valid`` (docs/theory.md §10.4, checked as in
docs/numerics.md) must bound the 60-digit truth: the coupled fixed point of §10.2 in its
unconditional form, solved as the ``2 n^2`` Kronecker system by LU in mpmath
(tests/hp_reference.py), for the matrices the design works with (``A``, ``Q``, the
computed ``P_bar``, ``P_n``).  ``J_upper >= J`` and ``J_e_lower <= J_e`` at every vertex
and at the nominal chain of the box, and tight.  The plants are the clustered builders of
test_certificates_ill_conditioned.py at ``n = 2..4`` (eigenvector condition 1e6 to 1e10,
the most those sizes reach; ``tr P_OP`` 4e7 to 2e14).  Before, these LMIs were posed in
the plant's units and Clarabel failed on 5 of the 7 plants (no certificate); where one
was returned, nothing charged its rounding.
"""

from __future__ import annotations

import functools
import warnings

import mpmath as mp
import numpy as np
import pytest
from hp_reference import coupled_lyapunov_trace, lyapunov_trace
from test_certificates_ill_conditioned import clustered_A

from eavesguard.design.lmi.coupled import (
    MarkovEavesLowerLMI,
    MarkovLegitUpperLMI,
    check_markov_bound,
)
from eavesguard.models.base.errors import InaccurateSolutionWarning
from eavesguard.models.expectations.coupled import (
    markov_eaves_error_trace,
    markov_legit_error_trace,
)
from eavesguard.models.expectations.steady import steady_state
from eavesguard.models.system.gilbert_elliott import GilbertElliott
from eavesguard.models.system.plant import PlantSpec

#: (n, seed, eigenvector condition reached by clustered_A)
PLANTS = [(2, 0, 1e6), (2, 2, 1e6), (3, 0, 1e8), (3, 1, 1e8), (4, 0, 1e10), (4, 1, 1e10),
          (4, 2, 1e10)]
USER = GilbertElliott(0.3, 1.0, 0.05, 0.2)
EAVES = GilbertElliott(0.1, 0.9, 0.1, 0.3)
USER_BOX = GilbertElliott([0.25, 0.35], 1.0, [0.04, 0.06], 0.2)
EAVES_BOX = GilbertElliott(0.1, [0.85, 0.95], 0.1, [0.25, 0.35])
MU = 0.8


@functools.cache
def state(n: int, seed: int, cond: float):
    A = clustered_A(seed, n, cond)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InaccurateSolutionWarning)
        return steady_state(PlantSpec(A=A, C=np.eye(n), Q=np.eye(n), R=np.eye(n),
                                      name=f"c{n}-{seed}"), "matched")


def truth_J(ss, chain: GilbertElliott, mu: float) -> float:
    """User: ``c_s = l_s + (1 - l_s) mu`` formed in 60 digits, ``V = P_bar``."""
    with mp.workdps(60):
        c = [mp.mpf(float(x)) + (1 - mp.mpf(float(x))) * mp.mpf(mu) for x in chain.losses]
    return coupled_lyapunov_trace(ss.plant.A, ss.plant.Q, ss.P_bar, c, chain.p_gb, chain.p_bg)


def truth_Je(ss, chain: GilbertElliott, mu: float) -> float:
    """Eavesdropper: ``c_s = l_s``, ``V = (1 - mu) P_bar + mu P_n`` summed in 60 digits."""
    V = [(1.0 - mu, ss.P_bar), (mu, ss.P_noise)]
    return coupled_lyapunov_trace(ss.plant.A, ss.plant.Q, V, list(chain.losses), chain.p_gb,
                                  chain.p_bg)


def test_the_reference_reduces_to_the_iid_lyapunov_when_both_states_lose_alike():
    # l_g = l_b = c: J = c tr L(sqrt(c) A, Q) + (1 - c) tr L(sqrt(c) A, V) (Lemma 2),
    # an independent 60-digit Kronecker solve of size n^2
    A = clustered_A(0, 2, 1e6)
    Q, V = np.eye(2), np.array([[2.0, 0.3], [0.3, 1.0]])
    c = 0.4
    ref = c * lyapunov_trace(A, Q, a=c) + (1 - c) * lyapunov_trace(A, V, a=c)
    got = coupled_lyapunov_trace(A, Q, V, [c, c], 0.05, 0.2)
    assert got == pytest.approx(ref, rel=1e-14)
    # and a distinct pair of losses changes it (the coupling is really there)
    assert coupled_lyapunov_trace(A, Q, V, [0.2, 0.6], 0.05, 0.2) != pytest.approx(ref,
                                                                                   rel=1e-3)


def test_the_reference_matches_the_exact_evaluator_on_the_paper_plant(paper_ss):
    J = float(markov_legit_error_trace(paper_ss, USER, MU))
    assert truth_J(paper_ss, USER, MU) == pytest.approx(J, rel=1e-10)


def _check(ss, lmi_cls, box, truth, upper: bool):
    cert = lmi_cls(ss, box).solve(MU)
    assert cert.valid and np.isfinite(cert.bound)
    chains = [*box.vertices(), box.nominal()]
    values = [truth(ss, ch, MU) for ch in chains]
    if upper:
        assert all(cert.bound >= v for v in values), (cert.bound, values)
        assert cert.bound <= max(values) * (1 + 1e-6)  # and tight
    else:
        assert all(cert.bound <= v for v in values), (cert.bound, values)
        assert cert.bound >= min(values) * (1 - 1e-6)
    return cert


def test_a_small_plants_point_certificates_bound_the_60_digit_truth():
    ss = state(*PLANTS[0])
    _check(ss, MarkovLegitUpperLMI, USER, truth_J, upper=True)
    _check(ss, MarkovEavesLowerLMI, EAVES, truth_Je, upper=False)


@pytest.mark.slow
@pytest.mark.parametrize("plant", PLANTS[1:], ids=[f"n{n}-s{s}" for n, s, _ in PLANTS[1:]])
def test_point_chain_certificates_bound_the_60_digit_truth(plant):
    ss = state(*plant)
    _check(ss, MarkovLegitUpperLMI, USER, truth_J, upper=True)
    _check(ss, MarkovEavesLowerLMI, EAVES, truth_Je, upper=False)


@pytest.mark.slow
@pytest.mark.parametrize("plant", PLANTS[::2], ids=[f"n{n}-s{s}" for n, s, _ in PLANTS[::2]])
def test_box_certificates_bound_the_60_digit_truth_at_every_vertex(plant):
    ss = state(*plant)
    _check(ss, MarkovLegitUpperLMI, USER_BOX, truth_J, upper=True)
    _check(ss, MarkovEavesLowerLMI, EAVES_BOX, truth_Je, upper=False)


def test_a_perturbed_certificate_is_charged_not_accepted():
    # shrink the user's certificate by 1e-6 of tr P_OP in one direction: the slack goes
    # negative, and the deficit's cost keeps the bound above the truth
    ss = state(*PLANTS[0])
    cert = MarkovLegitUpperLMI(ss, USER).solve(MU)
    v = np.linalg.eigh(ss.P_open_loop)[1][:, -1]
    Z = cert.Z - 1e-6 * ss.trace_P_open_loop * np.outer(v, v)[None]
    slack, bound = check_markov_bound(Z, ss, USER, MU, kind="legit upper")
    assert slack < -1e-8
    assert bound >= truth_J(ss, USER, MU)
    assert bound > cert.bound


@pytest.mark.slow
def test_a_robust_design_on_an_ill_conditioned_plant_stores_proven_bounds():
    # the Python API end to end (design_mu hands the Gilbert-Elliott boxes to the coupled
    # LMIs): the stored J_upper / J_e_lower bound the truth over the boxes' vertices
    from eavesguard.design.mu.design import design_mu
    from eavesguard.models.system.channels import ChannelSpec
    from eavesguard.models.system.spec import DesignSpec

    ss = state(*PLANTS[2])
    ge = {"model": "gilbert-elliott"}
    channel = ChannelSpec({**ge, "loss": [0.05, 0.8], "p_gb": 0.05, "p_bg": 0.2},
                          {**ge, "loss": [[0.25, 0.35], 1.0], "p_gb": [0.04, 0.06], "p_bg": 0.2},
                          {**ge, "loss": [0.1, [0.85, 0.95]], "p_gb": 0.1, "p_bg": [0.25, 0.35]})
    d = design_mu(ss.plant, channel, DesignSpec(legit_budget=0.99), noise="matched")
    p = d.plants[0]
    assert d.robust and p.legit.valid and p.eaves.valid
    J = max(truth_J(ss, c, d.mu) for c in USER_BOX.vertices())
    Je = min(truth_Je(ss, c, d.mu) for c in EAVES_BOX.vertices())
    assert J <= p.J_upper <= J * (1 + 1e-6)
    assert Je * (1 - 1e-6) <= p.J_e_lower <= Je
    assert p.J_upper <= 0.99 * ss.trace_P_open_loop * (1 + 1e-7)


def _within_or_warned(got_fn, truth: float) -> None:
    """Within 1e-8 of the 60-digit truth, or a warning whose stated bound covers the error."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", InaccurateSolutionWarning)
        got = float(got_fn())
    err = abs(got / truth - 1.0)
    stated = [str(w.message).split("at most ")[1].split(" ")[0] for w in caught
              if issubclass(w.category, InaccurateSolutionWarning) and "coupled" in str(w.message)]
    bounds = [np.inf if s == "inf" else float(s) for s in stated]
    assert err <= 1e-8 or any(b >= err for b in bounds), (got, truth, err, bounds)


@pytest.mark.parametrize("plant", PLANTS, ids=[f"n{p[0]}-s{p[1]}" for p in PLANTS])
def test_the_exact_coupled_evaluator_matches_the_60_digit_truth(plant):
    # issue 24: the plain Kronecker solve was +50 % off on n3-s1 and -94 % on n4-s1; refined
    # in double-double (models/linalg/coupled.py) it is within 1e-8, or says by how much not
    ss = state(*plant)
    _within_or_warned(lambda: markov_legit_error_trace(ss, USER, MU), truth_J(ss, USER, MU))
    _within_or_warned(lambda: markov_eaves_error_trace(ss, EAVES, MU), truth_Je(ss, EAVES, MU))


def test_the_batched_user_trace_is_refined_on_an_ill_conditioned_plant():
    # an array of mu goes through the refined path too when A's eigenvectors are ill-conditioned
    ss = state(4, 1, 1e10)
    mus = np.array([0.2, MU])
    got = markov_legit_error_trace(ss, USER, mus)
    ref = np.array([truth_J(ss, USER, m) for m in mus])
    np.testing.assert_allclose(got, ref, rtol=1e-8)
