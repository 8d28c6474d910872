"""Coupled Lyapunov equations of Gilbert-Elliott channels (docs/theory.md §10) against
Lemmas 2-3, the series form and an independent renewal series."""

from __future__ import annotations

import numpy as np
import pytest

from eavesguard.models.expectations.analysis import analyse
from eavesguard.models.expectations.coupled import (
    UnboundedExpectationError,
    coupled_operator_radius,
    markov_eaves_covariances,
    markov_eaves_error_trace,
    markov_eaves_series,
    markov_legit_covariances,
    markov_legit_error_trace,
    markov_legit_series,
    markov_mu_open_loop,
    solve_coupled_lyapunov,
)
from eavesguard.models.expectations.steady import (
    eaves_error_trace,
    legit_error_trace,
    mu_open_loop,
    steady_state,
)
from eavesguard.models.system.channels import ChannelSpec
from eavesguard.models.system.gilbert_elliott import GilbertElliott
from eavesguard.models.system.plant import PlantSpec

from reference import renewal_markov_trace

#: Bursty chains: (losses good/bad, p_gb, p_bg); short and long bursts, and a jammer.
CHAINS = [
    GilbertElliott(0.05, 0.8, 0.05, 0.2),
    GilbertElliott(0.3, 0.95, 0.02, 0.04),
    GilbertElliott(0.375, 1.0, 0.05, 0.2),
]


@pytest.fixture(scope="module")
def plant3():
    """A 3-state plant (complex pair and a slow real mode), C a single output."""
    A = np.array([[0.7, 0.3, 0.0], [-0.3, 0.7, 0.1], [0.0, 0.0, 0.9]])
    return PlantSpec(A=A, C=[[1.0, 0.0, 1.0]], Q=np.diag([0.02, 0.01, 0.005]), R=0.05,
                     name="three")


@pytest.mark.parametrize("gamma_bar, gamma_e", [(0.5, 0.3), (0.1, 0.9), (0.97, 0.02)])
@pytest.mark.parametrize("p_gb, p_bg", [(0.5, 0.5), (0.03, 0.2), (0.9, 0.01)])
def test_iid_parameters_give_lemmas_2_and_3(paper_ss, gamma_bar, gamma_e, p_gb, p_bg):
    user = GilbertElliott.iid(gamma_bar, p_gb=p_gb, p_bg=p_bg)
    eaves = GilbertElliott.iid(gamma_e, p_gb=p_gb, p_bg=p_bg)
    for mu in (0.0, 0.35, 0.8, 1.0):
        assert markov_legit_error_trace(paper_ss, user, mu) == pytest.approx(
            legit_error_trace(paper_ss, gamma_bar, mu), rel=1e-10, abs=0)
        assert markov_eaves_error_trace(paper_ss, eaves, mu) == pytest.approx(
            eaves_error_trace(paper_ss, gamma_e, mu), rel=1e-10, abs=0)
    assert markov_mu_open_loop(paper_ss, eaves) == pytest.approx(
        mu_open_loop(paper_ss, gamma_e), rel=1e-10)


@pytest.mark.parametrize("chain", CHAINS)
@pytest.mark.parametrize("which", ["paper", "three"])
def test_direct_solve_equals_series_and_renewal(paper_ss, plant3, chain, which):
    ss = paper_ss if which == "paper" else steady_state(plant3, "matched")
    A, Q, pi, loss, P = ss.plant.A, ss.plant.Q, chain.stationary, chain.losses, \
        chain.transition_matrix
    for mu in (0.0, 0.6):
        user = markov_legit_covariances(ss, chain, mu)
        series = markov_legit_series(ss, chain, mu)
        diff = np.trace(user.total) - np.trace(series.value.sum(axis=0))
        assert 0 <= diff <= series.trace_bound + 1e-15  # the tail bound holds
        assert np.allclose(user.X, series.value, rtol=1e-10, atol=1e-14)
        # renewal series over the time since the last estimate: an independent form
        c = loss + (1 - loss) * mu
        assert user.trace == pytest.approx(renewal_markov_trace(A, Q, ss.P_bar, c, P, pi),
                                           rel=1e-10)
        eav = markov_eaves_covariances(ss, chain, mu)
        eseries = markov_eaves_series(ss, chain, mu)
        assert 0 <= eav.trace - np.trace(eseries.value.sum(axis=0)) <= eseries.trace_bound
        start = (1 - mu) * ss.P_bar + mu * ss.P_noise
        assert eav.trace == pytest.approx(renewal_markov_trace(A, Q, start, loss, P, pi),
                                          rel=1e-10)
        assert np.allclose(user.conditional()[1] * pi[1], user.X[1])


