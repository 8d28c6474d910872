"""Unstable plants (docs/theory.md §13): the user's J and mu_max, the eavesdroppers' errors.

References: a Kronecker solve of the user's fixed point (numpy, not the
toolkit's Lyapunov solver); ``mu_max`` from the eigenvalues of ``A (x) A``;
the naive and oracle closed forms against a plain-numpy Monte Carlo of the
full loop (tests/unstable_reference.py: its own Riccati iteration) at
several ``s``, ``+- 4`` standard errors; the float64 horizon against a
plain iteration of ``Pi_s``.
"""

from __future__ import annotations

import numpy as np
import pytest
from unstable_reference import eaves_errors

from eavesguard.models.base.errors import SpecError, UnstableSystemError
from eavesguard.models.eavesdroppers.labelled import labelled_floor_series
from eavesguard.models.expectations.steady import steady_state
from eavesguard.models.expectations.unstable import (
    ERROR_SCALE_MAX,
    analyse_unstable,
    check_horizon,
    horizon_limit,
    mu_max,
    naive_error_series,
    oracle_error_series,
    prediction_traces,
)
from eavesguard.models.system.channels import ChannelSpec
from eavesguard.models.system.plant import PlantSpec

#: Lucke, Lu and Quevedo (IEEE TAC 2022) plant, with a sensor of the first state.
A = [[1.2, 0.1], [0.0, 0.5]]
Q = [[0.6, 0.2], [0.2, 0.5]]
C = [[1.0, 0.0]]
R = [[0.2]]
Z = 4.0


@pytest.fixture(scope="module")
def plant():
    return PlantSpec(A=A, C=C, Q=Q, R=R, name="lucke")


@pytest.fixture(scope="module")
def ss(plant):
    return steady_state(plant)


def _kronecker_X(A, Q, P_bar, a):
    """``X = a (A X A' + Q) + (1 - a) P_bar`` by ``vec(X) = (I - a A (x) A)^-1 vec(U)``."""
    A = np.asarray(A)
    n = A.shape[0]
    U = a * np.asarray(Q) + (1 - a) * P_bar
    return np.linalg.solve(np.eye(n * n) - a * np.kron(A, A), U.ravel()).reshape(n, n)


@pytest.mark.parametrize("gamma_bar, mu", [(0.3, 0.0), (0.3, 0.3), (0.5, 0.2), (0.2, 0.4)])
def test_user_J_against_kronecker_solve(plant, ss, gamma_bar, mu):
    r = analyse_unstable(plant, ChannelSpec(gamma=0.05, gamma_bar=gamma_bar, gamma_e=0.2),
                         mu=mu, horizon=5, ss=ss)
    a = gamma_bar + (1 - gamma_bar) * mu
    assert a * 1.44 < 1 and r.user_bounded
    X = _kronecker_X(A, Q, ss.P_bar, a)
    assert np.min(np.linalg.eigvalsh(X)) > 0
    assert r.J == pytest.approx(np.trace(X), rel=1e-10)


def test_mu_max_from_kronecker_eigenvalues(plant, ss):
    lam = np.max(np.abs(np.linalg.eigvals(np.kron(A, A))))  # rho(A (x) A) = rho(A)^2
    for gb in (0.1, 0.3, 0.6):
        expect = (1 / lam - gb) / (1 - gb)
        assert mu_max(plant.spectral_radius, gb) == pytest.approx(expect, rel=1e-12)
        ch = ChannelSpec(gamma=0.05, gamma_bar=gb, gamma_e=0.2)
        below = analyse_unstable(plant, ch, mu=max(expect - 1e-6, 0.0), horizon=3, ss=ss)
        above = analyse_unstable(plant, ch, mu=min(expect + 1e-6, 0.999), horizon=3, ss=ss)
        assert below.user_bounded and below.J is not None and below.J > 0
        assert not above.user_bounded and above.J is None
        # beyond mu_max the fixed point has no PSD solution (I - a A(x)A is past singular)
        X = _kronecker_X(A, Q, ss.P_bar, gb + (1 - gb) * min(expect + 1e-3, 0.999))
        assert np.min(np.linalg.eigvalsh(0.5 * (X + X.T))) < 0


def test_mu_max_empty_when_the_channel_is_too_lossy(plant):
    assert mu_max(plant.spectral_radius, 0.8) < 0  # 0.8 >= 1/1.44


@pytest.mark.parametrize("gamma_e, mu, seed", [(0.2, 0.3, 1), (0.5, 0.6, 2)])
def test_naive_and_oracle_closed_forms_against_monte_carlo(ss, gamma_e, mu, seed):
    steps, paths = 12, 40_000
    naive, oracle, x2 = eaves_errors(A, C, Q, R, ss.Sigma_noise, gamma_e, mu, steps, paths,
                                     np.random.default_rng(seed))
    e_naive = naive_error_series(ss, gamma_e, mu, steps + 1)[1:]
    e_oracle = oracle_error_series(ss, gamma_e, mu, steps + 1)[1:]
    e_x = prediction_traces(ss, steps + 1)[1:]
    for s in (1, 3, 6, 12):
        for mc, exact in ((naive, e_naive), (oracle, e_oracle), (x2, e_x)):
            row = mc[s - 1]
            se = row.std(ddof=1) / np.sqrt(paths)
            assert abs(row.mean() - exact[s - 1]) <= Z * se, (s, row.mean(), exact[s - 1], se)


