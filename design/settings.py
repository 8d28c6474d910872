"""Named tolerances and sizes of the design layer (cvxpy keeps ``settings.py``).

Change a value here, not at the call site.
"""

from __future__ import annotations

#: ``mu`` is kept in ``[0, 1 - MU_UPPER_MARGIN]`` (models.tolerances, shared with the
#: feasible interval of :func:`models.expectations.analysis.admissible_interval`).
from eavesguard.models.base.tolerances import MU_UPPER_MARGIN  # noqa: F401

#: Width of the final bracket of the outer bisection in ``mu`` (the design
#: promises the optimum to 1e-6; the bracket is far tighter).
MU_TOL = 1e-11

#: Final bracket width of the LMI-driven outer search (``design_mu(outer="lmi")``)
#: and of its budget end: each step is an LMI re-solve, and the LMI values are
#: accurate to ~1e-9 relative, so 1e-7 (error <= 5e-8 in mu, inside the
#: promised 1e-6) rather than MU_TOL.
LMI_MU_TOL = 1e-7


#: Relative tolerance accepted when a certified bound is compared with an
#: analytic or densely evaluated value, and when a constraint is checked.
CERT_RTOL = 1e-7

#: Points per channel interval of the dense worst-case evaluation.
WORST_CASE_POINTS = 201

#: Grid of the analytic verification of every design (a check), and of the
#: grid-then-bisect search used only for objective "relative" with aggregate
#: "sum" over two or more plants (the one possibly multimodal case).
VERIFY_POINTS = 1025
MULTIMODAL_POINTS = 2049

#: Dense grid in ``gamma_e`` of the true worst case of ``J_e`` over an interval,
#: before the Newton refinement (:mod:`design.mu.worst_case`).
GAMMA_E_POINTS = 257

#: The certified lower bound on ``J_e`` over a ``gamma_e`` interval must come
#: within this relative tolerance of the true worst case (:mod:`design.lmi.pieces`).
EAVES_CERT_RTOL = 1e-6

#: Most pieces the ``gamma_e`` interval may be cut into for that certificate.
EAVES_MAX_PIECES = 64