def test_operator_radius_is_that_of_the_kronecker_matrix(plant3):
    A = plant3.A
    for chain in CHAINS:
        c, P = chain.losses, chain.transition_matrix
        big = np.kron(np.diag(c) @ P.T, np.kron(A, A))
        assert coupled_operator_radius(A, c, P) == pytest.approx(
            np.max(np.abs(np.linalg.eigvals(big))), rel=1e-10)


def test_eavesdropper_error_is_affine_in_mu_and_user_error_is_not(paper_ss):
    chain = CHAINS[1]
    mus = np.linspace(0, 1, 9)
    je = np.array([markov_eaves_covariances(paper_ss, chain, m).trace for m in mus])
    assert np.max(np.abs(np.diff(je, 2))) < 1e-14 * je.max()  # zero second differences
    assert np.allclose(markov_eaves_error_trace(paper_ss, chain, mus), je, rtol=1e-12)
    j = np.array([markov_legit_covariances(paper_ss, chain, m).trace for m in mus])
    assert np.all(np.diff(j) > 0)  # more noise, more user error
    assert np.max(np.abs(np.diff(j, 2))) > 1e-6 * j.max()  # but not affine


def test_bursts_change_the_user_error_at_a_fixed_average_loss(paper_ss):
    """Longer bursts at the same average loss: the user's error grows (fewer, clumped
    losses are worse for a stable A: a burst of j losses costs sum_i A^i Q A'^i)."""
    mean_loss, share, loss_bad = 0.5, 0.4, 0.9
    loss_good = (mean_loss - share * loss_bad) / (1 - share)
    values = []
    for burst in (1.0, 1 / (1 - share), 5.0, 20.0):  # 1 / (1 - share): independent states
        p_bg = 1.0 / burst
        chain = GilbertElliott(loss_good, loss_bad, share / (1 - share) * p_bg, p_bg)
        assert chain.mean_loss == pytest.approx(mean_loss)
        values.append(markov_legit_error_trace(paper_ss, chain, 0.0))
    assert np.all(np.diff(values) > 0)
    # p_gb + p_bg = 1: equal rows, the states are i.i.d., so Lemma 2 at the mean loss
    assert values[1] == pytest.approx(legit_error_trace(paper_ss, mean_loss, 0.0), rel=1e-10)


def test_unbounded_expectation_names_the_failing_condition():
    A = np.array([[1.1, 0.0], [0.0, 0.5]])
    c, P = np.array([0.5, 0.95]), np.array([[0.9, 0.1], [0.2, 0.8]])
    R = np.stack([np.eye(2)] * 2)
    # an unstable A with enough packets is still bounded (rho = 0.8 x 1.21 < 1) ...
    X, rho, _ = solve_coupled_lyapunov(A, c, P, R)
    assert rho < 1 and np.all(np.linalg.eigvalsh(X) > 0)
    c = np.array([0.8, 0.99])  # ... fewer packets: rho >= 1
    with pytest.raises(UnboundedExpectationError,
                       match=r"the user's E\[P\] is unbounded: .*rho\(diag\(c\) P'\) rho\(A\)\^2 "
                             r"= .* >= 1"):
        solve_coupled_lyapunov(A, c, P, R, what="the user's E[P]")


def test_analyse_markov_channel_keeps_keys_and_adds_margin(paper_plant):
    spec_channel = ChannelSpec(0.2, {"model": "gilbert-elliott", "loss": [0.3, 0.9],
                                     "p_gb": 0.1, "p_bg": 0.2}, 0.3)
    r = analyse(paper_plant, spec_channel, mu=0.8)
    i = analyse(paper_plant, ChannelSpec(0.2, 0.5, 0.3), mu=0.8)
    assert set(i.to_dict()) == set(r.to_dict())
    assert r.channel_model == "gilbert-elliott" and i.channel_model == "iid"
    assert r.gamma_bar == pytest.approx(0.5)  # the stationary loss
    assert r.J_e == pytest.approx(i.J_e, rel=1e-12)  # the same i.i.d. eavesdropper
    assert r.J > i.J  # bursts hurt the user at the same average loss
    ss = steady_state(paper_plant, "paper")
    rho_a = paper_plant.spectral_radius ** 2
    assert i.boundedness_margin == pytest.approx(1 - max(0.5 + 0.5 * 0.8, 0.3) * rho_a)
    user = markov_legit_covariances(ss, spec_channel.user_chains()[1], 0.8)
    assert r.boundedness_margin == pytest.approx(min(user.margin, 1 - 0.3 * rho_a))


def test_batched_traces_equal_the_checked_single_solves(plant3):
    ss = steady_state(plant3, "matched")
    mus = np.linspace(0.0, 1.0, 7)
    batched = markov_legit_error_trace(ss, CHAINS[2], mus)
    single = [markov_legit_covariances(ss, CHAINS[2], m).trace for m in mus]
    assert np.allclose(batched, single, rtol=1e-12, atol=0)
