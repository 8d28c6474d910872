"""A plain-numpy Monte Carlo of the labelled eavesdropper: an independent reference.

The full loop, not the innovation form of the toolkit's simulator: the state
``x``, the measurements ``y``, the sensor's steady Kalman filter (its gain from
a Riccati iteration here, not the toolkit's DARE solver), ``K`` decoy tracks
branched off ``x_s(tau - 1)``, a uniform track choice from the generator (not
the keyed PRF), an i.i.d. or Gilbert-Elliott eavesdropper channel, and the
labelled eavesdropper of docs/theory.md §5.3: told each received packet's
track (under a random relabelling, so not which is real) and the branch
point, it averages its track predictions.  Used by
tests/models/test_labelled_floor.py; not the code under test.
"""

from __future__ import annotations

import numpy as np


def kalman_gain(A, C, Q, R, iters: int = 5000):
    """``(K_f, P_bar, M)`` of the steady filter by iterating the Riccati recursion."""
    M = np.array(Q, dtype=float)
    for _ in range(iters):  # a-priori covariance M -> A (M - M C' S^-1 C M) A' + Q
        S = C @ M @ C.T + R
        G = M @ C.T @ np.linalg.inv(S)
        M = A @ (M - G @ C @ M) @ A.T + Q
    S = C @ M @ C.T + R
    G = M @ C.T @ np.linalg.inv(S)
    return G, M - G @ C @ M, M


def _stationary(P):
    w, v = np.linalg.eig(P.T)
    pi = np.real(v[:, np.argmin(np.abs(w - 1.0))])
    return pi / pi.sum()


def labelled_errors(A, C, Q, R, decoys: int, steps: int, paths: int, rng, *,
                    gamma_e: float | None = None, chain=None, pre: int = 300) -> np.ndarray:
    """Squared errors ``|x_k - m_k|^2`` of the labelled eavesdropper, ``(steps, paths)``.

    Row ``s`` is ``s = k - tau + 1`` steps after the switch (row 0: the branch
    point ``x_s(tau - 1)``).  ``chain = (losses (2,), P (2, 2))`` is a
    Gilbert-Elliott eavesdropper channel, stationary at the switch; else
    i.i.d. losses ``gamma_e``.
    """
    A, C, Q, R = (np.asarray(a, dtype=float) for a in (A, C, Q, R))
    n, m, K = A.shape[0], C.shape[0], decoys
    G, _, M = kalman_gain(A, C, Q, R)
    LQ, LR = np.linalg.cholesky(Q), np.linalg.cholesky(R)
    LS = np.linalg.cholesky(C @ M @ C.T + R)
    x, xs = np.zeros((paths, n)), np.zeros((paths, n))

    def advance(x, xs):
        x = x @ A.T + rng.standard_normal((paths, n)) @ LQ.T  # x+ = A x + w
        y = x @ C.T + rng.standard_normal((paths, m)) @ LR.T  # y = C x + v
        pred = xs @ A.T
        return x, pred + (y - pred @ C.T) @ G.T  # the sensor's filter

    for _ in range(pre):  # to k = tau - 1
        x, xs = advance(x, xs)
    branch = xs.copy()
    est = np.repeat(branch[:, None, :], K + 1, axis=1)  # told the branch point
    err = np.empty((steps, paths))
    err[0] = ((x - est.mean(axis=1)) ** 2).sum(axis=1)
    perm = np.argsort(rng.random((paths, K + 1)), axis=1)  # labels hide the real track
    rows = np.arange(paths)
    if chain is not None:
        losses, P = np.asarray(chain[0], dtype=float), np.asarray(chain[1], dtype=float)
        state = (rng.random(paths) < _stationary(P)[1]).astype(int)  # stationary at tau
    d = None
    for s in range(1, steps):
        x, xs = advance(x, xs)
        e = rng.standard_normal((paths, K, m)) @ LS.T @ G.T  # K_f e_j, e_j ~ N(0, S)
        d = (branch @ A.T)[:, None, :] + e if d is None else d @ A.T + e
        tracks = np.concatenate([xs[:, None, :], d], axis=1)[rows[:, None], perm]
        if chain is not None:
            if s > 1:
                u = rng.random(paths)
                state = np.where(state == 0, (u < P[0, 1]).astype(int),
                                 (u >= P[1, 0]).astype(int))
            received = rng.random(paths) >= losses[state]
        else:
            received = rng.random(paths) >= gamma_e
        sent = rng.integers(0, K + 1, paths)  # the track sent, uniform
        est = est @ A.T  # every track predicted
        hit = np.nonzero(received)[0]
        est[hit, sent[hit]] = tracks[hit, sent[hit]]  # the received one reset
        err[s] = ((x - est.mean(axis=1)) ** 2).sum(axis=1)  # uniform posterior: the mean
    return err
