"""Compiled per-step kernels of the scheme-aware eavesdroppers (docs/theory.md §5).

Each kernel advances one estimator by one step for every path, in a loop over
paths compiled by numba (``cache=True``: compiled once per machine and reused).
The estimators of :mod:`models.eavesdroppers.estimators` hold the state arrays and call
these; the arithmetic is that of the formulas in their docstrings, written per
path so that branching (gates, pruned hypotheses) costs nothing.  The plain
numpy implementations they replaced are kept as an independent reference in
``tests/eaves_reference.py`` and the two agree to rounding
(tests/models/test_eaves_kernels.py).

Notation: ``Ginv[a]``, ``half_logdet[a]`` are the inverse and half the log
determinant (with ``n log 2 pi``) of ``G_a``, the covariance of
``x_s(k) - A^a x_s(k - a)``; index ``W + 1`` holds ``G_inf = P_OP - P_bar``.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from eavesguard.models.base.jit import INLINE, JIT

__all__ = ["gate_step", "gpb1_step", "mmse_step", "tracks_step", "track_mean", "record_errors",
           "record_weighted_errors"]





@nb.njit(**INLINE)
def _quad(d: np.ndarray, Ginv: np.ndarray, a: int) -> float:
    """``d' Ginv[a] d`` for one vector (indices, not views: views cost more than the sum)."""
    n = d.shape[0]
    q = 0.0
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += Ginv[a, i, j] * d[j]
        q += d[i] * s
    return q


@nb.njit(**INLINE)
def _quad_row(Z: np.ndarray, p: int, Ginv: np.ndarray, a: int) -> float:
    """``Z[p]' Ginv[a] Z[p]``."""
    n = Z.shape[1]
    q = 0.0
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += Ginv[a, i, j] * Z[p, j]
        q += Z[p, i] * s
    return q


@nb.njit(**INLINE)
def _apply_at(A: np.ndarray, X: np.ndarray, p: int, j: int, out: np.ndarray) -> None:
    """``out = A X[p, j]``."""
    n = A.shape[0]
    for i in range(n):
        s = 0.0
        for k in range(n):
            s += A[i, k] * X[p, j, k]
        out[i] = s


@nb.njit(**JIT)
def gate_step(A, Ginv, logdet, Sinv, logdet_n, levels, lr, x, age, z, received):
    """Both gates, one step, every path and threshold, in place.

    ``gated`` (``lr = False``): accept when ``d' G_a^-1 d <= level``;
    ``lr-gated``: accept when ``log N(z; A^a x_last, G_a) - log N(z; 0, Sigma_n)
    >= level``.  ``d = z - A^a x_last``; ``age`` counts steps since the last
    accepted packet (capped at ``W + 1``, the stationary covariance).
    ``Sinv`` is ``(1, n, n)``.
    """
    P, V, n = x.shape
    top = Ginv.shape[0] - 1
    pred = np.empty(n)
    d = np.empty(n)
    for p in range(P):
        rec = received[p]
        qn = _quad_row(z, p, Sinv, 0) + logdet_n if (lr and rec) else 0.0
        for v in range(V):
            _apply_at(A, x, p, v, pred)
            a = min(age[p, v] + 1, top)
            acc = False
            if rec:
                for i in range(n):
                    d[i] = z[p, i] - pred[i]
                q = _quad(d, Ginv, a)
                if lr:
                    acc = 0.5 * (qn - q - logdet[a]) >= levels[v]
                else:
                    acc = q <= levels[v]
            if acc:
                for i in range(n):
                    x[p, v, i] = z[p, i]
                age[p, v] = 0
            else:
                for i in range(n):
                    x[p, v, i] = pred[i]
                age[p, v] = a


