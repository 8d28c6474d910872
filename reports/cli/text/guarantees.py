"""Text of the three eavesdroppers beside a design (docs/theory.md §5.4).

Renders :class:`~eavesguard.reports.api.guarantees.Guarantees`; computes nothing.
"""

from __future__ import annotations

from typing import Any

__all__ = ["print_guarantees"]


def print_guarantees(g: Any) -> None:
    """Print the naive, measured MMSE and certified eavesdroppers side by side."""
    from eavesguard.reports.cli.output import format_table

    if g is None:
        return
    from eavesguard.reports.api.tables import guarantee_table

    title, header, rows = guarantee_table(g)
    print(f"\n{title}:")
    print(format_table(rows, header=header))
    for note in g.notes:
        print(f"note: {note}")
