"""A plant whose noise enters through one input (rank-1 ``Q = G Qw G'``, docs/theory.md §11.2):
``J``, ``J_e``, the design of ``mu`` and the Monte Carlo against an independent computation."""

from __future__ import annotations

import functools

import numpy as np
import pytest
import scipy.linalg
from numpy.testing import assert_allclose

import eavesguard as eg

#: Three states in a chain driven by one noise input at the end; one measured output.
A3 = np.array([[0.5, 0.2, 0.0], [0.0, 0.6, 0.3], [0.0, 0.0, 0.7]])
G3 = np.array([[0.0], [0.0], [1.0]])
C3 = np.array([[1.0, 0.0, 0.0]])
QW, R3 = 0.04, 0.01
GAMMA, GAMMA_BAR, GAMMA_E, MU = 0.2, 0.5, 0.3, 0.8
BUDGET = 0.97  # J(0) = 0.915 tr P_OP on this plant

DOC = {
    "plant": {"name": "chain", "A": A3.tolist(), "C": C3.tolist(), "G": G3.tolist(),
              "Qw": QW, "R": R3, "dt": 0.1},
    "channel": {"gamma": GAMMA, "gamma_bar": GAMMA_BAR, "gamma_e": GAMMA_E},
    "encoding": {"mu": MU},
    "design": {"legit_budget": BUDGET},
    "simulation": {"paths": 4000, "steps": 300, "burn_in": 100, "seed": 23},
}


@functools.cache
def _filter_and_open_loop():
    """``(Q, P_bar, P_OP)`` by scipy's DARE and a Kronecker solve, nothing of eavesguard's."""
    Q = G3 @ G3.T * QW
    M = scipy.linalg.solve_discrete_are(A3.T, C3.T, Q, np.array([[R3]]))
    P_bar = M - M @ C3.T @ np.linalg.solve(C3 @ M @ C3.T + R3, C3 @ M)
    return Q, P_bar, _lyap(1.0, Q)


def _lyap(a, U):
    """``X = a A X A' + U`` by its Kronecker form."""
    return np.linalg.solve(np.eye(9) - a * np.kron(A3, A3), U.reshape(-1)).reshape(3, 3)


def _reference(mu):
    """``(tr P_OP, J, J_e)`` at ``mu`` on the nominal channel (Lemmas 2-3 solved directly)."""
    return _reference_at(mu, GAMMA_BAR, GAMMA_E)


def _reference_at(mu, gamma_bar, gamma_e):
    Q, P_bar, P_op = _filter_and_open_loop()
    a = gamma_bar + (1 - gamma_bar) * mu
    X = _lyap(a, a * Q + (1 - a) * P_bar)  # Lemma 2
    P_n = P_op + P_bar  # the paper's noise: Sigma_n = P_bar
    Y = _lyap(gamma_e, gamma_e * Q + (1 - gamma_e) * ((1 - mu) * P_bar + mu * P_n))  # Lemma 3
    return np.trace(P_op), np.trace(X), np.trace(Y)


@pytest.fixture(scope="module")
def spec():
    return eg.Spec.from_dict(DOC)


def test_the_singular_Q_is_accepted_as_written(spec):
    p = spec.plant
    assert np.linalg.matrix_rank(p.Q) == 1
    assert p.form == "discrete, noise input" and p.dt == 0.1


def test_J_and_J_e_match_an_independent_computation(spec):
    r = eg.analyse(spec).plants[0]
    tr_op, J, J_e = _reference(MU)
    assert_allclose(r.trace_P_open_loop, tr_op, rtol=1e-10, atol=0)
    assert_allclose(r.J, J, rtol=1e-10, atol=0)
    assert_allclose(r.J_e, J_e, rtol=1e-10, atol=0)


@pytest.mark.slow
@pytest.mark.parametrize("outer", ["analytic", "lmi"])
def test_the_design_meets_its_budgets_and_is_optimal_on_a_fine_grid(spec, outer):
    d = eg.design_scheme(spec, threshold=False, outer=outer).design
    tr_op, J, J_e = _reference(d.mu)
    assert J <= BUDGET * tr_op * (1 + 1e-9)  # the user budget
    assert J_e >= tr_op * (1 - 1e-9)  # confidentiality against the naive eavesdropper
    assert_allclose(d.J, J, rtol=1e-8, atol=0)
    grid = np.linspace(0.0, 1.0 - 1e-9, 2001)
    vals = [(je - j) if (j <= BUDGET * t and je >= t) else -np.inf
            for t, j, je in map(_reference, grid)]
    assert J_e - J >= max(vals) - 1e-9 * tr_op


def test_monte_carlo_agrees_with_the_analytic_values(spec):
    r = eg.simulate(spec)
    assert r.J_z is not None and abs(r.J_z) < 4.5
    assert abs(r.J_e_z) < 4.5
    _, J, J_e = _reference(MU)
    assert_allclose(r.J, J, rtol=1e-10, atol=0)
    assert_allclose(r.J_e, J_e, rtol=1e-10, atol=0)


@pytest.mark.slow
def test_a_robust_design_over_a_channel_interval_checks_at_every_corner():
    """Interval channels go through the balanced LMIs (P_OP^(-1/2) coordinates, §4)."""
    doc = {**DOC, "channel": {"gamma": GAMMA, "gamma_bar": [0.45, 0.55], "gamma_e": [0.25, 0.35]}}
    d = eg.design_scheme(eg.Spec.from_dict(doc), threshold=False).design
    for gb in (0.45, 0.55):
        for ge in (0.25, 0.35):
            tr_op, J, J_e = _reference_at(d.mu, gb, ge)
            assert J <= BUDGET * tr_op * (1 + 1e-7)
            assert J_e >= tr_op * (1 - 1e-7)


def test_per_state_variances_are_the_diagonals_of_the_reference_covariances(spec):
    r = eg.analyse(spec).plants[0]
    Q, P_bar, P_op = _filter_and_open_loop()
    a = GAMMA_BAR + (1 - GAMMA_BAR) * MU
    X = _lyap(a, a * Q + (1 - a) * P_bar)
    Y = _lyap(GAMMA_E, GAMMA_E * Q + (1 - GAMMA_E) * ((1 - MU) * P_bar + MU * (P_op + P_bar)))
    assert [s.state for s in r.states] == ["x1", "x2", "x3"]
    assert_allclose([s.user for s in r.states], np.diag(X), rtol=1e-10, atol=0)
    assert_allclose([s.naive_eavesdropper for s in r.states], np.diag(Y), rtol=1e-10, atol=0)
    assert_allclose([s.P_open_loop for s in r.states], np.diag(P_op), rtol=1e-10, atol=0)
    assert_allclose(sum(s.user for s in r.states), r.J, rtol=1e-12, atol=0)
