"""L(T, U) of eq:lyap and the fast trace evaluation, against a Kronecker solve."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from eavesguard.models.base.errors import SpecError
from eavesguard.models.linalg.lyapunov import (
    ScaledLyapunovTraces,
    lyapunov_residual,
    lyapunov_solution,
)

from conftest import PAPER_A
from reference import kron_lyapunov


def jordan(lam: float, n: int) -> np.ndarray:
    """A single Jordan block: defective, eigenvector matrix singular."""
    return lam * np.eye(n) + np.diag(np.ones(n - 1), 1)


@pytest.mark.parametrize("T, U, source", [
    (PAPER_A, 0.01 * np.eye(2), "paper plant, P_OP = L(A, Q)"),
    (np.sqrt(0.5) * PAPER_A, np.diag([1.0, 2.0]), "scaled paper plant"),
    (jordan(0.9, 3), np.eye(3), "3x3 Jordan block"),
    (np.array([[0.3]]), np.array([[2.0]]), "scalar: closed form 2 / (1 - 0.09)"),
])
def test_solution_matches_kronecker_and_has_small_residual(T, U, source):
    V = lyapunov_solution(T, U)
    assert_allclose(V, kron_lyapunov(T, U), rtol=1e-10, atol=1e-14, err_msg=source)
    assert lyapunov_residual(T, U, V) < 1e-12
    assert_allclose(V, V.T, rtol=0, atol=0)


def test_scalar_closed_form():
    V = lyapunov_solution(np.array([[0.3]]), np.array([[2.0]]))
    assert_allclose(V[0, 0], 2.0 / (1 - 0.09), rtol=1e-14, atol=0)


def test_unstable_T_is_rejected_with_spectral_radius():
    with pytest.raises(SpecError, match=r"rho\(T\) < 1.*got rho = 1\.1"):
        lyapunov_solution(np.array([[1.1]]), np.eye(1))


@pytest.mark.parametrize("A, method", [
    (PAPER_A, "eigen"),
    (jordan(0.9, 3), "schur"),
    (jordan(0.7, 5), "schur"),
    (np.array([[0.5, 1.0], [0.0, 0.5 + 1e-9]]), "schur"),  # nearly defective
])
def test_fast_traces_agree_with_kronecker(A, method):
    rng = np.random.default_rng(7)
    n = A.shape[0]
    G = rng.standard_normal((n, n))
    U = G @ G.T + np.eye(n)
    ev = ScaledLyapunovTraces(A)
    assert ev.method == method
    a = np.linspace(0.0, 0.95 * ev.a_max, 9)
    ref = [np.trace(kron_lyapunov(np.sqrt(x) * A, U)) for x in a]
    assert_allclose(ev.traces(a, U), ref, rtol=1e-8, atol=1e-12)


def test_eigen_formula_would_be_wrong_for_a_jordan_block():
    """The reason for the Schur fallback: the naive eigen formula is garbage here."""
    A = jordan(0.9, 3)
    d, V = np.linalg.eig(A)
    Vinv = np.linalg.pinv(V)
    Ut = Vinv @ np.eye(3) @ Vinv.conj().T
    naive = np.real(np.sum(Ut * (V.conj().T @ V).T / (1 - np.outer(d, d.conj()))))
    truth = np.trace(kron_lyapunov(A, np.eye(3)))
    assert abs(naive - truth) > 1e-3 * truth
    assert_allclose(ScaledLyapunovTraces(A).traces(1.0, np.eye(3)), truth, rtol=1e-9)


def test_fast_traces_chunking_and_shape():
    ev = ScaledLyapunovTraces(PAPER_A)
    a = np.linspace(0, 1, 1001).reshape(7, 143)
    out = ev.traces(a, np.eye(2), chunk=100)
    assert out.shape == a.shape
    assert_allclose(out.ravel()[500], np.trace(kron_lyapunov(np.sqrt(0.5) * PAPER_A, np.eye(2))),
                    rtol=1e-12)


def test_fast_traces_reject_a_beyond_stability():
    ev = ScaledLyapunovTraces(PAPER_A)
    with pytest.raises(SpecError, match=r"0 <= a < 1/rho\(A\)\^2"):
        ev.traces(np.array([0.5, 2.0]), np.eye(2))


@pytest.mark.parametrize("A", [PAPER_A, jordan(0.9, 3)], ids=["eigen", "schur"])
def test_affine_traces_and_derivative(A):
    """tr L(sqrt(a) A, (1-a) U0 + a U1) and d/da against Kronecker solves and a central
    finite difference."""
    rng = np.random.default_rng(3)
    n = A.shape[0]
    G, H = rng.standard_normal((2, n, n))
    U0, U1 = G @ G.T + np.eye(n), H @ H.T + np.eye(n)
    ev = ScaledLyapunovTraces(A)
    a = np.linspace(0.05, 0.9 * min(ev.a_max, 1.0), 7)
    tr, dtr = ev.affine_traces(a, U0, U1)

    def ref(x):
        return np.trace(kron_lyapunov(np.sqrt(x) * A, (1 - x) * U0 + x * U1))

    eps = 1e-6
    assert_allclose(tr, [ref(x) for x in a], rtol=1e-9, atol=1e-12)
    assert_allclose(dtr, [(ref(x + eps) - ref(x - eps)) / (2 * eps) for x in a], rtol=1e-6)


def nearly_defective(e: float) -> np.ndarray:
    """Eigenvalues 0.9, 0.9 + e, 0.9 + 2e with unit couplings: a Jordan block at e = 0."""
    return np.array([[0.9, 1.0, 0.0], [0.0, 0.9 + e, 1.0], [0.0, 0.0, 0.9 + 2 * e]])


@pytest.mark.parametrize("e", [0.5, 0.1, 0.02, 0.002, 1e-4, 0.0])
def test_accurate_to_1e10_across_the_defective_transition(e):
    """The eigen formula loses cond(V)^2 eps; above EIGVEC_COND_MAX the Schur path with a
    checked Chebyshev interpolant takes over. Both must agree with a Kronecker solve to 1e-10
    on many values of a (which exercises the interpolant)."""
    A = nearly_defective(e)
    ev = ScaledLyapunovTraces(A)
    cond = np.linalg.cond(np.linalg.eig(A)[1])
    assert ev.method == ("eigen" if cond <= 1e2 else "schur")
    a = np.linspace(0.0, 0.95 * ev.a_max, 20001)
    U = np.diag([1.0, 2.0, 0.5])
    tr = ev.traces(a, U)
    idx = np.arange(0, a.size, 401)
    ref = np.array([np.trace(kron_lyapunov(np.sqrt(x) * A, U)) for x in a[idx]])
    assert_allclose(tr[idx], ref, rtol=1e-10, atol=0)
    tr2, dtr = ev.affine_traces(a, U, np.eye(3))
    ref2 = np.array([np.trace(kron_lyapunov(np.sqrt(x) * A, (1 - x) * U + x * np.eye(3)))
                     for x in a[idx]])
    assert_allclose(tr2[idx], ref2, rtol=1e-10, atol=0)
    assert np.all(np.isfinite(dtr))


def test_chebyshev_interpolant_is_checked_and_subdivides():
    from eavesguard.models.linalg.chebyshev import chebyshev_interpolate
    x = np.linspace(0.0, 1.0, 5001)
    calls = []

    def f(t):  # a pole just beyond the interval forces subdivision
        calls.append(t.size)
        return np.stack([1.0 / (1.0001 - t), np.sin(5 * t)])

    out = chebyshev_interpolate(f, x)
    assert_allclose(out[0], 1.0 / (1.0001 - x), rtol=1e-12)
    assert_allclose(out[1], np.sin(5 * x), rtol=0, atol=1e-12)
    assert sum(calls) < x.size  # it interpolated instead of evaluating everywhere
