"""Lazy exports of a package (PEP 562), shared by the root and the three layers.

A package lists its public names and the modules that define them; a name is imported on
first access and cached in the package's namespace, so ``import eavesguard`` and each
layer load light (the command line starts before numpy, cvxpy or matplotlib are needed).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterable, Mapping
from typing import Any

__all__ = ["lazy_exports"]


def lazy_exports(namespace: dict[str, Any], exports: Mapping[str, str | tuple[str, str]],
                 extra: Iterable[str] = ()) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``__getattr__`` and ``__dir__`` for a package whose public names load on first use.

    Parameters
    ----------
    namespace : dict
        The package's ``globals()``; a loaded name is cached there.
    exports : mapping
        Public name -> defining module (the attribute has the same name), or
        ``(module, attribute)``.
    extra : iterable of str
        Sub-packages ``dir()`` also shows (the root's three layers); ``getattr`` imports
        them, so every name ``dir()`` lists can be read.

    Returns
    -------
    (__getattr__, __dir__)
    """
    package = namespace["__name__"]
    subpackages = frozenset(extra)
    shown = sorted(set(exports) | subpackages)

    def __getattr__(name: str) -> Any:
        if name in subpackages:
            return importlib.import_module(f"{package}.{name}")
        try:
            target = exports[name]
        except KeyError:
            raise AttributeError(f"module {package!r} has no attribute {name!r}") from None
        module, attr = (target, name) if isinstance(target, str) else target
        value = getattr(importlib.import_module(module), attr)
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return list(shown)

    return __getattr__, __dir__
