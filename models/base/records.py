"""Result objects as plain dicts, built from their dataclass fields.

Every result's ``to_dict()`` goes through :func:`record_dict`, so a field
added to a result later appears in its JSON without anyone remembering to
list it.  Field metadata steers the few special cases:

``{"json": False}``
    leave the field out (large arrays kept for plotting, caches);
``{"flatten": True}``
    merge the field's own dict into the top level (a wrapper that adds
    ``source`` to the result it wraps);
``{"to_dict": {...}}``
    keyword arguments for the field's own ``to_dict`` (``series=False``).
"""

from __future__ import annotations

import dataclasses
import enum
from pathlib import PurePath
from typing import Any

__all__ = ["record_dict", "plain"]


def plain(value: Any, **to_dict_kwargs: Any) -> Any:
    """``value`` with nested results, tuples, paths and enums in plain form.

    Objects with a ``to_dict`` method are replaced by its result, dataclasses
    without one by :func:`record_dict`; tuples and lists become lists; numpy
    arrays are kept (the JSON writer converts them).
    """
    if hasattr(value, "to_dict") and not isinstance(value, type):
        return value.to_dict(**to_dict_kwargs)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return record_dict(value)
    if isinstance(value, enum.Enum):
        return value.value
    if isinstance(value, PurePath):
        return str(value)
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    return value


def record_dict(obj: Any) -> dict[str, Any]:
    """The fields of the dataclass instance ``obj`` as a dict (see the module notes).

    Parameters
    ----------
    obj : dataclass instance
        A result object.

    Returns
    -------
    dict
        Field name -> plain value, in field order; flattened fields merged in place.
    """
    out: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        if f.metadata.get("json", True) is False:
            continue
        value = plain(getattr(obj, f.name), **f.metadata.get("to_dict", {}))
        if f.metadata.get("flatten"):
            out.update(value)
        else:
            out[f.name] = value
    return out
