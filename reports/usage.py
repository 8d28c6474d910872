"""Usage errors of the command modules (imported by them and by :mod:`.cli`, importing neither)."""

from __future__ import annotations

from eavesguard.models.errors import EavesguardError

__all__ = ["CommandError", "fail"]


class CommandError(EavesguardError):
    """A usage error detected by a command (bad flag combination, bad value)."""


def fail(message: str) -> CommandError:
    """Build the error a command raises for bad usage: ``raise fail("...")``."""
    return CommandError(message)
