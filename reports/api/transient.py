"""The Python API of the transient through the attack (docs/theory.md §9).

``eg.transient(spec)`` (the command ``eavesguard transient``) and
``eg.design_transient(spec)`` (``eavesguard design --transient``), in the pattern of
:mod:`eavesguard.reports.api.commands`: a :class:`~eavesguard.Spec` in, a result object out whose
``to_dict()`` is built from its fields and is exactly the command's ``--json``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from eavesguard.models.base.records import record_dict
from eavesguard.models.system.spec import DesignSpec, Spec
from eavesguard.reports.api import tables as _tables
from eavesguard.reports.api.commands import _spec
from eavesguard.reports.api.display import Display
from eavesguard.reports.api.tables import Table

if TYPE_CHECKING:
    from eavesguard.design.transient.design import TransientDesign
    from eavesguard.models.expectations.transient_window import TransientExpectation

__all__ = ["transient", "design_transient", "TransientResult", "TransientDesignResult",
           "write_transient_folder"]

_HIDDEN = {"json": False}
#: Why ``design --transient`` refuses an unstable plant (docs/theory.md §13, "Transient").
UNSTABLE_JOINT = ("design --transient needs a stable plant: its joint design of (mu, h) "
                  "budgets and scores the window relative to tr P_OP, undefined for an "
                  "unstable plant; use 'eavesguard design' (legit_max, horizon) for mu "
                  "and 'eavesguard transient' for the window at that mu")


@dataclass(frozen=True, repr=False)
class TransientResult(Display):
    """Exact window metrics of a spec at ``(mu, h)`` (:func:`eavesguard.transient`).

    Attributes
    ----------
    mu, h : float
        Noise probability and detector threshold.
    window : int
        Steps from the attack.
    user_window_mean, eaves_window_mean, leakage, exposed_steps, false_alarm_cost,
    false_alarm_probability : float
        The window metrics (docs/theory.md §9.5).
    expectation : TransientExpectation
        The per-step exact expectations, grid error estimate and alarm law (not in JSON).
    source : str
        Where the spec came from (not in JSON).
    dt : float or None
        The plants' sampling period in seconds (``None``: not given).
    absolute : dict or None
        An unstable plant: the window in absolute terms (``user_peak`` against
        ``legit_max``, ``eaves_at_horizon``, ...; docs/theory.md §13, "Transient");
        ``leakage`` is then ``None``.  Not in the JSON of a stable plant.
    """

    mu: float
    h: float
    window: int
    user_window_mean: float
    eaves_window_mean: float
    leakage: float
    exposed_steps: float
    false_alarm_cost: float
    false_alarm_probability: float
    expectation: TransientExpectation = field(repr=False, metadata=_HIDDEN)
    source: str = field(default="<python>", metadata=_HIDDEN)
    dt: float | None = None
    absolute: dict | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict: ``mu``, ``h``, ``window`` and the six window metrics (and
        ``absolute`` for an unstable plant)."""
        out = record_dict(self)
        if out.get("absolute") is None:
            out.pop("absolute", None)
        return out

    def tables(self) -> list[Table]:
        """``eavesguard transient``'s table."""
        return _tables.transient_tables(self.expectation)

    def plot(self) -> Any:
        """The report's transient figure (exact expected errors through the attack), as a
        matplotlib ``Figure``."""
        from eavesguard.reports.render.figures_transient import transient_figure

        r = self.expectation
        return transient_figure(None, trace_legit=r.trace_legit, trace_eaves=r.trace_eaves,
                                trace_open_loop=r.trace_P_open_loop, attack_time=r.attack_time,
                                window=r.window, alarm_pmf=r.alarm_pmf,
                                title=f"exact expected errors through the attack (mu = "
                                      f"{r.mu:.4g}, h = {r.h:.3g})")

    def __str__(self) -> str:
        leak = "undefined (unstable plant)" if self.leakage is None else f"{self.leakage:.4g}"
        return (f"mu = {self.mu:.6g}, h = {self.h:.4g}, window {self.window}: user "
                f"{self.user_window_mean:.6g}, naive eavesdropper {self.eaves_window_mean:.6g}, "
                f"leakage {leak}, exposed {self.exposed_steps:.4g} steps, "
                f"false-alarm cost {self.false_alarm_cost:.4g}")


