"""Accuracy on ill-conditioned and badly scaled plants, against 60-digit references.

References come from :mod:`hp_reference` (mpmath, computed here in the test): the
Kronecker system of the Lyapunov equation solved by LU in 60 digits, and the
filtering Riccati equation by 60-digit doubling.  ``scipy``'s Kronecker solve is
shown to miss on the same plant, so the tests could fail.
"""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest
import scipy.linalg
from hp_reference import lyapunov_trace, posterior_trace
from test_robust_true_worst_case import check_against_brute_force

from eavesguard.design import design_mu
from eavesguard.models.base.errors import InaccurateSolutionWarning
from eavesguard.models.expectations.steady import eaves_error_trace, legit_error_trace, steady_state
from eavesguard.models.linalg.lyapunov import ScaledLyapunovTraces, lyapunov_solution
from eavesguard.models.system.channels import ChannelSpec
from eavesguard.models.system.kalman import steady_state_filter
from eavesguard.models.system.plant import PlantSpec
from eavesguard.models.system.spec import DesignSpec

PAPER_A = np.array([[0.5, 0.1], [0.4, 0.6]])


def ill_conditioned_A(seed: int = 1) -> np.ndarray:
    """5 states, nearly equal eigenvalues, non-normal: eigenvector condition above 1e12."""
    rng = np.random.default_rng(seed)
    n, lam = 5, rng.uniform(0.8, 0.97)
    c, sep = 10 ** rng.uniform(-0.5, 0.7), 10 ** rng.uniform(-4, -2.5)
    T = np.diag(lam - sep * np.arange(n)) + np.triu(c * rng.standard_normal((n, n)), 1)
    Z, _ = np.linalg.qr(rng.standard_normal((n, n)))
    return Z @ T @ Z.T


def spread_ill_conditioned_A(seed: int, n: int = 6, cond: float = 1e13) -> np.ndarray:
    """``n`` states, eigenvalues spread in ``0.3 <= |l| <= 0.85``, eigenvector condition ``cond``.

    ``Z (diag(l) + c N) Z'`` (``N`` strictly upper triangular, ``Z`` orthogonal) with the
    smallest coupling ``c`` on a log grid that reaches ``cond``: the eigenvectors are nearly
    parallel and the eigenvalues well conditioned as values inside the unit disc.
    """
    rng = np.random.default_rng(seed)
    lam = rng.uniform(0.3, 0.85, n) * rng.choice([-1, 1], n)
    Z, _ = np.linalg.qr(rng.standard_normal((n, n)))
    N = np.triu(rng.standard_normal((n, n)), 1)
    for c in np.logspace(-1, 4, 500):
        A = Z @ (np.diag(lam) + c * N) @ Z.T
        if np.linalg.cond(np.linalg.eig(A)[1]) > cond:
            return A
    raise AssertionError("no coupling reaches the condition")


def test_ill_conditioned_plant_has_accurate_trace_P_OP():
    A = ill_conditioned_A()
    assert np.linalg.cond(np.linalg.eig(A)[1]) > 1e12
    ref = lyapunov_trace(A, np.eye(5))
    kron = np.trace(scipy.linalg.solve_discrete_lyapunov(A, np.eye(5)))
    assert abs(kron - ref) > 1e-7 * ref  # the Kronecker solve loses digits here
    with warnings.catch_warnings():
        warnings.simplefilter("error", InaccurateSolutionWarning)  # accurate: no warning
        ss = steady_state(PlantSpec(A=A, C=np.eye(5), Q=np.eye(5), R=np.eye(5)), "matched")
    assert ss.trace_P_open_loop == pytest.approx(ref, rel=1e-8)
    # the fast traces (Schur path for such an A) agree too: L(sqrt(a) A, Q) at a = 1
    assert ss.traces.method == "schur"
    assert float(ss.traces.traces(np.array([1.0]), np.eye(5))[0]) == pytest.approx(ref, rel=1e-8)


