"""One-call steady-state analysis of a spec: what ``eavesguard analyse`` shows."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from eavesguard.models.base.choices import ChannelModel
from eavesguard.models.base.errors import SpecError
from eavesguard.models.base.tolerances import MU_MAX
from eavesguard.models.expectations.coupled import (
    markov_eaves_covariances,
    markov_legit_covariances,
    markov_mu_open_loop,
)
from eavesguard.models.expectations.steady import (
    SteadyState,
    eaves_error_trace,
    legit_error_trace,
    legit_loss_probability,
    mu_open_loop,
    steady_state,
)
from eavesguard.models.expectations.unstable import UnstableAnalysis, analyse_unstable
from eavesguard.models.linalg.lyapunov import lyapunov_solution
from eavesguard.models.system.channels import ChannelSpec
from eavesguard.models.system.plant import PlantSpec

__all__ = ["MuInterval", "Analysis", "StateVariances", "admissible_interval", "budget_mu",
           "analyse"]


@dataclass(frozen=True)
class MuInterval:
    """Interval of ``mu`` meeting the user budget and the confidentiality condition.

    Attributes
    ----------
    lo, hi : float or ndarray
        Ends.  ``lo`` is where ``J_e = (1 + eaves_margin) tr P_OP``
        (``mu_OP`` for a zero margin, Theorem 1), at least 0; ``hi`` is the
        largest ``mu <= MU_MAX = 1 - 1e-9`` with ``J <= legit_budget tr P_OP``
        (``MU_MAX`` for a budget of 1, Lemma 4: the strict ``mu < 1``), ``-inf``
        when even ``mu = 0`` exceeds the budget.
    empty : bool or ndarray
        ``lo > hi``: no ``mu`` meets both.
    """

    lo: Any
    hi: Any
    empty: Any

    def __str__(self) -> str:
        if np.ndim(self.lo):
            return f"intervals of mu over {np.shape(self.lo)} channels"
        return "empty" if self.empty else f"[{self.lo:.6g}, {self.hi:.6g}]"


def budget_mu(ss: SteadyState, gamma_bar: ArrayLike, target: ArrayLike) -> np.ndarray:
    """Largest ``mu`` in ``[0, MU_MAX]`` with ``J(mu) <= target``, batched over channels.

    ``J`` increases with ``mu`` (docs/theory.md §2, fact 2), so bisection, to
    rounding.  ``-inf`` where ``J(0) > target``; ``MU_MAX`` where
    ``J(MU_MAX) <= target`` (Lemma 4: a budget of ``tr P_OP`` always holds).
    """
    gb = np.asarray(gamma_bar, dtype=float)
    target = np.broadcast_to(np.asarray(target, dtype=float), gb.shape)
    J0 = np.asarray(legit_error_trace(ss, gb, np.zeros_like(gb)))
    J1 = np.asarray(legit_error_trace(ss, gb, np.full_like(gb, MU_MAX)))
    a, b = np.zeros_like(gb), np.full_like(gb, MU_MAX)
    todo = (J0 <= target) & (J1 > target)
    for _ in range(60):  # 2^-60 < 1e-18: to rounding
        if not np.any(todo):
            break
        mid = 0.5 * (a + b)
        ok = np.asarray(legit_error_trace(ss, gb, mid)) <= target
        a = np.where(todo & ok, mid, a)
        b = np.where(todo & ~ok, mid, b)
    out = np.where(J1 <= target, MU_MAX, a)
    return np.where(J0 > target, -np.inf, out)


def admissible_interval(ss: SteadyState, gamma_bar: ArrayLike, gamma_e: ArrayLike, *,
                        legit_budget: float = 1.0, eaves_margin: float = 0.0) -> MuInterval:
    """The ``mu`` with ``J(mu) <= legit_budget tr P_OP`` and ``J_e(mu) >= (1 + margin) tr P_OP``.

    The one place the feasible interval of ``mu`` is computed: the report, the
    design of ``mu`` (point channels) and the grid design of the studies call
    it.  ``J_e`` is affine and increasing in ``mu`` and ``J`` is increasing
    (docs/theory.md §2, facts 1-2), so both sets are intervals: the lower end
    solves the affine equation, the upper end comes from :func:`budget_mu`.
    With ``legit_budget = 1`` and ``eaves_margin = 0`` this is Theorem 1's
    ``mu_OP < mu < 1``.

    Parameters
    ----------
    ss : SteadyState
        Plant matrices and noise covariance (:func:`steady_state`).
    gamma_bar : float or ndarray
        User's dropout probability under attack, in ``[0, 1]``.
    gamma_e : float or ndarray
        Eavesdropper's dropout probability, in ``[0, 1]``; broadcast against ``gamma_bar``.
    legit_budget : float, optional
        User budget as a fraction of ``tr P_OP`` (1: the paper's ``J < tr P_OP``).
    eaves_margin : float, optional
        Required ``J_e / tr P_OP - 1`` (0: ``mu >= mu_OP``).

    Returns
    -------
    MuInterval
        Floats for scalar channels, else arrays of the broadcast shape.
    """
    gb, ge = np.broadcast_arrays(np.asarray(gamma_bar, dtype=float),
                                 np.asarray(gamma_e, dtype=float))
    tr_op = ss.trace_P_open_loop
    target_e = (1.0 + eaves_margin) * tr_op
    j0 = np.asarray(eaves_error_trace(ss, ge, 0.0))
    slope = np.asarray(eaves_error_trace(ss, ge, 1.0)) - j0  # J_e affine in mu
    with np.errstate(divide="ignore", invalid="ignore"):
        lo = np.where(j0 >= target_e, 0.0,
                      np.where(slope > 0, (target_e - j0) / slope, np.inf))
    hi = budget_mu(ss, gb, legit_budget * tr_op)
    empty = ~(lo <= hi)
    if lo.ndim == 0:
        return MuInterval(lo=float(lo), hi=float(hi), empty=bool(empty))
    return MuInterval(lo=lo, hi=hi, empty=empty)


@dataclass(frozen=True)
class StateVariances:
    """Steady-state error variances of one state: the diagonal entries behind the traces.

    Attributes
    ----------
    state : str
        The state's name (``[plant] states``, else ``x1 .. xn``).
    P_bar, P_open_loop : float
        Its variance in the sensor's ``P_bar`` and in ``P_OP``.
    user, naive_eavesdropper : float
        Its variance in ``lim E[P]`` (Lemma 2) and ``lim E[P^e]`` (Lemma 3) at ``mu``:
        ``J`` and ``J_e`` are the sums of these over the states.
    """

    state: str
    P_bar: float
    P_open_loop: float
    user: float
    naive_eavesdropper: float


def _scaled_solution(T: np.ndarray, U: np.ndarray, name: str) -> np.ndarray:
    """``L(T, U)`` solved for ``U`` of unit size and scaled back (linear in ``U``), so a huge
    but finite noise (``encoding.noise = 1e300``) gives finite variances, as it gives a
    finite ``J_e``; an overflow of the result itself becomes ``inf`` (``null`` in JSON)."""
    s = float(np.max(np.abs(U)))
    if s == 0 or not np.isfinite(s):
        return np.full(U.shape, np.inf if not np.isfinite(s) else 0.0)
    with np.errstate(over="ignore"):
        return s * lyapunov_solution(T, U / s, name=name)


def _iid_covariances(ss: SteadyState, channel: ChannelSpec,
                     mu: float) -> tuple[np.ndarray, np.ndarray]:
    """``lim E[P]`` (Lemma 2) and ``lim E[P^e]`` (Lemma 3) as matrices, for the per-state
    variances: the fixed points of ``expected_legit_covariance`` and
    ``expected_eaves_covariance``, solved at unit scale."""
    A, Q = ss.plant.A, ss.plant.Q
    a = float(legit_loss_probability(channel.gamma_bar, mu))
    ge = float(channel.gamma_e)
    X = _scaled_solution(np.sqrt(a) * A, a * Q + (1.0 - a) * ss.P_bar, "sqrt(a) A")
    with np.errstate(over="ignore"):
        received = (1.0 - mu) * ss.P_bar + mu * ss.P_noise  # estimate or noise accepted
        U = ge * Q + (1.0 - ge) * received
    Y = _scaled_solution(np.sqrt(ge) * A, U, "sqrt(gamma_e) A")
    return X, Y


def _weight_text(plant: PlantSpec) -> str | None:
    """``W`` in words: ``None``, the states a 0/1 diagonal keeps, or ``"matrix"``."""
    W = plant.W
    if W is None:
        return None
    d = np.diag(W)
    if np.array_equal(W, np.diag(d)) and set(d.tolist()) <= {0.0, 1.0}:
        return ", ".join(n for n, w in zip(plant.state_names, d, strict=True) if w == 1.0)
    return "matrix"


def _state_variances(plant: PlantSpec, ss: SteadyState, X: np.ndarray,
                     Y: np.ndarray) -> tuple[StateVariances, ...]:
    return tuple(StateVariances(state=name, P_bar=float(ss.P_bar[i, i]),
                                P_open_loop=float(ss.P_open_loop[i, i]), user=float(X[i, i]),
                                naive_eavesdropper=float(Y[i, i]))
                 for i, name in enumerate(plant.state_names))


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
    dt : float or None
        The plant's sampling period in seconds (``None``: not given).
    states : tuple of StateVariances
        Per-state error variances (the diagonals whose sums are the traces above).
    weight : str or None
        The plant's weight ``W`` when it has one (the states kept, or ``"matrix"``):
        then every trace above is ``tr(W P)`` (docs/theory.md §11.3).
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
    dt: float | None = None
    states: tuple[StateVariances, ...] = ()
    weight: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return asdict(self)


def analyse(plant: PlantSpec, channel: ChannelSpec, *, mu: float, noise: object = "paper",
            ss: SteadyState | None = None, horizon: int | None = None,
            decoys: int | None = None,
            legit_max: float | None = None) -> Analysis | UnstableAnalysis:
    """Steady-state analysis at ``mu`` (Lemmas 2-3, Theorem 1).

    Interval channels are analysed at their midpoints and the result says so
    in ``nominal_note``.  An unstable plant (``rho(A) >= 1``) has no
    ``P_OP``: its analysis is :func:`~eavesguard.models.expectations.unstable.analyse_unstable`
    (errors up to the ``horizon``, docs/theory.md §13).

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
    horizon, decoys, legit_max : optional
        ``[design] horizon``, ``[encoding] decoys``, ``[design] legit_max``; the
        horizon is needed (and used) for an unstable plant only.

    Returns
    -------
    Analysis or UnstableAnalysis
        The latter for an unstable plant.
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
    if not plant.stable:  # docs/theory.md §13: no P_OP; errors judged at the horizon
        return analyse_unstable(plant, channel, mu=mu, horizon=horizon, noise=noise,
                                decoys=decoys, legit_max=legit_max, ss=ss, note=note)
    return ANALYSES[channel.model](plant, channel, float(mu), ss, note)


def _analyse_iid(plant: PlantSpec, channel: ChannelSpec, mu: float, ss: SteadyState,
                 note: str | None) -> Analysis:
    """:func:`analyse` for i.i.d. losses: Lemmas 2-3 and Theorem 1."""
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
                    noise=ss.noise, nominal_note=note, boundedness_margin=margin,
                    dt=plant.dt,
                    states=_state_variances(plant, ss, *_iid_covariances(ss, channel, float(mu))),
                    weight=_weight_text(plant))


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
                    boundedness_margin=min(user.margin, eav.margin), dt=plant.dt,
                    states=_state_variances(plant, ss, user.total, eav.total))


#: The analysis of each channel model (docs/architecture.md: a new channel model registers
#: its own here).
ANALYSES: dict[ChannelModel, Callable[..., Analysis]] = {
    ChannelModel.IID: _analyse_iid,
    ChannelModel.GILBERT_ELLIOTT: _analyse_markov,
}