@dataclass(frozen=True, repr=False)
class TransientDesignResult(Display):
    """The joint ``(mu, h)`` design of a spec (:func:`eavesguard.design_transient`).

    Attributes
    ----------
    design : TransientDesign
        ``mu``, ``h``, ``transient`` (metrics), ``separate`` (today's design, metrics), ...
    source : str
        Where the spec came from.
    """

    design: TransientDesign = field(metadata={"flatten": True})
    source: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict: the design's fields and ``source``."""
        return record_dict(self)

    def tables(self) -> list[Table]:
        """``eavesguard design --transient``'s table."""
        return _tables.transient_design_tables(self.design)

    def __str__(self) -> str:
        d = self.design
        return (f"mu = {d.mu:.6g}, h = {d.h:.4g} (objective {d.transient.objective:.6g}); "
                f"separate mu = {d.separate.mu:.6g}, h = {d.separate.h:.4g} "
                f"({d.separate.objective:.6g}); gain {d.gain:.4g}")


def transient(spec: Spec, *, mu: float | None = None, h: float | None = None,
              window: int | None = None, out: str | Path | None = None) -> TransientResult:
    """Exact expected errors through the attack and the alarm, and the window metrics.

    Parameters
    ----------
    spec : Spec
        One plant and a ``[detector]`` (``kappa``, ``attack_time``, ``horizon``, ``h`` or
        ``pfa``).
    mu, h : float, optional
        Default: ``encoding.mu``; ``detector.h``, else designed from ``detector.pfa``.
    window : int, optional
        Default: ``design.window``.
    out : path, optional
        Folder for the figure ``transient.png`` (and ``data.json``, the metrics),
        written atomically (:func:`eavesguard.reports.render.folder.write_folder`):
        complete or absent after an error or an interrupt, refused before the
        computation when it is a file or holds files eavesguard did not write.

    Returns
    -------
    TransientResult

    References
    ----------
    .. [1] M. J. Crimson, J. M. Kennedy and D. E. Quevedo, "Remote State Estimation with
       Privacy Against Active Eavesdroppers", arXiv:2211.13411, 2022,
       doi:10.48550/arXiv.2211.13411.
    .. [2] docs/theory.md §9: the transient through the attack.

    Examples
    --------
    >>> import eavesguard as eg
    >>> doc = eg.Spec.from_toml(None).raw
    >>> quick = eg.Spec.from_dict({**doc, "detector": {"kappa": 0.01, "attack_time": 60,
    ...                                                "horizon": 160, "pfa": 0.1,
    ...                                                "paths": 2000}})
    >>> print(eg.transient(quick, window=40))
    mu = 0.8, h = 0.2007, window 40: user 0.0286169, naive eavesdropper 0.0327415,
    leakage 0.2575, exposed 13.19 steps, false-alarm cost 0.03289
    """
    from eavesguard.design.transient.metrics import transient_from_spec
    from eavesguard.models.expectations.transient_window import METRIC_NAMES
    from eavesguard.reports.render.folder import check_out

    spec = _spec(spec)
    if out is not None:
        check_out(out)  # before the computation, not after it
    r = transient_from_spec(spec, mu=mu, h=h, window=window)
    result = TransientResult(mu=r.mu, h=r.h, window=r.window,
                             **{k: getattr(r, k) for k in METRIC_NAMES}, expectation=r,
                             source=spec.source, dt=spec.dt, absolute=r.absolute)
    if out is not None:
        write_transient_folder(out, result)
    return result


