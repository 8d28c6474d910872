"""The inner loop of the Monte Carlo engine: one chunk of paths, all steps.

Follows the time line of :mod:`models.expectations.trajectory` (``k = 0 .. steps-1``).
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
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from eavesguard.models.base.choices import DetectorKind, Form
from eavesguard.models.base.run import Run, RunView
from eavesguard.models.base.validation import present
from eavesguard.models.system.indicator import STEPS_PER_BLOCK, KeyedIndicator

__all__ = ["LoopConfig", "ChunkOutput", "MarkovLoss", "run_chunk", "BLOCK_PATHS"]

#: Paths per generator block (fixed: changing it changes the random numbers).
BLOCK_PATHS = 1024
_DRAW = np.float32  # normals are drawn in float32
_INNOVATION_DTYPE = np.float32  # state of the innovation form (see run_chunk)


def _no_mask() -> np.ndarray:
    """A step block's numpy masks when the compiled kernels run it: none."""
    return np.empty(0)


if TYPE_CHECKING:
    from eavesguard.models.detection.hidden_markov import HmmShiryaevRecursion
    from eavesguard.models.detection.shiryaev import ShiryaevRecursion
@dataclass(frozen=True)
class MarkovLoss:
    """64-bit thresholds of Gilbert-Elliott channels (docs/theory.md §10.1).

    Each of ``before``, ``after`` (the user's chain before / from the attack)
    and ``eaves`` is ``(t_bad_start, t_gb, t_bg, t_loss_good, t_loss_bad)``:
    an event of probability ``p`` happens iff a 64-bit word is below ``t``.
    """

    before: tuple[int, int, int, int, int]
    after: tuple[int, int, int, int, int]
    eaves: tuple[int, int, int, int, int]


@dataclass(frozen=True)
class LoopConfig(RunView):
    """Everything the loop needs, prepared once by :func:`models.montecarlo.engine.simulate`.

    Matrices are float64; ``gains`` is ``(steps, n, m)`` (time-varying or
    repeated steady gain); square roots ``L_*`` satisfy ``L L' = cov``.
    Thresholds are 64-bit integers: a packet is lost iff the channel word is
    below the threshold (exact Bernoulli draws).  ``run`` is the run as it runs
    (:class:`models.base.run.Run`: ``form`` resolved, ``burn_in`` set, no key: the
    indicator holds it); its fields read as attributes (``cfg.paths``, ``cfg.steps``).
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
    run: Run
    stationary: bool
    t_gamma: int
    t_gamma_bar: int
    t_gamma_e: int
    indicator: KeyedIndicator
    detector_args: dict | None
    markov: MarkovLoss | None = None  # Gilbert-Elliott channels; None: i.i.d. (bit-identical)
    W_factor: np.ndarray | None = None  # F with F' F = W: errors weighted |F e|^2 (§11.3)
    compiled: bool = False  # steps by models.montecarlo.compiled (the same bits)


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
    draws its numbers from its own generator, in a fixed order.  With
    ``cfg.compiled`` the words come from :mod:`models.montecarlo.pcg64` (the same
    words as ``random_raw``) into arrays kept from one step block to the next
    (``slot``: the caller's name for a draw that must not share its array).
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
        self.states: np.ndarray | None = None
        if cfg.compiled:
            from eavesguard.models.montecarlo.pcg64 import states_of
            self.states = states_of(self.gens)
        self._kept: dict[str, np.ndarray] = {}

    def _array(self, slot: str | None, shape: tuple[int, ...], dtype: type) -> np.ndarray:
        """An array to draw into: the one kept under ``slot`` when its shape fits."""
        if slot is None:
            return np.empty(shape, dtype=dtype)
        arr = self._kept.get(slot)
        if arr is None or arr.shape != shape:
            arr = self._kept[slot] = np.empty(shape, dtype=dtype)
        return arr

    def normals(self, prefix: tuple[int, ...], slot: str | None = None) -> np.ndarray:
        """Standard normals of shape ``prefix + (nb, B)`` (a view; drawn block by block).

        Box-Muller on 32-bit uniforms from the block's generator, in float32:
        ``r = sqrt(-2 log u1)``, ``(r cos 2 pi u2, r sin 2 pi u2)`` with
        ``u1 in (0, 1]``, so tails reach 6.7 standard deviations.  About twice
        as fast as numpy's float32 ziggurat here (benchmarks/montecarlo.md).
        The logarithm, cosine and sine are numpy's on both loops.
        """
        arr = self._array(slot, (self.nb,) + prefix + (BLOCK_PATHS,), _DRAW)
        half = arr[0].size // 2
        if self.states is not None:
            from eavesguard.models.montecarlo.pcg64 import fill_uniforms
            U1 = self._array("u1", (self.nb, half), _DRAW)
            TH = self._array("theta", (self.nb, half), _DRAW)
            fill_uniforms(self.states, U1, TH)
        for b, g in enumerate(self.gens):
            if self.states is not None:
                u1, theta = U1[b], TH[b]
            else:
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

    def received(self, thresholds: np.ndarray, slot: str | None = None) -> np.ndarray:
        """Packet arrivals ``(count, nb, B)``: 64-bit word ``>=`` the step's loss threshold.

        ``P(word < t) = t / 2^64``: an exact Bernoulli draw of the dropout.
        """
        count = thresholds.size
        arr = self._array(slot, (self.nb, count, BLOCK_PATHS), bool)
        if self.states is not None:
            from eavesguard.models.montecarlo.pcg64 import fill_received
            fill_received(self.states, np.ascontiguousarray(thresholds, dtype=np.uint64), arr)
        else:
            for b, g in enumerate(self.gens):
                np.greater_equal(g.bit_generator.random_raw((count, BLOCK_PATHS)),
                                 thresholds[:, None], out=arr[b])
        return np.moveaxis(arr, 0, 1)

    def words(self, count: int, slot: str | None = None) -> np.ndarray:
        """Raw 64-bit words ``(count, nb, B)`` from the block generators."""
        arr = self._array(slot, (self.nb, count, BLOCK_PATHS), np.uint64)
        if self.states is not None:
            from eavesguard.models.montecarlo.pcg64 import fill_words
            fill_words(self.states, arr)
        else:
            for b, g in enumerate(self.gens):
                arr[b] = g.bit_generator.random_raw((count, BLOCK_PATHS))
        return np.moveaxis(arr, 0, 1)

    def sums(self, v: np.ndarray) -> np.ndarray:
        """Sums over each block's valid paths: ``(..., nb, B) -> (..., nb)``."""
        if self.partial:
            v = v * self.mask
        return v.sum(axis=-1)


