"""Certificates on 6-state plants with eigenvector condition above 1e13 (issue 24, numerics).

Every certificate marked ``valid`` must bound the 60-digit truth (tests/hp_reference.py:
the Kronecker system solved by LU in 60 digits): ``J_upper`` above ``J`` at the worst
``gamma_bar``, ``J_e_lower`` below ``J_e`` wherever it is evaluated on the ``gamma_e``
interval, the certified thresholds at or above the true ones, and the true worst case
not above the truth (it used to miss an interior minimum).  The truth is that of the
matrices the design works with (``A``, ``Q``, and the computed ``P_bar``, ``P_n``), each
trace taken separately, so that no rounding of a combined matrix enters it.  Plants whose
traces drown in the rounding of ``P_OP`` must be refused with that cause.
"""

from __future__ import annotations

import functools
import warnings

import numpy as np
import pytest
from hp_reference import lyapunov_trace

from eavesguard.design import certify_mu
from eavesguard.models.base.errors import InaccurateSolutionWarning, SolverFailure
from eavesguard.models.expectations.steady import steady_state
from eavesguard.models.system.channels import ChannelSpec
from eavesguard.models.system.plant import PlantSpec
from eavesguard.models.system.spec import DesignSpec

N = 6
DESIGN = DesignSpec(legit_budget=0.99)


def _coupled(seed: int, lam: np.ndarray, rng: np.random.Generator,
             cond: float = 1e13) -> np.ndarray:
    """``Z (diag(lam) + c N) Z'`` with the smallest ``c`` of a log grid reaching ``cond``."""
    n = len(lam)
    Z, _ = np.linalg.qr(rng.standard_normal((n, n)))
    U = np.triu(rng.standard_normal((n, n)), 1)
    for c in np.logspace(-1, 4, 500):
        A = Z @ (np.diag(lam) + c * U) @ Z.T
        if np.linalg.cond(np.linalg.eig(A)[1]) > cond:
            return A
    raise AssertionError(f"seed {seed}: no coupling reaches the condition")


def clustered_A(seed: int, n: int = N, cond: float = 1e13) -> np.ndarray:
    """Eigenvalues in a cluster ``l0 - s k`` inside the disc, eigenvectors nearly parallel."""
    rng = np.random.default_rng(seed)
    lam = rng.uniform(0.7, 0.95) - 10 ** rng.uniform(-3, -1.5) * np.arange(n)
    return _coupled(seed, lam, rng, cond)


def spread_A(seed: int) -> np.ndarray:
    """Well-separated eigenvalues ``0.3 <= |l| <= 0.85``, eigenvectors nearly parallel."""
    rng = np.random.default_rng(seed)
    lam = rng.uniform(0.3, 0.85, N) * rng.choice([-1, 1], N)
    return _coupled(seed, lam, rng)


@functools.cache
def plant(seed: int) -> PlantSpec:
    return PlantSpec(A=clustered_A(seed), C=np.eye(N), Q=np.eye(N), R=np.eye(N), name=f"c{seed}")


@functools.cache
def state(seed: int):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InaccurateSolutionWarning)  # checked in its own test
        return steady_state(plant(seed), "matched")


@functools.cache
def truth_trace(seed: int, which: str, a: float) -> float:
    """``tr L(sqrt(a) A, U)`` to 60 digits, ``U`` one of the design's own matrices."""
    ss = state(seed)
    U = {"Q": ss.plant.Q, "P": ss.P_bar, "Pn": ss.P_noise}[which]
    return lyapunov_trace(ss.plant.A, U, a=a)


def truth_J(seed: int, a: float) -> float:
    return a * truth_trace(seed, "Q", a) + (1 - a) * truth_trace(seed, "P", a)


def truth_Je(seed: int, g: float, mu: float) -> float:
    accepted = (1 - mu) * truth_trace(seed, "P", g) + mu * truth_trace(seed, "Pn", g)
    return g * truth_trace(seed, "Q", g) + (1 - g) * accepted


def truth_threshold(seed: int, g: float, level: float) -> float:
    """The ``mu`` with ``J_e(g, mu) = level`` (``J_e`` is affine in ``mu``)."""
    j0, j1 = truth_Je(seed, g, 0.0), truth_Je(seed, g, 1.0)
    return (level - j0) / (j1 - j0)


SEEDS = [0, 1, 2, 3]  # tr P_OP from 6e5 to 7e15; seed 1 moves 4e-4 with the rounding of P_OP


def test_the_plants_are_ill_conditioned():
    for seed in SEEDS:
        A = plant(seed).A
        assert np.linalg.cond(np.linalg.eig(A)[1]) > 1e13
        assert max(abs(np.linalg.eigvals(A))) < 1


