"""``python -m eavesguard.reports.cli``: the command line (the package form of the old module)."""

from eavesguard.reports.cli import entry_point

entry_point()
