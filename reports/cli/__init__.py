"""The ``eavesguard`` command line: a thin argparse front end.

Each sub-command lives in its own module ``reports/cli/commands/<name>.py`` with
``HELP`` (one line), ``add_arguments(parser)`` and ``run(args) -> int``;
``run`` checks the flags, calls the command's function of the Python API
(:mod:`eavesguard.reports.api.commands`) and prints its result.  Those modules import
heavy libraries (cvxpy, matplotlib, dask) only inside ``run``, so parsing
stays fast.  The CLI holds no mathematics.  Imports go one way: this module
loads the command modules by name; they import
:mod:`eavesguard.reports.cli.usage`, never this module (a test checks it).

Any :class:`models.base.errors.EavesguardError` (and file-system errors, and
running out of memory) become one line on standard error,
``eavesguard: error: ...``, exit status 2.  Anything else is a bug: it
becomes one line ``eavesguard: internal error: ...``, exit status 1
(``EAVESGUARD_DEBUG=1`` shows the traceback instead).
"""

from __future__ import annotations

import _thread
import argparse
import importlib
import os
import signal
import sys
import threading
import warnings
from collections.abc import Sequence

from eavesguard._interrupt import (
    EXIT_INTERRUPTED,
    INTERRUPTED,
    REPORTED,
    SIGINT_IGNORED,
    run_console,
)
from eavesguard.models.base.errors import EavesguardError

__all__ = ["main", "build_parser", "COMMANDS"]

