"""One-call steady-state analysis of a spec: what ``eavesguard analyse`` shows."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from scipy.optimize import brentq

from .channels import ChannelSpec
from .choices import ChannelModel
from .errors import SpecError
from .expectations import (
    SteadyState,
    eaves_error_trace,
    legit_error_trace,
    legit_loss_probability,
    mu_open_loop,
    steady_state,
)
from .markov_expectations import (
    markov_eaves_covariances,
    markov_legit_covariances,
    markov_mu_open_loop,
)
from .plant import PlantSpec

__all__ = ["MuInterval", "Analysis", "admissible_interval", "analyse"]


@dataclass(frozen=True)
class MuInterval:
    """Interval of ``mu`` meeting the user budget and the confidentiality condition.

    Attributes
    ----------
    lo, hi : float
        Ends.  ``lo`` is where ``J_e = (1 + eaves_margin) tr P_OP``
        (``mu_OP`` for a zero margin, Theorem 1); ``hi`` is where
        ``J = legit_budget tr P_OP``, or 1 (excluded) for a budget of 1
        (Lemma 4).
    empty : bool
        ``lo >= hi``: no ``mu`` meets both.
    """

    lo: float
    hi: float
    empty: bool

    def __str__(self) -> str:
        return "empty" if self.empty else f"({self.lo:.6g}, {self.hi:.6g})"


def admissible_interval(ss: SteadyState, gamma_bar: float, gamma_e: float, *,
                        legit_budget: float = 1.0, eaves_margin: float = 0.0) -> MuInterval:
    """The ``mu`` with ``J(mu) <= legit_budget tr P_OP`` and ``J_e(mu) >= (1 + margin) tr P_OP``.

    ``J_e`` is affine and increasing in ``mu`` and ``J`` is increasing
    (docs/theory.md §2, facts 1-2), so both sets are intervals.  With
    ``legit_budget = 1`` and ``eaves_margin = 0`` this is Theorem 1's
    ``mu_OP < mu < 1``.

    Parameters
    ----------
    ss : SteadyState
        Plant matrices and noise covariance (:func:`steady_state`).
    gamma_bar : float or ndarray
        User's dropout probability under attack, in ``[0, 1]``.
    gamma_e : float or ndarray
        Eavesdropper's dropout probability, in ``[0, 1]``.
    legit_budget : float, optional
        User budget as a fraction of ``tr P_OP`` (1: the paper's ``J < tr P_OP``).
    eaves_margin : float, optional
        Required ``J_e / tr P_OP - 1`` (0: ``mu >= mu_OP``).

    Returns
    -------
    MuInterval
        The interval, with ``empty`` set when no ``mu`` meets both.
    """
    tr_op = ss.trace_P_open_loop
    j0 = eaves_error_trace(ss, gamma_e, 0.0)
    j1 = eaves_error_trace(ss, gamma_e, 1.0)
    lo = (((1.0 + eaves_margin) * tr_op) - j0) / (j1 - j0)  # affine J_e
    target = legit_budget * tr_op
    if legit_budget >= 1.0:
        hi = 1.0  # Lemma 4: J(mu) < tr P_OP for every mu < 1
    elif legit_error_trace(ss, gamma_bar, 0.0) > target:
        hi = -np.inf
    else:
        hi = brentq(lambda m: legit_error_trace(ss, gamma_bar, m) - target, 0.0, 1.0,
                    xtol=1e-14, rtol=1e-14)
    lo_c = max(lo, 0.0)
    return MuInterval(lo=float(lo_c), hi=float(hi), empty=bool(not lo_c < hi))


@dataclass(frozen=True)
class Analysis:
    """Steady-state quantities of one plant, channel and ``mu``.

    Attributes
    ----------
    trace_P_bar, trace_P_open_loop, trace_P_noise : float
        ``tr P_bar`` (eq:pbar), ``tr P_OP`` (eq:openloop), ``tr P_n``
        (eq:covuppereavesdropper).
    spectral_radius : float
        ``rho(A)``.
    gamma, gamma_bar, gamma_e : float
        The (nominal) channel used.
    mu : float
        Noise probability analysed.
    J, J_e : float
        ``tr E[P]`` and ``tr E[P^e]`` at ``mu``.
    mu_open_loop : float
        ``mu_OP`` of Theorem 1.
    admissible_lo, admissible_hi : float
        Theorem 1's interval ``(mu_OP, 1)``.
    noise : str
        Noise choice.
    nominal_note : str or None
        Set when the spec had interval channels and the midpoint was analysed.
    channel_model : {"iid", "gilbert-elliott"}
        Channel model; for Gilbert-Elliott channels ``gamma, gamma_bar,
        gamma_e`` are the stationary loss probabilities and ``J, J_e`` come
        from the coupled Lyapunov equations (docs/theory.md §10).
    boundedness_margin : float
        ``1 - rho`` of the (coupled) Lyapunov operators, the smaller of the
        user's and the eavesdropper's: the expectations are finite iff it is
        positive (``rho = a rho(A)^2`` and ``gamma_e rho(A)^2`` for i.i.d.).
    """

    plant: str
    spectral_radius: float
    trace_P_bar: float
    trace_P_open_loop: float
    trace_P_noise: float
    gamma: float
    gamma_bar: float
    gamma_e: float
    mu: float
    J: float
    J_e: float
    mu_open_loop: float
    admissible_lo: float
    admissible_hi: float
    noise: str
    nominal_note: str | None = None
    channel_model: str = ChannelModel.IID
    boundedness_margin: float = float("nan")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return asdict(self)


def analyse(plant: PlantSpec, channel: ChannelSpec, *, mu: float, noise: object = "paper",
            ss: SteadyState | None = None) -> Analysis:
    """Steady-state analysis at ``mu`` (Lemmas 2-3, Theorem 1).

    Interval channels are analysed at their midpoints and the result says so
    in ``nominal_note``.

    Parameters
    ----------
    plant : PlantSpec
        The plant.
    channel : ChannelSpec
        Channel qualities (intervals: their midpoints are used).
    mu : float
        Probability of sending noise, in ``[0, 1)``.
    noise : {"paper", "matched"}, float or (n, n) array_like, optional
        Noise choice.
    ss : SteadyState, optional
        Precomputed steady state of ``plant`` with ``noise``.

    Returns
    -------
    Analysis
    """
    if mu is None:
        raise SpecError("no mu to analyse: set encoding.mu in the spec or pass --mu")
    note = None
    if channel.is_interval:
        note = ("channel has intervals " + ", ".join(f"{k} = {v}" for k, v in
                                                      channel.to_dict().items()
                                                      if isinstance(v, list))
                + "; analysed at the nominal midpoint")
        channel = channel.nominal()
    ss = ss if ss is not None else steady_state(plant, noise)
    if channel.is_markov:
        return _analyse_markov(plant, channel, float(mu), ss, note)
    mu_op = mu_open_loop(ss, channel.gamma_e)
    a = float(legit_loss_probability(channel.gamma_bar, mu))
    margin = 1.0 - max(a, channel.gamma_e) * plant.spectral_radius ** 2
    return Analysis(plant=plant.name, spectral_radius=plant.spectral_radius,
                    trace_P_bar=ss.trace_P_bar, trace_P_open_loop=ss.trace_P_open_loop,
                    trace_P_noise=ss.trace_P_noise, gamma=channel.gamma,
                    gamma_bar=channel.gamma_bar, gamma_e=channel.gamma_e, mu=float(mu),
                    J=float(legit_error_trace(ss, channel.gamma_bar, mu)),
                    J_e=float(eaves_error_trace(ss, channel.gamma_e, mu)),
                    mu_open_loop=float(mu_op), admissible_lo=float(mu_op), admissible_hi=1.0,
                    noise=ss.noise, nominal_note=note, boundedness_margin=margin)


def _analyse_markov(plant: PlantSpec, channel: ChannelSpec, mu: float, ss: SteadyState,
                    note: str | None) -> Analysis:
    """:func:`analyse` for Gilbert-Elliott channels: coupled Lyapunov equations (§10)."""
    before, after = channel.user_chains()
    eaves = channel.eaves_chain()
    user = markov_legit_covariances(ss, after, mu)
    eav = markov_eaves_covariances(ss, eaves, mu)
    mu_op = markov_mu_open_loop(ss, eaves)
    return Analysis(plant=plant.name, spectral_radius=plant.spectral_radius,
                    trace_P_bar=ss.trace_P_bar, trace_P_open_loop=ss.trace_P_open_loop,
                    trace_P_noise=ss.trace_P_noise, gamma=before.mean_loss,
                    gamma_bar=after.mean_loss, gamma_e=eaves.mean_loss, mu=mu, J=user.trace,
                    J_e=eav.trace, mu_open_loop=mu_op, admissible_lo=mu_op, admissible_hi=1.0,
                    noise=ss.noise, nominal_note=note, channel_model=ChannelModel.GILBERT_ELLIOTT,
                    boundedness_margin=min(user.margin, eav.margin))
