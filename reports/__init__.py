"""eavesguard reports: figures, tables, Markdown and HTML reports, and the CLI.

The top of the stack: imports ``models`` and ``design``.  Only this package
imports matplotlib (lazily, so ``eavesguard analyse`` stays fast).
"""

__all__: list[str] = []