def _alarm(cfg: LoopConfig, rec: ShiryaevRecursion | HmmShiryaevRecursion,
           alarmed: np.ndarray, tau: np.ndarray, lam: np.ndarray, ks: range) -> np.ndarray:
    """Shiryaev alarm over one step block; ``active[j]``: encoding on at step ``ks[j]``."""
    active = np.empty(lam.shape, dtype=bool)
    for j, k in enumerate(ks):
        active[j] = alarmed  # nu_k = 0 from tau + 1
        if k >= 1:
            new = (rec.step(lam[j].reshape(-1)) <= cfg.h).reshape(alarmed.shape) & ~alarmed
            tau[new] = k
            alarmed |= new
    return active


@dataclass
class _StepBlock:
    """The draws and masks of one block of ``STEPS_PER_BLOCK`` steps ``s0 .. s0 + cnt - 1``.

    ``e0`` is the first step of the block the eavesdropper listens to (the
    arrays of the eavesdropper start there); ``f_*`` are 0/1 masks as numbers
    (multiplying is far faster than ``np.copyto(..., where=)``).
    """

    ks: range
    e0: int
    lam: np.ndarray
    lam_e: np.ndarray
    w: np.ndarray | None
    v: np.ndarray | None
    z: np.ndarray | None
    packets: np.ndarray
    active: np.ndarray
    noise: np.ndarray
    # the masks of the numpy steps (the compiled kernels make their own from the booleans)
    f_got: np.ndarray = field(default_factory=_no_mask)
    f_nogot: np.ndarray = field(default_factory=_no_mask)
    f_nore: np.ndarray = field(default_factory=_no_mask)
    f_nz: np.ndarray = field(default_factory=_no_mask)
    f_est: np.ndarray = field(default_factory=_no_mask)


