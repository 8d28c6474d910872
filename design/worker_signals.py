"""Dask worker preload: a worker process ignores SIGINT (the command closes it).

Passed as ``preload`` to the local cluster of :mod:`design.distributed`.  A
terminal's Ctrl-C goes to the whole process group; a worker that takes it
prints ``Process Dask Worker process (from Nanny)`` tracebacks after the
command's own ``eavesguard: interrupted``.  The command closes its cluster on
an interrupt, so the workers need not react to the signal themselves.
"""

from __future__ import annotations

import signal
import threading

__all__ = ["dask_setup"]


def dask_setup(worker: object) -> None:
    """Ignore SIGINT in this worker process (called by Dask when the worker starts)."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
