"""What the sections of the design report share: options, the context, small helpers.

:class:`Context` carries what one section hands to the next as typed fields
(the designed ``mu``, the threshold, the seeds used), so every section reads
its inputs by name and a missing step shows up as ``None``, never as a
missing key.  Imported by :mod:`.report_sections`, :mod:`.report_dynamics`
and :mod:`.report`, and importing none of them.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from eavesguard.models.base.choices import Noise
from eavesguard.models.expectations.steady import SteadyState, steady_state
from eavesguard.models.system.spec import Spec
from eavesguard.reports.render.document import Table, fmt

if TYPE_CHECKING:
    from eavesguard.design.mu.results import MuDesign
    from eavesguard.design.threshold.design import ThresholdDesign

__all__ = ["ReportOptions", "Context", "scalars", "table"]


@dataclass(frozen=True)
class ReportOptions:
    """Sizes and seeds of the sampled parts of a report.

    Parameters
    ----------
    paths : int
        Monte Carlo paths of the closed-loop simulations.
    threshold_paths : int, optional
        Pre-change paths of the sampled threshold design (default: the spec's
        ``detector.paths``, so that the report's ``h`` is the one
        ``eavesguard design`` gives; its seed is always ``detector.seed``).
    seed : int, optional
        Root seed (default: the spec's ``simulation.seed``).
    mu_points : int
        Points of the ``mu`` axis of the curves.
    after_attack : int
        Steps simulated after the attack time.
    transient_grid : int
        Log-odds grid cells of the transient section (docs/theory.md §9).
    """

    paths: int = 2000
    threshold_paths: int | None = None
    seed: int | None = None
    mu_points: int = 201
    after_attack: int = 300
    transient_grid: int = 2048


@dataclass
class Context:
    """State shared by the sections of one report, in the order the sections fill it.

    Attributes
    ----------
    spec : Spec
    options : ReportOptions
    figdir : Path
        Folder the figures are drawn into.
    notes : list of str
        Parts omitted or degraded, and why.
    figures : list of str
        Figure files drawn, relative to ``figdir``.
    steady_states : tuple of SteadyState
        One per plant, with the spec's noise.
    mu, mu_source : float or None, str
        The ``mu`` of the later sections and where it came from (the spec's
        ``encoding.mu``, replaced by the designed one).
    interval : (float, float) or None
        The feasible interval of ``mu`` of the first plant.
    design : MuDesign or None
        The design of ``mu`` (``None``: none, or infeasible).
    threshold : ThresholdDesign or None
        The designed threshold of the detection section.
    h : float or None
        The threshold the detection section used.
    detection_ran : bool
        Whether the detection section sampled paths.
    simulation_seeds : dict of str to int
        Seeds of the closed-loop simulations that ran, by use.
    encoding : str or None
        The encoding of ``mu`` as the attack table names it (``"paper"``,
        ``"matched"``, ``"decoy:K"``; ``None``: a noise matrix, not in the table).
    """

    spec: Spec
    options: ReportOptions
    figdir: Path
    notes: list[str] = field(default_factory=list)
    figures: list[str] = field(default_factory=list)
    steady_states: tuple[SteadyState, ...] = field(init=False)
    mu: float | None = None
    mu_source: str = "encoding.mu of the spec"
    interval: tuple[float, float] | None = None
    design: MuDesign | None = None
    threshold: ThresholdDesign | None = None
    h: float | None = None
    detection_ran: bool = False
    simulation_seeds: dict[str, int] = field(default_factory=dict)
    encoding: str | None = None

    def __post_init__(self) -> None:
        self.steady_states = tuple(steady_state(p, self.spec.encoding.noise)
                                   for p in self.spec.plants)
        self.mu = self.spec.encoding.mu
        self.encoding = self.encoding_at(self.mu)

    def encoding_at(self, mu: float | None) -> str | None:
        """The spec's encoding at the share ``mu``, named as in the attack table."""
        label = self.spec.encoding.noise_label
        if label == Noise.DECOY:  # mu = K / (K + 1), docs/theory.md §5
            return None if mu is None or mu >= 1.0 else f"decoy:{max(1, round(mu / (1 - mu)))}"
        return label if label in (Noise.PAPER, Noise.MATCHED) else None

    @property
    def seed(self) -> int:
        """Root seed of the sampled parts."""
        s = self.options.seed
        return int(self.spec.simulation.seed if s is None else s)

    @property
    def channel(self) -> Any:
        """The nominal (point) channel."""
        ch = self.spec.channel
        return ch.nominal() if ch.is_interval else ch

    def ss(self, i: int = 0) -> SteadyState:
        """Steady state of plant ``i`` with the spec's noise."""
        return self.steady_states[i]

    def figure(self, name: str) -> Path:
        """Path for a new figure ``name`` (registered for the file list)."""
        self.figures.append(name)
        return self.figdir / name


def scalars(obj: Any, prefix: str = "") -> dict[str, Any]:
    """The scalar fields of a result object (nested one level), for tables."""
    if obj is None:
        return {}
    if hasattr(obj, "to_dict"):
        d = obj.to_dict()
    elif dataclasses.is_dataclass(obj):
        d = dataclasses.asdict(obj)
    elif isinstance(obj, dict):
        d = obj
    else:
        return {}
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, (bool, int, float, str, np.floating, np.integer)) or v is None:
            out[prefix + str(k)] = v.item() if isinstance(v, np.generic) else v
        elif isinstance(v, dict) and not prefix:
            out.update(scalars(v, prefix=f"{k}."))
    return out


def table(rows: list[tuple[str, Any, str]], header=("quantity", "value", "meaning")) -> Table:
    """A three-column table of (name, value, meaning) rows, values formatted."""
    return Table(header=tuple(header), rows=tuple((a, fmt(b), c) for a, b, c in rows))