class _Chunk:
    """One chunk of paths run over all steps, in named steps (see :func:`run_chunk`).

    State stack ``S``: innovation form ``(x_s, d_user, d_eaves)`` with
    ``d = x_s - x_hat``; direct form ``(x, x_s, x_hat_user, x_hat_eaves)``.
    The innovation form runs its state in float32 (half the memory traffic;
    relative rounding 1e-7, far below the Monte Carlo error); direct: float64.
    """

    def __init__(self, cfg: LoopConfig, blocks: range) -> None:
        self.cfg, self.blocks = cfg, blocks
        self.bl = bl = _Blocks(cfg, blocks)
        nb, B = bl.nb, BLOCK_PATHS
        self.n, self.m = n, m = cfg.A.shape[0], cfg.C.shape[0]
        self.first = blocks.start * B
        self.gpaths = np.arange(self.first, self.first + nb * B)
        self.direct = direct = cfg.form == Form.DIRECT
        self.step_sum = np.zeros((2, nb, cfg.steps))  # user, eavesdropper
        self.step_sq = np.zeros((2, nb, cfg.steps))
        self.acc = np.zeros((2, nb, B))  # per-path sums over k >= burn_in
        self.keep = keep = max(0, min(cfg.keep_paths - self.first, bl.valid))
        self.kept: dict[str, np.ndarray] | None = None
        if keep:
            self.kept = {k: np.zeros((keep, cfg.steps), dtype=np.int8)
                         for k in ("lam", "lam_e", "nu")}
            self.kept.update({k: np.zeros((keep, cfg.steps))
                              for k in ("sq_err_legit", "sq_err_eaves")})
        self.shiryaev = cfg.detector == DetectorKind.SHIRYAEV
        if self.shiryaev:
            args = present(cfg.detector_args, "detector_args of the Shiryaev alarm")
            Recursion: type[ShiryaevRecursion | HmmShiryaevRecursion]
            if "model" in args:  # hidden-Markov alarm (docs/theory.md §10.3)
                from eavesguard.models.detection.hidden_markov import (
                    HmmShiryaevRecursion as Recursion,
                )
            else:
                from eavesguard.models.detection.shiryaev import ShiryaevRecursion as Recursion
            self.rec = Recursion(**args, paths=nb * B)
            self.alarmed = np.zeros((nb, B), dtype=bool)
            self.tau = np.full((nb, B), -1, dtype=np.int64)
        self.dt = dt = np.float64 if direct else _INNOVATION_DTYPE
        self.Fw: np.ndarray | None = (None if cfg.W_factor is None
                                      else np.asarray(cfg.W_factor, dtype=dt))
        self.A, self.G, self.L_noise = (np.asarray(M, dtype=dt)
                                        for M in (cfg.A, cfg.G_innov, cfg.L_noise))
        self.S = np.zeros((4 if direct else 3, n, nb, B), dtype=dt)
        self.Sp, self.T = np.empty_like(self.S), np.empty_like(self.S)
        self.tn, self.tn2 = np.empty((n, nb, B), dtype=dt), np.empty((n, nb, B), dtype=dt)
        self.tm, self.tm2 = np.empty((m, nb, B)), np.empty((m, nb, B))
        self.sq = np.empty((2, n, nb, B), dtype=dt)
        self.e, self.e_dt = np.empty((2, nb, B)), np.empty((2, nb, B), dtype=dt)

    def draw_initial_state(self) -> None:
        """``k = 0`` draws: the stationary start (sensor error ``~ N(0, P_bar)``
        independent of the estimate ``~ N(0, P_OP - P_bar)``), or ``x_0 ~ N(0, Sigma0)``."""
        cfg, bl, S, tn = self.cfg, self.bl, self.S, self.tn
        if cfg.stationary:
            z0 = bl.normals((2, self.n))
            L_est0 = present(cfg.L_est0, "L_est0 of a stationary start")
            _mat(L_est0.astype(self.dt), z0[0], S[1] if self.direct else S[0], tn)
            if self.direct:
                S[0] = S[1] + _mat(present(cfg.L_err0, "L_err0 of the direct form"), z0[1],
                                   self.tn2, tn)
        else:
            z0 = bl.normals((1, self.n))
            _mat(cfg.L_state0, z0[0], S[0], tn)

    def draw_channels(self, s0: int, cnt: int) -> tuple[np.ndarray, np.ndarray, int]:
        """Packet arrivals of the step block: the user's ``lambda_k`` (eq:legitchannel,
        loss ``gamma`` before the attack, ``gamma_bar`` from it) and the
        eavesdropper's (eq:eavesdropperchannel, from ``attack_time`` on).

        Returns ``(lam, lam_e, e0)``: ``(cnt, nb, B)`` and ``(s0 + cnt - e0, nb, B)``
        booleans, ``e0`` the first step the eavesdropper listens to.
        """
        cfg, attack = self.cfg, self.cfg.attack_time
        if cfg.markov is not None:
            return self.draw_markov_channels(s0, cnt)
        ka = np.arange(s0, s0 + cnt)
        thr = np.where(ka < attack, np.uint64(cfg.t_gamma), np.uint64(cfg.t_gamma_bar))
        lam = self.bl.received(thr, "lam")
        e0 = min(max(attack, s0), s0 + cnt)
        lam_e = self.bl.received(np.full(s0 + cnt - e0, cfg.t_gamma_e, dtype=np.uint64),
                                 "lam_e")
        return lam, lam_e, e0

    def draw_markov_channels(self, s0: int, cnt: int) -> tuple[np.ndarray, np.ndarray, int]:
        """:meth:`draw_channels` for Gilbert-Elliott chains (docs/theory.md §10.1).

        ``s_0`` is stationary; ``s_k`` moves with the transitions of the regime
        of step ``k`` and the packet of step ``k`` is lost with that regime's
        loss in ``s_k``.  The user's chain keeps its state at the attack; the
        eavesdropper's runs from ``k = 0`` (stationary, so its law at the attack
        is its stationary one) and only its arrivals from ``attack_time`` are used.
        Four words per path and step: user transition and loss, eavesdropper's.
        """
        attack, mk = self.cfg.attack_time, present(self.cfg.markov, "markov thresholds")
        if s0 == 0:
            w0 = self.bl.words(2)
            self.bad = [w0[0] < np.uint64(mk.before[0]), w0[1] < np.uint64(mk.eaves[0])]
        w = self.bl.words(4 * cnt, "words").reshape(cnt, 4, self.bl.nb, BLOCK_PATHS)
        lam = np.empty((cnt, self.bl.nb, BLOCK_PATHS), dtype=bool)
        got_e = np.empty_like(lam)
        for j, k in enumerate(range(s0, s0 + cnt)):
            for i, (t, out) in enumerate((((mk.before if k < attack else mk.after), lam),
                                          (mk.eaves, got_e))):
                bad = self.bad[i]
                if k > 0:  # s_k from s_(k-1): leave bad w.p. p_bg, enter it w.p. p_gb
                    bad = np.where(bad, w[j, 2 * i] >= np.uint64(t[2]),
                                   w[j, 2 * i] < np.uint64(t[1]))
                    self.bad[i] = bad
                lost = w[j, 2 * i + 1] < np.where(bad, np.uint64(t[4]), np.uint64(t[3]))
                np.logical_not(lost, out=out[j])
        e0 = min(max(attack, s0), s0 + cnt)
        return lam, got_e[e0 - s0:], e0

    def encoding(self, lam: np.ndarray, s0: int, cnt: int) -> tuple[np.ndarray, np.ndarray]:
        """Alarm and indicator: ``(active, noise)``, noise where ``(nu_k, u_k) = (0, 0)``
        (eq:scheme); the alarm is known (``attack_time``) or Shiryaev's."""
        cfg, bl, attack = self.cfg, self.bl, self.cfg.attack_time
        nb, B = bl.nb, BLOCK_PATHS
        noise = np.zeros((cnt, nb, B), dtype=bool)
        if self.shiryaev:
            active = _alarm(cfg, self.rec, self.alarmed, self.tau, lam, range(s0, s0 + cnt))
            rows = np.flatnonzero(active.any(axis=0))
            if rows.size:
                flat = noise.reshape(cnt, -1)
                flat[:, rows] = cfg.indicator.noise_steps(self.gpaths[rows], s0, cnt,
                                                            compiled=cfg.compiled)
            noise &= active
        else:
            ka = np.arange(s0, s0 + cnt)
            active = np.broadcast_to((ka >= attack)[:, None, None], (cnt, nb, B))
            a0 = min(max(attack, s0), s0 + cnt)
            if a0 < s0 + cnt:
                noise[a0 - s0:] = cfg.indicator.noise_steps(
                    self.gpaths, a0, s0 + cnt - a0, compiled=cfg.compiled).reshape(
                    s0 + cnt - a0, nb, B)
        return active, noise

    def draw_block(self, s0: int, cnt: int) -> _StepBlock:
        """Every draw of one step block, in the fixed order of the block generators:
        channels, plant noises (``w``, ``v``; or the innovations ``z``), noise packets."""
        bl, dt = self.bl, self.dt
        lam, lam_e, e0 = self.draw_channels(s0, cnt)
        w = v = z = None
        if self.direct:
            w, v = bl.normals((cnt, self.n), "w"), bl.normals((cnt, self.m), "v")
        else:
            z = bl.normals((cnt, self.m), "z")
        packets = bl.normals((s0 + cnt - e0, self.n), "packets")
        active, noise = self.encoding(lam, s0, cnt)
        if self.cfg.compiled:  # the kernels make the masks from the booleans
            return _StepBlock(ks=range(s0, s0 + cnt), e0=e0, lam=lam, lam_e=lam_e, w=w, v=v,
                              z=z, packets=packets, active=active, noise=noise)
        got = lam & ~noise  # the user gets the estimate, eq:estlegitimate
        f_got = got.astype(dt)
        f_re = lam_e.astype(dt)
        f_nz = (lam_e & noise[e0 - s0:]).astype(dt)
        return _StepBlock(ks=range(s0, s0 + cnt), e0=e0, lam=lam, lam_e=lam_e, w=w, v=v, z=z,
                          packets=packets, active=active, noise=noise, f_got=f_got,
                          f_nogot=1 - f_got, f_nore=1 - f_re, f_nz=f_nz, f_est=f_re - f_nz)

    def step_direct(self, blk: _StepBlock, j: int, k: int) -> None:
        """One step of the direct form: plant, sensor filter, both estimators."""
        cfg, S, Sp, T, tn, tn2, tm, tm2 = (self.cfg, self.S, self.Sp, self.T, self.tn,
                                           self.tn2, self.tm, self.tm2)
        w, v = present(blk.w, "w of the direct form"), present(blk.v, "v of the direct form")
        if k == 0:
            if not cfg.stationary:  # x_s = K_0 y_0 with y_0 = C x_0 + v_0
                _mat(cfg.C, S[0], tm, tm2)
                tm += _mat(cfg.L_R, v[j], tm2, np.empty_like(tm))
                _mat(cfg.gains[0], tm, S[1], tn)
            Sp[:] = S
            Sp[2:] = 0.0  # no packet yet: prior mean 0
        else:
            _mat(self.A, S, Sp, T)  # A x, x_pred = A x_s, A x_hat (both estimators)
            Sp[0] += _mat(cfg.L_Q, w[j], tn, tn2)  # x+ = A x + w
            _mat(cfg.C, Sp[0] - Sp[1], tm, tm2)  # y - C x_pred = C (x - x_pred) + v
            tm += _mat(cfg.L_R, v[j], tm2, np.empty_like(tm))
            Sp[1] += _mat(cfg.gains[k], tm, tn, tn2)  # x_s = x_pred + K (y - C x_pred)
        Sp[2] *= blk.f_nogot[j]  # eq:estlegitimate: x_s if the estimate arrives, else A x_hat
        Sp[2] += np.multiply(Sp[1], blk.f_got[j], out=tn)
        if k >= cfg.attack_time:  # eq:eveasdropperestimation: copy what arrives, else predict
            i = k - blk.e0
            Sp[3] *= blk.f_nore[i]
            Sp[3] += np.multiply(Sp[1], blk.f_est[i], out=tn)
            packet = _mat(self.L_noise, blk.packets[i], tn, tn2)  # n_k ~ N(0, Sigma_n)
            Sp[3] += np.multiply(packet, blk.f_nz[i], out=tn2)
        self.S, self.Sp = Sp, S
        if self.Fw is None:
            np.subtract(self.S[0], self.S[2:4], out=self.sq)  # x - x_hat
        else:  # |F (x - x_hat)|^2 = (x - x_hat)' W (x - x_hat); T is free here
            self._weigh(np.subtract(self.S[0], self.S[2:4], out=self.T[:2]))
        np.square(self.sq, out=self.sq)

    def step_innovation(self, blk: _StepBlock, j: int, k: int) -> None:
        """One step of the innovation form: ``x_s`` and the differences ``d`` (fact 6)."""
        S, Sp, tn, tn2 = self.S, self.Sp, self.tn, self.tn2
        if k == 0:
            Sp[:] = S[0]  # d = x_s - 0 before any packet
        else:
            z = present(blk.z, "z of the innovation form")
            gz = _mat(self.G, z[j], tn, tn2)  # K eps, eps ~ N(0, C M C' + R)
            _mat(self.A, S, Sp, self.T)
            Sp += gz  # x_s+ = A x_s + K eps+,  d+ = A d + K eps+ (fact 6)
        Sp[1] *= blk.f_nogot[j]  # an estimate: x_hat = x_s, d = 0
        if k >= self.cfg.attack_time:
            i = k - blk.e0
            Sp[2] *= blk.f_nore[i]  # the eavesdropper copies what arrives
            # it copied a noise packet: d = x_s - n_k
            packet = np.subtract(Sp[0], _mat(self.L_noise, blk.packets[i], tn, tn2), out=tn2)
            Sp[2] += np.multiply(packet, blk.f_nz[i], out=tn2)
        self.S, self.Sp = Sp, S
        if self.Fw is not None:  # |F d|^2 = d' W d
            np.square(self._weigh(self.S[1:3]), out=self.sq)
        else:
            np.square(self.S[1:3], out=self.sq)

    def _weigh(self, err: np.ndarray) -> np.ndarray:
        """``F e`` of both errors ``(2, n, nb, B)`` into ``sq`` (docs/theory.md §11.3).

        Element-wise, in the order of :func:`_mat` (``F[i, 0] e_0``, then
        ``+ F[i, j] e_j``) and the dtype of the state, so that the kernels of
        :mod:`models.montecarlo.compiled` give the same bits; ``T`` (free after
        the step) holds the temporaries.
        """
        F = present(self.Fw, "the weight factor F")
        return _mat(F, err, self.sq, self.T[2:4] if self.direct else self.T[:2])

    def record(self, blk: _StepBlock, j: int, k: int) -> None:
        """Squared errors of step ``k`` into the per-step and per-path sums (and kept paths)."""
        e, bl = self.e, self.bl
        np.add.reduce(self.sq, axis=1, out=self.e_dt)  # |x - x_hat|^2, or |d|^2
        # E|x - x_hat|^2 = tr P_bar + E|d|^2 in the innovation form (fact 6)
        np.add(self.e_dt, 0.0 if self.direct else self.cfg.trace_P_bar, out=e,
               dtype=np.float64)
        self.step_sum[:, :, k] = bl.sums(e)
        self.step_sq[:, :, k] = bl.sums(np.square(e))
        if k >= self.cfg.burn_in:
            self.acc += e
        kept, keep = self.kept, self.keep
        if kept is not None:
            kept["lam"][:, k] = blk.lam[j].reshape(-1)[:keep]
            if k >= self.cfg.attack_time:
                kept["lam_e"][:, k] = blk.lam_e[k - blk.e0].reshape(-1)[:keep]
            kept["nu"][:, k] = ~blk.active[j].reshape(-1)[:keep]
            kept["sq_err_legit"][:, k] = e[0].reshape(-1)[:keep]
            kept["sq_err_eaves"][:, k] = e[1].reshape(-1)[:keep]

    def output(self) -> ChunkOutput:
        """The sums of the chunk over its valid paths."""
        V, acc = self.bl.valid, self.acc
        return ChunkOutput(self.blocks, self.step_sum[0], self.step_sq[0], self.step_sum[1],
                           self.step_sq[1], acc[0].reshape(-1)[:V].copy(),
                           acc[1].reshape(-1)[:V].copy(),
                           self.tau.reshape(-1)[:V].copy() if self.shiryaev else None,
                           self.kept)


