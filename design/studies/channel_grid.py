"""Robustness studies: the design of ``mu`` over a grid of channel qualities.

For every pair ``(gamma_bar, gamma_e)`` of a grid, the study reports
``mu_OP`` (Theorem 1), the designed ``mu`` (NaN where no ``mu`` meets the
user budget and the confidentiality constraint), ``J`` and ``J_e`` at it
(eq:tracelegitimate, eq:treavesdropper) and which constraint binds.  The
numbers come from :func:`design.mu.design.design_mu_grid` (vectorised
analytic design); this module only splits the grid into row batches and
runs them in-process or on a Dask cluster:

* in-process (default): batches of rows of ``gamma_bar`` in this process;
* ``workers = N``: a ``distributed.LocalCluster`` of ``N`` worker
  processes on the loopback interface;
* ``scheduler = ADDRESS``: an existing Dask scheduler (its workers must
  have eavesguard installed).

Each cell depends on its own channel only; the grid is split into the same
row batches (:data:`DEFAULT_TASKS`) in every backend, so in-process and Dask
give bit-identical numbers (with more than four workers, three batches per
worker: equal to the design's bisection tolerance).  A few large tasks per
worker keep the Dask overhead (about 2 ms per task, docs/numerics.md)
negligible.

Cells with ``gamma_bar <= gamma`` (the attack must degrade the user's
channel, eq:legitchannel) are not studied: such a grid is rejected with an
error naming the smallest admissible value.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from eavesguard.design.distributed import ClusterError, check_cluster_args, dask_mapper, max_workers
from eavesguard.models.base.errors import EavesguardError, SpecError
from eavesguard.models.base.executors import serial_map
from eavesguard.models.base.records import record_dict
from eavesguard.models.system.plant import PlantSpec
from eavesguard.models.system.spec import DesignSpec

__all__ = ["parse_grid", "StudyResult", "StudyClusterError", "run_study", "MAX_GRID_POINTS",
           "MAX_STUDY_POINTS",
           "DEFAULT_TASKS", "max_workers"]

#: Largest number of points on one grid axis.
MAX_GRID_POINTS = 2000
#: Most points of a whole grid (1000 x 1000), measured on the paper plant: each point keeps
#: about a kilobyte of results and work arrays and takes about 40 us (600 x 600: 14 s over
#: the start-up, 320 MB over the baseline).
MAX_STUDY_POINTS = 10**6
STUDY_BYTES_PER_POINT = 1024
STUDY_SECONDS_PER_POINT = 4e-5
#: Row batches of a study on up to four workers (the same split in every backend, so that
#: in-process and Dask give bit-identical numbers; more workers get three batches each).
DEFAULT_TASKS = 12
#: Values of ``StudyResult.binding``.


#: The Dask cluster could not be started or reached (the name studies raised before).
StudyClusterError = ClusterError


def parse_grid(text: str, name: str) -> np.ndarray:
    """Parse a grid ``LO:HI:N`` into ``N`` evenly spaced points from ``LO`` to ``HI``.

    Parameters
    ----------
    text : str
        ``"LO:HI:N"`` with ``0 < LO < HI < 1`` (dropout probabilities) and an
        integer ``2 <= N <= MAX_GRID_POINTS``.
    name : str
        Flag name for messages (``"--gamma-bar"``).

    Returns
    -------
    values : (N,) ndarray

    Raises
    ------
    SpecError
        Malformed text, ``LO >= HI``, values outside ``(0, 1)`` or a bad ``N``.
    """
    parts = str(text).split(":")
    if len(parts) != 3:
        raise SpecError(f"{name} must be LO:HI:N (e.g. 0.3:0.9:25); got {text!r}")
    try:
        lo, hi = float(parts[0]), float(parts[1])
    except ValueError:
        raise SpecError(f"{name} must be LO:HI:N with numbers LO and HI; got {text!r}") from None
    try:
        num = int(parts[2])
    except ValueError:
        raise SpecError(f"{name} must be LO:HI:N with an integer N; got {text!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise SpecError(f"{name} must have finite LO and HI; got {text!r}")
    if not (0.0 < lo < 1.0 and 0.0 < hi < 1.0):
        raise SpecError(f"{name} values must be dropout probabilities in (0, 1); got {text!r}")
    if lo == hi:
        raise SpecError(f"{name} must have LO < HI (a range, not one value); got LO = HI = "
                        f"{lo:g}: widen it, e.g. {max(lo - 0.1, lo / 2):g}:"
                        f"{min(hi + 0.1, (1 + hi) / 2):g}:{num}")
    if not lo < hi:
        raise SpecError(f"{name} must have LO < HI; got LO = {lo:g}, HI = {hi:g} "
                        f"(write {hi:g}:{lo:g}:{num})")
    if not 2 <= num <= MAX_GRID_POINTS:
        raise SpecError(f"{name} needs N between 2 and {MAX_GRID_POINTS} points; got N = {num}")
    return np.linspace(lo, hi, num)


@dataclass(frozen=True)
class StudyResult:
    """The design of ``mu`` on a channel grid; arrays are ``(len(gamma_bar), len(gamma_e))``.

    Attributes
    ----------
    gamma_bar, gamma_e : (nb,), (ne,) ndarray
        Grid axes: the user's dropout probability under attack (rows) and
        the eavesdropper's dropout probability (columns).
    mu_open_loop : (nb, ne) ndarray
        ``mu_OP`` of Theorem 1 at each cell.
    mu : (nb, ne) ndarray
        Designed ``mu``; NaN where infeasible.
    J, J_e : (nb, ne) ndarray
        User's and naive eavesdropper's expected error traces at ``mu``; NaN
        where infeasible.
    binding : (nb, ne) ndarray of str
        ``'budget'``, ``'confidentiality'``, ``'none'`` or ``'infeasible'``.
    plant : str
        Plant name.
    gamma : float
        The spec's pre-attack dropout probability (every ``gamma_bar`` exceeds it).
    trace_P_open_loop : float or None
        ``tr P_OP`` of the plant, for normalised displays.
    design : DesignSpec
        Budget, margin and objective used.
    noise : str
        Noise choice of the encoding.
    backend : str
        ``"in-process"``, ``"dask-local"`` or ``"dask-scheduler"``.
    workers : int
        Worker processes used (1 in-process).
    tasks : int
        Row batches computed.
    seconds : float
        Wall time of the computation.
    """

    gamma_bar: np.ndarray
    gamma_e: np.ndarray
    mu_open_loop: np.ndarray
    mu: np.ndarray
    J: np.ndarray
    J_e: np.ndarray
    binding: np.ndarray
    plant: str
    gamma: float
    trace_P_open_loop: float | None
    design: DesignSpec
    noise: str
    backend: str
    workers: int
    tasks: int
    seconds: float = field(compare=False)

    @property
    def feasible_fraction(self) -> float:
        """Fraction of cells with a feasible design."""
        return float(np.mean(np.isfinite(self.mu)))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of the fields (grids as nested lists, NaN as ``None``) and the
        feasible fraction."""
        def grid(a: np.ndarray) -> list:
            return [[None if not np.isfinite(v) else float(v) for v in row] for row in a]
        out = record_dict(self)
        out.update({k: grid(getattr(self, k)) for k in ("mu_open_loop", "mu", "J", "J_e")},
                   gamma_bar=self.gamma_bar.tolist(), gamma_e=self.gamma_e.tolist(),
                   binding=self.binding.tolist(), feasible_fraction=self.feasible_fraction)
        return out


