"""High-precision references (mpmath, 60 digits) for the numerics tests of ill-conditioned plants.

Independent of eavesguard: the Lyapunov equation is solved as its Kronecker
linear system ``(I - A (x) A) vec P = vec Q`` by LU in 60-digit arithmetic
(exact to far beyond double precision whatever the eigenvector conditioning),
and the filtering Riccati equation by the doubling algorithm (structure-
preserving, quadratically convergent) in the same arithmetic, then
``P_bar = M - M C' (C M C' + R)^-1 C M`` (no cancellation at 60 digits).
"""

from __future__ import annotations

import mpmath as mp
import numpy as np

DPS = 60


def _mat(X) -> mp.matrix:
    X = np.atleast_2d(np.asarray(X, dtype=float))
    return mp.matrix([[mp.mpf(float(v)) for v in row] for row in X])


def _trace(M: mp.matrix) -> mp.mpf:
    return mp.fsum(M[i, i] for i in range(M.rows))


def lyapunov_trace(A, Q, a: float = 1.0, W=None) -> float:
    """``tr(W P)`` with ``P = a A P A' + Q``, to 60 digits, as a float.

    ``a`` is applied exactly (``L(sqrt(a) A, Q)`` without rounding ``sqrt(a) A``);
    ``W = None``: the plain trace.
    """
    with mp.workdps(DPS):
        A, Q = mp.sqrt(mp.mpf(float(a))) * _mat(A), _mat(Q)
        n = A.rows
        K = mp.matrix(n * n, n * n)
        for i in range(n):
            for j in range(n):
                for k in range(n):
                    for m in range(n):
                        K[i * n + j, k * n + m] = (1 if (i == k and j == m) else 0) \
                            - A[i, k] * A[j, m]
        q = mp.matrix([Q[i, j] for i in range(n) for j in range(n)])
        p = mp.lu_solve(K, q)
        if W is None:
            return float(mp.fsum(p[i * n + i] for i in range(n)))
        Wm = _mat(W)
        return float(mp.fsum(Wm[i, j] * p[j * n + i] for i in range(n) for j in range(n)))


def posterior_trace(A, C, Q, R, *, steps: int = 80) -> float:
    """``tr P_bar`` of the steady-state filter by 60-digit doubling (module docstring).

    Doubling for the filtering DARE ``M = A M A' - A M C' (C M C' + R)^-1 C M A' + Q``:
    ``A_{k+1} = A_k (I + G_k H_k)^-1 A_k``, ``G_{k+1} = G_k + A_k (I + G_k H_k)^-1 G_k A_k'``,
    ``H_{k+1} = H_k + A_k' H_k (I + G_k H_k)^-1 A_k`` with ``A_0 = A'``,
    ``G_0 = C' R^-1 C``, ``H_0 = Q``; ``H_k -> M``.
    """
    with mp.workdps(DPS):
        A, C, Q, R = _mat(A), _mat(C), _mat(Q), _mat(R)
        n = A.rows
        I = mp.eye(n)
        Ak, Gk, Hk = A.T, C.T * mp.inverse(R) * C, Q
        for _ in range(steps):
            W = mp.inverse(I + Gk * Hk)
            Ak, Gk, Hk = (Ak * W * Ak, Gk + Ak * W * Gk * Ak.T, Hk + Ak.T * Hk * W * Ak)
            if mp.mnorm(Ak, 1) < mp.mpf(10) ** (-DPS + 5):
                break
        M = Hk
        S = C * M * C.T + R
        P = M - M * C.T * mp.inverse(S) * C * M
        return float(_trace(P))