#: Sub-commands, in the order ``--help`` lists them; ``reports.cli.commands.<name>``.
COMMANDS = ("analyse", "simulate", "threshold", "design", "transient", "jam", "report",
            "reproduce", "study", "attack")


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line, ``eavesguard: error: ...``, exit 2."""

    def error(self, message: str) -> None:  # noqa: D102 - argparse API
        sys.stderr.write(f"eavesguard: error: {_one_line(message)} (see '{self.prog} --help')\n")
        raise SystemExit(2)


def _command_modules() -> dict[str, object]:
    return {name: importlib.import_module(f"eavesguard.reports.cli.commands.{name}")
            for name in COMMANDS}


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every available sub-command."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        ver = version("eavesguard")
    except PackageNotFoundError:
        ver = "unknown"
    parser = _Parser(prog="eavesguard", allow_abbrev=False,
                     description="Design and check noise-injection privacy for remote state "
                                 "estimation against active eavesdroppers.")
    parser.add_argument("--version", action="version", version=f"eavesguard {ver}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, mod in _command_modules().items():
        p = sub.add_parser(name, help=mod.HELP, description=mod.HELP, allow_abbrev=False)
        mod.add_arguments(p)
        p.add_argument("--wide", action="store_true",
                       help="tables as wide as their cells (default: fit 100 columns)")
        p.set_defaults(_run=mod.run)
    return parser


#: Longest word (a name, a path) and longest message echoed in an error line.
_MAX_WORD, _MAX_LINE = 200, 2000


def _one_line(text: str) -> str:
    """An error message on one line, every word capped at 200 characters (with an
    ellipsis) and the whole at 2000, however long the names or paths it echoes."""
    words = [w if len(w) <= _MAX_WORD else w[:_MAX_WORD - 3] + "..." for w in text.split()]
    line = " ".join(words)
    return line if len(line) <= _MAX_LINE else line[:_MAX_LINE - 3] + "..."


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    sys.stderr.write(f"eavesguard: warning: {_one_line(str(message))}\n")


#: Ctrl-Cs received while the command runs (see :func:`_python_sigint`).
_INTERRUPTS = [0]


#: Set by :func:`_redeliver`: the next SIGINT handler call raises again (not a new Ctrl-C).
_REDELIVER = [False]


def _count_and_raise(signum: int, frame: object) -> None:
    """Python's SIGINT handler, counting the interrupts.

    The first Ctrl-C raises ``KeyboardInterrupt``: the command's clean-ups run
    (a temporary report folder removed, a Dask cluster closed) and it ends with
    one line and status 130.  A second Ctrl-C while they run is absorbed, so
    they finish (before, it broke out of them and Python ended with status -2
    and no line); a third ends the process at once, with the same line and
    status, for a clean-up that hangs.
    """
    if _REDELIVER[0]:  # a swallowed interrupt handed back (:func:`_redeliver`)
        _REDELIVER[0] = False
        raise KeyboardInterrupt
    _INTERRUPTS[0] += 1
    if _INTERRUPTS[0] == 1:
        raise KeyboardInterrupt
    if _INTERRUPTS[0] >= 3:
        try:
            os.write(2, INTERRUPTED.encode())
        finally:
            os._exit(EXIT_INTERRUPTED)


def _redeliver(default_hook):
    """An unraisable hook that hands a swallowed ``KeyboardInterrupt`` back to the main thread.

    Python raises ``KeyboardInterrupt`` wherever the main thread is when the
    signal is handled; inside a callback whose errors are ignored (an import
    lock's weakref callback, a ``__del__``) it would only be printed
    ("Exception ignored in ...") and the command would go on.  The hook asks
    for it again from a helper thread a millisecond later
    (``_thread.interrupt_main``), when the main thread has left the callback
    (asked from the hook itself, it would be raised inside it again).
    """
    def hook(unraisable) -> None:
        if isinstance(unraisable.exc_value, KeyboardInterrupt):
            _REDELIVER[0] = True
            try:
                threading.Timer(0.001, _thread.interrupt_main).start()
            except KeyboardInterrupt:  # a further Ctrl-C while the helper starts: it is
                pass  # already running (start() waits after starting it) and will redeliver
            return
        if _INTERRUPTS[0] or REPORTED[0]:  # after a Ctrl-C: the finalizer of an object it
            return  # left half-built (a Dask Future without '_cleared'); the line says it
        default_hook(unraisable)

    return hook


def _python_sigint() -> None:
    """From here a Ctrl-C is a ``KeyboardInterrupt`` (cleanups run; one line, exit 130).

    Before, the console script's handler (:mod:`eavesguard._console`) ends the
    process at once, so an interrupt during the imports prints no traceback.
    An interrupt swallowed where Python ignores errors is raised again
    (:func:`_redeliver`); one swallowed by a library is still counted, and
    :func:`main` then ends with the same line and status.
    """
    if threading.current_thread() is threading.main_thread():
        _INTERRUPTS[0] = 0
        REPORTED[0] = False
        if SIGINT_IGNORED[0]:  # started with SIGINT ignored: the caller's choice stands
            return
        signal.signal(signal.SIGINT, _count_and_raise)
        if not getattr(sys.unraisablehook, "_eavesguard", False):
            sys.unraisablehook = _redeliver(sys.unraisablehook)
            sys.unraisablehook._eavesguard = True


def _tolerant_streams() -> None:
    """Standard output and error write what their encoding cannot hold as escapes.

    A plant named ``"Plänt"`` printed to an ASCII terminal (or with
    ``PYTHONIOENCODING=ascii``) was an ``UnicodeEncodeError``; it now prints
    as ``Pl\\xe4nt``.
    """
    for stream in (sys.stdout, sys.stderr):
        reconfigure = getattr(stream, "reconfigure", None)
        if reconfigure is not None and getattr(stream, "errors", None) == "strict":
            try:
                reconfigure(errors="backslashreplace")
            except (ValueError, OSError):  # a closed or detached stream: leave it
                pass


def _interrupted() -> int:
    if not REPORTED[0]:
        from eavesguard.reports.progress import close_open_bars

        close_open_bars()  # the line starts on its own line, not after a bar
        sys.stderr.write(INTERRUPTED)
        REPORTED[0] = True
    return EXIT_INTERRUPTED


def _run_fitted(args: argparse.Namespace) -> int:
    """Run the command with its tables fitting 100 columns (unless ``--wide``), and its
    notes wrapped too on a terminal (or when ``COLUMNS`` is set); never the JSON."""
    from eavesguard.reports.cli.output import FittedStream, set_wide

    wide = bool(getattr(args, "wide", False))
    fit = not (wide or getattr(args, "json", False)) and (
        "COLUMNS" in os.environ or sys.stdout.isatty())
    stream = sys.stdout
    set_wide(wide)
    if fit:
        sys.stdout = FittedStream(stream)
    try:
        return int(args._run(args) or 0)
    finally:
        set_wide(False)  # the next command (in this process) starts from the default
        if fit:
            sys.stdout.flush()
            sys.stdout = stream


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status."""
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra:
        where = f"eavesguard {args.command}" if getattr(args, "command", None) else "eavesguard"
        sys.stderr.write(f"eavesguard: error: unrecognized arguments: {_one_line(' '.join(extra))} "
                         f"(see '{where} --help')\n")
        return 2
    if getattr(args, "_run", None) is None:  # a bare 'eavesguard': a short usage, not the help
        sys.stderr.write(f"usage: eavesguard [-h] [--version] COMMAND ...\n"
                         f"eavesguard: error: give a command, one of {', '.join(COMMANDS)} "
                         "(see 'eavesguard --help')\n")
        return 2
    _tolerant_streams()
    warnings.showwarning = _one_line_warning
    _python_sigint()
    try:
        status = _run_fitted(args)
        if _INTERRUPTS[0]:  # a Ctrl-C that some library swallowed
            raise KeyboardInterrupt
        return status
    except BrokenPipeError:  # e.g. 'eavesguard analyse | head -1': the reader has gone
        try:
            sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - silence the flush at exit
        except OSError:
            pass
        return 0
    except (EavesguardError, OSError) as exc:
        if _INTERRUPTS[0]:  # the consequence of a Ctrl-C (e.g. an import it broke)
            return _interrupted()
        if os.environ.get("EAVESGUARD_DEBUG"):
            raise
        sys.stderr.write(f"eavesguard: error: {_one_line(str(exc))}\n")
        return 2
    except MemoryError:
        if os.environ.get("EAVESGUARD_DEBUG"):
            raise
        sys.stderr.write("eavesguard: error: out of memory; make the problem smaller (fewer "
                         "paths or steps, a coarser grid)\n")
        return 2
    except KeyboardInterrupt:
        return _interrupted()
    except Exception as exc:  # a bug: still one line, and the way to see more
        if _INTERRUPTS[0]:  # ... unless a Ctrl-C caused it ("ImportError: initialization
            return _interrupted()  # failed" when it lands in an extension's start-up)
        if os.environ.get("EAVESGUARD_DEBUG"):
            raise
        text = _one_line(str(exc))
        sys.stderr.write(f"eavesguard: internal error: {type(exc).__name__}: {text} (a bug; "
                         "please report it; EAVESGUARD_DEBUG=1 shows the traceback)\n")
        return 1


def entry_point() -> None:
    """Console-script entry point (kept for older installs; see :mod:`eavesguard._console`).

    The same as :func:`eavesguard._console.entry_point`, without importing it
    (that module imports this one).
    """
    run_console(lambda: main)


if __name__ == "__main__":
    entry_point()
