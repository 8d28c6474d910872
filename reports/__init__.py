"""eavesguard reports: figures, tables, Markdown and HTML reports, and the CLI.

The top of the stack: imports ``models`` and ``design``.  Only this package
imports matplotlib (lazily, so ``eavesguard analyse`` stays fast).  The
command line is :func:`reports.cli.main`; the report writers are
:mod:`reports.document.build` (``eavesguard report``) and :mod:`reports.paper.reproduce`
(``eavesguard reproduce``), imported on use because they load matplotlib.
"""

from __future__ import annotations

from eavesguard._lazy import lazy_exports

#: Exported name -> the module that defines it, imported on first access.
_EXPORTS: dict[str, str] = {
    "main": "eavesguard.reports.cli",
}

__all__ = sorted(_EXPORTS)


__getattr__, __dir__ = lazy_exports(globals(), _EXPORTS)
