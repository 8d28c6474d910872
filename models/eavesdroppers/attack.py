"""The attack simulation: every eavesdropper on the same paths (docs/theory.md §5).

The plant side runs in innovation form with the steady filter
(docs/theory.md §2, fact 6): ``x_s+ = A x_s + K_f eps+``,
``eps ~ N(0, C M C' + R)``, from the stationary law ``x_s ~ N(0, P_OP - P_bar)``.
The encoding is on from step 0 (the switch, ``tau = 0``) and the
eavesdropper listens from step 0 with dropout probability ``gamma_e`` (i.i.d.), or
over a Gilbert-Elliott chain stationary at the switch.
Encodings: ``paper`` / ``matched`` (i.i.d. noise, keyed indicator
:class:`models.system.indicator.KeyedIndicator`) and ``decoy:K`` (``K`` decoy tracks,
keyed track choice :class:`models.eavesdroppers.decoys.KeyedTrackChoice`).

Common random numbers: every encoding and every eavesdropper sees the same
innovations, the same channel and (for ``paper`` and ``matched``) the same
standard normals behind the noise packets; decoy ``j`` has its own stream,
shared by every ``decoy:K`` with ``K >= j``.

Paths come in fixed blocks of :data:`BLOCK_PATHS`; block ``b`` draws from
``SeedSequence(seed, spawn_key=(b, role))`` and is computed on its own, and
per-step sums are accumulated in fixed point (exact integer sums), so the
result does not depend on how blocks are grouped into tasks or processes.
Memory: O(paths) for the per-path averages plus O(steps) per task.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import NotRequired, TypedDict

import numpy as np

from eavesguard.models.eavesdroppers.decoys import KeyedTrackChoice
from eavesguard.models.eavesdroppers.estimators import (
    EavesdropperModel,
    Observation,
    make_eavesdropper,
)
from eavesguard.models.eavesdroppers.kernels import record_errors, record_weighted_errors
from eavesguard.models.system.gilbert_elliott import GilbertElliott
from eavesguard.models.system.indicator import STEPS_PER_BLOCK, KeyedIndicator

__all__ = ["BLOCK_PATHS", "EncodingColumn", "AttackConfig", "AttackTask", "AttackChunk",
           "run_attack_task", "attack_tasks", "STEP_SCALE", "STEP_SQ_SCALE"]

#: Paths per generator block (fixed: changing it changes the random numbers).
BLOCK_PATHS = 2048
#: Fixed-point scales of the per-step sums (units of ``tr P_OP``), exact and associative.
STEP_SCALE = float(2**32)
STEP_SQ_SCALE = float(2**20)
_BATCH = STEPS_PER_BLOCK  # steps drawn at once (64: one indicator PRF block)
_ROLE_PLANT, _ROLE_CHANNEL, _ROLE_NOISE, _ROLE_DECOY = 0, 1, 2, 3


@dataclass(frozen=True)
class EncodingColumn:
    """One encoding of the table.

    Attributes
    ----------
    name : str
        ``"paper"``, ``"matched"`` or ``"decoy:K"``.
    mu : float
        Share of non-real packets (``K / (K + 1)`` for decoys).
    decoys : int
        ``K`` (0 for i.i.d. noise).
    L_noise : (n, n) ndarray
        Square root of the noise covariance (i.i.d. noise; unused for decoys).
    model : EavesdropperModel
        What the eavesdroppers know about this encoding.
    eavesdroppers : tuple of str
        The estimators run on this column.
    """

    name: str
    mu: float
    decoys: int
    L_noise: np.ndarray
    model: EavesdropperModel
    eavesdroppers: tuple[str, ...]


@dataclass(frozen=True)
class AttackConfig:
    """Everything a task needs (picklable: the key travels as bytes).

    ``B_innov = K_f L_S`` with ``L_S L_S' = C M C' + R``; ``L_state`` with
    ``L L' = P_OP - P_bar``.  ``W_factor``: ``F`` with ``F' F = W``, the plant's
    error weight (``None``: ``W = I``); the errors are then
    ``tr(W P_bar) + |F (x_s - x_hat)|^2`` (docs/theory.md §11.3), and
    ``trace_P_bar``, ``trace_P_open_loop`` are ``tr(W P_bar)``, ``tr(W P_OP)``.
    """

    A: np.ndarray
    B_innov: np.ndarray
    L_state: np.ndarray
    trace_P_bar: float
    trace_P_open_loop: float
    gamma_e: float | GilbertElliott
    columns: tuple[EncodingColumn, ...]
    key: bytes
    seed: int
    paths: int
    steps: int
    burn_in: int
    W_factor: np.ndarray | None = None


@dataclass(frozen=True)
class AttackTask:
    """A run of whole blocks of one configuration (the unit a mapper distributes)."""

    config: AttackConfig
    blocks: range


@dataclass
class AttackChunk:
    """Output of one task, per column then per eavesdropper.

    ``path_mean[c][e]`` is ``(paths in task, variants)``: each path's average
    error over the steps after the burn-in; ``step_sum``/``step_sq`` are
    ``(steps, variants)`` int64 fixed-point sums over the task's paths of the
    error and its square (scales :data:`STEP_SCALE`, :data:`STEP_SQ_SCALE`,
    in units of ``tr P_OP``).
    """

    blocks: range
    path_mean: list[list[np.ndarray]]
    step_sum: list[list[np.ndarray]]
    step_sq: list[list[np.ndarray]]


def attack_tasks(config: AttackConfig, *, blocks_per_task: int) -> list[AttackTask]:
    """Split the paths of ``config`` into tasks of ``blocks_per_task`` whole blocks."""
    n_blocks = -(-config.paths // BLOCK_PATHS)
    return [AttackTask(config, range(b, min(b + blocks_per_task, n_blocks)))
            for b in range(0, n_blocks, blocks_per_task)]


def _generator(seed: int, *key: int) -> np.random.Generator:
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=key)))


class _Draws(TypedDict):
    """One batch of a block's random numbers, ``(count, P, ...)``; ``rec`` the step's arrivals."""

    eps: np.ndarray
    received: np.ndarray
    noise: np.ndarray
    decoy: list[np.ndarray]
    rec: NotRequired[np.ndarray]


def _total(arrays: Iterable[np.ndarray]) -> np.ndarray:
    """The sum of integer arrays (exact in any order), a new array as ``sum`` makes."""
    first, *rest = arrays
    return sum(rest, start=first.copy())


class _BlockDraws:
    """The random numbers of one block, drawn in batches of ``_BATCH`` steps."""

    def __init__(self, cfg: AttackConfig, block: int, size: int) -> None:
        n, m = cfg.B_innov.shape
        self.size, self.n, self.m = size, n, m
        self.plant = _generator(cfg.seed, block, _ROLE_PLANT)
        self.channel = _generator(cfg.seed, block, _ROLE_CHANNEL)
        self.noise = _generator(cfg.seed, block, _ROLE_NOISE)
        K = max((c.decoys for c in cfg.columns), default=0)
        self.decoy = [_generator(cfg.seed, block, _ROLE_DECOY, j) for j in range(1, K + 1)]
        self.x_prev = self.plant.standard_normal((size, n)) @ cfg.L_state.T  # x_s(-1)
        self.gamma_e = cfg.gamma_e
        # the eavesdropper's channel state (Gilbert-Elliott), once drawn
        self.state: np.ndarray | None = None

    def batch(self, count: int) -> _Draws:
        P, n, m = self.size, self.n, self.m
        return {"eps": self.plant.standard_normal((count, P, m)),
                "received": self._received(count),
                "noise": self.noise.standard_normal((count, P, n)),
                "decoy": [g.standard_normal((count, P, m)) for g in self.decoy]}

    def _received(self, count: int) -> np.ndarray:
        """The eavesdropper's receipt flags of a batch, ``(count, P)`` bool.

        i.i.d.: received with probability ``1 - gamma_e``.  Gilbert-Elliott
        (docs/theory.md §10): the chain is stationary at the switch (step 0),
        moves by its transition matrix each step after, and a packet is lost
        with the loss probability of the state it is sent in.
        """
        ch = self.gamma_e
        if not isinstance(ch, GilbertElliott):
            return self.channel.random((count, self.size)) >= ch
        P = ch.transition_matrix
        loss = ch.losses
        u = self.channel.random((count, self.size, 2))
        out = np.empty((count, self.size), dtype=bool)
        for j in range(count):
            if self.state is None:  # step 0: the stationary law
                self.state = u[j, :, 0] < ch.stationary[1]  # True: bad
            else:  # P(bad | good) = p_gb, P(bad | bad) = 1 - p_bg
                self.state = u[j, :, 0] < np.where(self.state, P[1, 1], P[0, 1])
            out[j] = u[j, :, 1] >= np.where(self.state, loss[1], loss[0])
        return out


class _Column:
    """The encoding state and the eavesdroppers of one column, for one block."""

    def __init__(self, cfg: AttackConfig, col: EncodingColumn, paths: np.ndarray) -> None:
        self.col, self.paths = col, paths
        self.est = [make_eavesdropper(nm, col.model, paths.size) for nm in col.eavesdroppers]
        self.indicator = None if col.decoys else KeyedIndicator(cfg.key, col.mu)
        self.choice = KeyedTrackChoice(cfg.key, col.decoys) if col.decoys else None
        self.d = None  # decoy tracks (P, K, n) once branched
        steps = cfg.steps
        self.path_sum = [np.zeros((paths.size, e.variants)) for e in self.est]
        self.step_sum = [np.zeros((steps, e.variants), dtype=np.int64) for e in self.est]
        self.step_sq = [np.zeros((steps, e.variants), dtype=np.int64) for e in self.est]

    def keyed(self, start: int, count: int) -> np.ndarray:
        """Noise mask (i.i.d. noise) or track index (decoys) for a batch, ``(count, P)``."""
        if self.choice is not None:
            return self.choice.tracks(self.paths, start, count).T
        if self.indicator is None:
            raise AssertionError("a column without decoys has a keyed indicator")
        return self.indicator.noise_mask(self.paths, start, count).T


def _packet(cfg: AttackConfig, c: _Column, x_s: np.ndarray, x_prev: np.ndarray, dr: _Draws,
            j: int, keyed: np.ndarray) -> Observation:
    """The packet sent at this step and what the eavesdroppers learn about it."""
    col, B = c.col, cfg.B_innov
    if col.decoys:
        K = col.decoys
        e = np.stack([dr["decoy"][i][j] for i in range(K)], axis=1) @ B.T  # K_f e_j
        branch = None
        if c.d is None:  # branch at the switch: d_j(0) = A x_s(-1) + K_f e_j(0)
            c.d = (x_prev @ cfg.A.T)[:, None, :] + e
            branch = x_prev  # told to the labelled eavesdropper (docs/theory.md §5.3)
        else:  # d_j+ = A d_j + K_f e_j+
            c.d = c.d @ cfg.A.T + e
        tracks = np.concatenate([x_s[:, None, :], c.d], axis=1)  # track 0 is real
        z = tracks[np.arange(x_s.shape[0]), keyed]
        return Observation(received=dr["rec"], z=z, real=keyed == 0, track=keyed,
                           all_tracks=tracks, branch=branch)
    noise = dr["noise"][j] @ col.L_noise.T  # n_k ~ N(0, Sigma_n)
    z = np.where(keyed[:, None], noise, x_s)  # eq:scheme
    return Observation(received=dr["rec"], z=z, real=~keyed)


def _record(cfg: AttackConfig, c: _Column, k: int, x_s: np.ndarray, obs: Observation) -> None:
    """Run every eavesdropper of the column one step and add its squared error.

    Innovation form: the error is ``tr P_bar + |x_s - x_hat|^2``
    (:func:`models.eavesdroppers.kernels.record_errors`), with a weight
    ``tr(W P_bar) + |F (x_s - x_hat)|^2 = tr(W E[e e'])`` per path (docs/theory.md
    §11.3); the per-step sums are fixed point in units of ``tr P_OP``: exact sums,
    any grouping of blocks.
    """
    scale = 1.0 / cfg.trace_P_open_loop
    F = cfg.W_factor
    for i, est in enumerate(c.est):
        x_hat = est.step(obs)  # the estimators run unweighted: the MMSE estimate is the same
        if F is None:
            record_errors(x_s, x_hat, cfg.trace_P_bar, scale, k >= cfg.burn_in,
                          c.path_sum[i], c.step_sum[i][k], c.step_sq[i][k], STEP_SCALE,
                          STEP_SQ_SCALE)
        else:
            record_weighted_errors(x_s, x_hat, F, cfg.trace_P_bar, scale, k >= cfg.burn_in,
                                   c.path_sum[i], c.step_sum[i][k], c.step_sq[i][k],
                                   STEP_SCALE, STEP_SQ_SCALE)


def _run_block(cfg: AttackConfig, block: int) -> list[_Column]:
    start = block * BLOCK_PATHS
    size = min(BLOCK_PATHS, cfg.paths - start)
    paths = np.arange(start, start + size, dtype=np.int64)
    draws = _BlockDraws(cfg, block, size)
    cols = [_Column(cfg, col, paths) for col in cfg.columns]
    x_prev = draws.x_prev
    for k0 in range(0, cfg.steps, _BATCH):
        count = min(_BATCH, cfg.steps - k0)
        dr = draws.batch(count)
        keyed = [c.keyed(k0, count) for c in cols]
        rec_all = dr["received"]
        for j in range(count):
            x_s = x_prev @ cfg.A.T + dr["eps"][j] @ cfg.B_innov.T  # x_s+ = A x_s + K_f eps+
            dr["rec"] = rec_all[j]
            for c, kd in zip(cols, keyed, strict=True):
                _record(cfg, c, k0 + j, x_s, _packet(cfg, c, x_s, x_prev, dr, j, kd[j]))
            x_prev = x_s
    return cols


def run_attack_task(task: AttackTask) -> AttackChunk:
    """Simulate the blocks of one task (a picklable top-level function for mappers)."""
    cfg = task.config
    n_avg = cfg.steps - cfg.burn_in
    per_block = [_run_block(cfg, b) for b in task.blocks]
    ncol = len(cfg.columns)
    path_mean, step_sum, step_sq = [], [], []
    for ci in range(ncol):
        ne = len(cfg.columns[ci].eavesdroppers)
        path_mean.append([np.concatenate([blk[ci].path_sum[e] for blk in per_block]) / n_avg
                          for e in range(ne)])
        step_sum.append([_total(blk[ci].step_sum[e] for blk in per_block) for e in range(ne)])
        step_sq.append([_total(blk[ci].step_sq[e] for blk in per_block) for e in range(ne)])
    return AttackChunk(blocks=task.blocks, path_mean=path_mean, step_sum=step_sum,
                       step_sq=step_sq)


def combine_chunks(chunks: Sequence[AttackChunk]) -> AttackChunk:
    """Join task outputs in block order (exact: concatenation and integer sums)."""
    chunks = sorted(chunks, key=lambda ch: ch.blocks.start)
    first = chunks[0]
    ncol = len(first.path_mean)
    pm = [[np.concatenate([ch.path_mean[c][e] for ch in chunks])
           for e in range(len(first.path_mean[c]))] for c in range(ncol)]
    ss = [[_total(ch.step_sum[c][e] for ch in chunks) for e in range(len(first.step_sum[c]))]
          for c in range(ncol)]
    sq = [[_total(ch.step_sq[c][e] for ch in chunks) for e in range(len(first.step_sq[c]))]
          for c in range(ncol)]
    return AttackChunk(blocks=range(first.blocks.start, chunks[-1].blocks.stop),
                       path_mean=pm, step_sum=ss, step_sq=sq)


__all__ += ["combine_chunks"]