def coupled_lyapunov_trace(A, Q, V, c, p_gb: float, p_bg: float, W=None) -> float:
    """``J = tr(W (X_g + X_b))`` of the Gilbert-Elliott coupled Lyapunov fixed point, to 60 digits.

    The unconditional form of docs/theory.md §10.2 (forward transitions, no use of
    reversibility): ``X_s = c_s A (sum_r p_rs X_r) A' + pi_s (c_s Q + (1 - c_s) V)``
    with ``pi_b = p_gb / (p_gb + p_bg)``, solved as its ``2 n^2`` Kronecker system by LU.
    ``V`` is a matrix or a list of ``(weight, matrix)`` terms (summed in 60 digits);
    ``c`` the two ``c_s`` as given (mpmath converts each double exactly).
    """
    with mp.workdps(DPS):
        A, Q = _mat(A), _mat(Q)
        terms = V if isinstance(V, list) else [(1.0, V)]
        Vm = sum((mp.mpf(float(w)) * _mat(M) for w, M in terms[1:]),
                 mp.mpf(float(terms[0][0])) * _mat(terms[0][1]))
        n = A.rows
        gb, bg = mp.mpf(float(p_gb)), mp.mpf(float(p_bg))
        P = [[1 - gb, gb], [bg, 1 - bg]]
        pi = [bg / (gb + bg), gb / (gb + bg)]
        cs = [mp.mpf(x) for x in c]
        N2 = n * n
        K = mp.matrix(2 * N2, 2 * N2)
        rhs = mp.matrix(2 * N2, 1)
        for s in range(2):
            U = cs[s] * Q + (1 - cs[s]) * Vm
            for i in range(n):
                for j in range(n):
                    row = s * N2 + i * n + j
                    rhs[row] = pi[s] * U[i, j]
                    K[row, row] += 1
                    for r in range(2):
                        w = cs[s] * P[r][s]
                        for k in range(n):
                            for m in range(n):
                                K[row, r * N2 + k * n + m] -= w * A[i, k] * A[j, m]
        x = mp.lu_solve(K, rhs)
        Wm = mp.eye(n) if W is None else _mat(W)
        return float(mp.fsum(Wm[i, j] * x[s * N2 + j * n + i]
                             for s in range(2) for i in range(n) for j in range(n)))


def _kron_coupled(A: mp.matrix, c: list, P: list, R: list) -> list:
    """``X_s = c_s A (sum_r P[r][s] X_r) A' + R_s`` by its Kronecker system, LU in 60 digits."""
    n, S = A.rows, len(c)
    N2 = n * n
    K = mp.matrix(S * N2, S * N2)
    rhs = mp.matrix(S * N2, 1)
    for s in range(S):
        for i in range(n):
            for j in range(n):
                row = s * N2 + i * n + j
                rhs[row] = R[s][i, j]
                K[row, row] += 1
                for r in range(S):
                    w = c[s] * P[r][s]
                    for k in range(n):
                        for m in range(n):
                            K[row, r * N2 + k * n + m] -= w * A[i, k] * A[j, m]
    x = mp.lu_solve(K, rhs)
    return [mp.matrix([[x[s * N2 + i * n + j] for j in range(n)] for i in range(n)])
            for s in range(S)]


def _wtrace(W, M: mp.matrix) -> mp.mpf:
    if W is None:
        return _trace(M)
    Wm = _mat(W)
    n = M.rows
    return mp.fsum(Wm[i, j] * M[j, i] for i in range(n) for j in range(n))


def labelled_floor_reference(A, Q, P_bar, K: int, losses, p_gb: float | None = None,
                             p_bg: float | None = None, W=None, P_OP=None) -> float:
    """``L_lab = tr(W P_OP) - tr(W sum_c V_c) / (K + 1)`` from its definition, to 60 digits.

    ``P_OP = L(A, Q)`` solved here (or the given matrix), ``q_c = (1 - l_c) / (K + 1)``
    and ``V_c = (1 - q_c) A (sum_r P[r, c] V_r) A' + q_c pi_c (P_OP - P_bar)``
    (docs/theory.md §5.3), each as its Kronecker system; one state (i.i.d., loss
    ``losses[0]``) when ``p_gb`` is ``None``, else the chain ``P = [[1 - p_gb, p_gb],
    [p_bg, 1 - p_bg]]``, ``pi = (p_bg, p_gb) / (p_gb + p_bg)``, all exact from the doubles.
    """
    with mp.workdps(DPS):
        Am = _mat(A)
        P_op = (_kron_coupled(Am, [mp.mpf(1)], [[mp.mpf(1)]], [_mat(Q)])[0] if P_OP is None
                else _mat(P_OP))
        Wd = P_op - _mat(P_bar)
        ls = [mp.mpf(float(x)) for x in np.atleast_1d(losses)]
        if p_gb is None:
            P, pi = [[mp.mpf(1)]], [mp.mpf(1)]
        else:
            gb, bg = mp.mpf(float(p_gb)), mp.mpf(float(p_bg))
            P, pi = [[1 - gb, gb], [bg, 1 - bg]], [bg / (gb + bg), gb / (gb + bg)]
        q = [(1 - x) / (K + 1) for x in ls]
        V = _kron_coupled(Am, [1 - x for x in q], P, [q[s] * pi[s] * Wd for s in range(len(q))])
        total = V[0]
        for X in V[1:]:
            total = total + X
        return float(_wtrace(W, P_op) - _wtrace(W, total) / (K + 1))
