"""eavesguard design: optimisation of mu and h, threshold design, studies.

Imports ``models``; never ``reports`` (docs/architecture.md).  The LMI layer
(:mod:`design.lmi.problems`, cvxpy) is imported only when a design needs it.
"""

from __future__ import annotations

import importlib
from typing import Any

#: Exported name -> the module that defines it, imported on first access.
_EXPORTS: dict[str, str] = {
    "certify_mu": "eavesguard.design.mu.design",
    "design_mu": "eavesguard.design.mu.design",
    "design_mu_grid": "eavesguard.design.mu.design",
    "Certificate": "eavesguard.design.mu.results",
    "GridDesign": "eavesguard.design.mu.results",
    "MuDesign": "eavesguard.design.mu.results",
    "PlantDesign": "eavesguard.design.mu.results",
    "WorstCase": "eavesguard.design.mu.results",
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
