"""Result dataclasses of the design of ``mu``: certificates, worst cases, designs."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from eavesguard.models.base.choices import Outer

if TYPE_CHECKING:  # the certificates' and thresholds' modules load cvxpy or are loaded on use
    from eavesguard.design.lmi.pieces import EavesPieces
    from eavesguard.design.threshold.design import ThresholdDesign
from eavesguard.models.base.records import record_dict

__all__ = ["Certificate", "WorstCase", "PlantDesign", "MuDesign", "GridDesign"]


def _arr(M: np.ndarray | None) -> list | None:
    return None if M is None else np.asarray(M).tolist()


@dataclass(frozen=True)
class Certificate:
    """LMI certificates of one plant at the designed ``mu``, checked with numpy.

    Attributes
    ----------
    J_upper : float
        Certified ``J <= J_upper`` on every ``gamma_bar`` of the channel
        (``X >= E[P]``, Lemma 2; rigorous after the eigenvalue correction).
    J_e_lower : float
        Certified ``J_e >= J_e_lower`` on every ``gamma_e`` (``Y <= E[P^e]``, Lemma 3).
    X, Y : (n, n) ndarray
        The certificate matrices.
    gamma_bar_vertices, gamma_e_vertices : tuple of float
        Channel values at which the LMIs are imposed (one, or both interval ends).
    min_eig_X, min_eig_Y : tuple of float
        Smallest eigenvalue of each LMI slack, computed with numpy (>= 0 up to rounding).
    slack_X, slack_Y : tuple of float
        Relative Frobenius norms of the slacks (0 for a tight certificate).
    J_reference, J_e_reference : float
        Independent values the bounds are checked against: the analytic
        ``J``, ``J_e`` (:mod:`models.expectations.steady`) for a point channel; the
        dense worst case over the interval for an interval channel.
    J_gap, J_e_gap : float
        ``J_upper - J_reference`` and ``J_e_reference - J_e_lower`` (``>= 0``
        for a valid certificate; ``~0`` for a point channel).
    valid : bool
        Both bounds hold against the references (relative ``CERT_RTOL``).
    solver, status : str
        Solver and status (the worse of the two LMIs).
    inaccurate : bool
        Whether either solve was inaccurate (flagged, retried with SCS).
    pieces : design.eaves_pieces.EavesPieces or None
        For a ``gamma_e`` interval: the subdivided certificate (pieces, their
        bounds, the certified bound and the true worst case, gap <= 1e-6);
        ``Y`` is then the critical piece's ``Y(g)`` at its smaller-trace end.
    """

    J_upper: float
    J_e_lower: float
    X: np.ndarray = field(repr=False)
    Y: np.ndarray = field(repr=False)
    gamma_bar_vertices: tuple[float, ...]
    gamma_e_vertices: tuple[float, ...]
    min_eig_X: tuple[float, ...]
    min_eig_Y: tuple[float, ...]
    slack_X: tuple[float, ...]
    slack_Y: tuple[float, ...]
    J_reference: float
    J_e_reference: float
    J_gap: float
    J_e_gap: float
    valid: bool
    solver: str
    status: str
    inaccurate: bool
    pieces: EavesPieces | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (matrices as nested lists)."""
        return {"J_upper": self.J_upper, "J_e_lower": self.J_e_lower, "X": _arr(self.X),
                "Y": _arr(self.Y), "gamma_bar_vertices": list(self.gamma_bar_vertices),
                "gamma_e_vertices": list(self.gamma_e_vertices),
                "min_eig_X": list(self.min_eig_X), "min_eig_Y": list(self.min_eig_Y),
                "slack_X": list(self.slack_X), "slack_Y": list(self.slack_Y),
                "J_reference": self.J_reference, "J_e_reference": self.J_e_reference,
                "J_gap": self.J_gap, "J_e_gap": self.J_e_gap, "valid": self.valid,
                "solver": self.solver, "status": self.status, "inaccurate": self.inaccurate,
                "pieces": None if self.pieces is None else self.pieces.to_dict()}


