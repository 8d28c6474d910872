"""Exceptions and warnings raised by eavesguard.

The hierarchy subclasses built-in exceptions so that callers who do not know
eavesguard can still catch ``ValueError`` or ``RuntimeError``.  Every message
names the offending field, what was expected, what came in and, where one is
known, the fix.  The command line turns any of these into one line on
standard error, ``eavesguard: error: ...``, with exit status 2.
"""

from __future__ import annotations

__all__ = [
    "EavesguardError",
    "SpecError",
    "SpecTypeError",
    "UnstableSystemError",
    "InfeasibleDesignError",
    "SolverFailure",
    "AssumptionWarning",
    "InaccurateSolutionWarning",
]


class EavesguardError(Exception):
    """Base class of every error eavesguard raises on purpose."""


class SpecError(EavesguardError, ValueError):
    """A specification (plant, channel, encoding, design, detector) is invalid."""


class SpecTypeError(SpecError, TypeError):
    """A specification field has the wrong type (a string where a number belongs).

    Both a :class:`SpecError` (so the command line reports it in one line, exit
    status 2) and a built-in :class:`TypeError` (so Python callers can catch
    wrong types as such).
    """


class UnstableSystemError(SpecError):
    """The plant matrix ``A`` is not Schur stable (``rho(A) >= 1``)."""


class InfeasibleDesignError(EavesguardError, RuntimeError):
    """A design problem has no feasible point; the message says which constraint."""


class SolverFailure(EavesguardError, RuntimeError):
    """A numerical solver failed or returned an answer that does not check out."""


class AssumptionWarning(UserWarning):
    """An assumption of the paper (observability, controllability) does not hold."""


class InaccurateSolutionWarning(UserWarning):
    """A solver returned an inaccurate solution; the result is flagged."""
