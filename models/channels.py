"""Packet-dropping channels of sec:attackmodel, with interval uncertainty.

Channel quality is a dropout probability: ``gamma = P(lambda_k = 0)`` before
the attack time ``Lambda`` and ``gamma_bar > gamma`` after it for the
legitimate user (eq:legitchannel); ``gamma_e = P(lambda^e_k = 0)`` for the
eavesdropper after ``Lambda`` (eq:eavesdropperchannel), which receives
nothing before.  Each may be a number or an :class:`Interval` ``[lo, hi]``
when it is only known to lie in a range.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import SpecError
from .validation import as_probability

__all__ = ["Interval", "ChannelSpec", "Probability"]


@dataclass(frozen=True)
class Interval:
    """A closed interval ``[lo, hi]`` of probabilities, ``0 < lo <= hi < 1``."""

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


Probability = float | Interval


def _as_channel_value(value: Any, name: str) -> Probability:
    if isinstance(value, Interval):
        value = [value.lo, value.hi]
    if isinstance(value, (list, tuple)):
        if len(value) != 2:
            raise SpecError(f"{name} as an interval must be [lo, hi]; got {list(value)}")
        lo = as_probability(value[0], f"{name}[0] (lower end)")
        hi = as_probability(value[1], f"{name}[1] (upper end)")
        if lo > hi:
            raise SpecError(f"{name} interval must have lo <= hi; got [{lo:g}, {hi:g}]")
        return Interval(lo, hi) if lo < hi else lo
    return as_probability(value, name)


def _lo(p: Probability) -> float:
    return p.lo if isinstance(p, Interval) else p


def _hi(p: Probability) -> float:
    return p.hi if isinstance(p, Interval) else p


def _mid(p: Probability) -> float:
    return p.nominal if isinstance(p, Interval) else p


@dataclass(frozen=True)
class ChannelSpec:
    """Dropout probabilities of the legitimate and eavesdropper channels.

    Parameters
    ----------
    gamma : float or Interval
        Legitimate user's dropout probability before the attack (nominal channel).
    gamma_bar : float or Interval
        Legitimate user's dropout probability once the eavesdropper jams,
        ``gamma_bar > gamma`` (eq:legitchannel).
    gamma_e : float or Interval
        Eavesdropper's dropout probability during the attack (eq:eavesdropperchannel).

    All must lie in ``(0, 1)``; an interval is given as ``[lo, hi]``.  With
    intervals, ``gamma_bar > gamma`` must hold everywhere, i.e. the lower end
    of ``gamma_bar`` must exceed the upper end of ``gamma``.
    """

    gamma: Any
    gamma_bar: Any
    gamma_e: Any

    def __post_init__(self) -> None:
        g = _as_channel_value(self.gamma, "channel.gamma")
        gb = _as_channel_value(self.gamma_bar, "channel.gamma_bar")
        ge = _as_channel_value(self.gamma_e, "channel.gamma_e")
        if not _lo(gb) > _hi(g):
            raise SpecError(
                "channel.gamma_bar must be greater than channel.gamma (the attack degrades the "
                f"legitimate channel, eq:legitchannel); got gamma = {g}, gamma_bar = {gb}")
        object.__setattr__(self, "gamma", g)
        object.__setattr__(self, "gamma_bar", gb)
        object.__setattr__(self, "gamma_e", ge)

    @property
    def is_interval(self) -> bool:
        """Whether any of the three probabilities is an interval."""
        return any(isinstance(p, Interval) for p in (self.gamma, self.gamma_bar, self.gamma_e))

    def nominal(self) -> ChannelSpec:
        """The channel with every interval replaced by its midpoint."""
        return ChannelSpec(_mid(self.gamma), _mid(self.gamma_bar), _mid(self.gamma_e))

    def interval(self, name: str) -> Interval:
        """The field ``name`` as an interval (a point ``p`` gives ``[p, p]``)."""
        p = getattr(self, name)
        return p if isinstance(p, Interval) else Interval(p, p)

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python form, intervals as ``[lo, hi]``."""
        def conv(p: Probability) -> Any:
            return [p.lo, p.hi] if isinstance(p, Interval) else p
        return {"gamma": conv(self.gamma), "gamma_bar": conv(self.gamma_bar),
                "gamma_e": conv(self.gamma_e)}
