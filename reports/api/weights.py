"""Where a plant weight ``W`` is used, and where it is refused (docs/theory.md §11.3)."""

from __future__ import annotations

from eavesguard.models.base.errors import SpecError
from eavesguard.models.system.spec import Spec

__all__ = ["require_unweighted"]


def require_unweighted(spec: Spec, what: str) -> None:
    """Refuse a plant weight ``W`` where the toolkit does not weight the errors yet.

    ``W`` (docs/theory.md §11.3) weights ``analyse``, ``design`` (analytic and LMI,
    robust, several plants, ``--transient``), ``simulate``, ``transient``, ``study``
    and ``report`` (without its attack table) on i.i.d. channels; the attack tables,
    the scheme-aware designs and bursty channels still use ``tr P``, so they refuse
    rather than mix the two.
    """
    weighted = [p.name for p in spec.plants if p.W is not None]
    if weighted:
        raise SpecError(f"{what} does not weight the errors yet: plant '{weighted[0]}' has a "
                        "weight W (its J, J_e and tr P_OP are tr(W P)); remove [plant] W for "
                        f"{what} (analyse, design, simulate, transient, study and report use it)")