@nb.njit(**INLINE)
def _chol_solve_logdet(M: np.ndarray, d: np.ndarray, L: np.ndarray,
                       y: np.ndarray) -> tuple[float, float]:
    """``(d' M^-1 d, log det M)`` by a Cholesky factor written into ``L`` (``y``: scratch)."""
    n = M.shape[0]
    logdet = 0.0
    for j in range(n):
        s = M[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if s <= 0.0:
            return np.inf, np.inf
        L[j, j] = math.sqrt(s)
        logdet += 2.0 * math.log(L[j, j])
        for i in range(j + 1, n):
            t = M[i, j]
            for k in range(j):
                t -= L[i, k] * L[j, k]
            L[i, j] = t / L[j, j]
    q = 0.0
    for i in range(n):  # L y = d: |y|^2 = d' M^-1 d
        t = d[i]
        for k in range(i):
            t -= L[i, k] * y[k]
        y[i] = t / L[i, i]
        q += y[i] * y[i]
    return q, logdet


@nb.njit(**JIT)
def gpb1_step(A, U, Sinv, logdet_n, log_real, log_noise, x, Pc, z, received):
    """GPB1, one step, every path, in place.

    Predict ``x = A x``, ``Pc = A Pc A' + U``; posterior that a packet is real
    ``w = (1-mu) N(z; x, Pc) / ((1-mu) N(z; x, Pc) + mu N(z; 0, Sigma_n))``;
    ``x <- x + w d``, ``Pc <- (1-w) Pc + w (1-w) d d'`` with ``d = z - x``.
    """
    P, n = x.shape
    xp = np.empty(n)
    AP = np.empty((n, n))
    Pp = np.empty((n, n))
    L = np.zeros((n, n))
    d = np.empty(n)
    y = np.empty(n)
    for p in range(P):
        for i in range(n):
            s = 0.0
            for k in range(n):
                s += A[i, k] * x[p, k]
            xp[i] = s
        for i in range(n):
            for j in range(n):
                s = 0.0
                for k in range(n):
                    s += A[i, k] * Pc[p, k, j]
                AP[i, j] = s
        for i in range(n):
            for j in range(n):
                s = U[i, j]
                for k in range(n):
                    s += AP[i, k] * A[j, k]
                Pp[i, j] = s
        w = 0.0
        if received[p]:
            for i in range(n):
                d[i] = z[p, i] - xp[i]
            q, ld = _chol_solve_logdet(Pp, d, L, y)
            ll_real = -0.5 * (q + ld)
            ll_noise = -0.5 * (_quad_row(z, p, Sinv, 0) + logdet_n)
            lo = log_real - log_noise + ll_real - ll_noise if log_noise > -np.inf else 700.0
            lo = min(max(lo, -700.0), 700.0)
            w = 0.5 * (1.0 + math.tanh(0.5 * lo))
        for i in range(n):
            x[p, i] = xp[i] + w * d[i] if received[p] else xp[i]
        for i in range(n):
            for j in range(n):
                Pc[p, i, j] = (1.0 - w) * Pp[i, j] + (w * (1.0 - w) * d[i] * d[j]
                                                      if received[p] else 0.0)


@nb.njit(**JIT)
def _mmse_branches_log(w, w_inf, lq, lq_inf, ll_noise, p, S) -> tuple[float, float]:
    """``(new0, keep)`` of :func:`mmse_step` in log scale, for a packet that underflows."""
    m = ll_noise
    if w_inf[p] > 0.0:
        m = max(m, math.log(w_inf[p]) + lq_inf)
    for j in range(S):
        if w[p, j] > 0.0:
            m = max(m, math.log(w[p, j]) + lq[j])
    new0 = math.exp(math.log(w_inf[p]) + lq_inf - m) if w_inf[p] > 0.0 else 0.0
    for j in range(S):
        if w[p, j] > 0.0:
            new0 += math.exp(math.log(w[p, j]) + lq[j] - m)
    return new0, math.exp(ll_noise - m)


@nb.njit(**JIT)
def mmse_step(A, GS, HL, Ginf, hl_inf, Sinv, half_logdet_n, log_real, log_noise, slot, mean,
              w, w_inf, z, received, out):
    """The exact Bayes mixture for i.i.d. non-real packets, one step, in place.

    Hypothesis ``a`` (ring slot): the last real packet received came ``a`` steps
    ago, law ``N(A^a z, G_a)``; ``w_inf``: none in the window, law
    ``N(0, P_OP - P_bar)``.  The slot ``slot`` is ``W + 1`` steps old: its
    weight joins ``w_inf`` and it takes this step's packet.  Every slot is
    propagated, ``mean[p, :, j] <- A mean[p, :, j]``.  A packet moves
    ``(1 - mu) sum_a w_a N(z; A^a z_a, G_a)`` to the new slot and keeps
    ``mu N(z; 0, Sigma_n) w_a`` on each old hypothesis; weights are normalised.
    The branches are summed in linear scale relative to the likeliest one (in
    log scale when that underflows).  ``out = sum_a w_a A^a z_a``.

    Layout: ``mean`` is ``(paths, n, slots)`` and ``GS[:, :, j]``, ``HL[j]`` are
    ``G_a^-1`` and half its log determinant (with ``n log 2 pi``) at slot
    ``j``'s age, so the loops over slots run over contiguous memory.
    ``Ginf`` is ``(1, n, n)``, the inverse of ``G_inf``.
    """
    P, n, S = mean.shape
    tmp = np.empty((n, S))
    q = np.empty(S)
    lq = np.empty(S)
    for p in range(P):
        w_inf[p] += w[p, slot]
        w[p, slot] = 0.0
        for i in range(n):  # a zero-weight slot is propagated too: cheaper than a test
            for j in range(S):
                tmp[i, j] = 0.0
            for k in range(n):
                a = A[i, k]
                for j in range(S):
                    tmp[i, j] += a * mean[p, k, j]
        for i in range(n):
            for j in range(S):
                mean[p, i, j] = tmp[i, j]
        if received[p]:
            # log likelihoods of the branches: real after slot j / after none / noise
            ll_noise = log_noise - 0.5 * _quad_row(z, p, Sinv, 0) - half_logdet_n
            lq_inf = log_real - 0.5 * _quad_row(z, p, Ginf, 0) - hl_inf
            for j in range(S):
                q[j] = 0.0
            for i in range(n):
                for k in range(n):
                    zi, zk = z[p, i], z[p, k]
                    for j in range(S):
                        q[j] += (zi - mean[p, i, j]) * GS[i, k, j] * (zk - mean[p, k, j])
            m = ll_noise
            if w_inf[p] > 0.0:
                m = max(m, lq_inf)
            for j in range(S):
                lq[j] = log_real - 0.5 * q[j] - HL[j]
                if w[p, j] > 0.0:
                    m = max(m, lq[j])
            new0 = w_inf[p] * math.exp(lq_inf - m) if w_inf[p] > 0.0 else 0.0  # not 0 * inf
            for j in range(S):
                if w[p, j] > 0.0:
                    new0 += w[p, j] * math.exp(lq[j] - m)
            keep = math.exp(ll_noise - m)  # each old hypothesis: w_a mu N(z; 0, Sigma_n)
            if new0 + keep < 1e-250:  # the likeliest branch has a tiny weight
                new0, keep = _mmse_branches_log(w, w_inf, lq, lq_inf, ll_noise, p, S)
            total = new0 + keep  # the old weights sum to one
            for j in range(S):
                w[p, j] *= keep / total
            w_inf[p] *= keep / total
            w[p, slot] = new0 / total
            for i in range(n):
                mean[p, i, slot] = z[p, i]
        for i in range(n):
            s = 0.0
            for j in range(S):
                s += w[p, j] * mean[p, i, j]
            out[p, i] = s


@nb.njit(**JIT)
def tracks_step(A, x, z, received, track, out):
    """Decoys told each packet's track: predict every track, reset the one received, average.

    ``x[p, t] <- A x[p, t]``; ``x[p, track[p]] <- z[p]`` when received;
    ``out[p] = mean_t x[p, t]`` (the tracks are exchangeable given the labels).
    """
    P, T, n = x.shape
    tmp = np.empty(n)
    for p in range(P):
        for t in range(T):
            _apply_at(A, x, p, t, tmp)
            for i in range(n):
                x[p, t, i] = tmp[i]
        if received[p]:
            for i in range(n):
                x[p, track[p], i] = z[p, i]
    track_mean(x, out)


@nb.njit(**JIT)
def track_mean(x, out):
    """``out[p] = mean_t x[p, t]`` (the full-information eavesdropper, docs/theory.md §5)."""
    P, T, n = x.shape
    for p in range(P):
        for i in range(n):
            s = 0.0
            for t in range(T):
                s += x[p, t, i]
            out[p, i] = s / T


@nb.njit(**JIT)
def record_errors(x_s, x_hat, trace_P_bar, scale, add_path, path_sum, step_sum, step_sq,
                  sum_scale, sq_scale) -> None:
    """Squared errors ``tr P_bar + |x_s - x_hat|^2`` of every path and variant, accumulated.

    ``path_sum[p, v]`` gains the error when ``add_path`` (after the burn-in);
    ``step_sum[v]`` / ``step_sq[v]`` get the block's sums of the error and its
    square in units of ``scale`` (``1 / tr P_OP``) as fixed-point integers
    (scales ``sum_scale``, ``sq_scale``), which add exactly across blocks.
    """
    P, V, n = x_hat.shape
    for v in range(V):
        s1 = 0.0
        s2 = 0.0
        for p in range(P):
            e = trace_P_bar
            for i in range(n):
                d = x_s[p, i] - x_hat[p, v, i]
                e += d * d
            if add_path:
                path_sum[p, v] += e
            u = e * scale
            s1 += u
            s2 += u * u
        step_sum[v] = np.int64(np.rint(s1 * sum_scale))
        step_sq[v] = np.int64(np.rint(s2 * sq_scale))


@nb.njit(**JIT)
def record_weighted_errors(x_s, x_hat, F, trace_P_bar, scale, add_path, path_sum, step_sum,
                           step_sq, sum_scale, sq_scale) -> None:
    """:func:`record_errors` with an error weight: ``tr(W P_bar) + |F (x_s - x_hat)|^2``.

    ``F`` is ``(r, n)`` with ``F' F = W`` (docs/theory.md §11.3); ``trace_P_bar`` is then
    ``tr(W P_bar)`` and ``scale`` ``1 / tr(W P_OP)``.
    """
    P, V, n = x_hat.shape
    r = F.shape[0]
    d = np.empty(n)
    for v in range(V):
        s1 = 0.0
        s2 = 0.0
        for p in range(P):
            for i in range(n):
                d[i] = x_s[p, i] - x_hat[p, v, i]
            e = trace_P_bar
            for j in range(r):
                f = 0.0
                for i in range(n):
                    f += F[j, i] * d[i]
                e += f * f
            if add_path:
                path_sum[p, v] += e
            u = e * scale
            s1 += u
            s2 += u * u
        step_sum[v] = np.int64(np.rint(s1 * sum_scale))
        step_sq[v] = np.int64(np.rint(s2 * sq_scale))
