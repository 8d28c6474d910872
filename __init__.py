"""eavesguard: privacy in remote state estimation against active eavesdroppers.

The installed package ``eavesguard`` is this repository's root: ``eavesguard.models``
(plant, filter, expectations, detector, Monte Carlo), ``eavesguard.design`` (the design of
``mu`` and ``h``) and ``eavesguard.reports`` (reports and the CLI).  ``import eavesguard as
eg`` is light: the names below are imported on first use, so the command line starts fast.
The mathematics is in ``docs/theory.md``.
"""

from __future__ import annotations

import importlib
from typing import Any

#: Public name -> (module, attribute), imported on first access.
_EXPORTS: dict[str, tuple[str, str]] = {
    "Plant": ("eavesguard.models.plant", "PlantSpec"),
    "Channel": ("eavesguard.models.channels", "ChannelSpec"),
    "GilbertElliott": ("eavesguard.models.markov_channel", "GilbertElliott"),
    "Spec": ("eavesguard.models.specfile", "Spec"),
    "EavesguardError": ("eavesguard.models.errors", "EavesguardError"),
    "SpecError": ("eavesguard.models.errors", "SpecError"),
}

__all__ = sorted(_EXPORTS)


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
