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

Weighted errors (``W``, docs/theory.md §11.3) are left to the numpy loop (its
``einsum`` may fuse multiply-adds).  The kernels are compiled once per machine
(``cache=True``); see :func:`models.montecarlo.engine.simulate` (``loop``) for
when they are used.  tests/models/test_compiled_loop.py checks the bits
against the numpy loop.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numba as nb
import numpy as np

if TYPE_CHECKING:
    from eavesguard.models.montecarlo.loop import _Chunk, _StepBlock

__all__ = ["run_steps", "supports"]

_JIT = {"cache": True, "nogil": True, "error_model": "numpy"}
_PW_BLOCK = 128  # numpy's PW_BLOCKSIZE


@nb.njit(**_JIT)
def _pairwise(a: np.ndarray, lo: int, n: int) -> float:
    """``a[lo:lo + n].sum()`` in numpy's pairwise order (8 accumulators below 128)."""
    if n < 8:
        res = 0.0
        for i in range(lo, lo + n):
            res += a[i]
        return res
    if n <= _PW_BLOCK:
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
    n2 = n // 2
    n2 -= n2 % 8
    return _pairwise(a, lo, n2) + _pairwise(a, lo + n2, n - n2)


@nb.njit(**_JIT)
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


@nb.njit(**_JIT)
def _innovation_block(k0, cnt, attack, e0, burn_in, trace_P_bar, A, G, Ln, S, z, packets,
                      f_nogot, f_nore, f_nz, partial, mask, step_sum, step_sq, acc, kept_e):
    """Steps ``k0 .. k0 + cnt - 1`` of the innovation form (float32 state ``S``, in place)."""
    _, n, nb_, B = S.shape
    m = z.shape[1]
    new = np.empty((3, n), dtype=np.float32)
    gz = np.empty(n, dtype=np.float32)
    ebuf = np.empty((2, B))
    tmp = np.empty(B)
    for j in range(cnt):
        k = k0 + j
        q = k - e0
        for b in range(nb_):
            for p in range(B):
                if k == 0:
                    for s in range(3):
                        for i in range(n):
                            new[s, i] = S[0, i, b, p]
                else:
                    for i in range(n):
                        t = G[i, 0] * z[j, 0, b, p]
                        for c in range(1, m):
                            t += G[i, c] * z[j, c, b, p]
                        gz[i] = t
                    for s in range(3):
                        for i in range(n):
                            t = A[i, 0] * S[s, 0, b, p]
                            for c in range(1, n):
                                t += A[i, c] * S[s, c, b, p]
                            new[s, i] = t + gz[i]
                f = f_nogot[j, b, p]
                for i in range(n):
                    new[1, i] = new[1, i] * f
                if k >= attack:
                    fr, fz = f_nore[q, b, p], f_nz[q, b, p]
                    for i in range(n):
                        t = Ln[i, 0] * packets[q, 0, b, p]
                        for c in range(1, n):
                            t += Ln[i, c] * packets[q, c, b, p]
                        new[2, i] = new[2, i] * fr + (new[0, i] - t) * fz
                for s in range(3):
                    for i in range(n):
                        S[s, i, b, p] = new[s, i]
                for s in range(2):
                    v = new[s + 1, 0] * new[s + 1, 0]
                    for i in range(1, n):
                        v += new[s + 1, i] * new[s + 1, i]
                    ebuf[s, p] = np.float64(v) + trace_P_bar
            _record(k, j, b, burn_in, partial, mask, ebuf, tmp, step_sum, step_sq, acc, kept_e)


