"""The inner loop of the Monte Carlo engine: one chunk of paths, all steps.

Follows the time line of :mod:`models.trajectory` (``k = 0 .. steps-1``).
Paths are grouped in fixed blocks of ``BLOCK_PATHS``; block ``b`` draws all
its normals and channel words from its own generator
``PCG64(SeedSequence(seed, spawn_key=(b,)))``, in a fixed order, and every
per-step statistic is first summed within a block.  A chunk is a run of whole
blocks, so the result does not depend on the chunk size.  Products with the
plant matrices are written as element-wise numpy operations (no BLAS), which
give the same bits for every array length.

Two forms of the plant side (docs/theory.md §2, fact 6):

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

from .errors import SpecError
from .indicator import STEPS_PER_BLOCK, KeyedIndicator

__all__ = ["LoopConfig", "ChunkOutput", "run_chunk", "BLOCK_PATHS", "run_memory_bytes",
           "check_run_size", "MAX_STEPS", "MAX_PATH_STEPS", "MAX_MEMORY_BYTES"]

#: Paths per generator block (fixed: changing it changes the random numbers).
BLOCK_PATHS = 1024
_DRAW = np.float32  # normals are drawn in float32
_INNOVATION_DTYPE = np.float32  # state of the innovation form (see run_chunk)
#: Longest path: the per-step statistics take memory and time in proportion to ``steps``.
MAX_STEPS = 10**8
#: Most work per run, simulated path-steps (whole blocks of paths x steps; about 20 hours
#: at 1.4e7 path-steps/s).
MAX_PATH_STEPS = 10**12
#: Most memory a run may need (:func:`run_memory_bytes`).
MAX_MEMORY_BYTES = 4 * 2**30


def run_memory_bytes(*, paths: int, steps: int, n: int, m: int, blocks_per_chunk: int,
                     concurrent: int = 1, keep_paths: int = 0, shiryaev: bool = False,
                     time_varying: bool = False) -> dict[str, int]:
    """Bytes a run needs, by part (an upper estimate of the arrays of this module).

    * per path (O(paths)): the per-path averages of both estimators in the
      chunks' outputs, their concatenation, the division by the averaging
      length and the variance (7 float64), and the alarm times for Shiryaev;
    * per step (O(blocks x steps)): four per-block sums in the chunks' outputs
      and again in their concatenation (8 float64 per block and step), a few
      (steps,) results, and the time-varying gains;
    * per chunk (O(chunk x n)): the state stack, temporaries and one block of
      ``STEPS_PER_BLOCK`` steps of draws and masks, for each chunk running at once;
    * kept paths (O(keep_paths x steps)).
    """
    n_blocks = -(-paths // BLOCK_PATHS)
    chunk = blocks_per_chunk * BLOCK_PATHS
    draws = STEPS_PER_BLOCK * ((3 * n + m) * 4 + 8 * 8)  # float32 normals, bool + float masks
    return {
        "per path": paths * (56 + (24 if shiryaev else 0)),
        "per step": steps * (64 * n_blocks + 12 * 8 + (8 * n * m if time_varying else 0)),
        "per chunk": concurrent * chunk * (draws + 8 * (16 * n + 2 * m + 12)),
        "kept paths": keep_paths * steps * 64 + (16 * n * n * steps if keep_paths else 0),
    }


def check_run_size(*, paths: int, steps: int, extra_bytes: int = 0, **memory_args) -> int:
    """Refuse runs beyond :data:`MAX_STEPS`, :data:`MAX_PATH_STEPS` or :data:`MAX_MEMORY_BYTES`.

    ``memory_args`` go to :func:`run_memory_bytes`; ``extra_bytes`` is memory
    the caller needs besides (e.g. an analytic trajectory over the steps).

    Returns
    -------
    int
        The estimated bytes.

    Raises
    ------
    SpecError
        Naming the field, the limit and the fix.
    """
    if steps > MAX_STEPS:
        raise SpecError(f"steps = {steps:,} is above the limit of {MAX_STEPS:,} steps per path "
                        "(the per-step statistics take memory and time in proportion to steps); "
                        "lower steps (--steps or simulation.steps): the steady-state averages "
                        "settle within a few hundred steps")
    simulated = -(-paths // BLOCK_PATHS) * BLOCK_PATHS  # whole blocks (padded)
    work = simulated * steps
    if work > MAX_PATH_STEPS:
        blocks = "" if simulated == paths else f" (paths {paths:,} run as {simulated:,}, " \
            f"whole blocks of {BLOCK_PATHS})"
        raise SpecError(f"paths x steps = {simulated:,} x {steps:,} = {work:.3g} path-steps"
                        f"{blocks} is above the limit of {MAX_PATH_STEPS:.0e} per run (about 20 "
                        "hours at 1.4e7 path-steps/s); lower paths or steps (--paths, --steps or "
                        "simulation.paths, simulation.steps)")
    parts = run_memory_bytes(paths=paths, steps=steps, **memory_args)
    if extra_bytes:
        parts["the caller's reserve"] = extra_bytes
    total = sum(parts.values())
    if total > MAX_MEMORY_BYTES:
        big = max(parts, key=parts.get)
        raise SpecError(f"the run needs about {total / 2**30:.3g} GiB of memory (most of it "
                        f"{big}: {parts[big] / 2**30:.3g} GiB), above the limit of "
                        f"{MAX_MEMORY_BYTES / 2**30:g} GiB; lower paths (--paths or "
                        "simulation.paths) or steps (--steps or simulation.steps), or split the "
                        "run into several seeds")
    return total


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
    """``out[..., i, :, :] = sum_j M[i, j] X[..., j, :, :]``, element-wise (bit-reproducible).

    ``X`` has shape ``(..., c, nb, B)``; ``out`` and ``tmp`` ``(..., r, nb, B)``.
    """
    r, c = M.shape
    col = M.reshape(r, c, 1, 1)
    np.multiply(col[:, 0], X[..., 0:1, :, :], out=out)
    for j in range(1, c):
        np.multiply(col[:, j], X[..., j:j + 1, :, :], out=tmp)
        out += tmp
    return out


class _Blocks:
    """The generator blocks of one chunk; arrays are laid out ``(..., nb, B)``.

    Every block holds ``B = BLOCK_PATHS`` paths (the last block of the run is
    padded; the padding is simulated and left out of every statistic), and
    draws its numbers from its own generator, in a fixed order.
    """

    def __init__(self, cfg: LoopConfig, blocks: range) -> None:
        B = BLOCK_PATHS
        self.gens = [np.random.Generator(np.random.PCG64(
            np.random.SeedSequence(cfg.seed, spawn_key=(b,)))) for b in blocks]
        self.nb = len(blocks)
        valid = np.clip(cfg.paths - np.arange(blocks.start, blocks.stop) * B, 0, B)
        self.partial = bool(valid[-1] < B)
        self.mask = (np.arange(B)[None, :] < valid[:, None]) if self.partial else None
        self.valid = int(valid.sum())

    def normals(self, prefix: tuple[int, ...]) -> np.ndarray:
        """Standard normals of shape ``prefix + (nb, B)`` (a view; drawn block by block).

        Box-Muller on 32-bit uniforms from the block's generator, in float32:
        ``r = sqrt(-2 log u1)``, ``(r cos 2 pi u2, r sin 2 pi u2)`` with
        ``u1 in (0, 1]``, so tails reach 6.7 standard deviations.  About twice
        as fast as numpy's float32 ziggurat here (benchmarks/montecarlo.md).
        """
        arr = np.empty((self.nb,) + prefix + (BLOCK_PATHS,), dtype=_DRAW)
        half = arr[0].size // 2
        for b, g in enumerate(self.gens):
            u = g.bit_generator.random_raw(half).view(np.uint32)
            u1 = u[0::2].astype(_DRAW)
            u1 += _DRAW(0.5)
            u1 *= _DRAW(2.0**-32)  # (0, 1]
            theta = u[1::2].astype(_DRAW)
            theta *= _DRAW(2.0 * np.pi * 2.0**-32)
            np.log(u1, out=u1)
            u1 *= _DRAW(-2.0)
            np.sqrt(u1, out=u1)  # r
            flat = arr[b].reshape(-1)
            np.cos(theta, out=flat[:half])  # cos and sin into place: no temporaries
            flat[:half] *= u1
            np.sin(theta, out=theta)
            np.multiply(u1, theta, out=flat[half:])
        return np.moveaxis(arr, 0, -2)

    def received(self, thresholds: np.ndarray) -> np.ndarray:
        """Packet arrivals ``(count, nb, B)``: 64-bit word ``>=`` the step's loss threshold.

        ``P(word < t) = t / 2^64``: an exact Bernoulli draw of the dropout.
        """
        count = thresholds.size
        arr = np.empty((self.nb, count, BLOCK_PATHS), dtype=bool)
        for b, g in enumerate(self.gens):
            np.greater_equal(g.bit_generator.random_raw((count, BLOCK_PATHS)),
                             thresholds[:, None], out=arr[b])
        return np.moveaxis(arr, 0, 1)

    def sums(self, v: np.ndarray) -> np.ndarray:
        """Sums over each block's valid paths: ``(..., nb, B) -> (..., nb)``."""
        if self.partial:
            v = v * self.mask
        return v.sum(axis=-1)


