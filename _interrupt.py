"""What a Ctrl-C prints, and the handler used while the command line starts.

Light (only :mod:`os`): imported by the console script :mod:`eavesguard._console`
before any heavy import, and by :mod:`eavesguard.reports.cli`, neither importing
the other's dependencies through it.
"""

from __future__ import annotations

import os
import signal

__all__ = ["INTERRUPTED", "EXIT_INTERRUPTED", "interrupted_while_starting", "run_console",
           "SIGINT_IGNORED", "REPORTED"]

#: The line printed on Ctrl-C, and the exit status (128 + SIGINT).
INTERRUPTED = "eavesguard: interrupted\n"
EXIT_INTERRUPTED = 130


def interrupted_while_starting(signum: int, frame: object) -> None:
    """SIGINT before the command runs: one line on stderr, exit 130 now."""
    try:
        os.write(2, INTERRUPTED.encode())
    finally:
        os._exit(EXIT_INTERRUPTED)


#: Whether SIGINT was ignored when the process started (``nohup``, a background job of a
#: shell without job control): then the command leaves it ignored (``[True]``).
SIGINT_IGNORED = [False]
#: Whether the command line has already written :data:`INTERRUPTED` (written once).
REPORTED = [False]


def run_console(load_main) -> None:
    """Run the command line as a console script: ``SystemExit`` with its status.

    * SIGINT ignored at the start stays ignored (a choice of the caller);
      otherwise a Ctrl-C during the imports ends at once with the line and 130.
    * A ``KeyboardInterrupt`` that escapes :func:`main` (raised inside a
      clean-up after the command's own handling) still ends with the line and 130.
    * Once the status is known, further Ctrl-Cs are ignored: the interpreter's
      exit (thread joins, finalizers) is not interrupted into status -2.
    """
    ignored = signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    SIGINT_IGNORED[0] = ignored
    if not ignored:
        signal.signal(signal.SIGINT, interrupted_while_starting)
    main = load_main()
    try:
        status = main()
    except KeyboardInterrupt:  # e.g. a swallowed interrupt handed back after main's handling
        status = EXIT_INTERRUPTED
        if not REPORTED[0]:
            import sys

            sys.stderr.write(INTERRUPTED)  # the same stream as a progress bar: in order
            sys.stderr.flush()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    raise SystemExit(status)
