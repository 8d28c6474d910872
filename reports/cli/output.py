"""Plain-text and JSON output shared by the command modules."""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

__all__ = ["to_jsonable", "print_json", "format_table", "format_number"]


def to_jsonable(value: Any) -> Any:
    """Convert numpy scalars/arrays, tuples and dataclass dicts to JSON types.

    Non-finite floats become ``None`` (JSON ``null``) so no ``NaN`` is printed.
    """
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        f = float(value)
        return f if math.isfinite(f) else None
    return value


def print_json(obj: Any, stream=None) -> None:
    """Print ``obj`` as one JSON object (strict: no NaN)."""
    stream = stream or sys.stdout
    stream.write(json.dumps(to_jsonable(obj), indent=2, allow_nan=False) + "\n")


def format_number(x: Any, digits: int = 6) -> str:
    """A number with ``digits`` significant digits; other values as ``str``."""
    if isinstance(x, (float, np.floating)):
        return f"{float(x):.{digits}g}"
    return str(x)


def format_table(rows: Iterable[Sequence[Any]], header: Sequence[str] | None = None) -> str:
    """Left-aligned text table with a rule under the header."""
    cells = [[format_number(c) for c in r] for r in rows]
    if header:
        cells.insert(0, list(header))
    widths = [max(len(r[i]) for r in cells if i < len(r)) for i in range(max(map(len, cells)))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=False)).rstrip() for r in cells]
    if header:
        lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)