@pytest.mark.slow
@pytest.mark.parametrize("channel", [ChannelSpec(0.1, 0.5, 0.4),
                                     ChannelSpec(0.1, [0.45, 0.5], [0.3, 0.6])])
def test_ill_conditioned_plant_designs_where_brute_force_is_feasible(channel):
    # before the ill-conditioned fixes: "upper-bound LMI ... unbounded" / Clarabel "solver_error"
    plant = PlantSpec(A=ill_conditioned_A(), C=np.eye(5), Q=np.eye(5), R=np.eye(5), name="ill")
    design = DesignSpec(legit_budget=0.99)
    if isinstance(channel.gamma_e, float):
        ss = steady_state(plant, "matched")
        mus = np.linspace(0.0, 1.0 - 1e-9, 4001)  # brute force over mu, point channel
        J = legit_error_trace(ss, 0.5, mus)
        Je = eaves_error_trace(ss, 0.4, mus)
        tr = ss.trace_P_open_loop
        ok = (J <= 0.99 * tr) & (Je >= tr)
        assert ok.any()
        d = design_mu(plant, channel, design, noise="matched")
        assert d.certificate.valid and d.status == "optimal"
        assert d.objective >= np.max((Je - J)[ok]) * (1 - 1e-6)
    else:
        d = check_against_brute_force(plant, (0.45, 0.5), (0.3, 0.6), design, noise="matched")
        assert d is not None and d.status == "optimal"


