"""eavesguard: privacy in remote state estimation against active eavesdroppers.

The installed package ``eavesguard`` is this repository's root: ``eavesguard.models``
(plant, filter, expectations, detector, Monte Carlo), ``eavesguard.design`` (the design of
``mu`` and ``h``) and ``eavesguard.reports`` (reports and the CLI).  ``import eavesguard as
eg`` is light: the names below are imported on first use, so the command line starts fast.
The mathematics is in ``docs/theory.md``; the Python API in ``docs/api.md``.

``eg.Plant``, ``eg.Channel``, ``eg.Spec`` build a specification (or
``eg.Spec.from_toml(path)``); ``eg.Run`` and ``eg.Execution`` hold the settings of a
run (what is computed, and where), accepted by ``eg.simulate`` and ``eg.attack``;
``eg.analyse``, ``eg.design_scheme``, ``eg.threshold``,
``eg.simulate``, ``eg.report``, ``eg.study`` and ``eg.reproduce`` are the commands
(``eavesguard analyse``, ``eavesguard design``, ...); ``eg.transient`` and
``eg.design_transient`` are ``transient`` and ``design --transient``; ``eg.jam`` is
``jam`` (the jammer's choice of loss rate, docs/theory.md §12).

The command ``eavesguard design`` is the function ``eg.design_scheme``, so that
``eavesguard.design`` stays the design layer (``from eavesguard.design import design_mu``,
``import eavesguard.design.lmi``) and no public name shadows a subpackage.
"""

from __future__ import annotations

from eavesguard._lazy import lazy_exports

#: Public name -> (module, attribute), imported on first access.
_EXPORTS: dict[str, tuple[str, str]] = {
    "Plant": ("eavesguard.models.system.plant", "PlantSpec"),
    "Channel": ("eavesguard.models.system.channels", "ChannelSpec"),
    "GilbertElliott": ("eavesguard.models.system.gilbert_elliott", "GilbertElliott"),
    "Interval": ("eavesguard.models.system.channels", "Interval"),
    "Spec": ("eavesguard.models.system.spec", "Spec"),
    "example_path": ("eavesguard.models.system.spec", "paper_example_path"),
    "EavesguardError": ("eavesguard.models.base.errors", "EavesguardError"),
    "SpecError": ("eavesguard.models.base.errors", "SpecError"),
    "SpecTypeError": ("eavesguard.models.base.errors", "SpecTypeError"),
    "InfeasibleDesignError": ("eavesguard.models.base.errors", "InfeasibleDesignError"),
    "Run": ("eavesguard.models.base.run", "Run"),
    "Execution": ("eavesguard.models.base.run", "Execution"),
    "analyse": ("eavesguard.reports.api.commands", "analyse"),
    "design_scheme": ("eavesguard.reports.api.commands", "design"),
    "threshold": ("eavesguard.reports.api.commands", "threshold"),
    "simulate": ("eavesguard.reports.api.commands", "simulate"),
    "report": ("eavesguard.reports.api.report", "report"),
    "study": ("eavesguard.reports.api.commands", "study"),
    "burst_study": ("eavesguard.reports.api.commands", "burst_study"),
    "reproduce": ("eavesguard.reports.api.commands", "reproduce"),
    "transient": ("eavesguard.reports.api.transient", "transient"),
    "jam": ("eavesguard.reports.api.jam", "jam"),
    "JamResult": ("eavesguard.reports.api.jam", "JamResult"),
    "design_against_jammer": ("eavesguard.reports.api.jam", "design_against_jammer"),
    "design_transient": ("eavesguard.reports.api.transient", "design_transient"),
    "attack": ("eavesguard.reports.api.attack", "attack"),
    "AttackResult": ("eavesguard.reports.api.attack", "AttackResult"),
}

__all__ = sorted(_EXPORTS)


__getattr__, __dir__ = lazy_exports(globals(), _EXPORTS, extra=("models", "design", "reports"))
