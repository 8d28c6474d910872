"""Two-state Markov (Gilbert-Elliott) packet-loss channels (docs/theory.md §10).

A channel is a Markov chain ``s_k in {good, bad}`` with transition
probabilities ``p_gb = P(s_k = bad | s_(k-1) = good)`` and
``p_bg = P(s_k = good | s_(k-1) = bad)``; a packet sent at step ``k`` is lost
with probability ``l_good`` or ``l_bad`` according to ``s_k``.  The stationary
bad share is ``p_gb / (p_gb + p_bg)`` and the mean burst (sojourn in the bad
state) ``1 / p_bg``.  i.i.d. losses (eq:legitchannel) are the special case
``l_good = l_bad``.

In a spec, ``gamma``, ``gamma_bar`` or ``gamma_e`` becomes the inline table
``{model = "gilbert-elliott", loss = [l_good, l_bad], p_gb = .., p_bg = ..}``;
each probability may be an interval ``[lo, hi]``.  Probabilities are in the
closed ``[0, 1]`` (a jammer may block every packet in the bad state).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from eavesguard.models.base.choices import ChannelModel, values
from eavesguard.models.base.errors import SpecError
from eavesguard.models.base.validation import as_probability
from eavesguard.models.system.interval import Interval

__all__ = ["GilbertElliott", "gilbert_elliott_from_table",
           "probability_or_interval"]

_KEYS = ("model", "loss", "p_gb", "p_bg")


def probability_or_interval(value: Any, name: str, *, closed: bool = True) -> float | Interval:
    """A probability, or an interval ``[lo, hi]`` of them.

    Parameters
    ----------
    value : float or [lo, hi]
        Candidate.
    name : str
        Field name for messages.
    closed : bool, optional
        ``[0, 1]`` (inside a Gilbert-Elliott chain) or ``(0, 1)`` (an i.i.d. channel).

    Returns
    -------
    float or Interval
        A degenerate interval ``[p, p]`` becomes the number ``p``.
    """
    if isinstance(value, Interval):
        value = [value.lo, value.hi]
    if isinstance(value, (list, tuple)):
        if len(value) != 2:
            raise SpecError(f"{name} as an interval must be [lo, hi]; got {list(value)}")
        lo = as_probability(value[0], f"{name}[0] (lower end)", low_open=not closed,
                            high_open=not closed)
        hi = as_probability(value[1], f"{name}[1] (upper end)", low_open=not closed,
                            high_open=not closed)
        if lo > hi:
            raise SpecError(f"{name} interval must have lo <= hi; got [{lo:g}, {hi:g}]")
        return Interval(lo, hi) if lo < hi else lo
    return as_probability(value, name, low_open=not closed, high_open=not closed)


def _ends(p: float | Interval) -> tuple[float, ...]:
    return (p.lo, p.hi) if isinstance(p, Interval) else (p,)


def _mid(p: float | Interval) -> float:
    return p.nominal if isinstance(p, Interval) else p


def _plain(p: float | Interval) -> float | list[float]:
    return [p.lo, p.hi] if isinstance(p, Interval) else p


@dataclass(frozen=True)
class GilbertElliott:
    """A two-state Markov loss channel, possibly with interval probabilities.

    Parameters
    ----------
    loss_good, loss_bad : float or Interval
        Loss probability in the good and in the bad state, in ``[0, 1]``.
    p_gb : float or Interval
        ``P(bad | good)``, in ``[0, 1]``.
    p_bg : float or Interval
        ``P(good | bad)``, in ``[0, 1]``; ``1 / p_bg`` is the mean burst.
    name : str, optional
        Field name for messages (``channel.gamma_bar``, ...).

    Raises
    ------
    SpecError
        A probability outside ``[0, 1]``, or a reducible chain
        (``p_gb = p_bg = 0`` somewhere in the box: two absorbing states, so
        no unique stationary start).

    References
    ----------
    .. [1] M. J. Crimson, J. M. Kennedy and D. E. Quevedo, "Remote State Estimation with
       Privacy Against Active Eavesdroppers", arXiv:2211.13411, 2022,
       doi:10.48550/arXiv.2211.13411.
    .. [2] docs/theory.md §10: bursty channels.
    .. [3] E. N. Gilbert, "Capacity of a burst-noise channel", Bell System Technical
       Journal 39(5), 1960.

    Examples
    --------
    >>> import eavesguard as eg
    >>> ge = eg.GilbertElliott(loss_good=0.05, loss_bad=0.9, p_gb=0.1, p_bg=0.3)
    >>> round(ge.mean_loss, 4), round(ge.mean_burst, 4)
    (0.2625, 3.3333)
    """

    loss_good: Any
    loss_bad: Any
    p_gb: Any
    p_bg: Any
    name: str = field(default="channel", compare=False)

    def __post_init__(self) -> None:
        for key in ("loss_good", "loss_bad", "p_gb", "p_bg"):
            label = {"loss_good": "loss[0] (good state)", "loss_bad": "loss[1] (bad state)"}
            sub = label.get(key, key)
            object.__setattr__(self, key, probability_or_interval(getattr(self, key),
                                                                  f"{self.name}.{sub}"))
        if min(_ends(self.p_gb)) + min(_ends(self.p_bg)) == 0.0:
            raise SpecError(
                f"{self.name}: the chain is reducible (p_gb = p_bg = 0 is allowed by "
                f"p_gb = {self.p_gb}, p_bg = {self.p_bg}): both states are absorbing, so there "
                "is no unique stationary distribution to start from; make p_gb or p_bg > 0")

    @classmethod
    def iid(cls, loss: Any, *, p_gb: Any = 0.5, p_bg: Any = 0.5,
            name: str = "channel") -> GilbertElliott:
        """i.i.d. losses as a chain with equal losses in both states (any transitions)."""
        return cls(loss, loss, p_gb, p_bg, name=name)

    # -- structure ---------------------------------------------------------------------------
    @property
    def is_interval(self) -> bool:
        """Whether any probability is an interval."""
        return any(isinstance(getattr(self, k), Interval)
                   for k in ("loss_good", "loss_bad", "p_gb", "p_bg"))

    @property
    def is_iid(self) -> bool:
        """Equal (point) losses in both states: i.i.d. losses whatever the transitions."""
        return not self.is_interval and self.loss_good == self.loss_bad

    def nominal(self) -> GilbertElliott:
        """The chain with every interval replaced by its midpoint."""
        return GilbertElliott(_mid(self.loss_good), _mid(self.loss_bad), _mid(self.p_gb),
                              _mid(self.p_bg), name=self.name)

    def vertices(self) -> list[GilbertElliott]:
        """Point chains at the vertices of the box of probabilities.

        For two states each row of the transition matrix is an interval of
        the simplex, parametrised by one probability, so the vertices of the
        admissible transition polytope are the ends of ``p_gb`` and ``p_bg``.
        """
        ends = [_ends(getattr(self, k)) for k in ("loss_good", "loss_bad", "p_gb", "p_bg")]
        return [GilbertElliott(lg, lb, gb, bg, name=self.name)
                for lg, lb, gb, bg in itertools.product(*ends)]

    def _point(self) -> None:
        if self.is_interval:
            raise SpecError(f"{self.name} has interval probabilities; use nominal() or "
                            "vertices() for a point chain")

    @property
    def transition_matrix(self) -> np.ndarray:
        """``P[r, s] = P(s_k = s | s_(k-1) = r)``, rows (good, bad)."""
        self._point()
        return np.array([[1.0 - self.p_gb, self.p_gb], [self.p_bg, 1.0 - self.p_bg]])

    @property
    def losses(self) -> np.ndarray:
        """``(l_good, l_bad)``."""
        self._point()
        return np.array([self.loss_good, self.loss_bad], dtype=float)

    @property
    def stationary(self) -> np.ndarray:
        """Stationary distribution ``(p_bg, p_gb) / (p_gb + p_bg)``."""
        self._point()
        return np.array([self.p_bg, self.p_gb]) / (self.p_gb + self.p_bg)

    @property
    def mean_loss(self) -> float:
        """Stationary loss probability ``pi . (l_good, l_bad)``."""
        return float(self.stationary @ self.losses)

    @property
    def mean_burst(self) -> float:
        """Mean sojourn in the bad state, ``1 / p_bg`` (``inf`` if absorbing)."""
        self._point()
        return float("inf") if self.p_bg == 0 else 1.0 / self.p_bg

    @property
    def periodic(self) -> bool:
        """Whether ``p_gb = p_bg = 1`` is in the box (the chain alternates)."""
        return max(_ends(self.p_gb)) == 1.0 and max(_ends(self.p_bg)) == 1.0

    def mean_loss_range(self) -> tuple[float, float]:
        """Smallest and largest stationary loss over the box (at its vertices).

        The stationary loss is monotone in each probability separately, so
        its extremes sit at vertices.
        """
        vals = [v.mean_loss for v in self.vertices()]
        return min(vals), max(vals)

    def bad_share_range(self) -> tuple[float, float]:
        """Smallest and largest stationary bad share over the box."""
        vals = [float(v.stationary[1]) for v in self.vertices()]
        return min(vals), max(vals)

    def with_transitions(self, other: GilbertElliott) -> GilbertElliott:
        """This channel's losses with ``other``'s transitions."""
        return GilbertElliott(self.loss_good, self.loss_bad, other.p_gb, other.p_bg,
                              name=self.name)

    def to_dict(self) -> dict[str, Any]:
        """The spec table form (intervals as ``[lo, hi]``)."""
        return {"model": ChannelModel.GILBERT_ELLIOTT.value,
                "loss": [_plain(self.loss_good), _plain(self.loss_bad)],
                "p_gb": _plain(self.p_gb), "p_bg": _plain(self.p_bg)}

    def __str__(self) -> str:
        return (f"GE(loss = [{self.loss_good}, {self.loss_bad}], p_gb = {self.p_gb}, "
                f"p_bg = {self.p_bg})")


def gilbert_elliott_from_table(table: dict, name: str) -> Any:
    """Parse a spec's inline channel table, strictly.

    Parameters
    ----------
    table : dict
        ``{model = "gilbert-elliott", loss = [l_good, l_bad], p_gb, p_bg}`` or
        ``{model = "iid", loss = p}``.
    name : str
        Field name for messages (``channel.gamma``).

    Returns
    -------
    GilbertElliott, or the loss (float or ``[lo, hi]``) for ``model = "iid"``.
    """
    for key in table:
        if key not in _KEYS:
            raise SpecError(f"unknown key '{key}' in {name}; valid keys: {', '.join(_KEYS)}")
    model = table.get("model")
    if model not in values(ChannelModel):
        raise SpecError(f"{name}.model must be one of "
                        f"{', '.join(repr(m) for m in values(ChannelModel))}; got {model!r}")
    if "loss" not in table:
        raise SpecError(f"{name} is missing the key 'loss'")
    if model == ChannelModel.IID:
        extra = [k for k in ("p_gb", "p_bg") if k in table]
        if extra:
            raise SpecError(f"{name}: model 'iid' takes only 'loss'; got {', '.join(extra)}")
        return table["loss"]
    for key in ("p_gb", "p_bg"):
        if key not in table:
            raise SpecError(f"{name} is missing the key '{key}' (model 'gilbert-elliott' needs "
                            "loss = [l_good, l_bad], p_gb and p_bg)")
    loss = table["loss"]
    if not isinstance(loss, (list, tuple)) or len(loss) != 2:
        raise SpecError(f"{name}.loss must be [l_good, l_bad] (each a number or [lo, hi]); "
                        f"got {loss!r}")
    return GilbertElliott(loss[0], loss[1], table["p_gb"], table["p_bg"], name=name)
