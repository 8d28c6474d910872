"""The inner loop of the Monte Carlo engine: one chunk of paths, all steps.

Follows the time line of :mod:`models.trajectory` (``k = 0 .. steps-1``).
Paths are grouped in fixed blocks of ``BLOCK_PATHS``; block ``b`` draws all
its normals and channel words from its own generator
``PCG64(SeedSequence(seed, spawn_key=(b,)))``, in a fixed order, and every
per-step statistic is first summed within a block.  A chunk is a run of whole
blocks, so the result does not depend on the chunk size.  Products with the
plant matrices are written as element-wise numpy operations (no BLAS), which
give the same bits for every array length.

Two forms of the plant side (SPEC section 2, fact 6):

* ``"direct"``: ``x+ = A x + w``, ``y = C x + v``, the sensor's filter
  ``x_s = x_pred + K_k (y - C x_pred)``, ``x_pred = A x_s_prev``; the errors
  ``x - x_hat`` of the user (eq:estlegitimate) and the naive eavesdropper
  (eq:eveasdropperestimation).
* ``"innovation"`` (steady filter, stationary start): ``x_s+ = A x_s + K eps+``
  with i.i.d. innovations ``eps ~ N(0, C M C' + R)``, and the differences
  ``d = x_s - x_hat``; ``E|x - x_hat|^2 = tr P_bar + E|d|^2`` because the
  sensor's error is orthogonal to everything built from its estimates.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .indicator import STEPS_PER_BLOCK, KeyedIndicator

__all__ = ["LoopConfig", "ChunkOutput", "run_chunk", "BLOCK_PATHS"]

#: Paths per generator block (fixed: changing it changes the random numbers).
BLOCK_PATHS = 1024
_DRAW = np.float32  # normals are drawn in float32 (3x faster); arithmetic is float64


@dataclass(frozen=True)
class LoopConfig:
    """Everything the loop needs, prepared once by :func:`models.montecarlo.simulate`.

    Matrices are float64; ``gains`` is ``(steps, n, m)`` (time-varying or
    repeated steady gain); square roots ``L_*`` satisfy ``L L' = cov``.
    Thresholds are 64-bit integers: a packet is lost iff the channel word is
    below the threshold (exact Bernoulli draws).
    """

    A: np.ndarray
    C: np.ndarray
    L_Q: np.ndarray
    L_R: np.ndarray
    L_noise: np.ndarray
    gains: np.ndarray
    G_innov: np.ndarray
    L_est0: np.ndarray | None
    L_err0: np.ndarray | None
    L_state0: np.ndarray
    trace_P_bar: float
    form: str
    stationary: bool
    paths: int
    steps: int
    burn_in: int
    attack_time: int
    seed: int
    t_gamma: int
    t_gamma_bar: int
    t_gamma_e: int
    indicator: KeyedIndicator
    detector: str
    detector_args: dict | None
    h: float | None
    keep_paths: int


@dataclass
class ChunkOutput:
    """Sums of one chunk: per block (rows) and per step, and per path."""

    blocks: range
    step_legit: np.ndarray
    step_legit_sq: np.ndarray
    step_eaves: np.ndarray
    step_eaves_sq: np.ndarray
    path_legit: np.ndarray
    path_eaves: np.ndarray
    detection: np.ndarray | None
    kept: dict | None


def _mat(M: np.ndarray, X: np.ndarray, out: np.ndarray, tmp: np.ndarray) -> np.ndarray:
    """``out = M @ X`` for ``X`` of shape ``(c, P)``, element-wise (bit-reproducible)."""
    np.multiply(M[:, :1], X[0], out=out)
    for j in range(1, M.shape[1]):
        np.multiply(M[:, j:j + 1], X[j], out=tmp)
        out += tmp
    return out


def _thr(t: int) -> np.uint64:
    return np.uint64(t)


class _Draws:
    """Draw arrays of shape ``prefix + (P,)`` block by block, one generator per block."""

    def __init__(self, cfg: LoopConfig, blocks: range) -> None:
        self.gens, self.slices = [], []
        off = 0
        for b in blocks:
            bs = min(BLOCK_PATHS, cfg.paths - b * BLOCK_PATHS)
            seq = np.random.SeedSequence(cfg.seed, spawn_key=(b,))
            self.gens.append(np.random.Generator(np.random.PCG64(seq)))
            self.slices.append(slice(off, off + bs))
            off += bs
        self.P = off
        self.starts = np.array([s.start for s in self.slices])

    def normals(self, prefix: tuple[int, ...]) -> np.ndarray:
        out = np.empty(prefix + (self.P,), dtype=_DRAW)
        for g, s in zip(self.gens, self.slices, strict=True):
            out[..., s] = g.standard_normal(prefix + (s.stop - s.start,), dtype=_DRAW)
        return out

    def raw(self, count: int) -> np.ndarray:
        out = np.empty((count, self.P), dtype=np.uint64)
        for g, s in zip(self.gens, self.slices, strict=True):
            out[:, s] = g.bit_generator.random_raw((count, s.stop - s.start))
        return out

    def block_sums(self, v: np.ndarray) -> np.ndarray:
        return np.add.reduceat(v, self.starts)


def run_chunk(cfg: LoopConfig, blocks: range,
              progress: Callable[[int], None] | None = None) -> ChunkOutput:
    """Simulate the paths of ``blocks`` over all steps and return their sums."""
    dr = _Draws(cfg, blocks)
    P, n, steps, attack = dr.P, cfg.A.shape[0], cfg.steps, cfg.attack_time
    first = blocks.start * BLOCK_PATHS
    gpaths = np.arange(first, first + P)
    nb = len(blocks)
    out = ChunkOutput(blocks, *(np.zeros((nb, steps)) for _ in range(4)),
                      np.zeros(P), np.zeros(P), None, None)
    keep = max(0, min(cfg.keep_paths - first, P))
    kept = None
    if keep:
        kept = {k: np.zeros((keep, steps), dtype=np.int8) for k in ("lam", "lam_e", "nu")}
        kept.update({k: np.zeros((keep, steps)) for k in ("sq_err_legit", "sq_err_eaves")})
    shiryaev = cfg.detector == "shiryaev"
    if shiryaev:
        from .detector import ShiryaevRecursion
        rec = ShiryaevRecursion(**cfg.detector_args, paths=P)
        alarmed = np.zeros(P, dtype=bool)
        tau = np.full(P, -1, dtype=np.int64)
    A, C, direct = cfg.A, cfg.C, cfg.form == "direct"
    m = C.shape[0]
    tmp, tmp2 = np.empty((n, P)), np.empty((n, P))
    gz, pred_l, pred_e = np.empty((n, P)), np.empty((n, P)), np.empty((n, P))
    # --- k = 0: initial state and sensor estimate (time-line convention) ---
    if cfg.stationary:  # sensor error ~ N(0, P_bar) independent of estimate ~ N(0, P_OP - P_bar)
        z0 = dr.normals((2, n))
        xs = _mat(cfg.L_est0, z0[0], np.empty((n, P)), tmp)
        x = xs + _mat(cfg.L_err0, z0[1], np.empty((n, P)), tmp) if direct else None
    else:
        z0 = dr.normals((1, n))
        x = _mat(cfg.L_state0, z0[0], np.empty((n, P)), tmp)
        xs = np.zeros((n, P))
    dl, de = np.zeros((n, P)), np.zeros((n, P))  # innovation: x_s - x_hat; direct: x_hat
    ym, inn = np.empty((m, P)), np.empty((m, P))
    for s0 in range(0, steps, STEPS_PER_BLOCK):
        cnt = min(STEPS_PER_BLOCK, steps - s0)
        ks = np.arange(s0, s0 + cnt)
        thr = np.where(ks < attack, _thr(cfg.t_gamma), _thr(cfg.t_gamma_bar))[:, None]
        lam = dr.raw(cnt) >= thr  # user receives (lambda_k = 1), eq:legitchannel
        e0 = min(max(attack, s0), s0 + cnt)  # eavesdropper listens from attack_time
        lam_e = dr.raw(s0 + cnt - e0) >= _thr(cfg.t_gamma_e)  # eq:eavesdropperchannel
        if direct:
            w, v = dr.normals((cnt, n)), dr.normals((cnt, m))
        else:
            z = dr.normals((cnt, m))
        nz_draw = dr.normals((s0 + cnt - e0, n))
        # --- alarm nu_k: active[j] is True where the encoding is on (nu_k = 0) ---
        if shiryaev:
            active = np.empty((cnt, P), dtype=bool)
            for j, k in enumerate(ks):
                active[j] = alarmed  # encoding from tau + 1
                if k >= 1:
                    new = (rec.step(lam[j]) <= cfg.h) & ~alarmed
                    tau[new] = k
                    alarmed |= new
            rows = np.flatnonzero(active.any(axis=0))
            noise = np.zeros((cnt, P), dtype=bool)
            if rows.size:
                noise[:, rows] = cfg.indicator.noise_mask(gpaths[rows], s0, cnt).T
            noise &= active
        else:
            a0 = min(max(attack, s0), s0 + cnt)
            active = np.broadcast_to((ks >= attack)[:, None], (cnt, P))
            noise = np.zeros((cnt, P), dtype=bool)
            if a0 < s0 + cnt:
                noise[a0 - s0:] = cfg.indicator.noise_mask(gpaths, a0, s0 + cnt - a0).T
        got = lam & ~noise  # user gets the estimate, eq:estlegitimate
        for j, k in enumerate(ks):
            if direct:
                K = cfg.gains[k]
                if k == 0:
                    if cfg.stationary:
                        pass  # x and x_s drawn jointly above
                    else:
                        _mat(C, x, ym, np.empty((m, P)))
                        ym += _mat(cfg.L_R, v[j], inn, np.empty((m, P)))  # y_0 = C x_0 + v_0
                        _mat(K, ym, xs, tmp)  # x_s = K y_0 (prior mean 0)
                    pred_l.fill(0.0)  # no packet at k = 0: prior mean 0
                    pred_e.fill(0.0)
                else:
                    x_new = _mat(A, x, tmp2, tmp)
                    x_new += _mat(cfg.L_Q, w[j], gz, tmp)  # x+ = A x + w
                    x, tmp2 = x_new, x
                    xp = _mat(A, xs, gz, tmp)  # x_pred = A x_s
                    _mat(C, x, ym, np.empty((m, P)))
                    ym += _mat(cfg.L_R, v[j], inn, np.empty((m, P)))  # y = C x + v
                    ym -= _mat(C, xp, inn, np.empty((m, P)))  # y - C x_pred
                    xs = xp + _mat(K, ym, tmp, pred_l)  # x_s = x_pred + K (y - C x_pred)
                    _mat(A, dl, pred_l, tmp)  # user predicts A x_hat
                    _mat(A, de, pred_e, tmp)  # eavesdropper predicts
                g = got[j]
                dl = np.where(g, xs, pred_l)  # eq:estlegitimate
                if k >= attack:
                    re = lam_e[k - e0]
                    nzk = re & noise[j]
                    de = np.where(re, xs, pred_e)  # copies whatever arrives
                    if nzk.any():
                        packet = _mat(cfg.L_noise, nz_draw[k - e0], tmp, np.empty((n, P)))
                        de = np.where(nzk, packet, de)  # eq:eveasdropperestimation
                else:
                    de = pred_e.copy()  # nothing received before attack_time
                err_l, err_e = x - dl, x - de
                sl = np.add.reduce(err_l * err_l, axis=0)
                se = np.add.reduce(err_e * err_e, axis=0)
            else:
                if k == 0:
                    np.copyto(pred_l, xs)  # d = x_s - 0 without a packet
                    np.copyto(pred_e, xs)
                else:
                    _mat(cfg.G_innov, z[j], gz, tmp)  # K eps
                    xs = _mat(A, xs, tmp2, tmp) + gz  # x_s+ = A x_s + K eps+
                    _mat(A, dl, pred_l, tmp)
                    pred_l += gz  # d+ = A d + K eps+ when no estimate
                    _mat(A, de, pred_e, tmp)
                    pred_e += gz
                dl = pred_l * ~got[j]  # d = 0 when the estimate arrives
                if k >= attack:
                    re = lam_e[k - e0]
                    nzk = re & noise[j]
                    de = pred_e * ~re
                    if nzk.any():
                        packet = xs - _mat(cfg.L_noise, nz_draw[k - e0], tmp, np.empty((n, P)))
                        de += packet * nzk  # x_s - n_k after accepting noise
                else:
                    de = pred_e.copy()
                sl = np.add.reduce(dl * dl, axis=0) + cfg.trace_P_bar  # fact 6
                se = np.add.reduce(de * de, axis=0) + cfg.trace_P_bar
            out.step_legit[:, k] = dr.block_sums(sl)
            out.step_legit_sq[:, k] = dr.block_sums(sl * sl)
            out.step_eaves[:, k] = dr.block_sums(se)
            out.step_eaves_sq[:, k] = dr.block_sums(se * se)
            if k >= cfg.burn_in:
                out.path_legit += sl
                out.path_eaves += se
            if kept is not None:
                kept["lam"][:, k] = lam[j, :keep]
                kept["lam_e"][:, k] = lam_e[k - e0, :keep] if k >= attack else 0
                kept["nu"][:, k] = ~active[j, :keep]
                kept["sq_err_legit"][:, k] = sl[:keep]
                kept["sq_err_eaves"][:, k] = se[:keep]
        if progress is not None:
            progress(P * cnt)
    if shiryaev:
        out.detection = tau
    out.kept = kept
    return out