@nb.njit(**_JIT)
def _direct_block(k0, cnt, attack, e0, burn_in, stationary, A, C, L_Q, L_R, Ln, gains, S, w,
                  v, packets, f_got, f_nogot, f_nore, f_nz, f_est, partial, mask, step_sum,
                  step_sq, acc, kept_e):
    """Steps ``k0 .. k0 + cnt - 1`` of the direct form (float64 state ``S``, in place)."""
    _, n, nb_, B = S.shape
    m = C.shape[0]
    new = np.empty((4, n))
    tn = np.empty(n)
    tm = np.empty(m)
    ebuf = np.empty((2, B))
    tmp = np.empty(B)
    for j in range(cnt):
        k = k0 + j
        q = k - e0
        for b in range(nb_):
            for p in range(B):
                if k == 0:
                    if not stationary:  # x_s = K_0 (C x_0 + v_0)
                        for i in range(m):
                            t = C[i, 0] * S[0, 0, b, p]
                            for c in range(1, n):
                                t += C[i, c] * S[0, c, b, p]
                            u = L_R[i, 0] * v[j, 0, b, p]
                            for c in range(1, m):
                                u += L_R[i, c] * v[j, c, b, p]
                            tm[i] = t + u
                        for i in range(n):
                            t = gains[j, i, 0] * tm[0]
                            for c in range(1, m):
                                t += gains[j, i, c] * tm[c]
                            S[1, i, b, p] = t
                    for i in range(n):
                        new[0, i], new[1, i] = S[0, i, b, p], S[1, i, b, p]
                        new[2, i] = 0.0
                        new[3, i] = 0.0
                else:
                    for s in range(4):
                        for i in range(n):
                            t = A[i, 0] * S[s, 0, b, p]
                            for c in range(1, n):
                                t += A[i, c] * S[s, c, b, p]
                            new[s, i] = t
                    for i in range(n):
                        t = L_Q[i, 0] * w[j, 0, b, p]
                        for c in range(1, n):
                            t += L_Q[i, c] * w[j, c, b, p]
                        new[0, i] = new[0, i] + t
                    for i in range(n):
                        tn[i] = new[0, i] - new[1, i]
                    for i in range(m):
                        t = C[i, 0] * tn[0]
                        for c in range(1, n):
                            t += C[i, c] * tn[c]
                        u = L_R[i, 0] * v[j, 0, b, p]
                        for c in range(1, m):
                            u += L_R[i, c] * v[j, c, b, p]
                        tm[i] = t + u
                    for i in range(n):
                        t = gains[j, i, 0] * tm[0]
                        for c in range(1, m):
                            t += gains[j, i, c] * tm[c]
                        new[1, i] = new[1, i] + t
                fg, fn = f_got[j, b, p], f_nogot[j, b, p]
                for i in range(n):
                    new[2, i] = new[2, i] * fn + new[1, i] * fg
                if k >= attack:
                    fr, fz, fe = f_nore[q, b, p], f_nz[q, b, p], f_est[q, b, p]
                    for i in range(n):
                        t = Ln[i, 0] * packets[q, 0, b, p]
                        for c in range(1, n):
                            t += Ln[i, c] * packets[q, c, b, p]
                        new[3, i] = (new[3, i] * fr + new[1, i] * fe) + t * fz
                for s in range(4):
                    for i in range(n):
                        S[s, i, b, p] = new[s, i]
                for s in range(2):
                    d = new[0, 0] - new[s + 2, 0]
                    x = d * d
                    for i in range(1, n):
                        d = new[0, i] - new[s + 2, i]
                        x += d * d
                    ebuf[s, p] = x + 0.0
            _record(k, j, b, burn_in, partial, mask, ebuf, tmp, step_sum, step_sq, acc, kept_e)


def supports(cfg) -> bool:
    """Whether the kernels cover this loop configuration (weighted errors do not)."""
    return cfg.W_factor is None


def run_steps(chunk: _Chunk, blk: _StepBlock) -> None:
    """Run the steps of ``blk`` on ``chunk`` (its state, sums and kept paths), in place."""
    cfg, bl = chunk.cfg, chunk.bl
    ks = blk.ks
    cnt = len(ks)
    mask = bl.mask if bl.partial else np.ones((1, 1), dtype=bool)
    kept_e = np.zeros((2, cnt, chunk.keep))
    common = (ks.start, cnt, cfg.attack_time, blk.e0, cfg.burn_in)
    sums = (bl.partial, mask, chunk.step_sum, chunk.step_sq, chunk.acc, kept_e)
    if chunk.direct:
        gains = np.ascontiguousarray(cfg.gains[ks.start:ks.stop])
        _direct_block(*common, cfg.stationary, chunk.A, cfg.C, cfg.L_Q, cfg.L_R, chunk.L_noise,
                      gains, chunk.S, blk.w, blk.v, blk.packets, blk.f_got, blk.f_nogot,
                      blk.f_nore, blk.f_nz, blk.f_est, *sums)
    else:
        _innovation_block(*common, cfg.trace_P_bar, chunk.A, chunk.G, chunk.L_noise, chunk.S,
                          blk.z, blk.packets, blk.f_nogot, blk.f_nore, blk.f_nz, *sums)
    if chunk.kept is not None:
        _record_kept(chunk, blk, kept_e)


def _record_kept(chunk: _Chunk, blk: _StepBlock, kept_e: np.ndarray) -> None:
    """The kept paths' channel, alarm and squared errors of the step block."""
    kept, keep, attack = chunk.kept, chunk.keep, chunk.cfg.attack_time
    for j, k in enumerate(blk.ks):
        kept["lam"][:, k] = blk.lam[j].reshape(-1)[:keep]
        if k >= attack:
            kept["lam_e"][:, k] = blk.lam_e[k - blk.e0].reshape(-1)[:keep]
        kept["nu"][:, k] = ~blk.active[j].reshape(-1)[:keep]
    kept["sq_err_legit"][:, blk.ks.start:blk.ks.stop] = kept_e[0].T
    kept["sq_err_eaves"][:, blk.ks.start:blk.ks.stop] = kept_e[1].T
