"""The attack table: every eavesdropper against every encoding (docs/theory.md §5).

:func:`simulate_attack` builds the tasks of :mod:`models.eavesdroppers.attack`, runs them
through a ``mapper(fn, tasks) -> results in order`` (in-process by default, a
process pool, or a Dask cluster from the design layer) and combines them into
an :class:`AttackTable`: for each encoding (column) and eavesdropper (row)
the steady-state error with a confidence interval, its ratio to ``tr P_OP``,
the eavesdropper's gain relative to the user's, and the error against steps
after the switch; with the user's ``J``, the oracle's analytic value and, for
decoys, the certificates: the labelled floor ``L_lab(s)`` (exact for the
``tracks`` row, a floor for every eavesdropper without the key,
docs/theory.md §5.3) averaged over the same steps as the measurements, and
the weaker full-information floor ``L_K(s)``.  The burn-in defaults to the
settling time of ``L_lab(s)`` (:func:`models.eavesdroppers.labelled.settling_steps`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from contextlib import nullcontext
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np

from eavesguard.models.base.errors import SpecError, SpecTypeError
from eavesguard.models.base.executors import Mapper, process_pool_mapper, serial_map
from eavesguard.models.base.run import Execution, Run, RunView, settings
from eavesguard.models.base.validation import as_positive_int, as_probability
from eavesguard.models.eavesdroppers.attack import (
    BLOCK_PATHS,
    STEP_SCALE,
    STEP_SQ_SCALE,
    AttackChunk,
    AttackConfig,
    EncodingColumn,
    attack_tasks,
    combine_chunks,
    run_attack_task,
)
from eavesguard.models.eavesdroppers.decoys import (
    certificate_bound,
    decoy_mu,
    parse_encoding_name,
)
from eavesguard.models.eavesdroppers.estimators import (
    DECOY_ONLY,
    DECOY_WINDOW_MAX,
    EavesdropperModel,
    check_eavesdroppers,
)
from eavesguard.models.eavesdroppers.labelled import (
    full_information_floor,
    labelled_floor,
    labelled_floor_series,
    settling_steps,
)
from eavesguard.models.eavesdroppers.sizes import check_attack_size
from eavesguard.models.expectations.coupled import markov_legit_error_trace
from eavesguard.models.expectations.steady import SteadyState, legit_error_trace
from eavesguard.models.montecarlo.stats import mean_ci
from eavesguard.models.system.gilbert_elliott import GilbertElliott
from eavesguard.models.system.indicator import key_from_seed, parse_key

__all__ = ["AttackCell", "AttackTable", "simulate_attack", "choose_window", "choose_hypotheses",
           "choose_decoy_sizes", "choose_gate_levels", "check_attack_request", "as_names",
           "gate_meaning", "pilot_weight"]

CONFIDENCE = 0.95
#: The mmse window is doubled until the pilot error moves by less than this (x tr P_OP).
WINDOW_RTOL = 1e-5
_WINDOW_START, _WINDOW_MAX = 8, 512
#: Decoy mmse: the hypotheses kept are doubled until the pilot error moves by less than
#: this (x tr P_OP; pruning only raises the error, so the sequence falls to the exact one).
HYPOTHESES_RTOL = 1e-4
_HYPOTHESES_START, _HYPOTHESES_MAX = 8, 64
#: Burn-in of a table without decoy columns (with them: the labelled floor's settling time).
DEFAULT_BURN_IN = 100
#: Decoy mmse: the sets kept at most when given (memory: 2,048 x M sets and weights a block).
HYPOTHESES_LIMIT = 1024


@dataclass(frozen=True)
class AttackCell:
    """One eavesdropper against one encoding.

    Attributes
    ----------
    noise, eavesdropper : str
        Column and row.
    mse : float
        Steady-state mean squared error (steps after the burn-in, all paths).
    mse_ci : (float, float)
        Its 95 % t interval over paths.
    ratio : float
        ``mse / tr P_OP``.
    gain : float
        ``(tr P_OP - mse) / (tr P_OP - J)``: the share of the user's gain over
        open loop the eavesdropper also gets.
    level : float or None
        The threshold of a gate, the best on the pilot (``None`` otherwise;
        :func:`choose_gate_levels`).
    diff_mmse : (float, float, float) or None
        ``mse - mse(mmse)`` on the same paths with its interval (paired).
    step_mean, step_se : (steps,) ndarray
        Error at each step after the switch and its standard error.
    gate : str or None
        For a gate: ``"threshold"``, ``"accepts every packet"`` or ``"rejects every
        packet"`` (:func:`gate_meaning`; the last two for an infinite level).
    """

    noise: str
    eavesdropper: str
    mse: float
    mse_ci: tuple[float, float]
    ratio: float
    gain: float
    level: float | None
    diff_mmse: tuple[float, float, float] | None
    step_mean: np.ndarray = field(repr=False)
    step_se: np.ndarray = field(repr=False)
    gate: str | None = None

    def to_dict(self, *, series: bool = False) -> dict[str, Any]:
        """JSON-ready fields (per-step series only with ``series=True``; an infinite gate
        level is ``null`` with ``gate`` saying what it does)."""
        out = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "level" and v is not None and not np.isfinite(v):
                v = None
            if isinstance(v, np.ndarray):
                if series:
                    out[f.name] = v.tolist()
                continue
            out[f.name] = list(v) if isinstance(v, tuple) else v
        return out


@dataclass(frozen=True)
class AttackTable(RunView):
    """Eavesdroppers (rows) against encodings (columns); see :func:`simulate_attack`.

    Attributes
    ----------
    cells : tuple of AttackCell
    noises, eavesdroppers : tuple of str
    mu : dict
        Share of non-real packets per encoding.
    J : dict
        The user's steady error per encoding (Lemma 2, analytic).
    oracle : dict
        The oracle's analytic error per encoding (docs/theory.md §5).
    certificate : dict
        Per decoy encoding, the steady floors ``{"labelled": L_lab, "full": L_K}``
        (docs/theory.md §5.3, §5.2).
    certificate_steps : dict
        ``L_K`` at each step ``k = 0 .. steps-1`` of the table (the full-information
        floor), per decoy encoding.
    labelled_steps : dict
        ``L_lab(s)`` at each step ``k`` of the table, ``s = k + 1`` (the switch is
        ``k = 0``, :func:`models.eavesdroppers.labelled.labelled_floor_series`).
    floor_window : dict
        ``mean L_lab(s)`` over the measured steps ``burn_in .. steps-1``: the floor the
        averages of a decoy column are compared with.
    bracket : dict
        Per decoy encoding with an mmse row, ``[floor_window, mmse error]``: the exact
        MMSE error lies between (the pruned filter's error is an upper bound on it).
    settling : dict
        Per decoy encoding, the first step after which ``L_lab(s)`` stays within 1 %
        of ``L_lab`` (:func:`models.eavesdroppers.labelled.settling_steps`).
    settling_burn_in : int or None
        The largest of ``settling`` (the default burn-in), ``None`` without decoys.
    windows : dict
        Per encoding with an mmse row: ``window`` (``W``) and ``change`` (the last
        change of the pilot error, ``None`` when ``W`` was given); for decoys also
        ``hypotheses`` (the sets ``M`` kept) and ``hypotheses_change``, and
        ``change`` is how much doubling ``W`` would lower the pilot error
        (:func:`choose_decoy_sizes`).
    trace_P_open_loop, trace_P_bar : float
    gamma_e, gamma_bar : float or GilbertElliott
    run : Run
        The run as it ran (:class:`models.base.run.Run`, ``burn_in`` set, the key left
        out); ``paths``, ``steps``, ``burn_in``, ``seed`` read as attributes and are
        the run's keys of :meth:`to_dict`.
    execution : Execution or None
        Where it ran (not in :meth:`to_dict`: the table does not depend on it).
    key_fingerprint : str
    """

    cells: tuple[AttackCell, ...]
    noises: tuple[str, ...]
    eavesdroppers: tuple[str, ...]
    mu: dict
    J: dict
    oracle: dict
    certificate: dict
    certificate_steps: dict = field(repr=False)
    labelled_steps: dict = field(repr=False)
    floor_window: dict
    bracket: dict
    settling: dict
    settling_burn_in: int | None
    windows: dict
    trace_P_open_loop: float
    trace_P_bar: float
    gamma_e: Any
    gamma_bar: Any
    run: Run
    key_fingerprint: str
    execution: Execution | None = field(default=None, repr=False)

    @property
    def burn_in(self) -> int:
        """``run.burn_in`` (set)."""
        return self.run.burn_in or 0

    def cell(self, noise: str, eavesdropper: str) -> AttackCell:
        """The cell of one encoding and eavesdropper."""
        for c in self.cells:
            if c.noise == noise and c.eavesdropper == eavesdropper:
                return c
        raise KeyError(f"no cell ({noise}, {eavesdropper})")

    def __str__(self) -> str:
        best = [f"{nz}: mmse {self.cell(nz, 'mmse').ratio:.3f}" for nz in self.noises
                if any(c.noise == nz and c.eavesdropper == "mmse" for c in self.cells)]
        return (f"AttackTable({len(self.eavesdroppers)} eavesdroppers x {len(self.noises)} "
                f"encodings, {self.paths} paths x {self.steps} steps; ratios to tr P_OP: "
                f"{'; '.join(best) or 'no mmse row'})")

    def to_dict(self, *, series: bool = False) -> dict[str, Any]:
        """JSON-ready fields (``trace_P_open_loop``, ``J``, ``cells``, ``certificate``, ...)."""
        out: dict[str, Any] = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "cells":
                out["cells"] = [c.to_dict(series=series) for c in v]
            elif f.name in ("certificate_steps", "labelled_steps"):
                if series:
                    out[f.name] = {k: np.asarray(s).tolist() for k, s in v.items()}
            elif f.name == "run":
                out.update({k: getattr(self, k) for k in ("paths", "steps", "burn_in", "seed")})
            elif f.name == "execution":
                continue
            elif hasattr(v, "to_dict"):  # a Gilbert-Elliott channel
                out[f.name] = v.to_dict()
            else:
                out[f.name] = list(v) if isinstance(v, tuple) else v
        return out


def _column(ss: SteadyState, name: str, mu: float, gamma_e: float, eaves: tuple[str, ...],
            window: int, hypotheses: int = _HYPOTHESES_START,
            levels: dict[str, float] | None = None) -> EncodingColumn:
    kind, K = parse_encoding_name(name)
    P_cond = ss.P_open_loop - ss.P_bar
    if K is not None:  # "decoy:K"
        mu_c, Sig = decoy_mu(K), P_cond  # a decoy packet's marginal law
        rows = eaves
    else:
        mu_c = mu
        Sig = ss.P_bar if kind == "paper" else P_cond
        rows = tuple(e for e in eaves if e not in DECOY_ONLY)
    Sig = 0.5 * (Sig + Sig.T)
    kf = ss.filter
    model = EavesdropperModel(A=ss.plant.A, U=kf.K @ kf.innovation_cov @ kf.K.T,
                              P_cond=0.5 * (P_cond + P_cond.T), Sigma_noise=Sig, mu=mu_c,
                              decoys=K or 0, window=window, hypotheses=hypotheses,
                              gated_level=(levels or {}).get("gated"),
                              lr_level=(levels or {}).get("lr-gated"))
    return EncodingColumn(name=name, mu=mu_c, decoys=K or 0, L_noise=np.linalg.cholesky(Sig),
                          model=model, eavesdroppers=rows)


def _config(ss: SteadyState, columns: Sequence[EncodingColumn], *, gamma_e: float, key: bytes,
            seed: int, paths: int, steps: int, burn_in: int) -> AttackConfig:
    kf = ss.filter
    P_cond = ss.P_open_loop - ss.P_bar
    return AttackConfig(A=ss.plant.A, B_innov=kf.K @ np.linalg.cholesky(kf.innovation_cov),
                        L_state=np.linalg.cholesky(0.5 * (P_cond + P_cond.T)),
                        trace_P_bar=ss.trace_P_bar, trace_P_open_loop=ss.trace_P_open_loop,
                        gamma_e=gamma_e, columns=tuple(columns), key=key, seed=seed,
                        paths=paths, steps=steps, burn_in=burn_in,
                        W_factor=_weight_factor(ss))


def _weight_factor(ss: SteadyState) -> np.ndarray | None:
    """``F`` with ``F' F = W`` (the plant's error weight, docs/theory.md §11.3), or ``None``."""
    from eavesguard.models.linalg.factor import psd_factor

    W = ss.plant.W
    return None if W is None else np.ascontiguousarray(psd_factor(np.asarray(W, float)).T)


def _pilot_chunk(ss: SteadyState, col: EncodingColumn, *, gamma_e: float, key: bytes, seed: int,
                 steps: int, burn_in: int, paths: int) -> AttackChunk:
    """One column on the pilot: ``min(paths, BLOCK_PATHS)`` x ``min(steps, burn_in + 400)``."""
    cfg = _config(ss, [col], gamma_e=gamma_e, key=key, seed=seed,
                  paths=max(2, min(paths, BLOCK_PATHS)), steps=min(steps, burn_in + 400),
                  burn_in=burn_in)
    return run_attack_task(attack_tasks(cfg, blocks_per_task=1)[0])


def _pilot(ss: SteadyState, name: str, *, mu: float, gamma_e: float, key: bytes, seed: int,
           steps: int, burn_in: int, paths: int, window: int, hypotheses: int,
           memo: dict[tuple[int, int], float] | None = None) -> float:
    """The mmse error (x tr P_OP) of one column on the pilot paths.

    ``memo``: a dict of the sizes already run, ``(window, hypotheses) -> error``
    (:func:`choose_decoy_sizes` asks for some twice).
    """
    if memo is not None and (window, hypotheses) in memo:
        return memo[window, hypotheses]
    col = _column(ss, name, mu, gamma_e, ("mmse",), window, hypotheses)
    chunk = _pilot_chunk(ss, col, gamma_e=gamma_e, key=key, seed=seed, steps=steps,
                         burn_in=burn_in, paths=paths)
    value = float(chunk.path_mean[0][0].mean()) / ss.trace_P_open_loop
    if memo is not None:
        memo[window, hypotheses] = value
    return value


def choose_gate_levels(ss: SteadyState, name: str, eaves: Sequence[str], *, mu: float,
                       gamma_e: float, key: bytes, seed: int, steps: int, burn_in: int,
                       paths: int = BLOCK_PATHS) -> dict[str, float]:
    """The threshold of each gate in ``eaves`` with the least error on the pilot.

    Every level of :meth:`EavesdropperModel.gate_levels` runs on the pilot
    paths of :func:`choose_window` (the table's first block, shorter); the
    table then runs the chosen one only, a ninth of the work of running them all.

    Returns
    -------
    dict : ``{"gated": level, "lr-gated": level}`` for the gates in ``eaves``.
    """
    gates = tuple(e for e in ("gated", "lr-gated") if e in eaves)
    if not gates:
        return {}
    col = _column(ss, name, mu, gamma_e, gates, _WINDOW_START)
    chunk = _pilot_chunk(ss, col, gamma_e=gamma_e, key=key, seed=seed, steps=steps,
                         burn_in=burn_in, paths=paths)
    return {nm: float(col.model.gate_levels(nm)[int(np.argmin(m.mean(axis=0)))])
            for nm, m in zip(gates, chunk.path_mean[0], strict=True)}


def _grow(value, start, limit, tol) -> tuple[int, float]:
    """Double a size from ``start`` until ``value(size)`` moves by at most ``tol``."""
    prev, size = value(start), start
    while True:
        nxt = min(2 * size, limit)
        val = value(nxt)
        change = abs(val - prev)
        if change <= tol:
            return size, change
        if nxt == limit:
            return nxt, change
        prev, size = val, nxt


def choose_window(ss: SteadyState, name: str, *, mu: float, gamma_e: float, key: bytes,
                  seed: int, steps: int, burn_in: int,
                  paths: int = BLOCK_PATHS) -> tuple[int, float]:
    """Grow the mmse window ``W`` (doubling) until the pilot error stops moving.

    Pilot: ``min(paths, BLOCK_PATHS)`` paths, ``min(steps, burn_in + 400)`` steps, the same
    paths for every ``W``; stops when two windows differ by at most
    ``WINDOW_RTOL tr P_OP`` (decoy columns: at most :data:`DECOY_WINDOW_MAX`, with
    :data:`_HYPOTHESES_START` hypotheses).

    Returns
    -------
    (W, change) : the window and the last change of the pilot error (units of ``tr P_OP``).
    """
    limit = DECOY_WINDOW_MAX if parse_encoding_name(name)[0] == "decoy" else _WINDOW_MAX
    return _grow(lambda W: _pilot(ss, name, mu=mu, gamma_e=gamma_e, key=key, seed=seed,
                                  steps=steps, burn_in=burn_in, paths=paths, window=W,
                                  hypotheses=_HYPOTHESES_START),
                 _WINDOW_START, limit, WINDOW_RTOL)


def choose_hypotheses(ss: SteadyState, name: str, *, window: int, mu: float, gamma_e: float,
                      key: bytes, seed: int, steps: int, burn_in: int,
                      paths: int = BLOCK_PATHS) -> tuple[int, float]:
    """Grow the hypotheses ``M`` of the decoy mmse filter until the pilot error stops moving.

    Doubling from 8 to at most 64 on the pilot of :func:`choose_window`, until
    two sizes differ by at most ``HYPOTHESES_RTOL tr P_OP``.  Keeping fewer sets
    only raises the error, so the pilot errors fall towards the exact MMSE
    error and the one reported is an upper bound on it.

    Returns
    -------
    (M, change) : the hypotheses kept and the last change (units of ``tr P_OP``).
    """
    return _grow(lambda M: _pilot(ss, name, mu=mu, gamma_e=gamma_e, key=key, seed=seed,
                                  steps=steps, burn_in=burn_in, paths=paths, window=window,
                                  hypotheses=M),
                 _HYPOTHESES_START, _HYPOTHESES_MAX, HYPOTHESES_RTOL)


def choose_decoy_sizes(ss: SteadyState, name: str, *, mu: float, gamma_e: float, key: bytes,
                       seed: int, steps: int, burn_in: int, paths: int = BLOCK_PATHS,
                       window: int | None = None, hypotheses: int | None = None) -> dict:
    """The decoy filter's window ``W`` and sets ``M``, chosen together on the pilot.

    With a fixed number of sets a longer window spends them on older tracks,
    and the pilot error (an upper bound on the exact MMSE error: every pruned
    filter is an estimator) can rise (paper plant, ``decoy:4``: 0.96673 at
    ``W = 8``, 0.96681 at ``W = 16``, both with 16 sets).  So ``M`` is doubled
    from 8 at ``W = 8`` until the pilot error moves by at most
    :data:`HYPOTHESES_RTOL` (as :func:`choose_hypotheses`), then ``W`` is
    doubled (at most :data:`DECOY_WINDOW_MAX`) while that lowers the pilot
    error by more than :data:`HYPOTHESES_RTOL`.  A size given is kept.

    Returns
    -------
    dict : ``window``, ``change`` (how much doubling ``W`` would lower the pilot
    error; ``None`` when ``W`` was given), ``hypotheses``, ``hypotheses_change``
    (``None`` when ``M`` was given); units of ``tr P_OP``.
    """
    memo: dict = {}  # the same paths throughout: a size is run once

    def err(W: int, M: int) -> float:
        return _pilot(ss, name, mu=mu, gamma_e=gamma_e, key=key, seed=seed, steps=steps,
                      burn_in=burn_in, paths=paths, window=W, hypotheses=M, memo=memo)

    W = window or _WINDOW_START
    M, mchange = (hypotheses, None) if hypotheses is not None else _grow(
        lambda m: err(W, m), _HYPOTHESES_START, _HYPOTHESES_MAX, HYPOTHESES_RTOL)
    change = None
    if window is None:
        while 2 * W <= DECOY_WINDOW_MAX:
            change = err(W, M) - err(2 * W, M)
            if change <= HYPOTHESES_RTOL:
                break
            W *= 2
    return {"window": W, "change": change, "hypotheses": M, "hypotheses_change": mchange}


#: Cost of one column's pilots (the window, the decoy sets and the gates chosen on them)
#: in table path-steps per pilot path-step: i.i.d. and decoy columns, measured on the
#: paper example's default table (``benchmarks/report.md``, "attack progress").
PILOT_COST = {"iid": 0.5, "decoy": 2.2}


def pilot_weight(name: str, eaves: Sequence[str], *, paths: int, steps: int,
                 burn_in: int, window: int | None = None, hypotheses: int | None = None) -> int:
    """Expected cost of one column's pilots in table paths (0 when nothing is chosen on them).

    A pilot runs ``min(paths, BLOCK_PATHS)`` paths of ``min(steps, burn_in + 400)``
    steps (:func:`_pilot_chunk`) a few times (decoy columns more: their sets are grown
    too); :data:`PILOT_COST` is that work in table path-steps per pilot path-step.
    A ``window`` (and for decoys ``hypotheses``) given leaves only the gates' pilot.
    """
    decoy = parse_encoding_name(name)[0] == "decoy"
    sized = window is not None and (hypotheses is not None or not decoy)
    gates = bool({"gated", "lr-gated"} & set(eaves))
    if "mmse" in eaves and not sized:
        cost = PILOT_COST["decoy" if decoy else "iid"]
    elif gates:
        cost = 0.1  # the gates' pilot only: one run of two estimators
    else:
        return 0
    pilot_paths, pilot_steps = max(2, min(paths, BLOCK_PATHS)), min(steps, burn_in + 400)
    return max(1, round(cost * pilot_paths * pilot_steps / steps))


def _mixture_sizes(ss: SteadyState, name: str, eaves: tuple[str, ...], *, window: int | None,
                   hypotheses: int | None, **pilot: Any) -> dict:
    """The mmse window (and for decoys the hypotheses), given or grown; {} without mmse."""
    if "mmse" not in eaves:
        return {}
    if parse_encoding_name(name)[0] == "decoy":
        if window is not None and window > DECOY_WINDOW_MAX:  # before any pilot
            raise SpecError(f"the mmse window of a decoy encoding must be at most "
                            f"{DECOY_WINDOW_MAX}; got {window}")
        return choose_decoy_sizes(ss, name, window=window, hypotheses=hypotheses, **pilot)
    W, change = (window, None) if window is not None else choose_window(ss, name, **pilot)
    return {"window": W, "change": change}


def _cells(ss: SteadyState, cfg: AttackConfig, chunk: AttackChunk, J: dict[str, float],
           paths: int) -> list[AttackCell]:
    tr_op = ss.trace_P_open_loop
    cells = []
    for ci, col in enumerate(cfg.columns):
        means = chunk.path_mean[ci]
        mm = {nm: i for i, nm in enumerate(col.eavesdroppers)}.get("mmse")
        for ei, nm in enumerate(col.eavesdroppers):
            v = int(np.argmin(means[ei].mean(axis=0)))  # best threshold of a gate
            vals = means[ei][:, v]
            m, _, ci_ = mean_ci(vals, CONFIDENCE)
            ci_ = ci_ if ci_ is not None else (float("nan"), float("nan"))
            diff = None
            if mm is not None:
                dm, _, dci = mean_ci(vals - means[mm][:, 0], CONFIDENCE)
                diff = (dm, *(dci if dci is not None else (float("nan"),) * 2))
            s1 = chunk.step_sum[ci][ei][:, v] / STEP_SCALE * tr_op
            s2 = chunk.step_sq[ci][ei][:, v] / STEP_SQ_SCALE * tr_op**2
            sm = s1 / paths
            var = np.clip(s2 / paths - sm**2, 0.0, None) * paths / max(paths - 1, 1)
            levels = col.model.gate_levels(nm) if nm in ("gated", "lr-gated") else None
            cells.append(AttackCell(
                noise=col.name, eavesdropper=nm, mse=m, mse_ci=ci_, ratio=m / tr_op,
                gain=(tr_op - m) / (tr_op - J[col.name]),
                level=None if levels is None else float(levels[v]), diff_mmse=diff,
                step_mean=sm, step_se=np.sqrt(var / paths),
                gate=None if levels is None else gate_meaning(nm, float(levels[v]))))
    return cells


def _channel(value: Any, name: str, **ends: bool) -> Any:
    """A loss probability, or a point Gilbert-Elliott chain (docs/theory.md §10)."""
    if isinstance(value, GilbertElliott):
        if value.is_interval:
            raise SpecError(f"{name}: the attack table needs a point chain; got {value} "
                            "(use its nominal() or one of its vertices())")
        return value
    return as_probability(value, name, **ends)


def _legit_error(ss: SteadyState, channel: Any, mu: float) -> float:
    """Lemma 2's ``tr X`` (the user's ``J``; the oracle's error with the eavesdropper's
    channel, docs/theory.md §5), i.i.d. or over a chain (§10.2)."""
    if isinstance(channel, GilbertElliott):
        return float(markov_legit_error_trace(ss, channel, mu))
    return float(legit_error_trace(ss, channel, mu))
def gate_meaning(kind: str, level: float) -> str:
    """What a gate's threshold does: ``"threshold"``, or the packets an infinite one passes.

    ``gated`` accepts a packet when its distance ``d' G^-1 d`` is at most the
    level (``-inf``: none, ``inf``: all, the naive eavesdropper); ``lr-gated``
    when its log likelihood ratio is at least the level (``inf``: none,
    ``-inf``: all).  The text table and JSON say this in words: ``inf`` is no
    JSON number (it became ``null``).
    """
    if np.isfinite(level):
        return "threshold"
    accepts_all = (level > 0) == (kind == "gated")
    return "accepts every packet" if accepts_all else "rejects every packet"


#: Rows that follow the decoy tracks (no meaning on an i.i.d. column).
_DECOY_ONLY = ("tracks", "full")


def as_names(value: Any, what: str) -> list[str]:
    """A list of names from a sequence of strings or one comma-separated string."""
    if isinstance(value, str):
        return [v.strip() for v in value.split(",") if v.strip()]
    try:
        items = list(value)
    except TypeError:
        raise SpecTypeError(f"{what} must be a list of names (or one comma-separated string); "
                            f"got {type(value).__name__}") from None
    bad = [v for v in items if not isinstance(v, str)]
    if bad:
        raise SpecTypeError(f"{what} must be names (strings); got {bad[0]!r}")
    return items


def check_attack_request(ss: SteadyState, *, gamma_e: Any, gamma_bar: Any,
                         mu: float | None, noises: Any, eavesdroppers: Any,
                         paths: int | None = None, steps: int | None = None,
                         burn_in: int | None = None, seed: int | None = None,
                         key: bytes | str | None = None, window: int | None = None,
                         hypotheses: int | None = None, blocks_per_task: int = 4,
                         processes: int | None = None, concurrent: int = 1,
                         run: Run | None = None,
                         execution: Execution | None = None) -> dict[str, Any]:
    """Every argument of :func:`simulate_attack` checked, and the size refused if too large.

    Called by :func:`simulate_attack` and, before a cluster is started, by the
    API (:func:`eavesguard.reports.api.attack.attack`): a bad or too large
    request is refused in one line before any pilot, allocation or worker.
    ``mu`` may be ``None`` when every noise is ``decoy:K`` (their share is
    ``K / (K + 1)``).  ``concurrent``: tasks that run at once on a cluster.
    ``run`` / ``execution``: the run keywords (``paths``, ``steps``, ``burn_in``,
    ``seed``, ``key``) and ``processes`` as :class:`models.base.run.Run` /
    :class:`models.base.run.Execution` (no key: derived from the seed).

    Returns
    -------
    dict
        The validated values (``noises`` and ``eavesdroppers`` as tuples,
        ``key`` as bytes, ``processes`` resolved by
        :meth:`models.base.run.Execution.processes_for`), keyed by argument name,
        and ``run`` (without the key), ``execution``.

    Raises
    ------
    SpecError, SpecTypeError
        Naming the argument; sizes: :func:`models.eavesdroppers.sizes.check_attack_size`.
    """
    from eavesguard.models.eavesdroppers.estimators import EAVESDROPPERS

    run = settings(Run, run, "run", paths=paths, steps=steps, burn_in=burn_in, seed=seed,
                   key=key)  # burn_in None: the settling time, chosen by simulate_attack
    execution = settings(Execution, execution, "execution", processes=processes)
    ge = _channel(gamma_e, "gamma_e", low_open=False, high_open=True)
    gb = _channel(gamma_bar, "gamma_bar", low_open=False, high_open=True)
    paths = as_positive_int(run.paths, "paths", minimum=2)  # the attack's own: intervals
    steps, seed, burn_in = run.steps, run.seed, run.burn_in
    eaves = check_eavesdroppers(as_names(eavesdroppers if eavesdroppers is not None
                                       else EAVESDROPPERS, "eavesdroppers"))
    names = tuple(dict.fromkeys(as_names(noises, "noises")))
    if not names:
        raise SpecError("give at least one noise (paper, matched, decoy:K)")
    decoys = [parse_encoding_name(nm)[1] or 0 for nm in names]
    if all(decoys):  # decoy columns only: their share is K/(K+1), mu is not used
        mu = as_probability(mu, "mu", low_open=False) if mu is not None else 0.0
    else:
        mu = as_probability(mu, "mu (the noise share of the paper and matched columns)")
    labelled = [e for e in eaves if e in _DECOY_ONLY]
    if labelled and not any(decoys):
        raise SpecError(f"the eavesdropper(s) {', '.join(labelled)} run on decoy columns only "
                        f"(they follow the decoy tracks); the noises {', '.join(names)} have "
                        "none: add a decoy:K noise or choose other eavesdroppers")
    raw_key = key_from_seed(seed) if run.key is None else parse_key(run.key, "key")
    if window is not None:
        window = as_positive_int(window, "window")
    if hypotheses is not None:
        hypotheses = as_positive_int(hypotheses, "hypotheses")
        if hypotheses > HYPOTHESES_LIMIT:
            raise SpecError(f"hypotheses must be at most {HYPOTHESES_LIMIT} (the sets of a "
                            f"block of paths are held in memory); got {hypotheses}")
    blocks_per_task = as_positive_int(blocks_per_task, "blocks_per_task")
    processes = execution.processes_for(paths, steps)
    check_attack_size(paths=paths, steps=steps, n=ss.plant.A.shape[0], m=ss.plant.C.shape[0],
                      decoys=decoys, rows=len(eaves), blocks_per_task=blocks_per_task,
                      concurrent=max(processes, concurrent),
                      window=window, hypotheses=hypotheses)
    return {"gamma_e": ge, "gamma_bar": gb, "mu": mu, "noises": names,
            "eavesdroppers": eaves, "paths": paths, "steps": steps, "burn_in": burn_in,
            "seed": seed, "key": raw_key, "window": window, "hypotheses": hypotheses,
            "blocks_per_task": blocks_per_task, "processes": processes,
            "run": replace(run, key=None),
            "execution": replace(execution, processes=processes)}


def simulate_attack(ss: SteadyState, *, gamma_e: Any, gamma_bar: Any, mu: float,
                    noises: Sequence[str] = ("paper", "matched", "decoy:4"),
                    eavesdroppers: Sequence[str] | None = None, paths: int | None = None,
                    steps: int | None = None, burn_in: int | None = None,
                    seed: int | None = None, key: bytes | str | None = None,
                    window: int | None = None, hypotheses: int | None = None,
                    blocks_per_task: int | None = None, mapper: Mapper | None = None,
                    processes: int | None = None,
                    progress: Callable[[int, int, str], None] | None = None,
                    run: Run | None = None,
                    execution: Execution | None = None) -> AttackTable:
    """Every eavesdropper against every encoding on the same paths (docs/theory.md §5).

    Parameters
    ----------
    ss : SteadyState
        The plant's steady state (its noise choice is not used: each column has its own).
    gamma_e : float or GilbertElliott
        Eavesdropper's dropout probability, or its point Gilbert-Elliott chain
        (stationary at the switch, docs/theory.md §10).
    gamma_bar : float or GilbertElliott
        User's dropout probability under attack, or its chain (for the user's ``J``).
    mu : float
        Share of noise packets of the ``paper`` and ``matched`` columns (decoys:
        ``K / (K + 1)``), in ``(0, 1)``.
    noises : sequence of str
        ``"paper"``, ``"matched"``, ``"decoy:K"``.
    eavesdroppers : sequence of str, optional
        Rows (default all of :data:`models.eavesdroppers.estimators.EAVESDROPPERS`);
        ``tracks`` and ``full`` run on decoy columns only.
    paths, steps, seed : int
        Monte Carlo size (default 10,000 paths, 1,000 steps, seed 0).
    burn_in : int, optional
        Averages are over steps ``burn_in .. steps-1`` after the switch.  Default:
        the settling time of the labelled floor (the largest of the decoy columns'
        :func:`models.eavesdroppers.labelled.settling_steps`), or
        :data:`DEFAULT_BURN_IN` without decoy columns.
    key : bytes or str
        The indicator / track-choice key (hex string or bytes); ``None``: derived
        from the seed (:func:`models.system.indicator.key_from_seed`).
    window : int, optional
        The mmse window; ``None``: grown per encoding by :func:`choose_window`
        (decoy encodings: chosen with the sets by :func:`choose_decoy_sizes`).
    hypotheses : int, optional
        Sets kept by the decoy mmse filter; ``None``: chosen per decoy encoding by
        :func:`choose_decoy_sizes`.  The gates' thresholds are chosen on the same
        pilot (:func:`choose_gate_levels`).
    blocks_per_task : int, optional
        Blocks of :data:`models.eavesdroppers.attack.BLOCK_PATHS` paths per task
        (default 4; 1 with ``progress``, so that the bar moves every block).
    mapper : callable, optional
        ``mapper(fn, tasks) -> results in task order`` (:mod:`models.base.executors`,
        or a Dask mapper of :mod:`design.distributed`); default in-process.
    processes : int, optional
        Without a mapper: worker processes on this machine; ``None``:
        :func:`models.base.run.auto_processes` (the idle CPUs for long runs, the rule
        of the Monte Carlo engine).  The table does not depend on ``mapper``,
        ``processes`` or ``blocks_per_task``.
    progress : callable, optional
        ``progress(done, total, part)``, ``total`` known from the start: the paths
        plus :func:`pilot_weight` per column (the pilots choosing the mmse window and
        the gates' thresholds, in the cost of a table path), called before each
        column's pilots (``part = "pilot <column>"``), then as each task ends
        (``part = "paths"``).
    run : Run, optional
        ``paths``, ``steps``, ``burn_in``, ``seed`` and ``key`` as one
        :class:`models.base.run.Run` (its other fields are not used here).
    execution : Execution, optional
        ``processes`` and ``progress`` (a callable) as one
        :class:`models.base.run.Execution`.

    Returns
    -------
    AttackTable
    """
    from eavesguard.models.system.indicator import key_fingerprint

    execution = settings(Execution, execution, "execution", processes=processes,
                         progress=progress)
    if callable(execution.progress):
        progress = execution.progress
    if blocks_per_task is None:  # one block per task with a bar: it moves every block
        blocks_per_task = 1 if progress is not None else 4
    r = check_attack_request(ss, gamma_e=gamma_e, gamma_bar=gamma_bar, mu=mu, noises=noises,
                             eavesdroppers=eavesdroppers, paths=paths, steps=steps,
                             burn_in=burn_in, seed=seed, key=key, window=window,
                             hypotheses=hypotheses, blocks_per_task=blocks_per_task,
                             concurrent=getattr(mapper, "workers", 1), run=run,
                             execution=execution)
    ge, gb, mu, eaves, names = r["gamma_e"], r["gamma_bar"], r["mu"], r["eavesdroppers"], \
        r["noises"]
    paths, steps, burn_in, seed, raw_key = r["paths"], r["steps"], r["burn_in"], r["seed"], \
        r["key"]
    window, hypotheses, blocks_per_task, processes = r["window"], r["hypotheses"], \
        r["blocks_per_task"], r["processes"]
    decoys = {nm: parse_encoding_name(nm)[1] for nm in names}
    settling = {nm: settling_steps(ss, K, ge) for nm, K in decoys.items() if K}
    settled = max(settling.values()) if settling else None
    if burn_in is None:
        burn_in = settled if settled is not None else DEFAULT_BURN_IN
        if burn_in >= steps:
            raise SpecError(f"steps must exceed the burn-in, the settling time of the labelled "
                            f"floor ({burn_in} steps after the switch); got steps = {steps}: "
                            f"give steps > {burn_in} or a shorter burn_in")
    pilots = [pilot_weight(nm, eaves, paths=paths, steps=steps, burn_in=burn_in,
                           window=window, hypotheses=hypotheses) for nm in names]
    total = paths + sum(pilots)
    windows, columns = {}, []
    for i, nm in enumerate(names):
        if progress is not None and pilots[i]:
            progress(sum(pilots[:i]), total, f"pilot {nm}")
        info = _mixture_sizes(ss, nm, eaves, mu=mu, gamma_e=ge, key=raw_key, seed=seed,
                              steps=steps, burn_in=burn_in, paths=paths, window=window,
                              hypotheses=hypotheses)
        if info:
            windows[nm] = info
        levels = choose_gate_levels(ss, nm, eaves, mu=mu, gamma_e=ge, key=raw_key, seed=seed,
                                    steps=steps, burn_in=burn_in, paths=paths)
        columns.append(_column(ss, nm, mu, ge, eaves, info.get("window") or _WINDOW_START,
                               info.get("hypotheses") or _HYPOTHESES_START, levels))
    cfg = _config(ss, columns, gamma_e=ge, key=raw_key, seed=seed, paths=paths, steps=steps,
                  burn_in=burn_in)
    tasks = attack_tasks(cfg, blocks_per_task=blocks_per_task)
    pool = nullcontext(mapper) if mapper is not None else (
        process_pool_mapper(processes) if processes > 1 and len(tasks) > 1
        else nullcontext(serial_map))
    sizes = [min(paths, t.blocks.stop * BLOCK_PATHS) - t.blocks.start * BLOCK_PATHS
             for t in tasks]
    finished = [sum(pilots)]
    if progress is not None:
        progress(finished[0], total, "paths")

    def done(i: int) -> None:  # tasks may end in any order (a Dask cluster)
        if progress is not None:
            finished[0] += sizes[i]
            progress(finished[0], total, "paths")

    with pool as mapped:
        chunk = combine_chunks(mapped(run_attack_task, tasks, done=done))
    J = {c.name: _legit_error(ss, gb, c.mu) for c in columns}
    s = np.arange(steps)
    cells = tuple(_cells(ss, cfg, chunk, J, paths))
    dec = [c for c in columns if c.decoys]
    lab_steps = {c.name: labelled_floor_series(ss, c.decoys, ge, steps + 1)[1:]
                 for c in dec}  # step k of the table is s = k + 1
    window_floor = {nm: float(np.mean(v[burn_in:])) for nm, v in lab_steps.items()}
    bracket = {c.noise: [window_floor[c.noise], c.mse] for c in cells
               if c.noise in window_floor and c.eavesdropper == "mmse"}
    return AttackTable(
        cells=cells, noises=names, eavesdroppers=eaves,
        mu={c.name: c.mu for c in columns}, J=J,
        oracle={c.name: _legit_error(ss, ge, c.mu) for c in columns},
        certificate={c.name: {"labelled": labelled_floor(ss, c.decoys, ge),
                              "full": full_information_floor(ss, c.decoys)} for c in dec},
        certificate_steps={c.name: certificate_bound(ss, c.decoys, s) for c in dec},
        labelled_steps=lab_steps, floor_window=window_floor, bracket=bracket,
        settling=settling, settling_burn_in=settled,
        windows=windows, trace_P_open_loop=ss.trace_P_open_loop, trace_P_bar=ss.trace_P_bar,
        gamma_e=ge, gamma_bar=gb, run=replace(r["run"], burn_in=burn_in),
        key_fingerprint=key_fingerprint(raw_key), execution=r["execution"])