def test_growth_and_boundedness(plant, ss):
    ch = ChannelSpec(gamma=0.1, gamma_bar=0.3, gamma_e=0.2)
    r = analyse_unstable(plant, ch, mu=0.3, horizon=60, ss=ss)
    assert r.growth_rate == pytest.approx(1.44)
    ratio = np.array(r.naive_errors[1:]) / np.array(r.naive_errors[:-1])
    assert ratio[-1] == pytest.approx(1.44, rel=1e-3)  # the naive error grows like rho^(2s)
    assert r.oracle_bounded  # q rho^2 = 0.44 * 1.44 < 1
    assert r.oracle_error == pytest.approx(r.oracle_steady, rel=1e-6)
    assert "naive eavesdropper: diverges" in r.verdict and "BOUNDED" in r.verdict
    hard = analyse_unstable(plant, ChannelSpec(gamma=0.1, gamma_bar=0.3, gamma_e=0.6),
                            mu=0.5, horizon=60, ss=ss)  # q = 0.8, q rho^2 > 1
    assert not hard.oracle_bounded and hard.oracle_steady is None
    assert hard.oracle_errors[-1] / hard.oracle_errors[-2] > 1.1


def test_decoy_floor_is_labelled_floor_and_diverges(plant):
    ss = steady_state(plant, "decoy")
    ch = ChannelSpec(gamma=0.1, gamma_bar=0.3, gamma_e=0.2)
    r = analyse_unstable(plant, ch, mu=0.5, horizon=25, decoys=1, noise="decoy", ss=ss)
    floors = labelled_floor_series(ss, 1, 0.2, 26)
    assert r.decoy_floor == floors[25]
    pi = prediction_traces(ss, 26)
    assert np.all(np.array(r.decoy_floors) >= 0.5 * pi[1:] * (1 - 1e-12))  # K/(K+1) tr Pi_s
    assert "certified" in r.verdict and r.naive_error is None


def test_horizon_limit_against_plain_iteration(ss):
    T = horizon_limit(ss)
    Pi, s = np.array(ss.P_bar), 0
    while np.trace(Pi) <= ERROR_SCALE_MAX:
        Pi, s = np.asarray(A) @ Pi @ np.asarray(A).T + Q, s + 1
    assert T == s - 1  # tr Pi_T fits, tr Pi_(T+1) does not
    assert 1500 < T < 1900  # ~ ln(1e280) / (2 ln 1.2) = 1768
    assert check_horizon(ss, T) == T
    with pytest.raises(SpecError, match=f"the largest horizon that works is {T}"):
        check_horizon(ss, T + 1)


@pytest.mark.parametrize("horizon, match", [(0, "integer >= 1"), (None, "is needed"),
                                            (10**9, "beyond the float64 range")])
def test_bad_horizon(plant, ss, horizon, match):
    with pytest.raises(SpecError, match=match):
        analyse_unstable(plant, ChannelSpec(gamma=0.1, gamma_bar=0.3, gamma_e=0.2), mu=0.3,
                         horizon=horizon, ss=ss)


def test_legit_max_must_exceed_trace_P_bar(plant, ss):
    ch = ChannelSpec(gamma=0.1, gamma_bar=0.3, gamma_e=0.2)
    with pytest.raises(SpecError, match="not above tr P_bar"):
        analyse_unstable(plant, ch, mu=0.3, horizon=5, legit_max=ss.trace_P_bar, ss=ss)
    r = analyse_unstable(plant, ch, mu=0.3, horizon=5, legit_max=2.0, ss=ss)
    assert r.J > 2.0 and r.within_budget is False


def test_undetectable_unstable_plant_refused():
    with pytest.raises(SpecError, match=r"not detectable: the mode\(s\) at eigenvalue 1.2"):
        PlantSpec(A=[[1.2, 0.0], [0.0, 0.5]], C=[[0.0, 1.0]], Q=Q, R=R)


def test_undefined_open_loop_quantities_refuse_in_words(plant, ss):
    assert not ss.stable
    with pytest.raises(UnstableSystemError, match=r"P_OP is undefined \(unstable plant"):
        _ = ss.trace_P_open_loop
    with pytest.raises(UnstableSystemError, match="matched"):
        steady_state(plant, "matched")


def test_an_error_weight_on_an_unstable_plant_is_refused():
    p = PlantSpec(A=A, C=C, Q=Q, R=R, W=[[2.0, 0.0], [0.0, 1.0]], name="weighted")
    with pytest.raises(SpecError, match="W \\(an error weight\\) is not supported"):
        analyse_unstable(p, ChannelSpec(gamma=0.1, gamma_bar=0.3, gamma_e=0.2), mu=0.3,
                         horizon=5)
