"""Usage errors of the command modules (imported by them and by :mod:`.cli`, importing neither)."""

from __future__ import annotations

from eavesguard.models.base.errors import EavesguardError

__all__ = ["CommandError", "fail", "add_dask_arguments"]


class CommandError(EavesguardError):
    """A usage error detected by a command (bad flag combination, bad value)."""


def fail(message: str) -> CommandError:
    """Build the error a command raises for bad usage: ``raise fail("...")``."""
    return CommandError(message)


def add_dask_arguments(parser, *, what: str = "chunks", same: str = "same numbers") -> None:
    """``--workers N`` / ``--scheduler ADDRESS`` (one of them) and ``--timeout``, as
    ``simulate``, ``attack`` and ``study`` share them: ``what`` names what runs on Dask,
    ``same`` what stays identical to the in-process run."""
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="N",
                       help=f"run the {what} on a local Dask cluster of N worker processes "
                       f"(at most 4 x the CPUs, at most 64; {same} as in-process)")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help=f"run the {what} on the Dask scheduler at ADDRESS (tcp://host:port; "
                       "its workers need eavesguard installed)")
    parser.add_argument("--timeout", type=float, default=10.0,
                        help="seconds to wait for the Dask scheduler (default 10)")
