"""Mappers: where the tasks of a chunked computation run.

A chunked computation of the models layer (the Monte Carlo chunks of
:func:`models.montecarlo.engine.simulate`, the attack tables of the scheme-aware
work) is a list of picklable tasks and a function of one task.  A *mapper*
runs it::

    results = mapper(fn, tasks)            # == [fn(t) for t in tasks]
    results = mapper(fn, tasks, done=cb)   # cb(i) once task i has finished

and returns the results **in task order**, wherever it ran them, so a
computation whose tasks do not depend on the mapper gives the same bits on
every mapper.  ``fn`` must be a module-level function (picklable) when the
mapper runs tasks in other processes.

Mappers here: :func:`serial_map` (this process) and
:func:`process_pool_mapper` (a pool of local worker processes).  A Dask
mapper lives in :mod:`design.distributed` (the models layer never imports
Dask).
"""

from __future__ import annotations

import multiprocessing
import os
import signal
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from contextlib import contextmanager
from typing import Any

__all__ = ["Mapper", "serial_map", "process_pool_mapper", "thread_pool_mapper",
           "available_cpus"]

#: ``mapper(fn, tasks, *, done=None) -> list`` (results in task order).
Mapper = Callable[..., list]


def available_cpus() -> int:
    """CPUs this process may run on (its affinity mask where the system has one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # pragma: no cover - no affinity on this system
        return max(1, os.cpu_count() or 1)


def serial_map(fn: Callable[[Any], Any], tasks: Sequence[Any], *,
               done: Callable[[int], None] | None = None) -> list:
    """Run the tasks one after the other in this process."""
    out = []
    for i, task in enumerate(tasks):
        out.append(fn(task))
        if done is not None:
            done(i)
    return out


def _pool_mapper(pool) -> Mapper:
    def mapper(fn: Callable[[Any], Any], tasks: Sequence[Any], *,
               done: Callable[[int], None] | None = None) -> list:
        futures = [pool.submit(fn, task) for task in tasks]
        out = []
        for i, fut in enumerate(futures):
            out.append(fut.result())
            if done is not None:
                done(i)
        return out

    return mapper


@contextmanager
def process_pool_mapper(processes: int) -> Iterator[Mapper]:
    """A mapper on a pool of ``processes`` worker processes (``forkserver``, else ``spawn``).

    Each worker starts its own interpreter (about half a second), so this pays
    off for long computations.  Tasks reach the workers by pickling on this
    machine.  As with any ``multiprocessing`` code, a script using this must
    guard its entry point with ``if __name__ == "__main__":``.
    """
    methods = multiprocessing.get_all_start_methods()
    ctx = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
    pool = ProcessPoolExecutor(max_workers=processes, mp_context=ctx,
                               initializer=_ignore_sigint)
    try:
        yield _pool_mapper(pool)
    except BaseException:  # e.g. Ctrl-C: stop the workers now rather than finish their chunks
        workers = getattr(pool, "_processes", None) or {}  # pid -> process (CPython)
        for proc in list(workers.values()):
            proc.terminate()
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


def _ignore_sigint() -> None:
    """Worker processes leave Ctrl-C to the parent (which stops them): no tracebacks."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextmanager
def thread_pool_mapper(threads: int) -> Iterator[Mapper]:
    """A mapper on ``threads`` threads of this process (numpy releases the GIL in parts)."""
    with ThreadPoolExecutor(max_workers=threads) as pool:
        yield _pool_mapper(pool)