def _rows(plant: PlantSpec, gamma_bar: np.ndarray, gamma_e: np.ndarray, design: DesignSpec,
          noise: object) -> dict[str, np.ndarray]:
    """One task: the grid design for a batch of ``gamma_bar`` rows (runs on a worker)."""
    from eavesguard.design.mu.design import design_mu_grid

    g = design_mu_grid(plant, gamma_bar=gamma_bar, gamma_e=gamma_e, design=design, noise=noise)
    shape = (len(gamma_bar), len(gamma_e))
    return {"mu_open_loop": np.broadcast_to(np.asarray(g.mu_open_loop, float), shape).copy(),
            "mu": np.asarray(g.mu, float).reshape(shape),
            "J": np.asarray(g.J, float).reshape(shape),
            "J_e": np.asarray(g.J_e, float).reshape(shape),
            "binding": np.asarray(g.binding, dtype=str).reshape(shape)}


def _rows_task(task: tuple) -> dict[str, np.ndarray]:
    """One mapper task (:mod:`models.base.executors`): :func:`_rows` on its arguments."""
    return _rows(*task)


def _tasks(plant: PlantSpec, gb: np.ndarray, ge: np.ndarray, design: DesignSpec,
           noise: object, n_tasks: int) -> list[tuple]:
    """The grid split into about ``n_tasks`` batches of whole ``gamma_bar`` rows."""
    n_rows = gb.size
    return [(plant, gb[rows], ge, design, noise) for rows in
            np.array_split(np.arange(n_rows), max(1, min(n_rows, n_tasks))) if rows.size]


