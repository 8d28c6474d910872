"""Sampling a continuous-time plant (Van Loan), noise inputs and PBH tests (docs/theory.md §11)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import scipy.signal
from numpy.testing import assert_allclose

from eavesguard.models.base.tolerances import PBH_RTOL
from eavesguard.models.linalg.factor import psd_factor
from eavesguard.models.system.discretise import pbh_defects, sample_continuous

#: A two-mass spring-damper tied to the ground (k0, c0) and to each other (k, c);
#: noise forces on both masses: states (x1, x2, v1, v2).
_K0, _C0, _K, _CD, _M1, _M2 = 1.0, 0.2, 2.0, 0.3, 1.0, 0.5
TWO_MASS_AC = np.array([
    [0.0, 0.0, 1.0, 0.0],
    [0.0, 0.0, 0.0, 1.0],
    [-(_K0 + _K) / _M1, _K / _M1, -(_C0 + _CD) / _M1, _CD / _M1],
    [_K / _M2, -_K / _M2, _CD / _M2, -_CD / _M2],
])
TWO_MASS_G = np.array([[0.0, 0.0], [0.0, 0.0], [1.0 / _M1, 0.0], [0.0, 1.0 / _M2]])
TWO_MASS_QC = np.diag([0.1, 0.2])


@pytest.mark.parametrize("a, g, qc, dt", [
    (-1.0, 1.0, 1.0, 0.5),    # closed form q (e^(2 a dt) - 1) / (2 a)
    (-0.7, 1.3, 0.4, 0.05),
    (-20.0, 0.1, 3.0, 0.01),  # fast pole
    (0.0, 2.0, 0.5, 0.2),     # integrator: the limit Q = g^2 qc dt
])
def test_scalar_sampling_matches_the_closed_form(a, g, qc, dt):
    A, Q = sample_continuous(np.array([[a]]), np.array([[g]]), np.array([[qc]]), dt)
    q_exact = g * g * qc * dt if a == 0 else g * g * qc * np.expm1(2 * a * dt) / (2 * a)
    assert_allclose(A[0, 0], np.exp(a * dt), rtol=1e-14, atol=0)
    assert_allclose(Q[0, 0], q_exact, rtol=1e-12, atol=0)


def test_sampled_A_matches_scipy_cont2discrete():
    dt = 0.05
    A, _ = sample_continuous(TWO_MASS_AC, TWO_MASS_G, TWO_MASS_QC, dt)
    Ad = scipy.signal.cont2discrete((TWO_MASS_AC, TWO_MASS_G, np.eye(4), np.zeros((4, 2))), dt,
                                    method="zoh")[0]
    assert_allclose(A, Ad, rtol=1e-12, atol=1e-14)
    assert_allclose(A, scipy.linalg.expm(TWO_MASS_AC * dt), rtol=1e-12, atol=1e-14)


def test_sampled_Q_is_the_limit_of_the_euler_maruyama_covariance():
    """The covariance of ``N`` Euler-Maruyama steps of size ``dt / N`` from ``x = 0`` tends to
    ``Q`` like ``1 / N``: the error shrinks tenfold from N = 1000 to 10000 and is small."""
    dt = 0.05
    _, Q = sample_continuous(TWO_MASS_AC, TWO_MASS_G, TWO_MASS_QC, dt)
    errors = []
    for steps in (1000, 10000):
        h = dt / steps
        T = np.eye(4) + TWO_MASS_AC * h  # one Euler step
        W = TWO_MASS_G @ TWO_MASS_QC @ TWO_MASS_G.T * h  # covariance of G (beta(t + h) - beta(t))
        P = np.zeros((4, 4))
        for _ in range(steps):
            P = T @ P @ T.T + W
        errors.append(np.max(np.abs(P - Q)) / np.max(np.abs(Q)))
    assert errors[1] < 1e-5
    assert 8 < errors[0] / errors[1] < 12  # first order in the step


def test_sampled_Q_matches_sampled_euler_maruyama_paths():
    """20,000 Euler-Maruyama paths (200 sub-steps) against ``Q``, entry by entry within 4.5
    standard errors of a sample covariance (seed 23)."""
    dt, steps, paths = 0.05, 200, 20_000
    _, Q = sample_continuous(TWO_MASS_AC, TWO_MASS_G, TWO_MASS_QC, dt)
    rng = np.random.default_rng(23)
    h = dt / steps
    L = TWO_MASS_G @ np.linalg.cholesky(TWO_MASS_QC) * np.sqrt(h)
    x = np.zeros((paths, 4))
    for _ in range(steps):
        x = x + h * x @ TWO_MASS_AC.T + rng.standard_normal((paths, 2)) @ L.T
    S = x.T @ x / paths
    se = np.sqrt((np.outer(np.diag(Q), np.diag(Q)) + Q * Q) / paths)
    assert np.all(np.abs(S - Q) <= 4.5 * se + 1e-3 * np.abs(Q))


def test_sampled_Q_is_symmetric_and_full_rank_for_a_controllable_input():
    _, Q = sample_continuous(TWO_MASS_AC, TWO_MASS_G, TWO_MASS_QC, 0.05)
    assert np.array_equal(Q, Q.T)
    assert np.min(np.linalg.eigvalsh(Q)) > 0  # noise in 2 inputs spreads over 4 states


@pytest.mark.parametrize("M", [np.diag([2.0, 0.5]), np.diag([1.0, 0.0]),
                               np.array([[1.0, 1.0], [1.0, 1.0]])])
def test_psd_factor_reproduces_the_matrix(M):
    F = psd_factor(M)
    assert_allclose(F @ F.T, M, rtol=1e-12, atol=1e-15)


def test_psd_factor_is_cholesky_for_a_definite_matrix():
    M = np.array([[2.0, 0.3], [0.3, 1.0]])
    assert np.array_equal(psd_factor(M), np.linalg.cholesky(M))


def _rounded(z: complex) -> tuple[float, float]:
    return round(z.real, 9), round(z.imag, 9)


@pytest.mark.parametrize("A, B, radius, bad", [
    (np.diag([1.2, 0.5]), [[0.0], [1.0]], 1.0, [1.2]),  # unstable mode without input
    (np.diag([1.2, 0.5]), [[1.0], [0.0]], 1.0, []),  # the stable one does not count
    (np.diag([0.5, 0.5]), [[0.0], [1.0]], None, [0.5]),  # repeated mode, one input
    (np.array([[0.5, 0.1], [0.0, 0.6]]), [[0.0], [1.0]], None, []),  # reached through A
    (np.array([[0.5, 1.0], [0.0, 0.5]]), [[1.0], [0.0]], None, [0.5]),  # Jordan block, top
    (np.array([[0.5, 1.0], [0.0, 0.5]]), [[0.0], [1.0]], None, []),  # Jordan block, bottom
    (np.array([[0.0, -1.0], [1.0, 0.0]]), [[0.0], [0.0]], 1.0, [1j, -1j]),  # on the circle
])
def test_pbh_finds_exactly_the_uncontrollable_modes(A, B, radius, bad):
    got = pbh_defects(np.asarray(A), np.asarray(B, dtype=float), rtol=PBH_RTOL, radius=radius)
    assert sorted(map(_rounded, got)) == sorted(_rounded(complex(b)) for b in bad)


@pytest.mark.parametrize("module", ["eavesguard.models.system.discretise",
                                    "eavesguard.models.linalg.factor",
                                    "eavesguard.models.system.plant"])
def test_docstring_examples_run(module):
    import doctest
    import importlib

    result = doctest.testmod(importlib.import_module(module))
    assert result.attempted > 0 and result.failed == 0