def write_transient_folder(out: str | Path, result: TransientResult) -> list[str]:
    """Write ``transient.png`` and ``data.json`` into ``out``, atomically.

    ``data.json`` holds the metrics and the marks of an eavesguard folder
    (:data:`~eavesguard.reports.render.folder.MARKER_KEY`, the files written),
    so a later run may replace the folder but never a file the user put there.
    """
    import json

    from eavesguard.reports.cli.output import to_jsonable
    from eavesguard.reports.render.figures_transient import transient_figure
    from eavesguard.reports.render.folder import FILES_KEY, MARKER_KEY, write_folder

    r = result.expectation

    def build(tmp: Path) -> list[str]:
        transient_figure(tmp / "transient.png", trace_legit=r.trace_legit,
                         trace_eaves=r.trace_eaves, trace_open_loop=r.trace_P_open_loop,
                         attack_time=r.attack_time, window=r.window, alarm_pmf=r.alarm_pmf,
                         title=f"exact expected errors through the attack (mu = {r.mu:.4g}, "
                               f"h = {r.h:.3g})")
        files = ["transient.png", "data.json"]
        data = {**result.to_dict(), "source": result.source, MARKER_KEY: True,
                FILES_KEY: files}
        text = json.dumps(to_jsonable(data), indent=1, allow_nan=False)
        (tmp / "data.json").write_text(text + "\n", encoding="utf-8")
        return files

    return write_folder(out, build)


def design_transient(spec: Spec, *, legit_budget: float | None = None,
                     eaves_margin: float | None = None,
                     window: int | None = None,
                     progress: bool = False) -> TransientDesignResult:
    """Design ``(mu, h)`` jointly for the window through the attack (docs/theory.md §9.6).

    Parameters
    ----------
    spec : Spec
        One plant, point channels, a ``[detector]`` with the target ``pfa``.
    legit_budget, eaves_margin, window : optional
        Override the ``[design]`` section.
    progress : bool
        A progress bar on standard error naming the part at work (threshold, scan and
        refinement of ``h``, final expectations), weighted by their expected cost.

    Returns
    -------
    TransientDesignResult

    References
    ----------
    .. [1] M. J. Crimson, J. M. Kennedy and D. E. Quevedo, "Remote State Estimation with
       Privacy Against Active Eavesdroppers", arXiv:2211.13411, 2022,
       doi:10.48550/arXiv.2211.13411.
    .. [2] docs/theory.md §9.6: the joint design of mu and h.

    Examples
    --------
    >>> import eavesguard as eg
    >>> doc = eg.Spec.from_toml(None).raw
    >>> quick = eg.Spec.from_dict({**doc, "detector": {"kappa": 0.01, "attack_time": 60,
    ...                                                "horizon": 160, "pfa": 0.1,
    ...                                                "paths": 2000}})
    >>> print(eg.design_transient(quick, window=40))
    mu = 0.864106, h = 0.2007 (objective 0.00444524);
    separate mu = 0.864106, h = 0.2007 (0.00444524); gain 0
    """
    from eavesguard.design.transient.design import design_transient as design_joint
    from eavesguard.models.base.errors import SpecError

    spec = _spec(spec)
    if any(not p.stable for p in spec.plants):
        raise SpecError(UNSTABLE_JOINT)
    overrides = {k: v for k, v in (("legit_budget", legit_budget),
                                   ("eaves_margin", eaves_margin), ("window", window))
                 if v is not None}
    settings = DesignSpec(**{**dataclasses.asdict(spec.design), **overrides})
    from eavesguard.reports.progress import progress_bar

    with progress_bar("eavesguard design --transient", enabled=progress, counts=False) as bar:
        d = design_joint(spec.plant, spec.channel, settings, detector=spec.detector,
                         noise=spec.encoding.noise, progress=bar)
    return TransientDesignResult(design=d, source=spec.source)
