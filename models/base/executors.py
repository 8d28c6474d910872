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

import math
import multiprocessing
import os
import signal
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, ThreadPoolExecutor, wait
from contextlib import contextmanager
from typing import Any

from eavesguard.models.base.errors import SpecError

__all__ = ["Mapper", "serial_map", "process_pool_mapper", "thread_pool_mapper", "elastic_map",
           "available_cpus", "idle_cpus", "shared_map", "max_workers", "check_cluster_args",
           "DEFAULT_TIMEOUT", "MAX_TIMEOUT"]

#: Seconds to wait for a scheduler (or for a local cluster to start).
DEFAULT_TIMEOUT = 10.0
#: Longest wait accepted: a day.  (Python's clocks overflow near 9.2e9 s; 1e300 s was an
#: ``OverflowError`` after the cluster had started.)
MAX_TIMEOUT = 86_400.0

#: ``mapper(fn, tasks, *, done=None) -> list`` (results in task order).
Mapper = Callable[..., list]


def available_cpus() -> int:
    """CPUs this process may run on (its affinity mask where the system has one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # pragma: no cover - no affinity on this system
        return max(1, os.cpu_count() or 1)


def _cpu_times(cpus: set[int]) -> tuple[float, float] | None:
    """``(idle, total)`` jiffies of ``cpus`` from ``/proc/stat`` (None where it is missing)."""
    try:
        with open("/proc/stat") as f:
            lines = f.read().splitlines()
    except OSError:
        return None
    idle = total = 0.0
    for line in lines:
        name, _, rest = line.partition(" ")
        if name.startswith("cpu") and name[3:].isdigit() and int(name[3:]) in cpus:
            t = [float(x) for x in rest.split()[:8]]
            idle += t[3] + t[4]  # idle, iowait
            total += sum(t)
    return (idle, total) if total > 0 else None


def idle_cpus(interval: float = 0.05) -> float:
    """How many of this process's CPUs were idle over the next ``interval`` seconds.

    Sampled from ``/proc/stat`` on the CPUs of the affinity mask (0.0 to
    :func:`available_cpus`); the CPU time of this process over the interval counts as
    idle (its own threads, such as BLAS threads still spinning after a product, are
    not another job).  Where there is no ``/proc/stat``: the CPUs less the 1-minute
    load average.
    """
    try:
        cpus = set(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - no affinity on this system
        cpus = set(range(os.cpu_count() or 1))
    first = _cpu_times(cpus)
    if first is not None:
        own0, wall0 = time.process_time(), time.perf_counter()
        time.sleep(interval)
        second = _cpu_times(cpus)
        own = (time.process_time() - own0) / max(time.perf_counter() - wall0, 1e-9)
        if second is not None and second[1] > first[1]:
            idle = len(cpus) * (second[0] - first[0]) / (second[1] - first[1])
            return min(float(len(cpus)), idle + own)
    try:
        return max(0.0, available_cpus() - os.getloadavg()[0])
    except (AttributeError, OSError):  # pragma: no cover
        return float(available_cpus())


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
    with _process_pool(processes) as pool:
        yield _pool_mapper(pool)


@contextmanager
def _process_pool(processes: int) -> Iterator[ProcessPoolExecutor]:
    """A pool of worker processes, stopped at once on an exception (e.g. Ctrl-C)."""
    methods = multiprocessing.get_all_start_methods()
    ctx = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
    pool = ProcessPoolExecutor(max_workers=processes, mp_context=ctx,
                               initializer=_ignore_sigint)
    try:
        yield pool
    except BaseException:  # e.g. Ctrl-C: stop the workers now rather than finish their chunks
        workers = list((getattr(pool, "_processes", None) or {}).values())  # CPython's
        for proc in workers:
            proc.terminate()
        _end_results(pool, workers)
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


def _end_results(pool: ProcessPoolExecutor, workers: list) -> None:
    """Once the stopped workers are gone, close this process's end of their result pipe.

    A worker stopped while it was sending a result leaves half a message in the
    pipe; the pool's manager thread would wait for the rest for ever, and the
    interpreter, which joins that thread at exit, with it (the process never
    ended after a Ctrl-C).  With every writer closed the read ends at the end of
    the pipe, which the manager takes as a broken pool, and it stops.
    """
    for proc in workers:
        proc.join(2.0)  # a terminated worker ends within milliseconds
    writer = getattr(getattr(pool, "_result_queue", None), "_writer", None)
    if writer is not None and not any(proc.is_alive() for proc in workers):
        writer.close()


#: Tasks queued per worker process of :func:`shared_map` (one running, one waiting).
_IN_FLIGHT = 2


def _ready(prepare: Callable[[], Any] | None) -> None:
    """A worker's first task: import and load what the real tasks need."""
    if prepare is not None:
        prepare()