def cond_plant(seed: int) -> PlantSpec:
    """3 states, cond(Q) = 1e8, cond(R) = 1e7, two nearly equal rows of C, mixed scales."""
    rng = np.random.default_rng(seed)
    U, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    V, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    qs, rs = 10 ** rng.uniform(-4, 4), 10 ** rng.uniform(-4, 4)
    Q = qs * U @ np.diag([1, 1e-4, 1e-8]) @ U.T
    R = rs * V @ np.diag([1, 1e-3, 1e-7]) @ V.T
    C = rng.standard_normal((3, 3))
    C[1] = C[0] + 1e-7 * rng.standard_normal(3)
    A = rng.standard_normal((3, 3))
    A *= 0.9 / max(abs(np.linalg.eigvals(A)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # nearly equal rows: observability is marginal
        return PlantSpec(A=A, C=C, Q=0.5 * (Q + Q.T), R=0.5 * (R + R.T), name=f"cond{seed}")


@pytest.mark.parametrize("seed", [5, 6])
def test_badly_conditioned_noise_is_accepted_and_accurate(seed):
    # these two were refused before ("P_bar residual 3.04e-09", "1.14e-09")
    plant = cond_plant(seed)
    assert np.linalg.cond(plant.Q) > 1e7 and np.linalg.cond(plant.R) > 1e6
    kf = steady_state_filter(plant)
    ref = posterior_trace(plant.A, plant.C, plant.Q, plant.R)
    assert np.trace(kf.P_bar) == pytest.approx(ref, rel=1e-8)
    d = check_against_brute_force(plant, (0.4, 0.5), (0.3, 0.6), DesignSpec(legit_budget=0.99),
                                  noise="matched")
    assert d is not None


FUZZ = {  # name: (A, C, Q, R); all inside the documented range of Q and R
    "Q=1e12 I": (PAPER_A, np.eye(2), 1e12 * np.eye(2), np.eye(2)),
    "Q=1e40 I": (PAPER_A, np.eye(2), 1e40 * np.eye(2), np.eye(2)),
    "Jordan-like 1e6": (np.array([[0.99, 1e6], [0.0, 0.99]]), np.array([[1.0, 0.0]]),
                        0.01 * np.eye(2), 0.01 * np.eye(1)),
    "Q=1e6, R=1e-6": (PAPER_A, np.eye(2), 1e6 * np.eye(2), 1e-6 * np.eye(2)),
    "Q=1e-99, R=1e99": (PAPER_A, np.eye(2), 1e-99 * np.eye(2), 1e99 * np.eye(2)),
}


@pytest.mark.parametrize("name", list(FUZZ))
def test_hostile_scales_are_accepted_and_accurate(name):
    A, C, Q, R = FUZZ[name]
    plant = PlantSpec(A=A, C=C, Q=Q, R=R)
    kf = steady_state_filter(plant)
    ref = posterior_trace(A, C, Q, R)
    assert np.trace(kf.P_bar) == pytest.approx(ref, rel=1e-8)
    ss = steady_state(plant, "matched")
    assert ss.trace_P_open_loop == pytest.approx(lyapunov_trace(A, Q), rel=1e-8)


@pytest.mark.parametrize("name, feasible", [("Q=1e12 I", True), ("Q=1e6, R=1e-6", True),
                                            ("Q=1e-99, R=1e99", False)])
def test_hostile_scales_design_where_brute_force_is_feasible(name, feasible):
    # Q = 1e-99, R = 1e99: the sensor learns nothing (P_bar = P_OP), so J = tr P_OP for every
    # mu and no budget below 1 can be met: the brute force and the design agree on that
    A, C, Q, R = FUZZ[name]
    d = check_against_brute_force(PlantSpec(A=A, C=C, Q=Q, R=R), (0.4, 0.5), (0.3, 0.6),
                                  DesignSpec(legit_budget=0.99), noise="matched")
    assert (d is not None) == feasible
    assert d is None or d.certificate.valid


def test_lyapunov_warning_bounds_the_error_it_reports():
    # well-separated eigenvalues, eigenvectors nearly parallel (tr P_OP ~ 1e20): the
    # double-double refinement is accurate (~1e-11), but the bound it can prove is not below
    # 1e-8, so it warns with that bound, and the bound is above the 60-digit error
    A = spread_ill_conditioned_A(0)
    ref = lyapunov_trace(A, np.eye(6))
    with pytest.warns(InaccurateSolutionWarning, match=r"relative error at most (\S+) \(a bound"
                      ) as rec:
        V = lyapunov_solution(A, np.eye(6), name="A")
    bound = float(re.search(r"at most (\S+) ", str(rec[0].message)).group(1))
    assert abs(np.trace(V) - ref) / ref <= bound


def test_tiny_A_is_solved_and_traced():
    # A = 1e-300 I: rho^2 underflows to 0 (was a ZeroDivisionError); L(A, Q) = Q exactly
    A = 1e-300 * np.eye(2)
    assert np.array_equal(lyapunov_solution(A, np.eye(2)), np.eye(2))
    tr = ScaledLyapunovTraces(A)
    assert tr.a_max == np.inf
    assert float(tr.traces(np.array([0.5]), np.eye(2))[0]) == pytest.approx(2.0, rel=1e-15)


def _warned_bound(A: np.ndarray, U: np.ndarray) -> tuple[np.ndarray, float]:
    """``L(A, U)`` and the bound its warning states (0 when it does not warn: below 1e-8)."""
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always", InaccurateSolutionWarning)
        V = lyapunov_solution(A, U, name="A")
    msgs = [str(w.message) for w in rec if issubclass(w.category, InaccurateSolutionWarning)]
    if not msgs:
        return V, 1e-8
    return V, float(re.search(r"at most (\S+) ", msgs[0]).group(1))


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("U", ["I", "singular"])
def test_every_lyapunov_accuracy_bound_holds_on_ill_conditioned_plants(seed, U):
    # issue 24: tr P_OP off by 3.3e-6 while the warning estimated 7.2e-7; now the solution is
    # refined in double-double and the warning (or its absence: error <= 1e-8) is a bound
    A = spread_ill_conditioned_A(seed)
    assert np.linalg.cond(np.linalg.eig(A)[1]) > 1e13
    Um = np.eye(6) if U == "I" else np.diag([1.0, 1, 1, 1, 1, 0])  # singular: the I route
    ref = lyapunov_trace(A, Um)
    V, bound = _warned_bound(A, Um)
    assert abs(np.trace(V) - ref) / ref <= bound
    assert abs(np.trace(V) - ref) / ref <= 1e-8  # and the refined solution is accurate
