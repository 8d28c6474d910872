"""Independent reference computations for the tests (not the code under test).

The Lyapunov solution by the Kronecker identity
``vec(V) = (I - T (x) T)^-1 vec(U)`` and the filtering DARE by plain
fixed-point iteration of the Riccati recursion.
"""

from __future__ import annotations

import numpy as np


def kron_lyapunov(T: np.ndarray, U: np.ndarray) -> np.ndarray:
    """``L(T, U)`` of eq:lyap by a dense Kronecker solve."""
    n = T.shape[0]
    vec = np.linalg.solve(np.eye(n * n) - np.kron(T, T), U.reshape(-1))
    return vec.reshape(n, n)


def riccati_iteration(A, C, Q, R, iters: int = 5000) -> tuple[np.ndarray, np.ndarray]:
    """A-priori ``M`` and a-posteriori ``P_bar`` by iterating the Kalman recursion."""
    M = np.eye(A.shape[0])
    for _ in range(iters):
        S = C @ M @ C.T + R
        P = M - M @ C.T @ np.linalg.inv(S) @ C @ M
        M = A @ P @ A.T + Q
    S = C @ M @ C.T + R
    P = M - M @ C.T @ np.linalg.inv(S) @ C @ M
    return M, P


def ref_J(A, Q, P_bar, gamma_bar, mu):
    """Reference ``J`` from the fixed point, by Kronecker solve."""
    a = gamma_bar + (1 - gamma_bar) * mu
    return float(np.trace(kron_lyapunov(np.sqrt(a) * A, a * Q + (1 - a) * P_bar)))


def ref_Je(A, Q, P_bar, P_n, gamma_e, mu):
    """Reference ``J_e`` from the fixed point, by Kronecker solve."""
    U = gamma_e * Q + (1 - gamma_e) * ((1 - mu) * P_bar + mu * P_n)
    return float(np.trace(kron_lyapunov(np.sqrt(gamma_e) * A, U)))


def scipy_traces(ss, gamma_bar, gamma_e, mus):
    """J(mu), J_e(mu) on an array of mu, one ``scipy.linalg.solve_discrete_lyapunov`` each
    (the fixed points of docs/theory.md §2, independent of the fast traces under test)."""
    import scipy.linalg
    A, Q, P, Pn = ss.plant.A, ss.plant.Q, ss.P_bar, ss.P_noise
    J, Je = np.empty(len(mus)), np.empty(len(mus))
    for i, mu in enumerate(mus):
        a = gamma_bar + (1 - gamma_bar) * mu
        J[i] = np.trace(scipy.linalg.solve_discrete_lyapunov(np.sqrt(a) * A, a * Q + (1 - a) * P))
        U = gamma_e * Q + (1 - gamma_e) * ((1 - mu) * P + mu * Pn)
        Je[i] = np.trace(scipy.linalg.solve_discrete_lyapunov(np.sqrt(gamma_e) * A, U))
    return J, Je


def renewal_markov_trace(A, Q, start, loss, P, pi, *, terms: int = 4000) -> float:
    """``tr lim E[P_k]`` under a Markov loss chain by the renewal series over the time
    ``G`` since the last usable packet (the sec:markov argument with a hidden chain).

    ``P(G = j, s_k) = ((pi * (1 - loss)) (P diag(loss))^j)``: a packet at step ``k - j``,
    then ``j`` steps without; given ``G = j`` the covariance is
    ``A^j start A'^j + sum_{i<j} A^i Q A'^i``.  Independent of the coupled equations.
    """
    v = pi * (1.0 - loss)  # joint probability of a packet at step k - j and the state then
    cond = np.array(start, dtype=float)
    total = 0.0
    for _ in range(terms):
        total += v.sum() * np.trace(cond)
        v = (v @ P) * loss  # one more step without a usable packet
        cond = A @ cond @ A.T + Q
    return float(total)
