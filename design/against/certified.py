"""The certified decoy design: the integer ``K`` on the labelled floor (docs/theory.md §5.4).

With ``K`` exchangeable decoy tracks (``mu = K / (K + 1)``), every
eavesdropper without the key has a steady error of at least the labelled
floor ``L_lab(K, gamma_e) = tr P_OP - tr V / (K + 1)`` (docs/theory.md §5.3,
:mod:`eavesguard.models.eavesdroppers.labelled`).  The design chooses ``K``
under the user budget ``J(K / (K + 1)) <= legit_budget tr P_OP`` to maximise

* ``"difference"``: ``L_lab - J``, the certified gap, or
* ``"ratio"``: ``L_lab / J``,

aggregated over the plants that share ``K`` (``"min"``: the worst plant;
``"sum"``), optionally under a bound on the eavesdropper's share of the
user's gain over open loop, ``(tr P_OP - L_lab) / (tr P_OP - J) <= eaves_share``
for every plant.

Channel intervals are covered at their worst points: the budget at the
upper end of ``gamma_bar`` (``J`` increases with ``a = gamma_bar + (1 -
gamma_bar) mu``, docs/theory.md §2, fact 2), the floor at the worst
``gamma_e`` of the interval, computed by
:func:`~eavesguard.models.eavesdroppers.labelled.worst_labelled_floor` (the
floor need not be monotone in ``gamma_e``).  Gilbert-Elliott channels use
the coupled forms: the user's ``J`` of the Markov jump system
(docs/theory.md §10.2) and the floor with a Markov-modulated receipt.

The search is exact, not a grid: ``J`` increases with ``K``, so the budget
admits ``K = 1 .. K_max``; and ``L_lab <= tr P_OP`` bounds every objective
of a larger ``K`` by ``agg(tr P_OP - J(K))`` (difference) or
``agg(tr P_OP / J(K))`` (ratio), both decreasing in ``K``, so the scan stops
at the first ``K`` whose bound is below the best objective found.  The
tests compare it with a brute force over every admissible ``K``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from eavesguard.models.base.choices import Against, ChannelModel
from eavesguard.models.base.errors import InfeasibleDesignError, SpecError
from eavesguard.models.eavesdroppers.decoys import certificate_steady
from eavesguard.models.eavesdroppers.labelled import worst_labelled_floor
from eavesguard.models.expectations.coupled import markov_legit_error_trace
from eavesguard.models.expectations.steady import SteadyState, legit_error_trace
from eavesguard.models.system.channels import ChannelSpec
from eavesguard.models.system.encoding import decoy_mu
from eavesguard.models.system.gilbert_elliott import GilbertElliott
from eavesguard.models.system.interval import Interval
from eavesguard.models.system.spec import OBJECTIVES_OF

from .results import CERTIFICATE, GUARANTEE, AgainstDesign

__all__ = ["CERTIFIED_OBJECTIVES", "MAX_DECOYS", "CertifiedPlant", "CertifiedSearch",
           "design_certified", "certified_search", "user_error_worst", "floor_worst",
           "certified_objective"]

#: Largest number of decoy tracks tried (the budget and the bound stop the scan long before).
MAX_DECOYS = 10_000
#: The objectives of ``against = "certified"`` (and ``"mmse"``).
CERTIFIED_OBJECTIVES = OBJECTIVES_OF[Against.CERTIFIED]


@dataclass(frozen=True)
class CertifiedPlant:
    """One plant at one decoy count ``K`` of the certified design.

    Attributes
    ----------
    name : str
        The plant's name.
    decoys : int
        ``K``.
    J : float
        The user's steady error ``tr E[P]`` at ``mu = K / (K + 1)``, at the worst
        point of the user's channel (Lemma 2; coupled form for Gilbert-Elliott).
    gamma_bar_at : float or None
        The ``gamma_bar`` where that worst ``J`` sits (``None``: a chain).
    floor : float
        The labelled floor ``L_lab`` at the worst ``gamma_e`` (docs/theory.md §5.3).
    gamma_e_at : float or None
        The ``gamma_e`` where the floor is lowest (``None``: a chain).
    full_information_floor : float
        The weaker floor ``L_K`` of an eavesdropper that sees every track.
    eaves_share : float
        ``(tr P_OP - L_lab) / (tr P_OP - J)``: the share of the user's gain over
        open loop that the best eavesdropper without the key can get, at most.
    objective : float
        ``L_lab - J`` or ``L_lab / J``.
    trace_P_open_loop : float
    """

    name: str
    decoys: int
    J: float
    gamma_bar_at: float | None
    floor: float
    gamma_e_at: float | None
    full_information_floor: float
    eaves_share: float
    objective: float
    trace_P_open_loop: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


@dataclass(frozen=True)
class CertifiedSearch:
    """The result of :func:`certified_search`.

    Attributes
    ----------
    decoys : int
        The chosen ``K``.
    objective : float
        The aggregated objective at ``K``.
    plants : tuple of CertifiedPlant
        Every plant at ``K``, critical (lowest objective) first.
    candidates : tuple of dict
        Every ``K`` evaluated: ``decoys``, ``mu``, ``objective``, ``eaves_share``,
        ``feasible`` and, per plant, ``J`` and ``floor``.
    decoys_max : int
        The largest ``K`` within every plant's budget.
    scanned : int
        How many ``K`` the scan evaluated before the bound stopped it.
    """

    decoys: int
    objective: float
    plants: tuple[CertifiedPlant, ...]
    candidates: tuple[dict, ...]
    decoys_max: int
    scanned: int


def certified_objective(name: str, floor: np.ndarray | float, J: np.ndarray | float) -> Any:
    """``L_lab - J`` (``"difference"``) or ``L_lab / J`` (``"ratio"``)."""
    return floor - J if name == "difference" else floor / J


def _aggregate(values: np.ndarray, how: str) -> float:
    return float(np.sum(values) if how == "sum" else np.min(values))


def _require_point_chain(chain: Any, field_name: str) -> None:
    if isinstance(chain, GilbertElliott) and chain.is_interval:
        raise SpecError(f"against = 'certified' does not support interval probabilities inside "
                        f"a gilbert-elliott channel yet (channel.{field_name} = {chain}); give "
                        "point probabilities, or an i.i.d. interval")


def user_error_worst(ss: SteadyState, gamma_bar: Any, mu: np.ndarray
                     ) -> tuple[np.ndarray, float | None]:
    """The user's ``J(mu)`` at the worst point of its channel under attack, for many ``mu``.

    Parameters
    ----------
    ss : SteadyState
        The plant's steady state.
    gamma_bar : float, Interval or GilbertElliott
        The user's loss probability under attack, its interval, or its point chain
        under attack (:meth:`ChannelSpec.user_chains`).
    mu : (k,) ndarray
        Shares of non-real packets.

    Returns
    -------
    J : (k,) ndarray
    gamma_bar_at : float or None
        The worst ``gamma_bar``: the upper end of an interval (``J`` increases
        with ``gamma_bar``, docs/theory.md §2, fact 2); ``None`` for a chain.
    """
    if isinstance(gamma_bar, GilbertElliott):
        _require_point_chain(gamma_bar, "gamma_bar")
        return np.asarray(markov_legit_error_trace(ss, gamma_bar, mu), dtype=float), None
    at = gamma_bar.hi if isinstance(gamma_bar, Interval) else float(gamma_bar)
    return np.asarray(legit_error_trace(ss, at, mu), dtype=float), at


def floor_worst(ss: SteadyState, decoys: int, gamma_e: Any) -> tuple[float, float | None]:
    """The labelled floor at the worst eavesdropper channel (docs/theory.md §5.3).

    Parameters
    ----------
    ss : SteadyState
    decoys : int
        ``K >= 1``.
    gamma_e : float, Interval or GilbertElliott
        The eavesdropper's loss probability, its interval, or a chain (point
        or interval probabilities): the minimum over an interval or a box is
        computed by :func:`~eavesguard.models.eavesdroppers.labelled.worst_labelled_floor`.

    Returns
    -------
    floor : float
    gamma_e_at : float or None
        Where the floor is lowest (``None`` for a chain).
    """
    value, at = worst_labelled_floor(ss, decoys, gamma_e)
    return float(value), None if isinstance(at, GilbertElliott) else float(at)


def _bound(objective: str, trs: np.ndarray, J: np.ndarray, how: str) -> float:
    """An upper bound on the objective at ``K`` and every larger ``K`` (``L_lab <= tr P_OP``)."""
    return _aggregate(certified_objective(objective, trs, J), how)


def certified_search(states: Sequence[SteadyState], *, gamma_bar: Any, gamma_e: Any,
                     legit_budget: float, objective: str = "difference", aggregate: str = "min",
                     eaves_share: float | None = None, names: Sequence[str] | None = None,
                     exhaustive: bool = False) -> CertifiedSearch:
    """The decoy count ``K`` of the certified design (module docstring).

    Parameters
    ----------
    states : sequence of SteadyState
        The plants sharing ``K``, each with its own filter.
    gamma_bar, gamma_e : float, Interval or GilbertElliott
        The user's channel under attack and the eavesdropper's: numbers,
        intervals or point chains.
    legit_budget : float
        ``J <= legit_budget tr P_OP`` for every plant, at the worst ``gamma_bar``.
    objective : {"difference", "ratio"}
    aggregate : {"min", "sum"}
    eaves_share : float, optional
        In ``(0, 1]``: ``(tr P_OP - L_lab) / (tr P_OP - J) <= eaves_share`` for every plant.
    names : sequence of str, optional
        Plant names (default ``plant0``, ...).
    exhaustive : bool
        Evaluate every admissible ``K`` instead of stopping at the bound (the brute force).

    Returns
    -------
    CertifiedSearch

    Raises
    ------
    SpecError
        An unknown objective, or ``eaves_share`` outside ``(0, 1]``.
    InfeasibleDesignError
        One decoy already exceeds a budget, or no ``K`` meets the share bound.
    """
    if objective not in CERTIFIED_OBJECTIVES:
        valid = ", ".join(repr(o.value) for o in CERTIFIED_OBJECTIVES)
        raise SpecError(f"design.objective must be one of {valid} with against = 'certified' "
                        f"or 'mmse' ('relative' is for against = 'naive'); got {objective!r}")
    if eaves_share is not None and not 0.0 < eaves_share <= 1.0:
        raise SpecError(f"design.eaves_share must be in (0, 1]; got {eaves_share}")
    names = tuple(names) if names is not None else tuple(f"plant{i}" for i in range(len(states)))
    trs = np.array([ss.trace_P_open_loop for ss in states])
    size = min(64, MAX_DECOYS)
    while True:  # J at K = 1 .. size, the block grown until the budget stops it
        K = np.arange(1, size + 1)
        mu = K / (K + 1.0)  # mu = K / (K + 1), docs/theory.md §5
        worst = [user_error_worst(ss, gamma_bar, mu) for ss in states]
        J = np.array([w[0] for w in worst])  # (plants, K)
        within = np.all(J <= legit_budget * trs[:, None], axis=0)
        if not within.all() or size == MAX_DECOYS:
            break
        size = min(8 * size, MAX_DECOYS)
    k_max = int(K.size if within.all() else np.argmin(within))  # J increases with K
    if k_max == 0:
        i = int(np.argmax(J[:, 0] / trs))
        raise InfeasibleDesignError(
            f"no decoy encoding meets the user budget: one decoy (mu = 0.5) gives J = "
            f"{J[i, 0] / trs[i]:.4g} tr P_OP > legit_budget = {legit_budget:g} (plant "
            f"'{names[i]}', at the worst gamma_bar); raise design.legit_budget")
    best: tuple[float, int, tuple[CertifiedPlant, ...]] | None = None
    cands: list[dict] = []
    for j in range(k_max):
        if (not exhaustive and best is not None
                and _bound(objective, trs, J[:, j], aggregate) < best[0]):
            break
        k = int(K[j])
        plants = tuple(_plant(ss, name, k, float(J[i, j]), worst[i][1], gamma_e, objective)
                       for i, (ss, name) in enumerate(zip(states, names, strict=True)))
        value = _aggregate(np.array([p.objective for p in plants]), aggregate)
        share = max(p.eaves_share for p in plants)
        ok = eaves_share is None or share <= eaves_share
        cands.append({"decoys": k, "mu": decoy_mu(k), "objective": value, "eaves_share": share,
                      "feasible": bool(ok),
                      "plants": [{"name": p.name, "J": p.J, "floor": p.floor} for p in plants]})
        if ok and (best is None or value > best[0]):
            best = (value, k, plants)
    if best is None:
        low = min(c["eaves_share"] for c in cands)
        raise InfeasibleDesignError(
            f"no decoy count within the user budget (K <= {k_max}) meets design.eaves_share = "
            f"{eaves_share:g}: the smallest certified share of the user's gain is {low:.4g}; "
            "raise design.eaves_share or design.legit_budget")
    value, k, plants = best
    return CertifiedSearch(decoys=k, objective=value,
                           plants=tuple(sorted(plants, key=lambda p: p.objective)),
                           candidates=tuple(cands), decoys_max=k_max, scanned=len(cands))


def _plant(ss: SteadyState, name: str, k: int, J: float, gamma_bar_at: float | None,
           gamma_e: Any, objective: str) -> CertifiedPlant:
    floor, at = floor_worst(ss, k, gamma_e)
    tr = ss.trace_P_open_loop
    return CertifiedPlant(
        name=name, decoys=k, J=J, gamma_bar_at=gamma_bar_at, floor=floor, gamma_e_at=at,
        full_information_floor=certificate_steady(ss, k),
        eaves_share=(tr - floor) / (tr - J),  # the eavesdropper's share of the user's gain
        objective=float(certified_objective(objective, floor, J)), trace_P_open_loop=tr)


def design_certified(states: SteadyState | Sequence[SteadyState], channel: ChannelSpec, *,
                     legit_budget: float, objective: str = "difference",
                     aggregate: str = "min", eaves_share: float | None = None,
                     names: Sequence[str] | None = None) -> AgainstDesign:
    """The certified decoy design on the labelled floor (module docstring).

    Parameters
    ----------
    states : SteadyState or sequence of SteadyState
        The plant(s) sharing ``K``.
    channel : ChannelSpec
        Point, interval or Gilbert-Elliott (point chains) channels.
    legit_budget : float
        User budget ``J <= legit_budget tr P_OP`` at the worst ``gamma_bar``.
    objective : {"difference", "ratio"}
        ``L_lab - J`` or ``L_lab / J``.
    aggregate : {"min", "sum"}
        Over plants.
    eaves_share : float, optional
        Bound ``(tr P_OP - L_lab) / (tr P_OP - J) <= eaves_share``, in ``(0, 1]``.
    names : sequence of str, optional
        Plant names (default: each plant's own).

    Returns
    -------
    AgainstDesign
        ``certificate = "labelled"``; ``certified_eaves_error`` is the floor of the
        critical plant at its worst ``gamma_e``.

    Examples
    --------
    >>> import eavesguard as eg
    >>> from eavesguard.models.expectations.steady import steady_state
    >>> spec = eg.Spec.from_toml(None)
    >>> d = design_certified(steady_state(spec.plant), spec.channel, legit_budget=0.9)
    >>> d.decoys, round(d.certified_eaves_error / d.trace_P_open_loop, 3)
    (2, 0.904)
    """
    states = (states,) if isinstance(states, SteadyState) else tuple(states)
    names = tuple(names) if names is not None else tuple(ss.plant.name for ss in states)
    found = certified_search(states, gamma_bar=_user_channel(channel), gamma_e=channel.gamma_e,
                             legit_budget=legit_budget, objective=objective,
                             aggregate=aggregate, eaves_share=eaves_share, names=names)
    crit = found.plants[0]
    return AgainstDesign(
        against="certified", guarantee=GUARANTEE["certified"], certificate=CERTIFICATE,
        encoding=f"decoy:{found.decoys}", decoys=found.decoys, mu=decoy_mu(found.decoys),
        J=crit.J, certified_eaves_error=crit.floor,
        full_information_floor=crit.full_information_floor,
        eaves_share_bound=max(p.eaves_share for p in found.plants), eaves_share=eaves_share,
        eaves_error=None, eaves_error_ci=None, objective=found.objective,
        objective_name=objective, aggregate=aggregate,
        trace_P_open_loop=crit.trace_P_open_loop, legit_budget=legit_budget,
        eaves_epsilon=None, gamma_bar_at=crit.gamma_bar_at, gamma_e_at=crit.gamma_e_at,
        plants=tuple(p.to_dict() for p in found.plants), candidates=found.candidates,
        notes=_notes(channel, found))


#: The user's channel under attack, per channel model: a number or an interval, or its chain.
USER_CHANNEL_UNDER_ATTACK: dict[ChannelModel, Callable[[ChannelSpec], Any]] = {
    ChannelModel.IID: lambda channel: channel.gamma_bar,
    ChannelModel.GILBERT_ELLIOTT: lambda channel: channel.user_chains()[1],
}


def _user_channel(channel: ChannelSpec) -> Any:
    """The user's channel under attack (:data:`USER_CHANNEL_UNDER_ATTACK`)."""
    return USER_CHANNEL_UNDER_ATTACK[channel.model](channel)


def _notes(channel: ChannelSpec, found: CertifiedSearch) -> tuple[str, ...]:
    if found.scanned < found.decoys_max:
        notes = [f"{found.scanned} decoy counts evaluated of the {found.decoys_max} within the "
                 "budget; the rest are bounded below the optimum (L_lab <= tr P_OP)"]
    else:
        notes = [f"every decoy count within the budget evaluated (K <= {found.decoys_max})"]
    if channel.is_interval:
        notes.append("channel intervals: J at the worst (largest) gamma_bar, the floor at the "
                     "worst gamma_e of its interval, computed")
    return tuple(notes)
