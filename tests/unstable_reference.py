"""A plain-numpy Monte Carlo of an unstable plant's eavesdroppers: an independent reference.

The full loop (state ``x``, measurements ``y``, the sensor's steady Kalman
filter with its gain from a Riccati iteration, not the toolkit's DARE
solver), started one step before the switch with the public branch point
``x_s(tau - 1) = 0`` and ``x(tau - 1) ~ N(0, P_bar)`` (docs/theory.md §13).
After the switch each step sends the estimate or, with probability ``mu``,
i.i.d. noise ``N(0, Sigma_n)``; the eavesdropper receives a packet with
probability ``1 - gamma_e``.  The naive eavesdropper trusts every packet
and predicts with ``A`` otherwise; the oracle is told ``u_k`` and keeps only
the real ones.  Used by tests/models/test_unstable_expectations.py; not the
code under test.
"""

from __future__ import annotations

import numpy as np

from labelled_reference import kalman_gain


def eaves_errors(A, C, Q, R, Sigma_n, gamma_e: float, mu: float, steps: int, paths: int,
                 rng) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Squared errors at ``s = 1 .. steps``: ``(naive, oracle, x)``, each ``(steps, paths)``.

    ``x`` is ``|x_k|^2``, the error of an eavesdropper that received nothing.
    """
    A, C, Q, R = (np.atleast_2d(np.asarray(M, dtype=float)) for M in (A, C, Q, R))
    n = A.shape[0]
    G, P_bar, _ = kalman_gain(A, C, Q, R)
    LQ, LR = np.linalg.cholesky(Q), np.linalg.cholesky(R)
    LP = np.linalg.cholesky(P_bar)
    w, V = np.linalg.eigh(np.asarray(Sigma_n, dtype=float))
    LN = V * np.sqrt(np.maximum(w, 0.0))
    x = LP @ rng.standard_normal((n, paths))  # x(tau - 1) - x_s(tau - 1), branch point 0
    xs = np.zeros((n, paths))  # the sensor's estimate
    naive = np.zeros((n, paths))
    oracle = np.zeros((n, paths))
    out = np.empty((3, steps, paths))
    for s in range(steps):
        x = A @ x + LQ @ rng.standard_normal((n, paths))
        y = C @ x + LR @ rng.standard_normal((C.shape[0], paths))
        prior = A @ xs
        xs = prior + G @ (y - C @ prior)  # measurement update with the steady gain
        got = rng.random(paths) >= gamma_e
        real = rng.random(paths) >= mu
        packet = np.where(real, xs, LN @ rng.standard_normal((n, paths)))
        naive = np.where(got, packet, A @ naive)
        oracle = np.where(got & real, xs, A @ oracle)
        out[0, s] = np.sum((x - naive) ** 2, axis=0)
        out[1, s] = np.sum((x - oracle) ** 2, axis=0)
        out[2, s] = np.sum(x ** 2, axis=0)
    return out[0], out[1], out[2]
