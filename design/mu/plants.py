"""What the design of ``mu`` asks of one plant: the protocols of a plant under design.

The searches of :mod:`design.mu` hold one object per plant and ask it the same
questions whatever the channel model: its steady state and ``tr P_OP``, the two targets
``(1 + eaves_margin) tr P_OP`` and ``legit_budget tr P_OP`` (docs/theory.md §2), the
smallest ``mu`` whose eavesdropper error reaches a level, and its feasible interval of
``mu``.  :class:`DesignPlant` is that protocol; three classes implement it:

* ``design.mu.design._Plant``: i.i.d. channels (points or intervals), analytic traces and
  the true worst case over a ``gamma_e`` interval;
* ``design.mu.outer.LmiPlant``: the same plant with every value an LMI optimum (the
  ``outer="lmi"`` search);
* ``design.mu.gilbert_elliott._MarkovPlant``: Gilbert-Elliott channels (docs/theory.md §10.4).

:class:`AnalyticPlant` adds what the certificates (:mod:`design.mu.certify`) and the LMI
search read and set on an i.i.d. plant.  A new plant class (an unstable plant, a new
channel model) implements :class:`DesignPlant` and the searches take it unchanged.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, runtime_checkable

if TYPE_CHECKING:
    from eavesguard.design.mu.worst_case import EavesWorstCase
    from eavesguard.models.expectations.steady import SteadyState

__all__ = ["DesignPlant", "AnalyticPlant"]


@runtime_checkable
class DesignPlant(Protocol):
    """One plant under the design of ``mu`` (docs/theory.md §2, Theorem 1).

    Attributes
    ----------
    name : str
        The plant's name.
    ss : SteadyState
        Its steady state (plant, sensor filter, noise covariance).
    tr : float
        ``tr P_OP``, the open-loop error (the confidentiality level, Theorem 1).
    target_e, target_j : float
        ``(1 + eaves_margin) tr P_OP`` and the user's budget ``legit_budget tr P_OP``.
    opts : dict or None
        Extra solver options of its LMIs.
    """

    @property
    def name(self) -> str: ...

    @property
    def ss(self) -> SteadyState: ...

    @property
    def tr(self) -> float: ...

    @property
    def target_e(self) -> float: ...

    @property
    def target_j(self) -> float: ...

    @property
    def opts(self) -> dict | None: ...

    def min_mu_for(self, level: float) -> float:
        """Smallest ``mu`` with ``J_e >= level`` (``inf`` or NaN when none)."""
        ...

    def interval(self) -> tuple[float, float]:
        """The feasible ``[lo, hi]`` of ``mu``; raises
        :class:`~models.base.errors.InfeasibleDesignError` naming the constraint."""
        ...


@runtime_checkable
class AnalyticPlant(DesignPlant, Protocol):
    """An i.i.d.-channel plant under design, as the certificates and the LMI search see it.

    Attributes
    ----------
    gb_vertices, ge_vertices : tuple of float
        The ends of the ``gamma_bar`` and ``gamma_e`` intervals (one value for a point).
    gb_worst : float
        The worst ``gamma_bar`` (its upper end: ``J`` grows with it).
    robust_e : bool
        Whether ``gamma_e`` is an interval (then ``worst`` is its true worst case).
    worst : EavesWorstCase
        The true worst case of ``J_e`` over the ``gamma_e`` interval (``robust_e`` only).
    J_at_zero, J_e_at_one : float
        ``J(0)`` at ``gb_worst`` and ``J_e(1)``: the infeasibility checks of :meth:`check`.
    lo, hi, mu_open_loop : float
        Set by :meth:`interval`: the feasible interval and the smallest ``mu`` with
        ``J_e >= tr P_OP``.
    """

    gb_vertices: tuple[float, ...]
    ge_vertices: tuple[float, ...]
    gb_worst: float
    robust_e: bool
    worst: EavesWorstCase
    J_at_zero: float
    J_e_at_one: float
    lo: float
    hi: float
    mu_open_loop: float

    def check(self) -> None:
        """Raise when a constraint alone is infeasible (from ``J(0)`` and ``J_e(1)``)."""
        ...