def run_study(plant: PlantSpec, *, gamma_bar: np.ndarray, gamma_e: np.ndarray,
              gamma: float = 0.0, design: DesignSpec | None = None, noise: object = "paper",
              workers: int | None = None, scheduler: str | None = None,
              client: Any = None, timeout: float = 10.0, tasks_per_worker: int = 3,
              progress: Callable[[int, int], None] | None = None) -> StudyResult:
    """Design ``mu`` on every cell of a channel grid (the ``eavesguard study`` command).

    Parameters
    ----------
    plant : PlantSpec
        The plant.
    gamma_bar, gamma_e : (nb,), (ne,) array_like
        Grid axes, dropout probabilities in ``(0, 1)``; every ``gamma_bar``
        must exceed ``gamma``.
    gamma : float
        Pre-attack dropout probability of the user.
    design : DesignSpec, optional
        Budget, margin and objective (default ``DesignSpec()``).
    noise : str or (n, n) array_like
        Noise covariance choice of the encoding.
    workers : int, optional
        Run on a new ``LocalCluster`` of this many worker processes.
    scheduler : str, optional
        Run on the Dask scheduler at this address (``tcp://host:port``).
    client : distributed.Client, optional
        Run on this existing client (tests share one cluster this way).
    timeout : float
        Seconds to wait for the scheduler.
    tasks_per_worker : int
        Row batches per worker (a few large tasks).
    progress : callable, optional
        Called as ``progress(done, total)`` after each batch.

    Returns
    -------
    StudyResult
    """
    design = DesignSpec() if design is None else design
    gb = np.asarray(gamma_bar, dtype=float).ravel()
    ge = np.asarray(gamma_e, dtype=float).ravel()
    check_cluster_args(workers=workers, scheduler=scheduler, client=client, timeout=timeout)
    if gb.size < 1 or ge.size < 1:
        raise SpecError("the study grid is empty: give at least one gamma_bar and one gamma_e")
    if gb.size * ge.size > MAX_STUDY_POINTS:
        side = math.isqrt(MAX_STUDY_POINTS)
        raise SpecError(
            f"the study grid has {gb.size:,} x {ge.size:,} = {gb.size * ge.size:,} points, above "
            f"the limit of {MAX_STUDY_POINTS:,} (about {STUDY_BYTES_PER_POINT:,} bytes and "
            f"{STUDY_SECONDS_PER_POINT * 1e6:.0f} us each: about "
            f"{MAX_STUDY_POINTS * STUDY_BYTES_PER_POINT / 2**30:.1f} GiB and "
            f"{MAX_STUDY_POINTS * STUDY_SECONDS_PER_POINT / 60:.0f} minutes at the limit); the "
            f"largest square grid is {side:,} x {side:,}, or {MAX_STUDY_POINTS // ge.size:,} "
            f"gamma_bar points with these {ge.size:,} gamma_e points")
    if float(gb.min()) <= gamma:
        raise SpecError(f"every gamma_bar of the study must exceed the spec's channel.gamma = "
                        f"{gamma:g} (the attack degrades the user's channel, eq:legitchannel); "
                        f"got gamma_bar from {gb.min():g}: start the grid above {gamma:g}")
    start = time.perf_counter()
    finished = [0]

    def batch_done(i: int) -> None:
        finished[0] += 1
        if progress is not None:
            progress(finished[0], len(tasks))

    if workers is None and scheduler is None and client is None:
        backend, n_workers = "in-process", 1
        tasks = _tasks(plant, gb, ge, design, noise, DEFAULT_TASKS)
        parts = serial_map(_rows_task, tasks, done=batch_done)
    else:
        with dask_mapper(workers=workers, scheduler=scheduler, client=client,
                         timeout=timeout) as mapper:
            backend, n_workers = mapper.backend, mapper.workers
            tasks = _tasks(plant, gb, ge, design, noise,
                           max(DEFAULT_TASKS, n_workers * tasks_per_worker))
            parts = mapper(_rows_task, tasks, done=batch_done)
    cat = {k: np.concatenate([p[k] for p in parts], axis=0) for k in parts[0]}
    tr_op = None
    try:
        from eavesguard.models.expectations.steady import steady_state

        tr_op = steady_state(plant, noise).trace_P_open_loop
    except EavesguardError:  # pragma: no cover - the grid design already validated the plant
        tr_op = None
    return StudyResult(gamma_bar=gb, gamma_e=ge, mu_open_loop=cat["mu_open_loop"], mu=cat["mu"],
                       J=cat["J"], J_e=cat["J_e"], binding=cat["binding"], plant=plant.name,
                       gamma=float(gamma), trace_P_open_loop=tr_op, design=design,
                       noise=noise if isinstance(noise, str) else "matrix", backend=backend,
                       workers=n_workers, tasks=len(tasks),
                       seconds=time.perf_counter() - start)
