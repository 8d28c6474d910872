"""Compiled kernel of the exact decoy eavesdropper (docs/theory.md §5.1).

A hypothesis is the set ``S`` of ring slots holding the last packet of each
track seen in the window, stored as the bits of one ``int64`` (the window is
at most 62 steps, :data:`models.eavesdroppers.estimators.DECOY_WINDOW_MAX`): the slots
are the set bits, ``|S|`` their count.  Each step, for every path:

1. the slot ``W + 1`` steps old leaves every set (its track is unseen again);
2. the slots some set still holds are propagated, ``A^a z -> A^(a+1) z``
   (a slot no set holds is never read again, so it is left alone);
3. a received packet ``z`` forms the children of every set: it continues the
   track of slot ``t in S`` (prior ``1 / (K + 1)``, likelihood
   ``N(z; A^a z_t, G_a)``) or starts an unseen one (prior
   ``(K + 1 - |S|) / (K + 1)``, likelihood ``N(z; 0, P_OP - P_bar)``); equal
   children merge in an open-addressing table and the heaviest ``M`` are kept;
4. the estimate is ``sum_S w_S sum_{t in S} A^a z_t / (K + 1)``, computed as
   ``sum_t q_t A^a z_t / (K + 1)`` with the slot marginals ``q_t = sum_{S ni t} w_S``;
   a step that changes no set (no packet, no slot leaving a set) only
   propagates it, ``out <- A out``.

Bits are walked with a count-trailing-zeros instruction, so a set costs its
``|S|`` slots, not the window.  The ``M``-th heaviest child is found by
counting the children in bins of an eighth of a binade and selecting only in
the bin that holds it (:func:`_kth_largest`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numba as nb
import numpy as np

from eavesguard.models.base.jit import INLINE, JIT
from eavesguard.models.eavesdroppers.kernels import _quad, _quad_row

if TYPE_CHECKING:
    def trailing_zeros(x: int | np.integer) -> int:
        """The index of the lowest set bit (numba's intrinsic, as a jitted kernel calls it)."""
        ...
else:  # numba annotates the intrinsic as its typing hook, (context, argument) -> signature
    from numba.cpython.unsafe.numbers import trailing_zeros

__all__ = ["decoy_mmse_step", "NEGLIGIBLE"]

#: Children lighter than this (relative to the heaviest child of the heaviest set) are not formed.
NEGLIGIBLE = 1e-13
LOG_NEGLIGIBLE = math.log(NEGLIGIBLE)
_ONE = np.int64(1)
_FIB = np.int64(-7046029254386353131)  # 2^64 / golden ratio, as a signed integer


@nb.njit(**INLINE)
def _insert(keys, pos, stamp, g, mask, weight, dkeys, dvals, used) -> int:
    """Add ``weight`` to the set ``mask``; returns the number of distinct sets so far.

    The open-addressing table (``keys``, ``pos``, ``stamp``) maps a set to its
    place in the dense lists ``dkeys``, ``dvals`` (sets in the order first
    formed).  An entry is live when its ``stamp`` is ``g`` (a fresh stamp per
    path and step, so the table is never cleared).
    """
    size = keys.shape[0]
    h = ((mask * _FIB) >> 29) & (size - 1)  # Fibonacci hashing
    while True:
        if stamp[h] != g:
            stamp[h] = g
            keys[h] = mask
            pos[h] = used
            dkeys[used] = mask
            dvals[used] = weight
            return used + 1
        if keys[h] == mask:
            dvals[pos[h]] += weight
            return used
        h = (h + 1) & (size - 1)


@nb.njit(**INLINE)
def _quickselect(v: np.ndarray, used: int, k: int) -> float:
    """The ``k``-th largest of ``v[:used]`` (1-based), reordering ``v`` in place."""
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


#: Bins of the selection: an eighth of a binade each (the exponent and 3 mantissa bits).
_BIN_SHIFT = np.int64(52 - 3)
_BINS = 64


@nb.njit(**INLINE)
def _bin(bits: np.int64, eref: np.int64) -> np.int64:
    """The selection bin of a non-negative float (its bits), counted down from ``eref``."""
    return max(min(eref - (bits >> _BIN_SHIFT), np.int64(_BINS - 1)), np.int64(0))


@nb.njit(**INLINE)
def _exponent(ref: float) -> np.int64:
    """The bin key (``bits >> _BIN_SHIFT``) of the top of ``ref``'s binade."""
    return (np.int64(math.frexp(ref)[1] + 1022) << np.int64(3)) + np.int64(7)


@nb.njit(**INLINE)
def _select_in_bin(v, used, k, count, small, eref) -> tuple[float, int]:
    """:func:`_kth_largest` once ``count`` holds the bin counts; also how many are above."""
    bits = v.view(np.int64)
    above, B = 0, 0
    while above + count[B] < k:
        above += count[B]
        B += 1
    m = 0
    for i in range(used):
        if _bin(bits[i], eref) == B:
            small[m] = v[i]
            m += 1
    cut = _quickselect(small, m, k - above)
    for i in range(m):
        if small[i] > cut:
            above += 1
    return cut, above


@nb.njit(**INLINE)
def _count_bins(v, used, count, eref) -> None:
    """``count[b]``: how many of ``v[:used]`` lie in bin ``b`` (:func:`_bin`)."""
    bits = v.view(np.int64)
    for b in range(_BINS):
        count[b] = 0
    for i in range(used):
        count[_bin(bits[i], eref)] += 1


@nb.njit(**INLINE)
def _kth_largest(v: np.ndarray, used: int, k: int, count: np.ndarray, small: np.ndarray,
                 ref: float) -> float:
    """The ``k``-th largest of the non-negative ``v[:used]`` (1-based); ``v`` is not changed.

    The bit pattern of a non-negative float orders like the float, so its top
    bits (the exponent and 3 mantissa bits: an eighth of a binade) bin the
    values in order.  They are counted in 64 bins below ``ref`` (``count``;
    values above ``ref``'s binade share the first bin, values 8 or more binades
    below it the last) and only the bin holding the answer is selected in
    (:func:`_quickselect` on ``small``).  Any ``ref > 0`` gives the exact
    answer; one near the largest value makes that bin small.  On the attack
    table's weights (about 48 values over 7 binades, the 16th largest wanted)
    this costs half of binning by whole binades and a third of a quickselect
    over all of them (measured, development).
    """
    eref = _exponent(ref)
    _count_bins(v, used, count, eref)
    return _select_in_bin(v, used, k, count, small, eref)[0]


@nb.njit(**INLINE)
def _compact(dkeys, dvals, count, small, ref, used, masks, weights, nh, p) -> None:
    """Keep the ``masks.shape[1]`` heaviest of the ``used`` sets, normalised, in row ``p``.

    The cut is the ``M``-th largest weight, selected as in :func:`_kth_largest`
    (``ref`` a weight near the largest); sets above it are kept, then sets
    equal to it in the order first formed, so the result depends on nothing
    but the weights and that order.
    """
    M = masks.shape[1]
    cut, ties = -1.0, M
    if used > M:
        eref = _exponent(ref)
        _count_bins(dvals, used, count, eref)
        cut, above = _select_in_bin(dvals, used, M, count, small, eref)
        ties = M - above
    c = 0
    total = 0.0
    for i in range(used):
        v = dvals[i]
        if v > cut or (v == cut and ties > 0):
            if v == cut:
                ties -= 1
            masks[p, c] = dkeys[i]
            weights[p, c] = v
            total += v
            c += 1
    inv = 1.0 / total
    for i in range(c):
        weights[p, i] *= inv
    nh[p] = c


@nb.njit(**INLINE)
def _best_child_of(masks, weights, p, hmax, lin, l_new, unseen) -> float:
    """The largest child weight of the set ``hmax`` (the heaviest set: about the heaviest child)."""
    rest, c, top = masks[p, hmax], 0, 0.0
    while rest:
        top = max(top, lin[trailing_zeros(rest)])
        rest &= rest - _ONE
        c += 1
    return weights[p, hmax] * max(top, l_new * unseen[c])


@nb.njit(**INLINE)
def _children(keys, pos, stamp, g, dkeys, dvals, masks, weights, nh, p, lin, l_new, unseen,
              floor, bit) -> tuple[int, float]:
    """Form and merge the children of every set of path ``p``; (how many sets, the heaviest)."""
    used = 0
    mx = 0.0
    for h in range(nh[p]):
        mk, w = masks[p, h], weights[p, h]
        rest, c = mk, 0
        while rest:  # joins the track last seen at slot j
            j = trailing_zeros(rest)
            rest &= rest - _ONE
            c += 1
            cw = w * lin[j]
            if cw > floor:
                mx = max(mx, cw)
                used = _insert(keys, pos, stamp, g, (mk ^ (_ONE << j)) | bit, cw, dkeys,
                               dvals, used)
        cw = w * l_new * unseen[c]
        if cw > floor:  # joins an unseen track
            mx = max(mx, cw)
            used = _insert(keys, pos, stamp, g, mk | bit, cw, dkeys, dvals, used)
    return used, mx


@nb.njit(**JIT)
def _children_log(keys, pos, stamp, g, dkeys, dvals, masks, weights, nh, p, ll, ll_new, tracks,
                  bit) -> int:
    """:func:`_children` in log scale, for the rare packet that underflows there."""
    m = -np.inf  # the heaviest child
    for h in range(nh[p]):
        lw = math.log(weights[p, h])
        rest, c = masks[p, h], 0
        while rest:
            m = max(m, lw + ll[trailing_zeros(rest)])
            rest &= rest - _ONE
            c += 1
        if c < tracks:
            m = max(m, lw + ll_new + math.log((tracks - c) / tracks))
    used = 0
    for h in range(nh[p]):
        mk = masks[p, h]
        lw = math.log(weights[p, h]) - m
        rest, c = mk, 0
        while rest:
            j = trailing_zeros(rest)
            rest &= rest - _ONE
            c += 1
            lc = lw + ll[j]
            if lc > LOG_NEGLIGIBLE:
                used = _insert(keys, pos, stamp, g, (mk ^ (_ONE << j)) | bit, math.exp(lc),
                               dkeys, dvals, used)
        if c < tracks:
            lc = lw + ll_new + math.log((tracks - c) / tracks)
            if lc > LOG_NEGLIGIBLE:
                used = _insert(keys, pos, stamp, g, mk | bit, math.exp(lc), dkeys, dvals,
                               used)
    return used


@nb.njit(**INLINE)
def _forget(masks, weights, nh, p, bit) -> tuple[bool, np.int64, int]:
    """Drop the slot ``bit`` from every set of path ``p``.

    Returns whether any set held it, the union of the sets and the heaviest set.
    """
    stale = False
    union = np.int64(0)
    hmax = 0
    for h in range(nh[p]):
        mk = masks[p, h]
        if mk & bit:
            mk &= ~bit
            masks[p, h] = mk
            stale = True
        union |= mk
        if weights[p, h] > weights[p, hmax]:
            hmax = h
    return stale, union, hmax


@nb.njit(**INLINE)
def _propagate_slots(A, mean, p, union, tmp) -> None:
    """``mean[p, j] <- A mean[p, j]`` for the slots ``j`` in ``union``."""
    n = A.shape[0]
    rest = union
    while rest:
        j = trailing_zeros(rest)
        rest &= rest - _ONE
        for i in range(n):
            s = 0.0
            for k in range(n):
                s += A[i, k] * mean[p, j, k]
            tmp[i] = s
        for i in range(n):
            mean[p, j, i] = tmp[i]


@nb.njit(**INLINE)
def _likelihoods(Ginv, half_logdet, ages, mean, z, p, union, log_tracks, ll, lin, d) -> float:
    """Log and scaled likelihoods of joining each held slot; returns the new track's scaled one."""
    n = z.shape[1]
    top = Ginv.shape[0] - 1
    ll_new = -0.5 * _quad_row(z, p, Ginv, top) - half_logdet[top]
    mref = ll_new
    rest = union
    while rest:
        j = trailing_zeros(rest)
        rest &= rest - _ONE
        for i in range(n):
            d[i] = z[p, i] - mean[p, j, i]
        a = ages[j]
        ll[j] = -0.5 * _quad(d, Ginv, a) - half_logdet[a] - log_tracks
        mref = max(mref, ll[j])
    rest = union
    while rest:
        j = trailing_zeros(rest)
        rest &= rest - _ONE
        lin[j] = math.exp(ll[j] - mref)
    ll[ll.shape[0] - 1] = ll_new  # the log-scale fallback reads it there
    return math.exp(ll_new - mref)


@nb.njit(**INLINE)
def _estimate(masks, weights, nh, p, mean, q, inv_tracks, out) -> None:
    """``out[p] = sum_t q_t mean[p, t] / (K + 1)``, ``q_t`` the weight of the sets holding ``t``."""
    n = mean.shape[2]
    union = np.int64(0)
    for h in range(nh[p]):
        w = weights[p, h]
        rest = masks[p, h]
        while rest:
            j = trailing_zeros(rest)
            rest &= rest - _ONE
            if not (union >> j) & _ONE:
                q[j] = 0.0
                union |= _ONE << j
            q[j] += w
    for i in range(n):
        out[p, i] = 0.0
    while union:
        j = trailing_zeros(union)
        union &= union - _ONE
        wt = q[j] * inv_tracks
        for i in range(n):
            out[p, i] += wt * mean[p, j, i]


@nb.njit(**JIT)
def decoy_mmse_step(A, Ginv, half_logdet, tracks, slot, ages, mean, masks, weights, nh, keys,
                    pos, stamp, dkeys, dvals, gen, z, received, out):
    """The exact Bayes eavesdropper for ``K`` exchangeable decoy tracks, one step, in place.

    See the module docstring for the steps.  ``mean[p, j]`` is ``A^a z`` of the
    packet in slot ``j`` (``a = ages[j]`` after this step's propagation, done
    here); ``Ginv[a]``, ``half_logdet[a]`` belong to ``G_a`` (index ``W + 1``:
    ``G_inf = P_OP - P_bar``); ``gen`` is a fresh positive stamp per call;
    ``out`` holds the previous estimate (zeros at the start: no track seen).
    Children below :data:`NEGLIGIBLE` times the heaviest child of the heaviest
    set (at most the heaviest child) are not formed; when every child
    underflows in linear scale they are formed in log scale.  A step that
    changes no set (no packet, no slot leaving a set) only propagates:
    ``out <- A out``.
    """
    P, S, n = mean.shape
    ll = np.empty(S + 1)
    lin = np.empty(S)
    q = np.empty(S)
    d = np.empty(n)
    tmp = np.empty(n)
    count = np.empty(_BINS, dtype=np.int64)
    small = np.empty(dvals.shape[0])
    bit = _ONE << np.int64(slot)
    inv_tracks = 1.0 / tracks
    log_tracks = math.log(tracks)
    unseen = np.empty(tracks + 1)  # prior of "an unseen track" given |S| = c
    for c in range(tracks + 1):
        unseen[c] = (tracks - c) * inv_tracks
    for p in range(P):
        g = gen * P + p + 1  # a fresh stamp for every path and call
        stale, union, hmax = _forget(masks, weights, nh, p, bit)
        _propagate_slots(A, mean, p, union, tmp)
        used, ref = -1, 1.0  # ref: a weight near the heaviest set's
        if received[p]:
            l_new = _likelihoods(Ginv, half_logdet, ages, mean, z, p, union, log_tracks, ll,
                                 lin, d)
            floor = NEGLIGIBLE * _best_child_of(masks, weights, p, hmax, lin, l_new, unseen)
            used, ref = _children(keys, pos, stamp, g, dkeys, dvals, masks, weights, nh, p, lin,
                                  l_new, unseen, floor, bit)
            if ref <= 1e-200:  # every child underflows in linear scale: the same in log scale
                used, ref = _children_log(keys, pos, stamp, -g, dkeys, dvals, masks, weights, nh,
                                          p, ll, ll[S], tracks, bit), 1.0
            for i in range(n):
                mean[p, slot, i] = z[p, i]
        elif stale:  # sets that now coincide merge
            used = 0
            for h in range(nh[p]):
                used = _insert(keys, pos, stamp, g, masks[p, h], weights[p, h], dkeys, dvals,
                               used)
        if used >= 0:
            _compact(dkeys, dvals, count, small, ref, used, masks, weights, nh, p)
            _estimate(masks, weights, nh, p, mean, q, inv_tracks, out)
        else:  # the same sets and weights, every slot propagated: out <- A out
            for i in range(n):
                tmp[i] = out[p, i]
            for i in range(n):
                s = 0.0
                for k in range(n):
                    s += A[i, k] * tmp[k]
                out[p, i] = s