def run_chunk(cfg: LoopConfig, blocks: range,
              progress: Callable[[int], None] | None = None) -> ChunkOutput:
    """Simulate the paths of ``blocks`` over all steps and return their sums.

    The steps: the initial state; then per block of ``STEPS_PER_BLOCK`` steps
    the draws (:meth:`_Chunk.draw_channels`, the plant noises, the noise
    packets) and the encoding masks, then for each step the recursion of the
    form and the recording of the squared errors, in numpy or, with
    ``cfg.compiled``, by the kernels of :mod:`models.montecarlo.compiled`
    (the same draws and the same bits).
    """
    chunk = _Chunk(cfg, blocks)
    run_steps: Callable[[_Chunk, _StepBlock], None] | None = None
    if cfg.compiled:  # numba loads only when asked for
        from eavesguard.models.montecarlo.compiled import run_steps
    # an overflow (a huge noise covariance) is refused after the run, in one line
    with np.errstate(over="ignore", invalid="ignore"):
        chunk.draw_initial_state()
        step = chunk.step_direct if chunk.direct else chunk.step_innovation
        for s0 in range(0, cfg.steps, STEPS_PER_BLOCK):
            cnt = min(STEPS_PER_BLOCK, cfg.steps - s0)
            blk = chunk.draw_block(s0, cnt)
            if run_steps is not None:
                run_steps(chunk, blk)
            else:
                for j, k in enumerate(blk.ks):
                    step(blk, j, k)
                    chunk.record(blk, j, k)
            if progress is not None:
                progress(chunk.bl.valid * cnt)
    return chunk.output()
