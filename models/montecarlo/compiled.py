"""Compiled step loop of the Monte Carlo engine: the same bits as the numpy loop, faster.

:func:`run_steps` advances one chunk (:class:`models.montecarlo.loop._Chunk`)
over one block of ``STEPS_PER_BLOCK`` steps, consuming the draws and masks the
numpy code prepared for that block (:meth:`~models.montecarlo.loop._Chunk.draw_block`),
so the random numbers, the keyed indicator and the Shiryaev alarm are those of
the numpy loop.  The kernels fuse the per-step arithmetic of
:meth:`~models.montecarlo.loop._Chunk.step_innovation`,
:meth:`~models.montecarlo.loop._Chunk.step_direct` and
:meth:`~models.montecarlo.loop._Chunk.record` into one pass over the paths,
step by step, and reproduce numpy's rounding exactly:

* the products with the plant matrices are accumulated in the order of
  :func:`models.montecarlo.loop._mat` (``M[i, 0] x_0``, then ``+ M[i, j] x_j``),
  in the dtype of the numpy code (float32 state in the innovation form,
  float64 in the direct form; float32 draws promoted where numpy promotes them);
  no ``fastmath``, so no reassociation and no fused multiply-adds;
* the 0/1 masks are multiplied, not branched on, as in numpy (``inf * 0``);
* the per-step sums over a block's paths use numpy's pairwise summation
  (:func:`_pairwise`, the order of ``np.add.reduce`` on a contiguous row);
  the per-path sums add step after step, as ``acc += e``.

Weighted errors (``W``, docs/theory.md §11.3) are ``|F e|^2`` with ``F' F = W``:
``F e`` in the order of ``_mat`` and the dtype of the state, squared and added
over the states, as in the numpy loop (:meth:`~models.montecarlo.loop._Chunk._weigh`).
The kernels are compiled once per machine (``cache=True``); see
:func:`models.montecarlo.engine.simulate` (``loop``) for when they are used.
tests/models/test_compiled_loop.py and test_compiled_weighted.py check the
bits against the numpy loop.
"""

from __future__ import annotations

from typing import Any

import numba as nb
import numpy as np

from eavesguard.models.base.jit import INLINE, JIT

__all__ = ["run_steps"]

_PW_BLOCK = 128  # numpy's PW_BLOCKSIZE


