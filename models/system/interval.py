"""Closed intervals of probabilities, for channels known only to lie in a range."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Interval"]


@dataclass(frozen=True)
class Interval:
    """A closed interval ``[lo, hi]`` of probabilities (in ``(0, 1)`` for an i.i.d. channel,
    in ``[0, 1]`` inside a Gilbert-Elliott channel, docs/theory.md §10)."""

    lo: float
    hi: float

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