def shared_map(fn: Callable[[Any], Any], tasks: Sequence[Any], processes: int, *,
               done: Callable[[int], None] | None = None,
               prepare: Callable[[], Any] | None = None) -> list:
    """Run the tasks in this process and on ``processes - 1`` worker processes, results in order.

    This process starts on the first tasks at once; each worker first runs
    ``prepare()`` (imports, compiled code: with its interpreter about half a
    second or more), and only then gets tasks, at most two at a time, taken
    from the end of the list, while this process takes the rest from the
    front.  So a worker that starts late or runs on a busy CPU takes fewer
    tasks, and the whole is never slower than this process alone by more
    than the two tasks a worker holds.  ``fn`` and ``prepare`` must be picklable.
    """
    out: list[Any] = [None] * len(tasks)
    pending = deque(range(len(tasks)))
    with _process_pool(processes - 1) as pool:
        pings = {pool.submit(_ready, prepare) for _ in range(processes - 1)}
        running: dict[Any, int] = {}

        def collect(futures) -> None:
            for fut in futures:
                i = running.pop(fut)
                out[i] = fut.result()
                if done is not None:
                    done(i)

        while pending or running:
            ready = sum(1 for ping in pings if ping.done() and ping.result() is None)
            while pending and len(running) < _IN_FLIGHT * ready:
                i = pending.pop()
                running[pool.submit(fn, tasks[i])] = i
            collect([fut for fut in running if fut.done()])
            if pending:
                i = pending.popleft()
                out[i] = fn(tasks[i])
                if done is not None:
                    done(i)
            elif running:
                collect(wait(list(running), return_when=FIRST_COMPLETED).done)
        for ping in pings:
            ping.cancel()
    return out


def _ignore_sigint() -> None:
    """Worker processes leave Ctrl-C to the parent (which stops them): no tracebacks."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextmanager
def thread_pool_mapper(threads: int) -> Iterator[Mapper]:
    """A mapper on ``threads`` threads of this process (numpy releases the GIL in parts)."""
    with ThreadPoolExecutor(max_workers=threads) as pool:
        yield _pool_mapper(pool)


def elastic_map(fn: Callable[[Any], Any], tasks: Sequence[Any], helpers: Callable[[], int], *,
                done: Callable[[int], None] | None = None) -> tuple[list, int]:
    """Run the tasks on this thread at once and on ``helpers()`` more threads as they come.

    ``helpers`` runs on its own thread while this one already works (it may measure
    the idle CPUs, :func:`idle_cpus`, for 50 ms without delaying the start); the
    threads it asks for share the remaining tasks, so a late one takes fewer.  An
    error (or a ``KeyboardInterrupt``) on any thread stops the others taking tasks
    and is raised here once they have finished the ones they hold.

    Returns
    -------
    (results, threads) : (list, int)
        The results in task order, and the threads that ran (this one included).
    """
    results: list[Any] = [None] * len(tasks)
    pending, lock = iter(range(len(tasks))), threading.Lock()
    errors: list[BaseException] = []

    def take() -> int | None:
        with lock:
            return None if errors else next(pending, None)

    def work() -> None:
        try:
            while (i := take()) is not None:
                results[i] = fn(tasks[i])
                if done is not None:
                    done(i)
        except BaseException as exc:  # noqa: BLE001 - raised again on the calling thread
            with lock:
                errors.append(exc)

    threads: list[threading.Thread] = []

    def recruit() -> None:
        for _ in range(max(0, helpers()) if not errors else 0):
            t = threading.Thread(target=work, daemon=True)
            threads.append(t)
            t.start()

    recruiter = threading.Thread(target=recruit, daemon=True)
    recruiter.start()
    try:
        work()
        recruiter.join()
        for t in threads:
            t.join()
    except BaseException as exc:  # e.g. Ctrl-C while waiting: the helpers stop taking tasks
        with lock:
            errors.append(exc)
        raise
    if errors:
        raise errors[0]
    return results, 1 + len(threads)


def max_workers() -> int:
    """Largest ``workers`` of a local cluster: ``4 * os.cpu_count()``, at most 64.

    More worker processes than this only add start-up time and memory (each is a
    Python process); a request above it is refused rather than left to hang.
    """
    return min(64, 4 * (os.cpu_count() or 1))


def check_cluster_args(*, workers: int | None = None, scheduler: str | None = None,
                       client: Any = None, timeout: float = DEFAULT_TIMEOUT) -> float:
    """Refuse a bad choice of cluster before any work; return ``timeout`` as a float.

    Raises
    ------
    SpecError
        More than one of ``workers``, ``scheduler``, ``client``; ``workers``
        not an integer in ``[1, max_workers()]``; ``timeout`` not a finite
        positive number of seconds.
    """
    if sum(x is not None for x in (workers, scheduler, client)) > 1:
        raise SpecError("give at most one of workers (a local cluster), scheduler (an address) "
                        "or client")
    if workers is not None and not (isinstance(workers, int) and not isinstance(workers, bool)
                                    and workers >= 1):
        raise SpecError(f"workers must be a positive integer; got {workers!r}")
    if workers is not None and workers > max_workers():
        raise SpecError(f"workers must be at most {max_workers()} (4 x the {os.cpu_count()} "
                        f"CPUs, at most 64); got {workers}: use fewer workers, or --scheduler "
                        "for a larger cluster")
    if isinstance(timeout, bool) or not isinstance(timeout, (int, float)) \
            or not math.isfinite(timeout) or timeout <= 0:
        raise SpecError(f"the Dask timeout must be a finite number of seconds above 0; got "
                        f"{timeout!r} (e.g. --timeout 30)")
    if timeout > MAX_TIMEOUT:
        raise SpecError(f"the Dask timeout must be at most {MAX_TIMEOUT:,.0f} s (a day; the "
                        f"clocks of asyncio and the sockets overflow far beyond it); got "
                        f"{timeout:.4g} s (e.g. --timeout 30)")
    return float(timeout)
