"""Closed intervals of probabilities, for channels known only to lie in a range."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from eavesguard.models.base.errors import SpecError
from eavesguard.models.base.validation import as_probability

__all__ = ["Interval"]


@dataclass(frozen=True)
class Interval:
    """A closed interval ``[lo, hi]`` of probabilities (in ``(0, 1)`` for an i.i.d. channel,
    in ``[0, 1]`` inside a Gilbert-Elliott channel, docs/theory.md §10).

    References
    ----------
    .. [1] M. J. Crimson, J. M. Kennedy and D. E. Quevedo, "Remote State Estimation with
       Privacy Against Active Eavesdroppers", arXiv:2211.13411, 2022,
       doi:10.48550/arXiv.2211.13411.
    .. [2] docs/theory.md §2: the model, its design problem and channel intervals.
    .. [3] docs/theory.md §10: bursty channels.

    Examples
    --------
    >>> import eavesguard as eg
    >>> i = eg.Interval(0.4, 0.6)
    >>> i.lo, i.hi
    (0.4, 0.6)
    >>> eg.Interval(0.6, 0.4)
    Traceback (most recent call last):
    ...
    eavesguard.models.base.errors.SpecError: an Interval must have lo <= hi; ...
    """

    lo: float
    hi: float

    def __post_init__(self) -> None:
        lo = as_probability(self.lo, "Interval.lo", low_open=False, high_open=False)
        hi = as_probability(self.hi, "Interval.hi", low_open=False, high_open=False)
        if lo > hi:
            raise SpecError(f"an Interval must have lo <= hi; got Interval({lo:g}, {hi:g}) "
                            f"(write Interval({hi:g}, {lo:g}))")
        object.__setattr__(self, "lo", lo)
        object.__setattr__(self, "hi", hi)

    @property
    def nominal(self) -> float:
        """The midpoint, used where one value is needed."""
        return 0.5 * (self.lo + self.hi)

    @property
    def vertices(self) -> tuple[float, float]:
        """The two ends ``(lo, hi)``."""
        return (self.lo, self.hi)

    def grid(self, num: int) -> np.ndarray:
        """``num`` evenly spaced points from ``lo`` to ``hi``."""
        return np.linspace(self.lo, self.hi, num)

    def __str__(self) -> str:
        return f"[{self.lo:g}, {self.hi:g}]"
