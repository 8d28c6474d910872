"""How API results show in a notebook: a one-line ``repr``, an HTML table, a DataFrame.

Every result of :mod:`eavesguard.reports.api` lists its rows ``(quantity, value,
meaning)`` once, in :meth:`Display.tables` (built by :mod:`eavesguard.reports.api.tables`);
the command line prints those rows (``reports/cli/output.format_table``), a notebook
shows them as HTML (``_repr_html_``) and :meth:`Display.to_frame` gives them to pandas when it is
installed (the optional extra ``eavesguard[frames]``; never required).
"""

from __future__ import annotations

import html
from typing import Any

from eavesguard.reports.api.tables import Table

__all__ = ["Display", "format_value"]


def format_value(x: Any, digits: int = 6) -> str:
    """A cell as the command line prints it: floats to ``digits`` significant digits."""
    import numpy as np

    if isinstance(x, (float, np.floating)):
        return f"{float(x):.{digits}g}"
    return "" if x is None else str(x)


class Display:
    """Mixin: ``__repr__``, ``_repr_html_`` and ``to_frame`` from :meth:`tables`."""

    def tables(self) -> list[Table]:  # pragma: no cover - every result overrides it
        """The result's tables, the rows the command line prints."""
        raise NotImplementedError

    def __repr__(self) -> str:
        text = str(self).replace("\n", "; ")
        return f"<{type(self).__name__}: {text}>"

    def _repr_html_(self) -> str:
        parts = []
        for title, header, rows in self.tables():
            head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
            body = "".join("<tr>" + "".join(f"<td>{html.escape(format_value(c))}</td>"
                                            for c in r) + "</tr>" for r in rows)
            cap = f"<caption>{html.escape(title)}</caption>" if title else ""
            parts.append(f"<table>{cap}<thead><tr>{head}</tr></thead><tbody>{body}</tbody>"
                         "</table>")
        return "\n".join(parts)

    def to_frame(self) -> Any:
        """The rows as a ``pandas.DataFrame`` (one table) or a dict of them (several).

        Raises
        ------
        ImportError
            When pandas is not installed: ``pip install 'eavesguard[frames]'``.
        """
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("to_frame() needs pandas: pip install 'eavesguard[frames]' (or "
                              "pandas)") from None
        frames = {title: pd.DataFrame([list(r) for r in rows], columns=list(header))
                  for title, header, rows in self.tables()}
        return next(iter(frames.values())) if len(frames) == 1 else frames
