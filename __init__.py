"""eavesguard: privacy in remote state estimation against active eavesdroppers.

The installed package ``eavesguard`` is this repository's root: ``eavesguard.models``
(plant, filter, expectations, detector, Monte Carlo), ``eavesguard.design`` (the design of
``mu`` and ``h``) and ``eavesguard.reports`` (reports and the CLI).  ``import eavesguard as
eg`` is light: the names below are imported on first use, so the command line starts fast.
The mathematics is in ``docs/theory.md``; the Python API in ``docs/api.md``.

``eg.Plant``, ``eg.Channel``, ``eg.Spec`` build a specification (or
``eg.Spec.from_toml(path)``); ``eg.analyse``, ``eg.design``, ``eg.threshold``,
``eg.simulate``, ``eg.report``, ``eg.study`` and ``eg.reproduce`` are the commands;
``eg.transient`` and ``eg.design_transient`` are ``transient`` and ``design --transient``.

The name ``eavesguard.design`` is the *function* :func:`eavesguard.reports.api.design`;
the design layer is the subpackage of the same name, imported as
``from eavesguard.design import design_mu`` (or ``from eavesguard.design import lmi``).
"""

from __future__ import annotations

import importlib
import sys
import types
from typing import Any

#: Public name -> (module, attribute), imported on first access.
_EXPORTS: dict[str, tuple[str, str]] = {
    "Plant": ("eavesguard.models.plant", "PlantSpec"),
    "Channel": ("eavesguard.models.channels", "ChannelSpec"),
    "GilbertElliott": ("eavesguard.models.markov_channel", "GilbertElliott"),
    "Interval": ("eavesguard.models.channels", "Interval"),
    "Spec": ("eavesguard.models.specfile", "Spec"),
    "example_path": ("eavesguard.models.specfile", "paper_example_path"),
    "EavesguardError": ("eavesguard.models.errors", "EavesguardError"),
    "SpecError": ("eavesguard.models.errors", "SpecError"),
    "SpecTypeError": ("eavesguard.models.errors", "SpecTypeError"),
    "InfeasibleDesignError": ("eavesguard.models.errors", "InfeasibleDesignError"),
    "analyse": ("eavesguard.reports.api", "analyse"),
    "design": ("eavesguard.reports.api", "design"),
    "threshold": ("eavesguard.reports.api", "threshold"),
    "simulate": ("eavesguard.reports.api", "simulate"),
    "report": ("eavesguard.reports.api", "report"),
    "study": ("eavesguard.reports.api", "study"),
    "reproduce": ("eavesguard.reports.api", "reproduce"),
    "transient": ("eavesguard.reports.api_transient", "transient"),
    "design_transient": ("eavesguard.reports.api_transient", "design_transient"),
    "attack": ("eavesguard.reports.attack_api", "attack"),
    "AttackResult": ("eavesguard.reports.attack_api", "AttackResult"),
}

__all__ = sorted(_EXPORTS)


class _Package(types.ModuleType):
    """The package module: an exported name is never replaced by a subpackage of that name.

    Importing ``eavesguard.design`` binds the attribute ``design`` of this
    package to the subpackage; the public ``eavesguard.design`` is the API
    function, so that binding is skipped (the subpackage stays in
    ``sys.modules``, where every ``from eavesguard.design import ...`` finds it).
    """

    def __setattr__(self, name: str, value: Any) -> None:
        if name in _EXPORTS and isinstance(value, types.ModuleType):
            return
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package


def __getattr__(name: str) -> Any:
    try:
        module, attr = _EXPORTS[name]
    except KeyError:
        raise AttributeError(f"module 'eavesguard' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(module), attr)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