@dataclass(frozen=True)
class WorstCase:
    """True worst case over the channel intervals (analytic traces).

    Attributes
    ----------
    J : float
        ``max J`` over ``points`` values of ``gamma_bar`` in its interval
        (the top end: ``J`` increases with ``gamma_bar``).
    gamma_bar : float
        Where it is attained.
    J_e : float
        ``min J_e`` over the ``gamma_e`` interval, exact (dense grid and
        Newton, :mod:`design.mu.worst_case`; ``J_e`` is not monotone in
        ``gamma_e``: interior minima are found, not assumed away).
    gamma_e : float
        Where it is attained.
    objective : float
        The design objective at that worst case.
    points : int
        Points per interval.
    J_gap, J_e_gap : float
        Certified bound minus truth: ``J_upper - J`` and ``J_e - J_e_lower``.
    budget_met, confidentiality_met : bool
        The constraints hold at the true worst case.
    mu_open_loop : float
        True worst-case confidentiality threshold: the smallest ``mu`` with
        ``J_e(gamma_e, mu) >= tr P_OP`` for every ``gamma_e`` in its interval,
        i.e. ``max_gamma_e mu_OP(gamma_e)`` (Theorem 1 at the worst
        ``gamma_e``; Newton on the concave worst case, :mod:`design.mu.worst_case`).
        NaN if no ``mu < 1`` reaches it.
    gamma_e_threshold : float
        The ``gamma_e`` where that threshold is attained.
    mu_open_loop_certified : float
        A ``mu`` from which the subdivided LMI certificate proves
        ``J_e >= tr P_OP`` on the whole interval
        (:func:`design.mu.certify.certified_threshold`).
    mu_open_loop_gap : float
        ``mu_open_loop_certified - mu_open_loop`` (``>= 0``, of the order of
        the certificate's tolerance).
    feasible_lo, feasible_lo_certified, feasible_lo_gap : float
        The same for the lower end of the feasible interval (the level
        ``(1 + eaves_margin) tr P_OP``); the upper end (budget) has no gap:
        its worst case is the ``gamma_bar`` upper end exactly (design.lmi).
    """

    J: float
    gamma_bar: float
    J_e: float
    gamma_e: float
    objective: float
    points: int
    J_gap: float
    J_e_gap: float
    budget_met: bool
    confidentiality_met: bool
    mu_open_loop: float = float("nan")
    gamma_e_threshold: float = float("nan")
    mu_open_loop_certified: float = float("nan")
    mu_open_loop_gap: float = float("nan")
    feasible_lo: float = float("nan")
    feasible_lo_certified: float = float("nan")
    feasible_lo_gap: float = float("nan")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return dict(self.__dict__)


@dataclass(frozen=True)
class PlantDesign:
    """One plant of a (possibly multi-plant) design at the shared ``mu``.

    Attributes
    ----------
    name : str
    J, J_e : float
        Point channel: analytic ``J(mu)``, ``J_e(mu)``.  Interval channel:
        the true worst case (``J`` at the top of the ``gamma_bar`` interval,
        ``min_g J_e``); the certified bounds are in ``certificate``.
    mu_open_loop : float
        Smallest ``mu`` with ``J_e >= tr P_OP`` (Theorem 1; for an interval
        channel at the worst ``gamma_e``; the certified one is in ``worst_case``).
    trace_P_open_loop : float
    objective : float
        This plant's objective at ``mu``.
    feasible : (float, float)
        This plant's own interval of ``mu`` meeting both constraints.
    certificate : Certificate
    worst_case : WorstCase or None
    """

    name: str
    J: float
    J_e: float
    mu_open_loop: float
    trace_P_open_loop: float
    objective: float
    feasible: tuple[float, float]
    certificate: Certificate
    worst_case: WorstCase | None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {"name": self.name, "J": self.J, "J_e": self.J_e,
                "mu_open_loop": self.mu_open_loop, "trace_P_open_loop": self.trace_P_open_loop,
                "objective": self.objective, "feasible": list(self.feasible),
                "certificate": self.certificate.to_dict(),
                "worst_case": None if self.worst_case is None else self.worst_case.to_dict()}


