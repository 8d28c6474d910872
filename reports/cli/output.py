"""Plain-text and JSON output shared by the command modules."""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

__all__ = ["to_jsonable", "print_json", "format_table", "format_number", "set_wide",
           "FittedStream", "TABLE_WIDTH"]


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


#: Columns the command tables (and, on a terminal, the notes) fit; ``--wide`` lifts it.
TABLE_WIDTH = 100
#: Narrowest wrapped last column kept beside the others; narrower, the columns are split.
_MIN_WRAP = 24
#: Whether ``--wide`` was given (set by the command line for the current command).
_WIDE = [False]


def set_wide(wide: bool) -> None:
    """``--wide``: tables as wide as their cells (the layout before tables fitted 100 columns)."""
    _WIDE[0] = bool(wide)


def format_table(rows: Iterable[Sequence[Any]], header: Sequence[str] | None = None, *,
                 width: int | None = None) -> str:
    """Left-aligned text table with a rule under the header, at most ``width`` columns.

    A table wider than ``width`` (default :data:`TABLE_WIDTH`, none with ``--wide``)
    wraps its last column (the "meaning") onto continuation lines; when that
    column would be narrower than 24 characters, the columns are split into
    blocks that fit, each repeating the first column (as pandas prints a wide
    frame).
    """
    cells = [[format_number(c) for c in r] for r in rows]
    if header:
        cells.insert(0, list(header))
    ncol = max(map(len, cells))
    cells = [r + [""] * (ncol - len(r)) for r in cells]
    widths = [max(len(r[i]) for r in cells) for i in range(ncol)]
    limit = None if _WIDE[0] else (TABLE_WIDTH if width is None else width)
    if limit is None or _span(widths) <= limit:
        return "\n".join(_plain(cells, widths, bool(header)))
    room = limit - _span(widths[:-1]) - 2
    if ncol > 1 and room >= _MIN_WRAP:
        return "\n".join(_wrap_last(cells, widths, room, bool(header)))
    return "\n\n".join(_blocks(cells, widths, limit, bool(header)))


def _span(widths: Sequence[int]) -> int:
    """Characters of a row with these column widths (two spaces between columns)."""
    return sum(widths) + 2 * max(len(widths) - 1, 0)


def _plain(cells: list[list[str]], widths: list[int], header: bool) -> list[str]:
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip()
             for r in cells]
    if header:
        lines.insert(1, "  ".join("-" * w for w in widths))
    return lines


def _wrap_last(cells: list[list[str]], widths: list[int], room: int, header: bool) -> list[str]:
    """The table with its last column wrapped to ``room`` characters."""
    import textwrap

    widths = widths[:-1] + [min(widths[-1], room)]
    out = []
    for i, r in enumerate(cells):
        parts = textwrap.wrap(r[-1], room, break_on_hyphens=False) or [""]
        for j, part in enumerate(parts):
            head = r[:-1] if j == 0 else [""] * (len(r) - 1)
            out.append("  ".join(c.ljust(w) for c, w in zip([*head, part], widths,
                                                             strict=True)).rstrip())
        if i == 0 and header:
            out.append("  ".join("-" * w for w in widths))
    return out


def _blocks(cells: list[list[str]], widths: list[int], limit: int, header: bool) -> list[str]:
    """The table split into column blocks that fit ``limit``, each led by the first column."""
    groups: list[list[int]] = []
    current: list[int] = []
    used = widths[0]
    for i in range(1, len(widths)):
        if current and used + 2 + widths[i] > limit:
            groups.append(current)
            current, used = [], widths[0]
        current.append(i)
        used += 2 + widths[i]
    groups.append(current)
    out = []
    for g in groups:
        sub = [[r[0]] + [r[i] for i in g] for r in cells]
        w = [widths[0]] + [widths[i] for i in g]
        room = limit - _span(w[:-1]) - 2
        fits = _span(w) <= limit or len(w) < 2 or room < _MIN_WRAP
        out.append("\n".join(_plain(sub, w, header) if fits else
                              _wrap_last(sub, w, room, header)))
    return out


class FittedStream:
    """A text stream that wraps each line longer than ``width`` at spaces (notes, verdicts).

    Lines that fit pass unchanged; continuation lines are indented by two
    spaces; a word longer than the width (a path) is kept whole.  Used on a
    terminal (or when ``COLUMNS`` is set) unless ``--wide`` or ``--json``.
    """

    def __init__(self, stream: Any, width: int = TABLE_WIDTH):
        self._stream, self._width, self._pending = stream, width, ""

    def write(self, text: str) -> int:
        import textwrap

        self._pending += text
        *lines, self._pending = self._pending.split("\n")
        for line in lines:
            if len(line) > self._width:
                line = textwrap.fill(line, self._width, subsequent_indent="  ",
                                     break_long_words=False, break_on_hyphens=False)
            self._stream.write(line + "\n")
        return len(text)

    def flush(self) -> None:
        if self._pending:
            self._stream.write(self._pending)
            self._pending = ""
        self._stream.flush()

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)
