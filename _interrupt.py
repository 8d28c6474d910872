"""What a Ctrl-C prints, and the handler used while the command line starts.

Light (only :mod:`os`): imported by the console script :mod:`eavesguard._console`
before any heavy import, and by :mod:`eavesguard.reports.cli`, neither importing
the other's dependencies through it.
"""

from __future__ import annotations

import os

__all__ = ["INTERRUPTED", "EXIT_INTERRUPTED", "interrupted_while_starting"]

#: The line printed on Ctrl-C, and the exit status (128 + SIGINT).
INTERRUPTED = "eavesguard: interrupted\n"
EXIT_INTERRUPTED = 130


def interrupted_while_starting(signum: int, frame: object) -> None:
    """SIGINT before the command runs: one line on stderr, exit 130 now."""
    try:
        os.write(2, INTERRUPTED.encode())
    finally:
        os._exit(EXIT_INTERRUPTED)