def _check_certificate(seed: int, pd, mu: float) -> None:
    cert = pd.certificate
    assert cert.valid
    a = max(cert.gamma_bar_vertices) + (1 - max(cert.gamma_bar_vertices)) * mu
    J = truth_J(seed, a)
    assert cert.J_upper >= J, (cert.J_upper, J)
    assert cert.J_upper <= J * (1 + 1e-5)  # and tight
    assert abs(cert.J_reference - J) <= 1e-12 * J  # the analytic reference is accurate
    lo, hi = cert.gamma_e_vertices[0], cert.gamma_e_vertices[-1]
    points = {lo, hi} | ({pd.worst_case.gamma_e} if pd.worst_case is not None else set())
    for g in sorted(points):
        Je = truth_Je(seed, g, mu)
        assert cert.J_e_lower <= Je, (g, cert.J_e_lower, Je)
        assert cert.J_e_reference <= Je * (1 + 1e-12)  # the worst case is not overstated
    g_ref = pd.worst_case.gamma_e if pd.worst_case is not None else lo
    Je_ref = truth_Je(seed, g_ref, mu)
    assert cert.J_e_reference == pytest.approx(Je_ref, rel=1e-12)
    assert cert.J_e_lower >= Je_ref * (1 - 1e-5)  # and tight


@pytest.mark.slow
@pytest.mark.parametrize("seed", SEEDS)
def test_point_channel_certificates_bound_the_60_digit_truth(seed):
    (pd,) = certify_mu(plant(seed), ChannelSpec(0.1, 0.5, 0.4), 0.9, DESIGN, noise="matched")
    _check_certificate(seed, pd, 0.9)


@pytest.mark.slow
@pytest.mark.parametrize("seed", SEEDS)
def test_interval_channel_certificates_and_thresholds_bound_the_60_digit_truth(seed):
    channel = ChannelSpec(0.1, [0.45, 0.5], [0.3, 0.6])
    (pd,) = certify_mu(plant(seed), channel, 0.9, DESIGN, noise="matched")
    _check_certificate(seed, pd, 0.9)
    w = pd.worst_case
    tr = state(seed).trace_P_open_loop
    for g in (0.3, 0.6, w.gamma_e_threshold):  # the true threshold is the max over g
        need = truth_threshold(seed, g, tr)
        assert w.mu_open_loop_certified >= need, (g, w.mu_open_loop_certified, need)
        assert w.feasible_lo_certified >= need
    assert w.mu_open_loop == pytest.approx(truth_threshold(seed, w.gamma_e_threshold, tr),
                                           abs=1e-9)


@pytest.mark.slow
def test_a_gamma_bar_interval_with_a_point_gamma_e_proves_its_threshold():
    seed = 2
    (pd,) = certify_mu(plant(seed), ChannelSpec(0.1, [0.45, 0.5], 0.4), 0.9, DESIGN,
                       noise="matched")
    _check_certificate(seed, pd, 0.9)
    w = pd.worst_case
    need = truth_threshold(seed, 0.4, state(seed).trace_P_open_loop)
    assert w.mu_open_loop_certified >= need
    assert w.mu_open_loop_certified - need <= 1e-6


@pytest.mark.parametrize("seed", [0, 3])
def test_plants_whose_traces_drown_in_rounding_are_refused_with_the_cause(seed):
    # well-separated eigenvalues and condition 1e13: tr P_OP ~ 1e19, and the traces move
    # by more than 1 under the rounding of P_OP; once refused as "eaves_margin cannot be
    # met" (J_e/tr P_OP = -2.8) or with a LinAlgError
    A = spread_A(seed)
    with pytest.raises(SolverFailure, match=r"move by \S+ relative under the rounding of P_OP "
                       r".*eigenvectors are nearly parallel"):
        steady_state(PlantSpec(A=A, C=np.eye(N), Q=np.eye(N), R=np.eye(N)), "matched")


@pytest.mark.slow
def test_an_ill_conditioned_interval_design_matches_the_brute_force():
    # issue 24: such a problem was refused as "the interval reaches too close to
    # 1/rho(A)^2" (1/rho^2 = 1.54, brute-force optimum mu = 0.8035): the Schur traces were
    # too noisy to interpolate; refined, they interpolate and the design is the optimum
    from test_robust_true_worst_case import check_against_brute_force

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InaccurateSolutionWarning)
        d = check_against_brute_force(plant(2), (0.45, 0.5), (0.3, 0.6), DESIGN, noise="matched")
    assert d is not None and d.certificate.valid


def test_an_interpolation_failure_names_its_cause():
    from eavesguard.design.mu.worst_case import _cause

    assert "too close to 1/rho(A)^2 = 1.1" in _cause(1.1, 1.0)
    far = _cause(1.54, 0.6)  # the case: the pole is far, the solves lose digits
    assert "1/rho(A)^2 = 1.54 is far" in far and "eigenvectors" in far
