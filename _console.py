"""The ``eavesguard`` console script: Ctrl-C handled before the heavy imports.

The command line imports numpy, scipy and the command modules before it
runs; a Ctrl-C during that first half second must end as every interrupt
does, with one line ``eavesguard: interrupted`` and exit status 130, not a
Python traceback from inside an import.  So this module (imported through
the light package ``__init__``, nothing else) installs a SIGINT handler
that writes the line and exits at once, then imports the CLI.
:func:`eavesguard.reports.cli.main` restores Python's handler (a
``KeyboardInterrupt`` it turns into the same line) once the command runs,
so that cleanups (temporary report folders, Dask clusters) still run.
"""

from __future__ import annotations

from ._interrupt import EXIT_INTERRUPTED, INTERRUPTED, run_console

__all__ = ["entry_point", "INTERRUPTED", "EXIT_INTERRUPTED"]


def _load_main():
    from eavesguard.reports.cli import main

    return main


def entry_point() -> None:
    """Console-script entry point (``[project.scripts]``): :func:`run_console`."""
    run_console(_load_main)
