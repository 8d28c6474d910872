"""Result objects of the Python API (:mod:`eavesguard.reports.api.commands`), one per command.

Each wraps the layer's own result and adds what the command reports beside
it (the spec's ``source``, notes, the analytic references of a simulation).
``to_dict()`` is built from the fields (:func:`~eavesguard.models.base.records.record_dict`)
and is exactly what the command prints with ``--json``; ``str()`` is a short
summary.  Heavy modules are not imported here: the wrapped types are only
annotations.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from eavesguard.models.base.records import record_dict
from eavesguard.reports.api import tables as _tables
from eavesguard.reports.api.display import Display
from eavesguard.reports.api.tables import Table

if TYPE_CHECKING:
    from eavesguard.design.against.results import AgainstDesign
    from eavesguard.design.mu.results import MuDesign
    from eavesguard.design.studies.channel_grid import StudyResult
    from eavesguard.design.threshold.design import ThresholdDesign
    from eavesguard.models.expectations.analysis import Analysis
    from eavesguard.models.montecarlo.engine import SimulationResult
    from eavesguard.reports.api.guarantees import Guarantees
    from eavesguard.reports.paper.reproduce import Reproduction

__all__ = ["AnalyseResult", "DesignResult", "ThresholdResult", "SimulateResult",
           "StudyRun", "ReproduceResult"]

_FLAT = {"flatten": True}


def _g(x: float | None) -> str:
    return "-" if x is None else f"{x:.6g}"


def _analysis_line(a: Any) -> str:
    """One plant's analysis in a line (an unstable plant's has no ``P_OP``, §13)."""
    if not getattr(a, "stable", True):
        J = "undefined (diverges)" if a.J is None else f"{a.J:.6g}"
        return (f"{a.plant}: unstable (rho(A) = {a.spectral_radius:.6g}), J = {J} at mu = "
                f"{a.mu:g} (mu_max = {a.mu_max:.6g}), oracle error at T = {a.horizon}: "
                f"{a.oracle_error:.6g}; tr P_OP undefined (unstable plant)")
    return (f"{a.plant}: J = {a.J:.6g}, naive J_e = {a.J_e:.6g} at mu = {a.mu:g} "
            f"(tr P_OP = {a.trace_P_open_loop:.6g}, mu_OP = {a.mu_open_loop:.6g})")


@dataclass(frozen=True, repr=False)
class AnalyseResult(Display):
    """Steady-state analysis of every plant of a spec (:func:`eavesguard.analyse`).

    Attributes
    ----------
    plants : tuple of Analysis
        One analysis per plant, at the same ``mu``.
    source : str
        Where the spec came from.
    """

    plants: tuple[Analysis, ...]
    source: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict: one plant's fields at the top level, or ``{"plants": [...]}``."""
        d = record_dict(self)
        if len(self.plants) == 1:
            return {**d.pop("plants")[0], **d}
        return d

    def tables(self) -> list[Table]:
        """``eavesguard analyse``'s tables: per plant, the quantities and per-state variances."""
        return [t for a in self.plants for t in _tables.analysis_tables(a)]

    def __str__(self) -> str:
        return "\n".join(_analysis_line(a) for a in self.plants)


