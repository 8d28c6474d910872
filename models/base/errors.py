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
    """Base class of every error eavesguard raises on purpose.

    References
    ----------
    .. [1] M. J. Crimson, J. M. Kennedy and D. E. Quevedo, "Remote State Estimation with
       Privacy Against Active Eavesdroppers", arXiv:2211.13411, 2022,
       doi:10.48550/arXiv.2211.13411.

    Examples
    --------
    >>> import eavesguard as eg
    >>> issubclass(eg.SpecError, eg.EavesguardError)
    True
    >>> issubclass(eg.InfeasibleDesignError, eg.EavesguardError)
    True
    """


class SpecError(EavesguardError, ValueError):
    """A specification (plant, channel, encoding, design, detector) is invalid.

    References
    ----------
    .. [1] M. J. Crimson, J. M. Kennedy and D. E. Quevedo, "Remote State Estimation with
       Privacy Against Active Eavesdroppers", arXiv:2211.13411, 2022,
       doi:10.48550/arXiv.2211.13411.

    Examples
    --------
    >>> import eavesguard as eg
    >>> eg.Channel(gamma=1.5, gamma_bar=0.5, gamma_e=0.3)
    Traceback (most recent call last):
    ...
    eavesguard.models.base.errors.SpecError: channel.gamma must be in (0, 1); got 1.5
    """


class SpecTypeError(SpecError, TypeError):
    """A specification field has the wrong type (a string where a number belongs).

    Both a :class:`SpecError` (so the command line reports it in one line, exit
    status 2) and a built-in :class:`TypeError` (so Python callers can catch
    wrong types as such).

    References
    ----------
    .. [1] M. J. Crimson, J. M. Kennedy and D. E. Quevedo, "Remote State Estimation with
       Privacy Against Active Eavesdroppers", arXiv:2211.13411, 2022,
       doi:10.48550/arXiv.2211.13411.

    Examples
    --------
    >>> import eavesguard as eg
    >>> try:
    ...     eg.Channel(gamma="high", gamma_bar=0.5, gamma_e=0.3)
    ... except TypeError as e:
    ...     print(type(e).__name__, e)
    SpecTypeError channel.gamma must be a number in (0, 1); got 'high'
    """


class UnstableSystemError(SpecError):
    """The plant matrix ``A`` is not Schur stable (``rho(A) >= 1``)."""


class InfeasibleDesignError(EavesguardError, RuntimeError):
    """A design problem has no feasible point; the message says which constraint.

    References
    ----------
    .. [1] M. J. Crimson, J. M. Kennedy and D. E. Quevedo, "Remote State Estimation with
       Privacy Against Active Eavesdroppers", arXiv:2211.13411, 2022,
       doi:10.48550/arXiv.2211.13411.
    .. [2] docs/theory.md §2: the structural facts the design of mu uses.

    Examples
    --------
    >>> import eavesguard as eg
    >>> try:
    ...     eg.design_scheme(eg.Spec.from_toml(None), legit_budget=0.5, threshold=False)
    ... except eg.InfeasibleDesignError as e:
    ...     print(str(e)[:62])
    legit_budget 0.5 is below J(0)/tr P_OP = 0.510722 for plant 'p
    """


class SolverFailure(EavesguardError, RuntimeError):
    """A numerical solver failed or returned an answer that does not check out."""


class AssumptionWarning(UserWarning):
    """An assumption of the paper (observability, controllability) does not hold."""


class InaccurateSolutionWarning(UserWarning):
    """A solver returned an inaccurate solution; the result is flagged."""
