"""eavesguard design: optimisation of mu and h, threshold design, studies.

Imports ``models``; never ``reports`` (docs/theory.md §7).  The LMI layer
(:mod:`design.lmi`, cvxpy) is imported only when a design needs it.
"""

from .mu_design import certify_mu, design_mu, design_mu_grid
from .results import Certificate, GridDesign, MuDesign, PlantDesign, WorstCase

__all__: list[str] = [
    "design_mu",
    "design_mu_grid",
    "certify_mu",
    "MuDesign",
    "GridDesign",
    "PlantDesign",
    "Certificate",
    "WorstCase",
]