@dataclass(frozen=True, repr=False)
class DesignResult(Display):
    """The designed ``mu`` (and ``h``) of a spec (:func:`eavesguard.design`).

    Attributes
    ----------
    design : MuDesign, MarkovMuDesign or AgainstDesign
        The design; ``design.mu`` always; ``design.feasible``,
        ``design.certificate``, ... of the naive design, ``design.decoys``,
        ``design.certified_eaves_error``, ... against a scheme-aware eavesdropper.
    source : str
        Where the spec came from.
    guarantees : Guarantees or None
        The naive, measured MMSE and certified eavesdroppers at the designed ``mu``
        side by side (:mod:`eavesguard.reports.api.guarantees`; ``None``: not asked).
    """

    design: MuDesign | AgainstDesign = field(metadata=_FLAT)
    source: str
    guarantees: Guarantees | None = None

    @property
    def mu(self) -> float:
        """The designed ``mu``."""
        return self.design.mu

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict: the design's fields and ``source``."""
        return record_dict(self)

    def tables(self) -> list[Table]:
        """``eavesguard design``'s tables."""
        d = self.design
        lead = [] if self.guarantees is None else [_tables.guarantee_table(self.guarantees)]
        if hasattr(d, "certificate"):
            return lead + _tables.design_tables(d)
        return lead + _tables.markov_design_tables(d)  # Gilbert-Elliott channels

    def __str__(self) -> str:
        d = self.design
        if not hasattr(d, "feasible"):  # a design against a scheme-aware eavesdropper
            return str(d)
        h = "" if d.threshold is None else f"; h = {d.threshold.h:.6g}"
        return (f"mu = {d.mu:.6g} (feasible [{d.feasible[0]:.6g}, {d.feasible[1]:.6g}], "
                f"binding {d.binding}); J = {d.J:.6g}, naive J_e = {d.J_e:.6g}{h}")


@dataclass(frozen=True, repr=False)
class ThresholdResult(Display):
    """The detector threshold of a spec (:func:`eavesguard.threshold`).

    Attributes
    ----------
    threshold : ThresholdDesign
        ``h``, its false-alarm probability and the delay distribution.
    source : str
        Where the spec came from.
    notes : tuple of str
        Simplifications made (interval channels replaced by their midpoints).
    hidden_markov : BurstyThresholdDesign or None
        Gilbert-Elliott channels: the grid result and the i.i.d. detector measured
        under the bursts (docs/theory.md §10.3).
    attack_loss : LossSweep or None
        With ``attack_loss``: the exact false alarms and delays of the detector at the
        attack's true loss rates and its critical rate (docs/theory.md §12.1).
    dt : float or None
        The plants' sampling period in seconds (times are also given in seconds).
    """

    threshold: ThresholdDesign = field(metadata=_FLAT)
    source: str
    notes: tuple[str, ...] = ()
    hidden_markov: Any = None
    attack_loss: Any = None
    dt: float | None = None

    @property
    def h(self) -> float:
        """The threshold on the no-change posterior."""
        return self.threshold.h

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict: the threshold design's fields, ``source`` and ``notes``."""
        return record_dict(self)

    def tables(self) -> list[Table]:
        """``eavesguard threshold``'s table."""
        return _tables.threshold_tables(self)

    def plot(self) -> Any:
        """The report's detection-delay histogram (sampled method), as a matplotlib ``Figure``.

        Raises
        ------
        SpecError
            For the exact method, which keeps the delay law but no sampled delays.
        """
        import numpy as np

        from eavesguard.models.base.errors import SpecError
        from eavesguard.reports.render import figures

        t = self.threshold
        if t.delay_samples is None:
            raise SpecError("plot() draws the sampled delays; this threshold was designed with "
                            "the exact method: use method='sampled'")
        kept = t.paths - (t.false_alarms or 0)
        missed = 0 if t.delay.never is None else round(t.delay.never * kept)
        return figures.delay_histogram(None, delays=np.asarray(t.delay_samples), h=t.h,
                                       paths=t.paths, missed=missed,
                                       false_alarms=t.false_alarms or 0,
                                       title=f"detection delay at h = {t.h:.3g}, attack at k = "
                                             f"{t.attack_time}")

    def __str__(self) -> str:
        t = self.threshold
        return (f"h = {t.h:.6g} ({t.method}), false-alarm probability {t.pfa:.4g}, "
                f"delay mean {_g(t.delay.mean)}")


