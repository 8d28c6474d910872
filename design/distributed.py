"""Dask for the chunked computations: one place for the client code.

:func:`dask_mapper` yields a mapper in the sense of :mod:`models.base.executors`
(``mapper(fn, tasks, *, done=None)`` returns ``[fn(t) for t in tasks]`` in
task order) that runs the tasks on Dask:

* ``workers = N``: a new ``distributed.LocalCluster`` of ``N`` worker
  processes (one thread each) on the loopback interface, closed on exit;
* ``scheduler = ADDRESS``: an existing Dask scheduler (its workers must
  have eavesguard installed);
* ``client``: an existing ``distributed.Client`` (left open on exit).

The results come back in task order whatever order the workers finish in,
so a computation whose tasks do not depend on where they run (the Monte
Carlo chunks of :func:`models.montecarlo.engine.simulate`, the row batches of
:func:`design.studies.channel_grid.run_study`) gives the same bits as in-process.  Every
failure to start or reach a cluster is a :class:`ClusterError` with one
line saying what to do.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any

from eavesguard.models.base.errors import EavesguardError
from eavesguard.models.base.executors import (  # re-exported: the cluster's rules
    DEFAULT_TIMEOUT,
    MAX_TIMEOUT,
    check_cluster_args,
    max_workers,
)

__all__ = ["ClusterError", "DaskMapper", "dask_mapper", "max_workers", "check_cluster_args",
           "DEFAULT_TIMEOUT", "MAX_TIMEOUT"]

class ClusterError(EavesguardError, ConnectionError):
    """The Dask cluster could not be started or reached."""


@contextmanager
def _sigint_blocked() -> Iterator[None]:
    """Start a local cluster's processes with SIGINT blocked, so they never see a Ctrl-C.

    A Ctrl-C at a terminal goes to the whole process group: Dask's worker
    processes printed tracebacks (``Process Dask Worker process (from Nanny)``,
    ``AssertionError: Status.init``, or a ``KeyboardInterrupt`` inside their
    imports) after the command's own line.  Blocking SIGINT in the calling
    thread is not enough: the processes are spawned from the cluster's event-loop
    threads, whose signal mask is their own (measured: SIGINT unblocked there), so
    each spawn (:class:`multiprocessing.popen_spawn_posix.Popen`) blocks it in the
    thread that forks, for the fork only.  The child keeps the mask through
    ``exec``; a Ctrl-C stays pending in it until the preload
    :mod:`eavesguard.design.worker_signals` ignores SIGINT, which discards it.  In
    the main thread a Ctrl-C during the start is held and delivered when the mask
    is restored, so it still interrupts the command (which closes the cluster).
    The cluster's logs are silenced below CRITICAL: workers closed under a running
    heartbeat log ``Failed to communicate with scheduler`` errors (a task's own
    error still reaches the command as the task's exception).
    """
    import signal
    import threading

    block = getattr(signal, "pthread_sigmask", None)
    if block is None or threading.current_thread() is not threading.main_thread():
        yield
        return
    from multiprocessing import popen_spawn_posix

    spawner = popen_spawn_posix.Popen
    launch = getattr(spawner, "_launch")  # noqa: B009 - a private method, typed as such

    def blocked_launch(self: Any, process_obj: Any) -> Any:
        old = block(signal.SIG_BLOCK, {signal.SIGINT})
        try:
            return launch(self, process_obj)
        finally:
            block(signal.SIG_SETMASK, old)

    old = block(signal.SIG_BLOCK, {signal.SIGINT})
    setattr(spawner, "_launch", blocked_launch)  # noqa: B010
    try:
        yield
    finally:
        setattr(spawner, "_launch", launch)  # noqa: B010
        block(signal.SIG_SETMASK, old)


def _client(workers: int | None, scheduler: str | None, timeout: float):
    """A Dask client and the cluster it owns (or None), with clear errors."""
    try:
        from distributed import Client, LocalCluster
    except ModuleNotFoundError:
        raise ClusterError("Dask is not installed: install eavesguard[distributed] "
                           "(dask[distributed]) or run in-process") from None
    if scheduler is not None:
        try:
            return Client(scheduler, timeout=timeout), None
        except (OSError, TimeoutError, ValueError) as exc:
            text = " ".join(str(exc).split()) or type(exc).__name__
            raise ClusterError(
                f"cannot reach the Dask scheduler at {scheduler[:200]!r} within {timeout:g} s "
                f"({text[:300]}); start one with 'dask scheduler' or use --workers N") from None
    try:
        with _sigint_blocked():  # the workers never see a terminal's Ctrl-C
            cluster = LocalCluster(n_workers=workers, processes=True, threads_per_worker=1,
                                   host="127.0.0.1", dashboard_address=":0",  # any free port
                                   silence_logs=logging.CRITICAL,  # see _sigint_blocked
                                   preload=["eavesguard.design.worker_signals"])
        return Client(cluster, timeout=timeout), cluster
    except (OSError, TimeoutError, RuntimeError) as exc:
        raise ClusterError(f"cannot start a Dask LocalCluster of {workers} workers: "
                           f"{' '.join(str(exc).split())[:300]}") from None


class DaskMapper:
    """A mapper (:mod:`models.base.executors`) on a Dask client.

    Attributes
    ----------
    client : distributed.Client
    workers : int
        Workers of the cluster when it was opened (at least 1).
    backend : str
        ``"dask-local"`` (a local cluster, or a given client) or ``"dask-scheduler"``.
    """

    def __init__(self, client: Any, backend: str) -> None:
        self.client, self.backend = client, backend
        self.workers = max(1, len(client.scheduler_info().get("workers", {})))

    def __call__(self, fn: Callable[[Any], Any], tasks: Sequence[Any], *,
                 done: Callable[[int], None] | None = None) -> list:
        """``[fn(t) for t in tasks]`` on the cluster, in task order; ``done(i)`` as each ends."""
        from distributed import as_completed

        futures = {self.client.submit(fn, task, pure=False): i for i, task in enumerate(tasks)}
        results: list[Any] = [None] * len(futures)
        for fut in as_completed(list(futures)):
            i = futures[fut]
            results[i] = fut.result()
            if done is not None:
                done(i)
        return results


@contextmanager
def dask_mapper(*, scheduler: str | None = None, workers: int | None = None,
                client: Any = None, timeout: float = DEFAULT_TIMEOUT) -> Iterator[DaskMapper]:
    """A :class:`DaskMapper` on a new local cluster, a scheduler or a given client.

    Parameters
    ----------
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:port``).
    workers : int, optional
        Start a ``LocalCluster`` of this many worker processes (default when
        neither ``scheduler`` nor ``client`` is given: Dask's default size).
    client : distributed.Client, optional
        Use this client (tests share one cluster this way); it stays open.
    timeout : float
        Seconds to wait for the scheduler, finite and above 0.

    Yields
    ------
    DaskMapper

    Raises
    ------
    SpecError
        A bad choice of arguments (:func:`check_cluster_args`).
    ClusterError
        Dask missing, the scheduler unreachable, or the cluster not started.
    """
    timeout = check_cluster_args(workers=workers, scheduler=scheduler, client=client,
                                 timeout=timeout)
    if client is not None:
        yield DaskMapper(client, "dask-local")
        return
    own, cluster = _client(workers, scheduler, timeout)
    try:
        yield DaskMapper(own, "dask-local" if scheduler is None else "dask-scheduler")
    finally:
        own.close()
        if cluster is not None:
            cluster.close()