@nb.njit(**JIT)
def _block_sum(a: np.ndarray, lo: int, n: int) -> float:
    """``a[lo:lo + n].sum()`` for ``n <= 128`` in numpy's order (8 accumulators)."""
    if n < 8:
        res = 0.0
        for i in range(lo, lo + n):
            res += a[i]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = 8
    while i < n - (n % 8):
        r0 += a[lo + i]
        r1 += a[lo + i + 1]
        r2 += a[lo + i + 2]
        r3 += a[lo + i + 3]
        r4 += a[lo + i + 4]
        r5 += a[lo + i + 5]
        r6 += a[lo + i + 6]
        r7 += a[lo + i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@nb.njit(**JIT)
def _pairwise(a: np.ndarray, lo: int, n: int) -> float:
    """``a[lo:lo + n].sum()`` in numpy's pairwise order: halves (multiples of 8) down
    to blocks of at most 128, added back up as ``left + right``.

    Written with an explicit stack (numba's cache does not hold recursive functions).
    """
    seg_lo = np.empty(64, dtype=np.int64)
    seg_n = np.empty(64, dtype=np.int64)
    left = np.empty(64)  # the left half's sum, once known
    right_next = np.zeros(64, dtype=np.bool_)
    top = 0
    seg_lo[0], seg_n[0] = lo, n
    while True:
        c = seg_n[top]
        if c > _PW_BLOCK:  # descend into the left half
            n2 = c // 2
            n2 -= n2 % 8
            right_next[top] = False
            seg_lo[top + 1], seg_n[top + 1] = seg_lo[top], n2
            top += 1
            continue
        r = _block_sum(a, seg_lo[top], c)
        while True:  # climb: finish parents whose right half this was
            if top == 0:
                return r
            top -= 1
            if not right_next[top]:  # the left half is done: run the right one
                left[top] = r
                right_next[top] = True
                c = seg_n[top]
                n2 = c // 2
                n2 -= n2 % 8
                seg_lo[top + 1], seg_n[top + 1] = seg_lo[top] + n2, c - n2
                top += 1
                break
            r = left[top] + r


@nb.njit(**INLINE)
def _mat(M: np.ndarray, X: np.ndarray, out: np.ndarray) -> None:
    """``out[i] = M[i, 0] X[0] + M[i, 1] X[1] + ...``, rows of paths, in that order."""
    r, c = M.shape
    B = X.shape[1]
    for i in range(r):
        m0 = M[i, 0]
        for p in range(B):
            out[i, p] = m0 * X[0, p]
        for j in range(1, c):
            mj = M[i, j]
            for p in range(B):
                out[i, p] += mj * X[j, p]


@nb.njit(**JIT)
def _record(k, j, b, burn_in, partial, mask, ebuf, tmp, step_sum, step_sq, acc, kept_e):
    """:meth:`models.montecarlo.loop._Chunk.record` for block ``b`` of step ``k``."""
    B = ebuf.shape[1]
    keep = kept_e.shape[2]
    for s in range(2):
        for p in range(B):
            tmp[p] = ebuf[s, p] * mask[b, p] if partial else ebuf[s, p]
        step_sum[s, b, k] = _pairwise(tmp, 0, B)
        for p in range(B):
            e = ebuf[s, p]
            tmp[p] = (e * e) * mask[b, p] if partial else e * e
        step_sq[s, b, k] = _pairwise(tmp, 0, B)
        if k >= burn_in:
            for p in range(B):
                acc[s, b, p] += ebuf[s, p]
        for p in range(min(B, keep - b * B)):
            kept_e[s, j, b * B + p] = ebuf[s, p]


@nb.njit(**JIT)
def _innovation_block(k0, cnt, attack, e0, burn_in, trace_P_bar, A, G, Ln, weighted, F, S, z,
                      packets, lam, lam_e, noise, partial, mask, step_sum, step_sq, acc, kept_e):
    """Steps ``k0 .. k0 + cnt - 1`` of the innovation form, in place.

    ``S`` is ``(nb, 3, n, B)`` float32 (``x_s``, ``d_user``, ``d_eaves``); the draws
    ``(nb, steps, rows, B)``; the arrivals ``lam``, ``lam_e`` ``(nb, steps, B)`` and
    the noise mask ``(steps, nb, B)`` booleans, made 0/1 numbers as in numpy.
    With ``weighted`` the errors are ``|F d|^2`` (float32 ``F``, docs/theory.md §11.3).
    """
    nb_, _, n, B = S.shape
    one = np.float32(1.0)
    f1 = np.empty(B, dtype=np.float32)
    f2 = np.empty(B, dtype=np.float32)
    new = np.empty((3, n, B), dtype=np.float32)
    gz = np.empty((n, B), dtype=np.float32)
    tn = np.empty((n, B), dtype=np.float32)
    ev = np.empty(B, dtype=np.float32)
    ebuf = np.empty((2, B))
    tmp = np.empty(B)
    for j in range(cnt):
        k = k0 + j
        q = k - e0
        for b in range(nb_):
            if k == 0:  # d = x_s - 0 before any packet
                for s in range(3):
                    new[s] = S[b, 0]
            else:  # x_s+ = A x_s + K eps+, d+ = A d + K eps+
                _mat(G, z[b, j], gz)
                for s in range(3):
                    _mat(A, S[b, s], new[s])
                    for i in range(n):
                        for p in range(B):
                            new[s, i, p] += gz[i, p]
            for p in range(B):  # an estimate arrives: x_hat = x_s, d = 0
                f1[p] = one - np.float32(lam[b, j, p] and not noise[j, b, p])
            for i in range(n):
                for p in range(B):
                    new[1, i, p] *= f1[p]
            if k >= attack:  # the eavesdropper copies what arrives; a noise packet: x_s - n
                _mat(Ln, packets[b, q], tn)
                for p in range(B):
                    f1[p] = one - np.float32(lam_e[b, q, p])
                    f2[p] = np.float32(lam_e[b, q, p] and noise[j, b, p])
                for i in range(n):
                    for p in range(B):
                        new[2, i, p] = new[2, i, p] * f1[p] + (new[0, i, p] - tn[i, p]) * f2[p]
            S[b] = new
            for s in range(2):
                d = new[s + 1]
                if weighted:  # F d, in the order of the numpy loop's _mat
                    _mat(F, d, tn)
                    d = tn
                for p in range(B):
                    ev[p] = d[0, p] * d[0, p]
                for i in range(1, n):
                    for p in range(B):
                        ev[p] += d[i, p] * d[i, p]
                for p in range(B):
                    ebuf[s, p] = np.float64(ev[p]) + trace_P_bar
            _record(k, j, b, burn_in, partial, mask, ebuf, tmp, step_sum, step_sq, acc, kept_e)


@nb.njit(**JIT)
def _direct_block(k0, cnt, attack, e0, burn_in, stationary, A, C, L_Q, L_R, Ln, gains, weighted,
                  F, S, w, v, packets, lam, lam_e, noise, partial, mask, step_sum, step_sq, acc,
                  kept_e):
    """Steps ``k0 .. k0 + cnt - 1`` of the direct form, in place.

    ``S`` is ``(nb, 4, n, B)`` float64 (``x``, ``x_s``, both ``x_hat``); the draws
    ``(nb, steps, rows, B)`` float32; the booleans as in :func:`_innovation_block`.
    With ``weighted`` the errors are ``|F (x - x_hat)|^2`` (docs/theory.md §11.3).
    """
    nb_, _, n, B = S.shape
    m = C.shape[0]
    new = np.empty((4, n, B))
    tn = np.empty((n, B))
    tn2 = np.empty((n, B))
    tm = np.empty((m, B))
    tm2 = np.empty((m, B))
    ebuf = np.empty((2, B))
    tmp = np.empty(B)
    f1, f2, f3 = np.empty(B), np.empty(B), np.empty(B)
    for j in range(cnt):
        k = k0 + j
        q = k - e0
        for b in range(nb_):
            if k == 0:
                if not stationary:  # x_s = K_0 y_0, y_0 = C x_0 + v_0
                    _mat(C, S[b, 0], tm)
                    _mat(L_R, v[b, j], tm2)
                    tm += tm2
                    _mat(gains[j], tm, S[b, 1])
                new[0] = S[b, 0]
                new[1] = S[b, 1]
                new[2] = 0.0  # no packet yet: prior mean 0
                new[3] = 0.0
            else:
                for s in range(4):  # A x, x_pred = A x_s, A x_hat
                    _mat(A, S[b, s], new[s])
                _mat(L_Q, w[b, j], tn)  # x+ = A x + w
                new[0] += tn
                for i in range(n):
                    for p in range(B):
                        tn2[i, p] = new[0, i, p] - new[1, i, p]
                _mat(C, tn2, tm)  # y - C x_pred = C (x - x_pred) + v
                _mat(L_R, v[b, j], tm2)
                tm += tm2
                _mat(gains[j], tm, tn)  # x_s = x_pred + K (y - C x_pred)
                new[1] += tn
            for p in range(B):  # eq:estlegitimate
                f1[p] = np.float64(lam[b, j, p] and not noise[j, b, p])
                f2[p] = 1.0 - f1[p]
            for i in range(n):
                for p in range(B):
                    new[2, i, p] = new[2, i, p] * f2[p] + new[1, i, p] * f1[p]
            if k >= attack:  # eq:eveasdropperestimation
                _mat(Ln, packets[b, q], tn)
                for p in range(B):
                    f1[p] = np.float64(lam_e[b, q, p])  # f_re
                    f3[p] = np.float64(lam_e[b, q, p] and noise[j, b, p])  # f_nz
                    f2[p] = f1[p] - f3[p]  # f_est
                    f1[p] = 1.0 - f1[p]  # f_nore
                for i in range(n):
                    for p in range(B):
                        new[3, i, p] = ((new[3, i, p] * f1[p] + new[1, i, p] * f2[p])
                                        + tn[i, p] * f3[p])
            S[b] = new
            for s in range(2):
                for i in range(n):  # x - x_hat
                    for p in range(B):
                        tn2[i, p] = new[0, i, p] - new[s + 2, i, p]
                d = tn2
                if weighted:  # F (x - x_hat), in the order of the numpy loop's _mat
                    _mat(F, tn2, tn)
                    d = tn
                for p in range(B):
                    ebuf[s, p] = d[0, p] * d[0, p]
                for i in range(1, n):
                    for p in range(B):
                        ebuf[s, p] += d[i, p] * d[i, p]
            _record(k, j, b, burn_in, partial, mask, ebuf, tmp, step_sum, step_sq, acc, kept_e)


def _blocks_first(a: np.ndarray) -> np.ndarray:
    """``(steps, [rows,] nb, B)`` as a C-contiguous ``(nb, steps, [rows,] B)`` array."""
    return np.ascontiguousarray(np.moveaxis(a, -2, 0))


def run_steps(chunk: Any, blk: Any) -> None:
    """Run the steps of ``blk`` on ``chunk`` (its state, sums and kept paths), in place.

    ``chunk`` is a :class:`models.montecarlo.loop._Chunk` and ``blk`` a
    :class:`models.montecarlo.loop._StepBlock` (not imported: the loop imports this).
    """
    cfg, bl = chunk.cfg, chunk.bl
    ks = blk.ks
    cnt = len(ks)
    mask = bl.mask if bl.partial else np.ones((1, 1), dtype=bool)
    kept_e = np.zeros((2, cnt, chunk.keep))
    S = np.ascontiguousarray(np.moveaxis(chunk.S, 2, 0))  # (nb, states, n, B)
    common = (ks.start, cnt, cfg.attack_time, blk.e0, cfg.burn_in)
    sums = (bl.partial, mask, chunk.step_sum, chunk.step_sq, chunk.acc, kept_e)
    bools = (_blocks_first(blk.lam), _blocks_first(blk.lam_e), blk.noise)
    weight = (chunk.Fw is not None,  # F in the dtype of the state (unused without a weight)
              np.ascontiguousarray(chunk.A if chunk.Fw is None else chunk.Fw))
    if chunk.direct:
        gains = np.ascontiguousarray(cfg.gains[ks.start:ks.stop])
        _direct_block(*common, cfg.stationary, chunk.A, cfg.C, cfg.L_Q, cfg.L_R, chunk.L_noise,
                      gains, *weight, S, _blocks_first(blk.w), _blocks_first(blk.v),
                      _blocks_first(blk.packets), *bools, *sums)
    else:
        _innovation_block(*common, cfg.trace_P_bar, chunk.A, chunk.G, chunk.L_noise, *weight,
                          S, _blocks_first(blk.z), _blocks_first(blk.packets), *bools, *sums)
    chunk.S[...] = np.moveaxis(S, 0, 2)
    if chunk.kept is not None:
        _record_kept(chunk, blk, kept_e)


def _record_kept(chunk: Any, blk: Any, kept_e: np.ndarray) -> None:
    """The kept paths' channel, alarm and squared errors of the step block."""
    kept, keep, attack = chunk.kept, chunk.keep, chunk.cfg.attack_time
    for j, k in enumerate(blk.ks):
        kept["lam"][:, k] = blk.lam[j].reshape(-1)[:keep]
        if k >= attack:
            kept["lam_e"][:, k] = blk.lam_e[k - blk.e0].reshape(-1)[:keep]
        kept["nu"][:, k] = ~blk.active[j].reshape(-1)[:keep]
    kept["sq_err_legit"][:, blk.ks.start:blk.ks.stop] = kept_e[0].T
    kept["sq_err_eaves"][:, blk.ks.start:blk.ks.stop] = kept_e[1].T
