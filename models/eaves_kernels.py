"""Compiled per-step kernels of the scheme-aware eavesdroppers (docs/theory.md §5).

Each kernel advances one estimator by one step for every path, in a loop over
paths compiled by numba (``cache=True``: compiled once per machine and reused).
The estimators of :mod:`models.eavesdroppers` hold the state arrays and call
these; the arithmetic is that of the formulas in their docstrings, written per
path so that branching (gates, pruned hypotheses) costs nothing.  The plain
numpy implementations they replaced are kept as an independent reference in
``tests/eaves_reference.py`` and the two agree to rounding
(tests/test_eaves_kernels.py).

Notation: ``Ginv[a]``, ``half_logdet[a]`` are the inverse and half the log
determinant (with ``n log 2 pi``) of ``G_a``, the covariance of
``x_s(k) - A^a x_s(k - a)``; index ``W + 1`` holds ``G_inf = P_OP - P_bar``.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

__all__ = ["gate_step", "gpb1_step", "mmse_step", "decoy_mmse_step", "propagate"]

_JIT = {"cache": True, "nogil": True, "error_model": "numpy"}
#: Helpers are inlined into the kernels (numba IR): about 18 % faster than calls that pass
#: every array's descriptor (measured on the attack table, development).
_INLINE = {**_JIT, "inline": "always"}


@nb.njit(**_INLINE)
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


@nb.njit(**_INLINE)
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


@nb.njit(**_INLINE)
def _apply_at(A: np.ndarray, X: np.ndarray, p: int, j: int, out: np.ndarray) -> None:
    """``out = A X[p, j]``."""
    n = A.shape[0]
    for i in range(n):
        s = 0.0
        for k in range(n):
            s += A[i, k] * X[p, j, k]
        out[i] = s


@nb.njit(**_JIT)
def propagate(A: np.ndarray, X: np.ndarray) -> None:
    """``X[p, j] <- A X[p, j]`` in place for a ``(paths, slots, n)`` stack."""
    P, S, n = X.shape
    tmp = np.empty(n)
    for p in range(P):
        for j in range(S):
            _apply_at(A, X, p, j, tmp)
            for i in range(n):
                X[p, j, i] = tmp[i]


@nb.njit(**_JIT)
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


@nb.njit(**_INLINE)
def _chol_solve_logdet(M: np.ndarray, d: np.ndarray, L: np.ndarray) -> tuple[float, float]:
    """``(d' M^-1 d, log det M)`` by a Cholesky factor written into ``L``."""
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
    y = np.empty(n)
    for i in range(n):  # L y = d: |y|^2 = d' M^-1 d
        t = d[i]
        for k in range(i):
            t -= L[i, k] * y[k]
        y[i] = t / L[i, i]
        q += y[i] * y[i]
    return q, logdet


@nb.njit(**_JIT)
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
            q, ld = _chol_solve_logdet(Pp, d, L)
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


@nb.njit(**_JIT)
def mmse_step(Ginv, half_logdet, Sinv, half_logdet_n, log_real, log_noise, slot, ages,
              mean, w, w_inf, z, received, out):
    """The exact Bayes mixture for i.i.d. non-real packets, one step, in place.

    Hypothesis ``a`` (ring slot): the last real packet received came ``a`` steps
    ago, law ``N(A^a z, G_a)``; ``w_inf``: none in the window, law
    ``N(0, P_OP - P_bar)``.  The slot ``slot`` is ``W + 1`` steps old: its
    weight joins ``w_inf`` and it takes this step's packet.  A packet moves
    ``(1 - mu) sum_a w_a N(z; A^a z_a, G_a)`` to the new slot and keeps
    ``mu N(z; 0, Sigma_n) w_a`` on each old hypothesis; weights are normalised.
    ``out = sum_a w_a A^a z_a``.  ``mean`` must already be propagated.
    """
    P, S, n = mean.shape
    top = Ginv.shape[0] - 1
    ll = np.empty(S)
    d = np.empty(n)
    for p in range(P):
        w_inf[p] += w[p, slot]
        w[p, slot] = 0.0
        if received[p]:
            # log weights of the branches: real after slot j / after none / noise
            ll_noise = log_noise - 0.5 * _quad_row(z, p, Sinv, 0) - half_logdet_n
            ll_inf = -np.inf
            if w_inf[p] > 0.0:
                ll_inf = (log_real + math.log(w_inf[p]) - 0.5 * _quad_row(z, p, Ginv, top)
                          - half_logdet[top])
            m = max(ll_noise, ll_inf)
            for j in range(S):
                if w[p, j] > 0.0:
                    for i in range(n):
                        d[i] = z[p, i] - mean[p, j, i]
                    a = ages[j]
                    ll[j] = (log_real + math.log(w[p, j]) - 0.5 * _quad(d, Ginv, a)
                             - half_logdet[a])
                    m = max(m, ll[j])
            new0 = math.exp(ll_inf - m)
            for j in range(S):
                if w[p, j] > 0.0:
                    new0 += math.exp(ll[j] - m)
            keep = math.exp(ll_noise - m)  # each old hypothesis: w_a mu N(z; 0, Sigma_n)
            total = new0 + keep  # the old weights sum to one
            for j in range(S):
                w[p, j] *= keep / total
            w_inf[p] *= keep / total
            w[p, slot] = new0 / total
            for i in range(n):
                mean[p, slot, i] = z[p, i]
        for i in range(n):
            s = 0.0
            for j in range(S):
                s += w[p, j] * mean[p, j, i]
            out[p, i] = s


#: Children lighter than this (relative to the heaviest) are not formed.
NEGLIGIBLE = 1e-13
LOG_NEGLIGIBLE = math.log(NEGLIGIBLE)


@nb.njit(**_INLINE)
def _insert(tab_keys, tab_vals, tab_cnts, tab_slots, stamp, gen, mask, weight, slots, p, src,
            count, drop, put, scratch, used) -> int:
    """Add ``weight`` to the set ``mask`` in an open-addressing table.

    A new entry copies the parent's slot list ``slots[p, src]`` with entry ``drop`` replaced by
    ``put`` (``drop = count``: ``put`` is appended; ``drop < 0``: copied as it is)
    and is listed in ``scratch``; returns the number of entries listed.
    """
    size = tab_keys.shape[0]
    h = ((mask * np.int64(-7046029254386353131)) >> 29) & (size - 1)  # Fibonacci hashing
    while True:
        if stamp[h] != gen:
            stamp[h] = gen
            tab_keys[h] = mask
            tab_vals[h] = weight
            tab_cnts[h] = count + 1 if drop == count else count
            for i in range(count):
                tab_slots[h, i] = slots[p, src, i]
            if drop >= 0:
                tab_slots[h, drop] = put
            scratch[used] = h
            return used + 1
        if tab_keys[h] == mask:
            tab_vals[h] += weight
            return used
        h = (h + 1) & (size - 1)


@nb.njit(**_INLINE)
def _kth_largest(v: np.ndarray, used: int, k: int) -> float:
    """The ``k``-th largest of ``v[:used]`` (1-based), reordering ``v`` in place (quickselect)."""
    target = used - k  # its index in ascending order
    lo, hi = 0, used - 1
    while lo < hi:
        mid = (lo + hi) // 2  # median of three: no random pivot, the same answer every run
        a, b, c = v[lo], v[mid], v[hi]
        pivot = max(min(a, b), min(max(a, b), c))
        i, j = lo, hi
        while i <= j:
            while v[i] < pivot:
                i += 1
            while v[j] > pivot:
                j -= 1
            if i <= j:
                v[i], v[j] = v[j], v[i]
                i += 1
                j -= 1
        if target <= j:
            hi = j
        elif target >= i:
            lo = i
        else:
            break
    return v[target]


@nb.njit(**_INLINE)
def _compact(tab_keys, tab_vals, tab_cnts, tab_slots, scratch, vscratch, used, masks, weights,
             counts, slots, nh, p) -> None:
    """Keep the ``masks.shape[1]`` heaviest listed sets, normalised, in row ``p``.

    The cut is the ``M``-th largest weight (a linear-time selection); sets
    above it are kept, then sets equal to it in table order, so the result
    does not depend on anything but the weights and the table.
    """
    M = masks.shape[1]
    cut = -1.0
    if used > M:
        for i in range(used):
            vscratch[i] = tab_vals[scratch[i]]
        cut = _kth_largest(vscratch, used, M)
    above = 0
    for i in range(used):
        if tab_vals[scratch[i]] > cut:
            above += 1
    ties = M - above
    c = 0
    total = 0.0
    for i in range(used):
        h = scratch[i]
        v = tab_vals[h]
        if v > cut or (v == cut and ties > 0):
            if v == cut:
                ties -= 1
            masks[p, c] = tab_keys[h]
            weights[p, c] = v
            counts[p, c] = tab_cnts[h]
            for t in range(tab_cnts[h]):
                slots[p, c, t] = tab_slots[h, t]
            total += v
            c += 1
    for i in range(c):
        weights[p, i] /= total
    nh[p] = c


@nb.njit(**_INLINE)
def _forget(masks, counts, slots, nh, p, slot) -> bool:
    """Drop ``slot`` (``W + 1`` steps old) from every set of path ``p``: its track is unseen."""
    bit = np.int64(1) << np.int64(slot)
    stale = False
    for h in range(nh[p]):
        if masks[p, h] & bit:
            masks[p, h] &= ~bit
            c = counts[p, h]
            for t in range(c):
                if slots[p, h, t] == slot:
                    slots[p, h, t] = slots[p, h, c - 1]
                    break
            counts[p, h] = c - 1
            stale = True
    return stale


@nb.njit(**_INLINE)
def _children_linear(tab_keys, tab_vals, tab_cnts, tab_slots, stamp, g, scratch, masks,
                     weights, counts, slots, nh, p, lin, l_new, unseen, floor, bit,
                     slot) -> int:
    """Form the children of every set of path ``p`` (linear weights); returns how many."""
    used = 0
    for h in range(nh[p]):
        mk, ct, w = masks[p, h], counts[p, h], weights[p, h]
        for t in range(ct):  # joins the track last seen at that slot
            j = slots[p, h, t]
            c = w * lin[j]
            if c > floor:
                used = _insert(tab_keys, tab_vals, tab_cnts, tab_slots, stamp, g,
                               (mk ^ (np.int64(1) << j)) | bit, c, slots, p, h, ct, t, slot,
                               scratch, used)
        c = w * l_new * unseen[ct]
        if c > floor:  # joins an unseen track
            used = _insert(tab_keys, tab_vals, tab_cnts, tab_slots, stamp, g, mk | bit, c,
                           slots, p, h, ct, ct, slot, scratch, used)
    return used


@nb.njit(**_JIT)
def _children_log(tab_keys, tab_vals, tab_cnts, tab_slots, stamp, g, scratch, masks, weights,
                  counts, slots, nh, p, ll, ll_new, tracks, bit, slot) -> int:
    """:func:`_children_linear` in log scale, for the rare packet that underflows there."""
    m = -np.inf  # the heaviest child
    for h in range(nh[p]):
        lw = math.log(weights[p, h])
        if counts[p, h] < tracks:
            m = max(m, lw + ll_new + math.log((tracks - counts[p, h]) / tracks))
        for t in range(counts[p, h]):
            m = max(m, lw + ll[slots[p, h, t]])
    used = 0
    for h in range(nh[p]):
        mk, ct = masks[p, h], counts[p, h]
        lw = math.log(weights[p, h]) - m
        for t in range(ct):
            j = slots[p, h, t]
            lc = lw + ll[j]
            if lc > LOG_NEGLIGIBLE:
                used = _insert(tab_keys, tab_vals, tab_cnts, tab_slots, stamp, g,
                               (mk ^ (np.int64(1) << j)) | bit, math.exp(lc), slots, p, h, ct,
                               t, slot, scratch, used)
        if ct < tracks:
            lc = lw + ll_new + math.log((tracks - ct) / tracks)
            if lc > LOG_NEGLIGIBLE:
                used = _insert(tab_keys, tab_vals, tab_cnts, tab_slots, stamp, g, mk | bit,
                               math.exp(lc), slots, p, h, ct, ct, slot, scratch, used)
    return used


@nb.njit(**_JIT)
def decoy_mmse_step(Ginv, half_logdet, tracks, slot, ages, mean, masks, weights, counts, slots,
                    nh, tab_keys, tab_vals, tab_cnts, tab_slots, stamp, scratch, vscratch, gen,
                    z, received, out):
    """The exact Bayes eavesdropper for ``K`` exchangeable decoy tracks, one step, in place.

    A hypothesis is the set ``S`` of ring slots holding the last packet of each
    track seen in the window (``masks`` as bits, ``slots`` as a list of
    ``counts`` entries); tracks not in ``S`` are unseen, law
    ``N(0, P_OP - P_bar)``.  A packet ``z`` joins the track of slot
    ``t in S`` with prior ``1 / (K + 1)`` and likelihood ``N(z; A^a z_t, G_a)``,
    or an unseen track with prior ``(K + 1 - |S|) / (K + 1)`` and likelihood
    ``N(z; 0, P_OP - P_bar)``.  Equal sets are merged (a set is a sufficient
    statistic), the heaviest ``M`` kept; children below ``NEGLIGIBLE`` times
    the heaviest are not formed.  By exchangeability the real track is each
    of the ``K + 1`` with probability ``1 / (K + 1)`` given the sets, so
    ``out = sum_S w_S sum_{t in S} A^a z_t / (K + 1)``.  ``mean`` must already
    be propagated; ``gen`` is a fresh positive stamp per call.
    """
    P, S, n = mean.shape
    top = Ginv.shape[0] - 1
    ll = np.empty(S)
    d = np.empty(n)
    bit = np.int64(1) << np.int64(slot)
    inv_tracks = 1.0 / tracks
    log_tracks = math.log(tracks)
    unseen = np.empty(tracks + 1)  # prior of "an unseen track" given |S| = c
    for c in range(tracks + 1):
        unseen[c] = (tracks - c) * inv_tracks
    lin = np.empty(S)
    for p in range(P):
        g = gen * P + p + 1  # a fresh stamp for every path and call
        stale = _forget(masks, counts, slots, nh, p, slot)
        if received[p]:
            union = np.int64(0)
            for h in range(nh[p]):
                union |= masks[p, h]
            ll_new = -0.5 * _quad_row(z, p, Ginv, top) - half_logdet[top]
            for j in range(S):
                if (union >> j) & 1:
                    for i in range(n):
                        d[i] = z[p, i] - mean[p, j, i]
                    a = ages[j]
                    ll[j] = -0.5 * _quad(d, Ginv, a) - half_logdet[a] - log_tracks
            mref = ll_new
            for j in range(S):
                if (union >> j) & 1:
                    mref = max(mref, ll[j])
            l_new = math.exp(ll_new - mref)
            for j in range(S):
                if (union >> j) & 1:
                    lin[j] = math.exp(ll[j] - mref)
            best = 0.0  # the heaviest child
            for h in range(nh[p]):
                w = weights[p, h]
                best = max(best, w * l_new * unseen[counts[p, h]])
                for t in range(counts[p, h]):
                    best = max(best, w * lin[slots[p, h, t]])
            if best > 1e-200:
                used = _children_linear(tab_keys, tab_vals, tab_cnts, tab_slots, stamp, g,
                                        scratch, masks, weights, counts, slots, nh, p, lin,
                                        l_new, unseen, best * NEGLIGIBLE, bit, slot)
            else:  # every child underflows in linear scale: the same in log scale
                used = _children_log(tab_keys, tab_vals, tab_cnts, tab_slots, stamp, g, scratch,
                                     masks, weights, counts, slots, nh, p, ll, ll_new, tracks,
                                     bit, slot)
            _compact(tab_keys, tab_vals, tab_cnts, tab_slots, scratch, vscratch, used, masks,
                     weights, counts, slots, nh, p)
            for i in range(n):
                mean[p, slot, i] = z[p, i]
        elif stale:  # sets that now coincide merge
            used = 0
            for h in range(nh[p]):
                used = _insert(tab_keys, tab_vals, tab_cnts, tab_slots, stamp, g, masks[p, h],
                               weights[p, h], slots, p, h, counts[p, h], -1, 0, scratch, used)
            _compact(tab_keys, tab_vals, tab_cnts, tab_slots, scratch, vscratch, used, masks,
                     weights, counts, slots, nh, p)
        for i in range(n):
            out[p, i] = 0.0
        for h in range(nh[p]):
            wt = weights[p, h] * inv_tracks
            for t in range(counts[p, h]):
                j = slots[p, h, t]
                for i in range(n):
                    out[p, i] += wt * mean[p, j, i]


@nb.njit(**_JIT)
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
