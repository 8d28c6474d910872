"""eavesguard reports: figures, tables, Markdown and HTML reports, and the CLI.

The top of the stack: imports ``models`` and ``design``.  Only this package
imports matplotlib (lazily, so ``eavesguard analyse`` stays fast).  The
command line is :func:`reports.cli.main`; the report writers are
:mod:`reports.report` (``eavesguard report``) and :mod:`reports.reproduce`
(``eavesguard reproduce``), imported on use because they load matplotlib.
"""

from .cli import main

__all__ = ["main"]