@dataclass(frozen=True, repr=False)
class SimulateResult(Display):
    """A Monte Carlo run beside the analytic values (:func:`eavesguard.simulate`).

    Attributes
    ----------
    simulation : SimulationResult
        The run (per-step series included; the JSON leaves them out).
    J, J_e : float
        Steady-state ``J(mu)`` and ``J_e(mu)`` under attack (Lemmas 2-3).
    J_run_expected, J_e_run_expected : float or None
        Expected value of this run's averages over ``k >= burn_in`` (the
        covariance trajectory, docs/theory.md §2); ``None`` with the Shiryaev alarm.
    J_z, J_e_z : float or None
        ``(Monte Carlo - J_run_expected) / standard error``.
    J_inside_ci, J_e_inside_ci : bool or None
        Whether the 95 % interval holds the run's expectation.
    trace_P_open_loop : float
        ``tr P_OP``.
    source : str
        Where the spec came from.
    h_source : str or None
        Where the Shiryaev threshold came from (``detector.h`` or designed).
    """

    simulation: SimulationResult = field(metadata={**_FLAT, "to_dict": {"series": False}})
    J: float
    J_e: float
    J_run_expected: float | None
    J_e_run_expected: float | None
    J_z: float | None
    J_e_z: float | None
    J_inside_ci: bool | None
    J_e_inside_ci: bool | None
    trace_P_open_loop: float
    source: str
    h_source: str | None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (no per-step series)."""
        return record_dict(self)

    def tables(self) -> list[Table]:
        """``eavesguard simulate``'s table."""
        return _tables.simulate_tables(self)

    def __str__(self) -> str:
        s = self.simulation
        return (f"{s.paths} paths x {s.steps} steps at mu = {s.mu:g}: J_mc = {s.J_mc:.6g} "
                f"(analytic {_g(self.J_run_expected)}), J_e_mc = {s.J_e_mc:.6g} "
                f"(analytic {_g(self.J_e_run_expected)})")


@dataclass(frozen=True, repr=False)
class StudyRun(Display):
    """A robustness study over a channel grid (:func:`eavesguard.study`).

    Attributes
    ----------
    study : StudyResult
        The grid of designs.
    source : str
        Where the spec came from.
    out : Path or None
        The folder written (``None``: none).
    channel_box : ((float, float), (float, float)) or None
        The spec's ``(gamma_e, gamma_bar)`` intervals, drawn on the heatmaps
        (:func:`eavesguard.reports.document.studies.channel_box`).
    """

    study: StudyResult = field(metadata=_FLAT)
    source: str
    out: Path | None = None
    channel_box: Any = None  # the spec's channel, drawn on the heatmaps

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict: the study's axes and arrays, ``source`` and ``out``."""
        return record_dict(self)

    def tables(self) -> list[Table]:
        """A summary of the study (the command writes the grid to a folder)."""
        s = self.study
        nb, ne = s.mu.shape
        return [("study", _tables.QUANTITY_HEADER, [
            ("plant", s.plant, ""), ("grid", f"{nb} x {ne}", "gamma_bar x gamma_e"),
            ("feasible cells", f"{s.feasible_fraction:.1%}", "a mu meets both constraints"),
            ("backend", s.backend, "where the cells were designed"),
            ("out", "-" if self.out is None else str(self.out), "folder written")])]

    def plot(self) -> Any:
        """The report's study heatmaps (mu_OP, designed mu, J and J_e over the grid), as a
        matplotlib ``Figure``."""
        from eavesguard.reports.render import figures

        s = self.study
        tr = s.trace_P_open_loop
        return figures.study_heatmaps(None, gamma_bar=s.gamma_bar, gamma_e=s.gamma_e,
                                      panels=[("mu_OP (Theorem 1)", s.mu_open_loop),
                                              ("designed mu", s.mu),
                                              ("J / tr P_OP at the design", s.J / tr),
                                              ("J_e / tr P_OP at the design", s.J_e / tr)],
                                      title=f"robustness study, plant {s.plant}",
                                      binding=s.binding, box=self.channel_box)

    def __str__(self) -> str:
        s = self.study
        nb, ne = s.mu.shape
        return (f"study of plant {s.plant}: {nb} x {ne} grid, feasible cells "
                f"{s.feasible_fraction:.1%}, on {s.backend}")


