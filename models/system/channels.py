"""Packet-dropping channels of sec:attackmodel, with interval uncertainty.

Channel quality is a dropout probability: ``gamma = P(lambda_k = 0)`` before
the attack time ``Lambda`` and ``gamma_bar > gamma`` after it for the
legitimate user (eq:legitchannel); ``gamma_e = P(lambda^e_k = 0)`` for the
eavesdropper after ``Lambda`` (eq:eavesdropperchannel), which receives
nothing before.  Each may be a number or an :class:`Interval` ``[lo, hi]``
when it is only known to lie in a range, or a two-state Markov
(Gilbert-Elliott) channel, :class:`models.system.gilbert_elliott.GilbertElliott`
(docs/theory.md §10).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from eavesguard.models.base.choices import ChannelModel
from eavesguard.models.base.errors import SpecError
from eavesguard.models.system.gilbert_elliott import (
    GilbertElliott,
    gilbert_elliott_from_table,
    probability_or_interval,
)
from eavesguard.models.system.interval import Interval
from eavesguard.models.system.jamming import (
    EavesLossCurve,
    check_gamma_e_passive,
    check_gamma_e_table,
)

__all__ = ["Interval", "ChannelSpec", "Probability"]


Probability = float | Interval


def _as_channel_value(value: Any, name: str) -> Any:
    if isinstance(value, dict):
        value = gilbert_elliott_from_table(value, name)
    if isinstance(value, GilbertElliott):
        return GilbertElliott(value.loss_good, value.loss_bad, value.p_gb, value.p_bg, name=name)
    return probability_or_interval(value, name, closed=False)


def _lo(p: Any) -> float:
    if isinstance(p, GilbertElliott):
        return p.mean_loss_range()[0]
    return p.lo if isinstance(p, Interval) else p


def _hi(p: Any) -> float:
    if isinstance(p, GilbertElliott):
        return p.mean_loss_range()[1]
    return p.hi if isinstance(p, Interval) else p


def _mid(p: Any) -> Any:
    if isinstance(p, GilbertElliott):
        return p.nominal()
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

    Each may instead be a :class:`GilbertElliott` chain (or its spec table,
    docs/theory.md §10); then ``gamma_bar > gamma`` compares stationary loss
    probabilities.  The user has one chain: at the attack it keeps its state
    and switches to the ``gamma_bar`` parameters.  An i.i.d. side paired with
    a Markov side is the chain with equal losses in both states and the
    other side's transitions.  The user's chain under attack must be
    aperiodic: its steady state is reached from the pre-attack distribution.

    gamma_e_passive : float, optional
        The eavesdropper's dropout probability when it listens without jamming (the
        user's loss rate is then ``gamma``); default ``gamma_e``.
    gamma_e_table : list of [g, gamma_e], optional
        The eavesdropper's dropout probability against the user's loss rate ``g``
        under attack, linear between the rows (a function of ``g``: each ``g`` once).
        Both define :meth:`eaves_loss_curve` (docs/theory.md §12.2).

    References
    ----------
    .. [1] M. J. Crimson, J. M. Kennedy and D. E. Quevedo, "Remote State Estimation with
       Privacy Against Active Eavesdroppers", arXiv:2211.13411, 2022,
       doi:10.48550/arXiv.2211.13411.
    .. [2] docs/theory.md §2: the model.

    Examples
    --------
    >>> import eavesguard as eg
    >>> ch = eg.Channel(gamma=0.2, gamma_bar=0.5, gamma_e=0.3)
    >>> ch.gamma, ch.gamma_bar, ch.gamma_e
    (0.2, 0.5, 0.3)
    >>> eg.Channel(gamma=0.2, gamma_bar=eg.Interval(0.4, 0.6), gamma_e=0.3).gamma_bar
    Interval(lo=0.4, hi=0.6)
    """

    gamma: Any
    gamma_bar: Any
    gamma_e: Any
    gamma_e_passive: float | None = None
    gamma_e_table: tuple[tuple[float, float], ...] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "gamma_e_passive", check_gamma_e_passive(self.gamma_e_passive))
        object.__setattr__(self, "gamma_e_table", check_gamma_e_table(self.gamma_e_table))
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
        if self.model == ChannelModel.GILBERT_ELLIOTT and self.user_chains()[1].periodic:
            after = self.user_chains()[1]
            raise SpecError(
                f"channel.gamma_bar: the user's chain under attack is periodic (p_gb = p_bg = 1 "
                f"is allowed by p_gb = {after.p_gb}, p_bg = {after.p_bg}): its state "
                "distribution oscillates and the steady state under attack does not exist; "
                "make p_gb or p_bg < 1")

    @property
    def model(self) -> ChannelModel:
        """The channel model: Gilbert-Elliott if any side is a chain, else i.i.d.

        Every layer looks its computations up by this name in a table of channel
        models (docs/architecture.md), instead of branching on the model.
        """
        chains = any(isinstance(p, GilbertElliott) for p in (self.gamma, self.gamma_bar,
                                                               self.gamma_e))
        return ChannelModel.GILBERT_ELLIOTT if chains else ChannelModel.IID

    def loss_chains(self) -> tuple[GilbertElliott, GilbertElliott, GilbertElliott] | None:
        """The three loss chains (user before, user from the attack, eavesdropper) of a
        Gilbert-Elliott channel, ``None`` for i.i.d. losses (docs/theory.md §10.1)."""
        if self.model == ChannelModel.IID:
            return None
        return (*self.user_chains(), self.eaves_chain())

    def mean_losses(self) -> ChannelSpec:
        """The i.i.d. channel of the same average losses (the chains' stationary means)."""
        chains = self.loss_chains()
        if chains is None:
            return self
        before, after, eaves = chains
        return ChannelSpec(before.mean_loss, after.mean_loss, eaves.mean_loss)

    def user_chains(self) -> tuple[GilbertElliott, GilbertElliott]:
        """The user's chain before and from the attack (one state, two parameter sets).

        An i.i.d. side takes the other side's transitions (equal losses in
        both states); two i.i.d. sides give i.i.d. chains.
        """
        g, gb = self.gamma, self.gamma_bar
        if isinstance(g, GilbertElliott) and not isinstance(gb, GilbertElliott):
            gb = GilbertElliott.iid(gb, name="channel.gamma_bar").with_transitions(g)
        elif isinstance(gb, GilbertElliott) and not isinstance(g, GilbertElliott):
            g = GilbertElliott.iid(g, name="channel.gamma").with_transitions(gb)
        elif not isinstance(g, GilbertElliott):
            g = GilbertElliott.iid(g, name="channel.gamma")
            gb = GilbertElliott.iid(gb, name="channel.gamma_bar")
        return g, gb

    def eaves_chain(self) -> GilbertElliott:
        """The eavesdropper's chain (i.i.d. losses as a chain with equal losses)."""
        ge = self.gamma_e
        return ge if isinstance(ge, GilbertElliott) else GilbertElliott.iid(
            ge, name="channel.gamma_e")

    def require_iid(self, what: str) -> None:
        """Refuse Gilbert-Elliott channels in a computation that has no Markov form.

        Raises
        ------
        SpecError
            Naming the first Markov field and what refused it.
        """
        for key in ("gamma", "gamma_bar", "gamma_e"):
            if isinstance(getattr(self, key), GilbertElliott):
                raise SpecError(f"{what} does not support gilbert-elliott channels yet "
                                f"(channel.{key}); give numbers or intervals")

    @property
    def is_interval(self) -> bool:
        """Whether any of the three probabilities is an interval (also inside a chain)."""
        return any(isinstance(p, Interval) or (isinstance(p, GilbertElliott) and p.is_interval)
                   for p in (self.gamma, self.gamma_bar, self.gamma_e))

    def nominal(self) -> ChannelSpec:
        """The channel with every interval replaced by its midpoint."""
        return ChannelSpec(_mid(self.gamma), _mid(self.gamma_bar), _mid(self.gamma_e),
                           self.gamma_e_passive, self.gamma_e_table)

    def eaves_loss_curve(self) -> EavesLossCurve:
        """``gamma_e(g)``: the eavesdropper's loss against the user's loss rate under attack.

        Linear through ``(gamma, gamma_e_passive)`` and ``(gamma_bar, gamma_e)``
        (the upper end of an interval ``gamma_bar``; midpoints of the others) unless
        ``gamma_e_table`` is given (docs/theory.md §12.2).
        """
        self.require_iid("the eavesdropper's loss against the jamming rate")
        return EavesLossCurve(_mid(self.gamma), _hi(self.gamma_bar), _mid(self.gamma_e),
                              self.gamma_e_passive, self.gamma_e_table)

    def interval(self, name: str) -> Interval:
        """The field ``name`` as an interval (a point ``p`` gives ``[p, p]``)."""
        p = getattr(self, name)
        if isinstance(p, GilbertElliott):
            raise SpecError(f"channel.{name} is a gilbert-elliott chain, not one probability")
        return p if isinstance(p, Interval) else Interval(p, p)

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python form, intervals as ``[lo, hi]``."""
        def conv(p: Any) -> Any:
            if isinstance(p, GilbertElliott):
                return p.to_dict()
            return [p.lo, p.hi] if isinstance(p, Interval) else p
        out = {"gamma": conv(self.gamma), "gamma_bar": conv(self.gamma_bar),
               "gamma_e": conv(self.gamma_e)}
        if self.gamma_e_passive is not None:
            out["gamma_e_passive"] = self.gamma_e_passive
        if self.gamma_e_table is not None:
            out["gamma_e_table"] = [list(r) for r in self.gamma_e_table]
        return out
