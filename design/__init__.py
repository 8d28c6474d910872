"""eavesguard design: optimisation of mu and h, threshold design, studies.

Imports ``models``; never ``reports`` (docs/architecture.md).  The LMI layer
(:mod:`design.lmi.problems`, cvxpy) is imported only when a design needs it.
"""

from __future__ import annotations

from eavesguard._lazy import lazy_exports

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


__getattr__, __dir__ = lazy_exports(globals(), _EXPORTS)
