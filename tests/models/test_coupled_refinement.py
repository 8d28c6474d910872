"""The coupled Lyapunov solve refined in double-double (models/linalg/coupled.py, issue 24).

References: exact rational arithmetic (the residual) and the 60-digit Kronecker LU of
tests/hp_reference.py (the solution), both independent of the refined solve.
"""

from __future__ import annotations

import warnings
from fractions import Fraction

import numpy as np
import pytest
from hp_reference import coupled_lyapunov_trace
from test_certificates_ill_conditioned import clustered_A

from eavesguard.models.base.errors import InaccurateSolutionWarning
from eavesguard.models.expectations.coupled import solve_coupled_lyapunov
from eavesguard.models.linalg.coupled import coupled_residual, refined_coupled
from eavesguard.models.system.spec import load_spec

#: Chain with p_gb = 0.05, p_bg = 0.2 (pi = (0.8, 0.2)), as the 60-digit reference takes it.
P = np.array([[0.95, 0.05], [0.2, 0.8]])
PI = np.array([0.8, 0.2])


def _solve(A, c, R):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", InaccurateSolutionWarning)
        X, _, _ = solve_coupled_lyapunov(A, c, P, R)
    stated = [str(w.message).split("at most ")[1].split(" ")[0] for w in caught
              if issubclass(w.category, InaccurateSolutionWarning)]
    return float(np.trace(X.sum(axis=0))), [np.inf if s == "inf" else float(s) for s in stated]


def test_the_residual_is_formed_in_double_double():
    # X and the exact R = X - T(X) in rationals: the computed residual of the exact solution
    # is within its stated error rho, and far below what plain double could resolve (1e-16)
    rng = np.random.default_rng(3)
    A, c = 0.6 * rng.standard_normal((2, 2)), np.array([0.3, 0.9])
    X = rng.standard_normal((2, 2, 2))
    X = X @ np.swapaxes(X, 1, 2)
    F = np.vectorize(Fraction)
    Af, Xf, cf, Pf = F(A), F(X), F(c), F(P)
    Rf = np.array([Xf[s] - cf[s] * (Af @ sum(Pf[r, s] * Xf[r] for r in range(2)) @ Af.T)
                   for s in range(2)])
    hi = Rf.astype(float)
    lo = (Rf - F(hi)).astype(float)
    res, rho = coupled_residual(A, c, P, (hi, lo), (X, np.zeros_like(X)))
    assert np.linalg.norm(res) <= rho
    assert rho < 1e-28 * np.linalg.norm(X)


def test_the_refinement_is_skipped_where_the_first_residual_proves_the_bound():
    # paper plant: the Kronecker solution comes back bit for bit, with a proven bound
    A = load_spec().plant.A
    c = np.array([0.4, 1.0])
    R = (PI * c)[:, None, None] * np.eye(A.shape[0])[None]
    M = np.eye(8) - np.kron(np.diag(c) @ P.T, np.kron(A, A))
    X0 = np.linalg.solve(M, R.reshape(-1)).reshape(2, 2, 2)
    X0 = 0.5 * (X0 + np.swapaxes(X0, 1, 2))
    X, res, bound = refined_coupled(A, c, P, (R, np.zeros_like(R)), X0)
    assert np.array_equal(X, X0)
    assert bound <= 1e-12 and res <= 1e-14


@pytest.mark.parametrize("seed", [0, 1])
def test_a_very_ill_conditioned_solve_is_accurate_or_warns_with_a_covering_bound(seed):
    # 5 states, eigenvector condition 1e13: seed 1 warns (bound 4e-8), seed 0 proves 1e-8
    A = clustered_A(seed, 5, 1e13)
    c = np.array([0.3, 1.0])
    got, bounds = _solve(A, c, (PI * c)[:, None, None] * np.eye(5)[None])
    err = abs(got / coupled_lyapunov_trace(A, np.eye(5), np.zeros((5, 5)), list(c), 0.05, 0.2)
              - 1.0)
    assert (err <= 1e-8 and not bounds) or any(b >= err for b in bounds), (err, bounds)
    assert bool(bounds) == (seed == 1)  # the warning is given where the bound is not proven


def test_a_singular_right_hand_side_is_bounded_through_the_identity():
    # c_b = 0 and V = 0 make R_b = 0: the Loewner bound through R fails, the one through
    # L((I)_s) must still give the truth within 1e-8 or warn with a covering bound
    A = clustered_A(1, 4, 1e10)
    c = np.array([0.9, 0.0])
    got, bounds = _solve(A, c, (PI * c)[:, None, None] * np.eye(4)[None])
    err = abs(got / coupled_lyapunov_trace(A, np.eye(4), np.zeros((4, 4)), list(c), 0.05, 0.2)
              - 1.0)
    assert (err <= 1e-8 and not bounds) or any(b >= err for b in bounds), (err, bounds)


def test_a_weighted_trace_of_the_refined_solve_matches_the_60_digit_truth():
    # the Loewner bound covers tr(W sum_s X_s) for every W >= 0 (docs/theory.md §11.3)
    A = clustered_A(1, 4, 1e10)
    W = np.diag([1.0, 10.0, 0.1, 3.0])
    c = np.array([0.3, 1.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error", InaccurateSolutionWarning)
        X, _, _ = solve_coupled_lyapunov(A, c, P, (PI * c)[:, None, None] * np.eye(4)[None])
    ref = coupled_lyapunov_trace(A, np.eye(4), np.zeros((4, 4)), list(c), 0.05, 0.2, W=W)
    assert float(np.sum(W * X.sum(axis=0))) == pytest.approx(ref, rel=1e-8)
    # the plain Kronecker solve misses it on this plant (what issue 24 found)
    M = np.eye(32) - np.kron(np.diag(c) @ P.T, np.kron(A, A))
    X0 = np.linalg.solve(M, ((PI * c)[:, None, None] * np.eye(4)[None]).reshape(-1))
    assert float(np.sum(W * X0.reshape(2, 4, 4).sum(axis=0))) != pytest.approx(ref, rel=1e-6)