def _alarm(cfg, rec, alarmed, tau, lam, ks):
    """Shiryaev alarm over one step block; ``active[j]``: encoding on at step ``ks[j]``."""
    active = np.empty(lam.shape, dtype=bool)
    for j, k in enumerate(ks):
        active[j] = alarmed  # nu_k = 0 from tau + 1
        if k >= 1:
            new = (rec.step(lam[j].reshape(-1)) <= cfg.h).reshape(alarmed.shape) & ~alarmed
            tau[new] = k
            alarmed |= new
    return active


def run_chunk(cfg: LoopConfig, blocks: range,
              progress: Callable[[int], None] | None = None) -> ChunkOutput:
    """Simulate the paths of ``blocks`` over all steps and return their sums."""
    bl = _Blocks(cfg, blocks)
    nb, B = bl.nb, BLOCK_PATHS
    n, m, steps, attack = cfg.A.shape[0], cfg.C.shape[0], cfg.steps, cfg.attack_time
    first = blocks.start * B
    gpaths = np.arange(first, first + nb * B)
    direct = cfg.form == "direct"
    step_sum = np.zeros((2, nb, steps))  # user, eavesdropper
    step_sq = np.zeros((2, nb, steps))
    acc = np.zeros((2, nb, B))  # per-path sums over k >= burn_in
    keep = max(0, min(cfg.keep_paths - first, bl.valid))
    kept = None
    if keep:
        kept = {k: np.zeros((keep, steps), dtype=np.int8) for k in ("lam", "lam_e", "nu")}
        kept.update({k: np.zeros((keep, steps)) for k in ("sq_err_legit", "sq_err_eaves")})
    shiryaev = cfg.detector == "shiryaev"
    if shiryaev:
        from .detector import ShiryaevRecursion
        rec = ShiryaevRecursion(**cfg.detector_args, paths=nb * B)
        alarmed = np.zeros((nb, B), dtype=bool)
        tau = np.full((nb, B), -1, dtype=np.int64)
    # State stack: innovation (x_s, d_user, d_eaves) with d = x_s - x_hat;
    # direct (x, x_s, x_hat_user, x_hat_eaves).
    # The innovation form runs its state in float32 (half the memory traffic;
    # relative rounding 1e-7, far below the Monte Carlo error); direct: float64.
    dt = np.float64 if direct else _INNOVATION_DTYPE
    A, G, L_noise = (np.asarray(M, dtype=dt) for M in (cfg.A, cfg.G_innov, cfg.L_noise))
    S = np.zeros((4 if direct else 3, n, nb, B), dtype=dt)
    Sp, T = np.empty_like(S), np.empty_like(S)
    tn, tn2 = np.empty((n, nb, B), dtype=dt), np.empty((n, nb, B), dtype=dt)
    tm, tm2 = np.empty((m, nb, B)), np.empty((m, nb, B))
    sq = np.empty((2, n, nb, B), dtype=dt)
    e, e_dt = np.empty((2, nb, B)), np.empty((2, nb, B), dtype=dt)
    # --- k = 0 draws: stationary start (sensor error ~ N(0, P_bar) independent of
    # the estimate ~ N(0, P_OP - P_bar)), or x_0 ~ N(0, Sigma0) ---
    if cfg.stationary:
        z0 = bl.normals((2, n))
        _mat(cfg.L_est0.astype(dt), z0[0], S[1] if direct else S[0], tn)
        if direct:
            S[0] = S[1] + _mat(cfg.L_err0, z0[1], tn2, tn)
    else:
        z0 = bl.normals((1, n))
        _mat(cfg.L_state0, z0[0], S[0], tn)
    for s0 in range(0, steps, STEPS_PER_BLOCK):
        cnt = min(STEPS_PER_BLOCK, steps - s0)
        ks = range(s0, s0 + cnt)
        ka = np.arange(s0, s0 + cnt)
        thr = np.where(ka < attack, np.uint64(cfg.t_gamma), np.uint64(cfg.t_gamma_bar))
        lam = bl.received(thr)  # user receives, eq:legitchannel
        e0 = min(max(attack, s0), s0 + cnt)  # the eavesdropper listens from attack_time
        lam_e = bl.received(np.full(s0 + cnt - e0, cfg.t_gamma_e, dtype=np.uint64))
        if direct:
            w, v = bl.normals((cnt, n)), bl.normals((cnt, m))
        else:
            z = bl.normals((cnt, m))
        packets = bl.normals((s0 + cnt - e0, n))
        # --- alarm and indicator: noise[j] where (nu_k, u_k) = (0, 0), eq:scheme ---
        noise = np.zeros((cnt, nb, B), dtype=bool)
        if shiryaev:
            active = _alarm(cfg, rec, alarmed, tau, lam, ks)
            rows = np.flatnonzero(active.any(axis=0))
            if rows.size:
                flat = noise.reshape(cnt, -1)
                flat[:, rows] = cfg.indicator.noise_mask(gpaths[rows], s0, cnt).T
            noise &= active
        else:
            active = np.broadcast_to((ka >= attack)[:, None, None], (cnt, nb, B))
            a0 = min(max(attack, s0), s0 + cnt)
            if a0 < s0 + cnt:
                noise[a0 - s0:] = cfg.indicator.noise_mask(gpaths, a0, s0 + cnt - a0).T.reshape(
                    s0 + cnt - a0, nb, B)
        got = lam & ~noise  # the user gets the estimate, eq:estlegitimate
        # 0/1 masks as numbers: multiplying is far faster than np.copyto(..., where=)
        f_got = got.astype(dt)
        f_nogot = 1 - f_got
        f_re = lam_e.astype(dt)
        f_nore = 1 - f_re
        f_nz = (lam_e & noise[e0 - s0:]).astype(dt)
        f_est = f_re - f_nz
        for j, k in enumerate(ks):
            if direct:
                if k == 0:
                    if not cfg.stationary:  # x_s = K_0 y_0 with y_0 = C x_0 + v_0
                        _mat(cfg.C, S[0], tm, tm2)
                        tm += _mat(cfg.L_R, v[j], tm2, np.empty_like(tm))
                        _mat(cfg.gains[0], tm, S[1], tn)
                    Sp[:] = S
                    Sp[2:] = 0.0  # no packet yet: prior mean 0
                else:
                    _mat(A, S, Sp, T)  # A x, x_pred = A x_s, A x_hat (both estimators)
                    Sp[0] += _mat(cfg.L_Q, w[j], tn, tn2)  # x+ = A x + w
                    _mat(cfg.C, Sp[0] - Sp[1], tm, tm2)  # y - C x_pred = C (x - x_pred) + v
                    tm += _mat(cfg.L_R, v[j], tm2, np.empty_like(tm))
                    Sp[1] += _mat(cfg.gains[k], tm, tn, tn2)  # x_s = x_pred + K (y - C x_pred)
                Sp[2] *= f_nogot[j]  # eq:estlegitimate: x_s if the estimate arrives, else A x_hat
                Sp[2] += np.multiply(Sp[1], f_got[j], out=tn)
                if k >= attack:  # eq:eveasdropperestimation: copy what arrives, else predict
                    i = k - e0
                    Sp[3] *= f_nore[i]
                    Sp[3] += np.multiply(Sp[1], f_est[i], out=tn)
                    packet = _mat(L_noise, packets[i], tn, tn2)  # n_k ~ N(0, Sigma_n)
                    Sp[3] += np.multiply(packet, f_nz[i], out=tn2)
                S, Sp = Sp, S
                np.subtract(S[0], S[2:4], out=sq)  # x - x_hat
                np.square(sq, out=sq)
            else:
                if k == 0:
                    Sp[:] = S[0]  # d = x_s - 0 before any packet
                else:
                    gz = _mat(G, z[j], tn, tn2)  # K eps, eps ~ N(0, C M C' + R)
                    _mat(A, S, Sp, T)
                    Sp += gz  # x_s+ = A x_s + K eps+,  d+ = A d + K eps+ (fact 6)
                Sp[1] *= f_nogot[j]  # an estimate: x_hat = x_s, d = 0
                if k >= attack:
                    i = k - e0
                    Sp[2] *= f_nore[i]  # the eavesdropper copies what arrives
                    # it copied a noise packet: d = x_s - n_k
                    packet = np.subtract(Sp[0], _mat(L_noise, packets[i], tn, tn2), out=tn2)
                    Sp[2] += np.multiply(packet, f_nz[i], out=tn2)
                S, Sp = Sp, S
                np.square(S[1:3], out=sq)
            np.add.reduce(sq, axis=1, out=e_dt)  # |x - x_hat|^2, or |d|^2
            # E|x - x_hat|^2 = tr P_bar + E|d|^2 in the innovation form (fact 6)
            np.add(e_dt, 0.0 if direct else cfg.trace_P_bar, out=e, dtype=np.float64)
            step_sum[:, :, k] = bl.sums(e)
            step_sq[:, :, k] = bl.sums(np.square(e))
            if k >= cfg.burn_in:
                acc += e
            if kept is not None:
                kept["lam"][:, k] = lam[j].reshape(-1)[:keep]
                if k >= attack:
                    kept["lam_e"][:, k] = lam_e[k - e0].reshape(-1)[:keep]
                kept["nu"][:, k] = ~active[j].reshape(-1)[:keep]
                kept["sq_err_legit"][:, k] = e[0].reshape(-1)[:keep]
                kept["sq_err_eaves"][:, k] = e[1].reshape(-1)[:keep]
        if progress is not None:
            progress(bl.valid * cnt)
    V = bl.valid
    return ChunkOutput(blocks, step_sum[0], step_sq[0], step_sum[1], step_sq[1],
                       acc[0].reshape(-1)[:V].copy(), acc[1].reshape(-1)[:V].copy(),
                       tau.reshape(-1)[:V].copy() if shiryaev else None, kept)
