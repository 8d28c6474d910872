"""eavesguard reports: figures, tables, Markdown and HTML reports, and the CLI.

The top of the stack: imports ``models`` and ``design``.  Only this package
imports matplotlib (lazily, so ``eavesguard analyse`` stays fast).  The
command line is :func:`reports.cli.main`; the report writers are
:mod:`reports.document.build` (``eavesguard report``) and :mod:`reports.paper.reproduce`
(``eavesguard reproduce``), imported on use because they load matplotlib.
"""

from __future__ import annotations

import importlib
from typing import Any

#: Exported name -> the module that defines it, imported on first access.
_EXPORTS: dict[str, str] = {
    "main": "eavesguard.reports.cli",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    """Import an exported name on first use (PEP 562), so the layer loads light."""
    try:
        module = _EXPORTS[name]
    except KeyError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    """The exported names, nothing the module uses internally."""
    return sorted(__all__)
