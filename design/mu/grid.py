"""Analytic design of ``mu`` over a whole grid of point channels at once.

For robustness studies (design/studies/channel_grid.py): the same closed-form feasible
interval and the same bisection on the sign of the slope as
:func:`design.mu.design.design_mu` (docs/theory.md §2, facts 1-3), batched over
every ``(gamma_bar, gamma_e)`` cell together; no LMIs (certify a chosen cell
with ``design_mu`` or ``certify_mu``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from eavesguard.design.mu.curves import EavesLine, PlantCurves
from eavesguard.design.mu.outer import bisect_supergradient, objective_and_slope
from eavesguard.design.mu.results import GridDesign
from eavesguard.design.settings import MU_TOL
from eavesguard.models.base.choices import Binding
from eavesguard.models.base.errors import SpecError, SpecTypeError
from eavesguard.models.expectations.analysis import admissible_interval
from eavesguard.models.expectations.steady import steady_state
from eavesguard.models.system.plant import PlantSpec
from eavesguard.models.system.spec import DesignSpec

__all__ = ["design_mu_grid"]

#: The default design (a frozen dataclass, safe to share).
DEFAULT_DESIGN = DesignSpec()


def design_mu_grid(plant: PlantSpec, *, gamma_bar: Any, gamma_e: Any,
                   design: DesignSpec = DEFAULT_DESIGN, noise: object = "paper") -> GridDesign:
    """Analytic designs of ``mu`` over a grid of point channels, all cells at once.

    Each cell equals :func:`design_mu` at that ``(gamma_bar, gamma_e)`` to
    ``1e-6`` in ``mu`` (same closed-form feasible interval; batched
    bisection on the slope sign over every cell together).  No LMIs: for
    studies over many channels; certify a chosen cell with :func:`design_mu`.

    Parameters
    ----------
    plant : PlantSpec
    gamma_bar, gamma_e : (Nb,), (Ne,) array_like
        User's dropout probabilities under attack; eavesdropper's dropout probabilities.
    design : DesignSpec
        ``aggregate`` is irrelevant (one plant).
    noise : {"paper", "matched"} or (n, n) array_like

    Returns
    -------
    GridDesign
        Arrays shaped ``(Nb, Ne)``; NaN and ``"infeasible"`` where no ``mu`` is admissible.
    """
    if not isinstance(plant, PlantSpec):
        raise SpecTypeError(f"plant must be a PlantSpec; got {type(plant).__name__}")
    gb = np.atleast_1d(np.asarray(gamma_bar, dtype=float))
    ge = np.atleast_1d(np.asarray(gamma_e, dtype=float))
    for arr, nm in ((gb, "gamma_bar"), (ge, "gamma_e")):
        if arr.ndim != 1 or not np.all((arr > 0) & (arr < 1)):
            raise SpecError(f"{nm} must be a 1-D array of probabilities in (0, 1); got {arr}")
    ss = steady_state(plant, noise)
    curves = PlantCurves(ss)
    tr = ss.trace_P_open_loop
    line = EavesLine(ss, ge)
    GB, GE = np.meshgrid(gb, ge, indexing="ij")
    c0 = np.broadcast_to(line.c0, GB.shape).ravel()
    s_e = np.broadcast_to(line.slope, GB.shape).ravel()
    gbf = GB.ravel()
    iv = admissible_interval(ss, gb[:, None], ge[None, :], legit_budget=design.legit_budget,
                             eaves_margin=design.eaves_margin)
    feas = ~iv.empty.ravel()
    lo_s, hi_s = np.where(feas, iv.lo.ravel(), 0.0), np.where(feas, iv.hi.ravel(), 0.0)

    def slope(mu: np.ndarray) -> np.ndarray:
        J, dJ = curves.J(gbf, mu)
        return objective_and_slope(design.objective, J, dJ, c0 + s_e * mu, s_e)[1]

    mu, binding, iters = bisect_supergradient(slope, lo_s, hi_s, tol=MU_TOL)
    J, _ = curves.J(gbf, mu)
    J_e = c0 + s_e * mu
    obj = objective_and_slope(design.objective, J, 0.0, J_e, 0.0)[0]
    nan = np.nan
    shape = GB.shape

    def cell(x: np.ndarray) -> np.ndarray:
        return np.where(feas, x, nan).reshape(shape)

    return GridDesign(gamma_bar=gb, gamma_e=ge,
                      mu_open_loop=((tr - c0) / s_e).reshape(shape),
                      mu=cell(mu), J=cell(J), J_e=cell(J_e), objective=cell(obj),
                      feasible_lo=cell(lo_s), feasible_hi=cell(hi_s),
                      binding=np.where(feas, binding, Binding.INFEASIBLE.value).reshape(shape),
                      objective_name=design.objective, design=dict(design.__dict__),
                      iterations=iters)