@dataclass(frozen=True, repr=False)
class ReproduceResult(Display):
    """The paper's printed numbers, paper vs computed (:func:`eavesguard.reproduce`).

    Attributes
    ----------
    reproduction : Reproduction
        The table (``rows``), the options and notes.
    out : Path
        The folder written.
    """

    reproduction: Reproduction = field(metadata=_FLAT)
    out: Path

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict: ``rows``, ``options``, ``notes`` and ``out``."""
        return record_dict(self)

    def tables(self) -> list[Table]:
        """``eavesguard reproduce``'s table."""
        return _tables.reproduce_tables(self.reproduction)

    def __str__(self) -> str:
        rows = self.reproduction.rows
        agree = sum(r.agrees is True for r in rows)
        return f"{agree} of {len(rows)} paper values reproduced; written to {self.out}"


@dataclass(frozen=True, repr=False)
class UnstableDesignResult(Display):
    """The design of a spec with an unstable plant (docs/theory.md §13).

    Attributes
    ----------
    design : UnstableDesign
        :mod:`eavesguard.design.mu.unstable`.
    source : str
        Where the spec came from.
    """

    design: Any
    source: str

    @property
    def mu(self) -> float:
        """The designed ``mu``."""
        return self.design.mu

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict: the design's fields and ``source``."""
        return {**self.design.to_dict(), "source": self.source}

    def tables(self) -> list[Table]:
        """The quantities of the design, each naming the eavesdropper it holds against."""
        return _tables.unstable_design_tables(self.design)

    def __str__(self) -> str:
        d = self.design
        k = "" if d.decoys is None else f", K = {d.decoys}"
        return (f"{d.plant}: unstable, mu = {d.mu:.6g}{k} against the {d.against} eavesdropper "
                f"at T = {d.horizon} (J = {d.J:.6g} <= legit_max = {d.legit_max:g})")


@dataclass(frozen=True, repr=False)
class UnstableSimulateResult(Display):
    """Monte Carlo of a spec with an unstable plant (docs/theory.md §13).

    Attributes
    ----------
    user : UserErrorResult
        The user's steady error by its error recursion, beside Lemma 2.
    eaves : UnstableAttackTable
        Naive, oracle and prior from the switch to the horizon, beside their closed forms.
    source, key_source : str
    """

    user: Any
    eaves: Any
    source: str
    key_source: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {"stable": False, "user": dict(self.user.__dict__), "eaves": self.eaves.to_dict(),
                "source": self.source, "key_source": self.key_source}

    def tables(self) -> list[Table]:
        """Monte Carlo beside the closed forms."""
        u, t = self.user, self.eaves
        rows: list[tuple[Any, ...]] = [
            ("user J (error recursion)", u.mean, f"[{u.ci[0]:.6g}, {u.ci[1]:.6g}]",
             "-" if u.analytic is None else u.analytic,
             "heavy tail: interval unreliable" if u.heavy_tail else "Lemma 2")]
        for r in t.rows:
            rows.append((f"{r.eavesdropper} at s = {t.horizon}", r.at_horizon,
                         f"+- {r.half_width[-1]:.3g}",
                         "-" if r.analytic is None else float(r.analytic[-1]),
                         f"growth {r.growth_rate:.4g} / step"))
        return [("unstable plant: Monte Carlo", ("quantity", "Monte Carlo", "95% CI",
                                                "closed form", "note"), rows)]

    def __str__(self) -> str:
        return (f"unstable plant: user J = {self.user.mean:.6g} (Monte Carlo) vs "
                f"{self.user.analytic:.6g} (Lemma 2)")