@dataclass(frozen=True)
class MuDesign:
    """The designed noise probability ``mu`` (eq:muchoice) and how it was obtained.

    Attributes
    ----------
    mu : float
        Designed ``mu``, within ``1e-6`` of the optimum (bracket ``MU_TOL``).
    J, J_e : float
        Of the critical plant (see :class:`PlantDesign` for their meaning).
    mu_open_loop : float
        Largest ``mu_OP`` over the plants: the shared Theorem-1 threshold,
        for an interval channel at the worst ``gamma_e`` (the true worst
        case; ``worst_case.mu_open_loop_certified`` is where the LMI
        certificate proves it).
    feasible : (float, float)
        Shared interval of ``mu`` meeting every plant's constraints at the
        true worst case over the channel intervals.
    objective : float
        Aggregated objective value at ``mu``.
    objective_name, aggregate : str
        ``"difference"``/``"relative"``; ``"min"``/``"sum"``.
    binding : {"budget", "confidentiality", "none"}
        Which constraint decides ``mu`` (``"none"``: interior optimum).
    binding_plant : str or None
        The plant whose constraint binds.
    critical_plant : str
        The plant with the smallest objective (the worst plant).
    certificate : Certificate
        Of the critical plant; every plant's is in ``plants``.
    solver, status : str
        Of the certificate LMIs (``"CLARABEL"``; ``"optimal"``).
    method : str
        How the outer search ran: bisection only, or (objective
        ``"relative"``, aggregate ``"sum"``, two or more plants) the dense
        grid with its size, or the LMI outer search.
    iterations : int
        Outer iterations.
    verification : dict
        Grid check of the optimum (:func:`design.mu.outer.verification_grid`).
    timings : dict
        Seconds per stage.
    worst_case : WorstCase or None
        For interval channels: the critical plant's true worst case, with
        ``mu_open_loop``/``feasible_lo`` (and their certified values and gaps)
        shared over the plants like ``mu_open_loop``/``feasible`` above (the
        largest over the plants; each plant's own are in ``plants``).
    plants : tuple of PlantDesign
    threshold : ThresholdDesign or None
        Detector threshold ``h`` (design.threshold), when the detector has a target.
    notes : tuple of str
    robust : bool
        Whether the channel had intervals.
    channel, design : dict
        The inputs.
    noise : str
    outer : {"analytic", "lmi"}
        Which outer search ran (``design_mu(outer=...)``).
    decoys : int or None
        With ``noise = "decoy"``: the designed number of decoy tracks ``K``,
        ``mu = K / (K + 1)`` (docs/theory.md §5.4).
    lmi_counts : dict
        LMI solves in this design (from :func:`design.lmi.problems.solve_counts`):
        ``solves`` and ``compilations`` (a compilation is a solve for which
        cvxpy built a new parametric program; every other solve is a DPP
        re-solve), the same restricted to the outer search
        (``outer_solves``, ``outer_compilations``), and ``outer_evaluations``
        (slope evaluations of the LMI outer search; 0 for ``"analytic"``).
    """

    mu: float
    J: float
    J_e: float
    mu_open_loop: float
    feasible: tuple[float, float]
    objective: float
    objective_name: str
    aggregate: str
    binding: str
    binding_plant: str | None
    critical_plant: str
    certificate: Certificate
    solver: str
    status: str
    method: str
    iterations: int
    verification: dict
    timings: dict
    worst_case: WorstCase | None
    plants: tuple[PlantDesign, ...]
    threshold: ThresholdDesign | None
    notes: tuple[str, ...]
    robust: bool
    channel: dict
    design: dict
    noise: str
    outer: str = Outer.ANALYTIC
    lmi_counts: dict = field(default_factory=dict)
    decoys: int | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of the fields (a field added later is in it too)."""
        return record_dict(self)


@dataclass(frozen=True)
class GridDesign:
    """Analytic designs over a grid of point channels (for robustness studies).

    Arrays are shaped ``(len(gamma_bar), len(gamma_e))``.

    Attributes
    ----------
    gamma_bar, gamma_e : (Nb,), (Ne,) ndarray
        The channel values.
    mu_open_loop : ndarray
        ``mu_OP`` (Theorem 1) per cell.
    mu, J, J_e, objective : ndarray
        The design per cell; NaN where infeasible.
    feasible_lo, feasible_hi : ndarray
        Interval of admissible ``mu`` per cell (NaN where empty).
    binding : ndarray of str
        ``"budget"``, ``"confidentiality"``, ``"none"`` or ``"infeasible"``.
    objective_name : str
    design : dict
    iterations : int
    """

    gamma_bar: np.ndarray
    gamma_e: np.ndarray
    mu_open_loop: np.ndarray
    mu: np.ndarray
    J: np.ndarray
    J_e: np.ndarray
    objective: np.ndarray
    feasible_lo: np.ndarray
    feasible_hi: np.ndarray
    binding: np.ndarray
    objective_name: str
    design: dict
    iterations: int

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (NaN stays NaN here; ``reports.output`` prints it as null)."""
        out = {k: np.asarray(getattr(self, k)).tolist() for k in
               ("gamma_bar", "gamma_e", "mu_open_loop", "mu", "J", "J_e", "objective",
                "feasible_lo", "feasible_hi", "binding")}
        out.update(objective_name=self.objective_name, design=dict(self.design),
                   iterations=self.iterations, method="analytic batched bisection")
        return out
