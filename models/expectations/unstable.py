"""Expected errors for an unstable plant (``rho(A) >= 1``), docs/theory.md §13.

``P_OP`` does not exist, so every "ratio to ``tr P_OP``" is undefined: the
user's error is judged against an absolute budget ``legit_max`` and an
eavesdropper's error as a function of ``s``, the steps since the switch
(``s = k - tau + 1``), up to a horizon ``T``.

Convention (the one of the labelled floor, docs/theory.md §5.3): the branch
point ``x_s(tau - 1)`` is public, so without loss of generality it is ``0``
and the state one step before the switch has covariance ``P_bar``; then
``E|x_k|^2 = tr Pi_s`` with

    Pi_0 = P_bar,  Pi_s = A Pi_(s-1) A' + Q.

* User (Lemma 2, the same fixed point): ``X = a (A X A' + Q) + (1 - a) P_bar``,
  ``a = gamma_bar + (1 - gamma_bar) mu``, finite iff ``a rho(A)^2 < 1``, i.e.
  ``mu < mu_max = (rho(A)^-2 - gamma_bar) / (1 - gamma_bar)``.
* Naive eavesdropper (eq:esteavesdropper, it trusts every packet): after a
  real packet and ``j`` losses its error is ``tr Pi_j``; after a noise packet
  and ``j`` losses ``E|x_k|^2 + tr A^j Sigma_n A'^j``; before any packet
  ``tr Pi_s``.  So

      E_naive(s) = gamma_e^s tr Pi_s + sum_(j<s) (1 - gamma_e) gamma_e^j
                   [(1 - mu) tr Pi_j + mu (tr Pi_s + tr A^j Sigma_n A'^j)],

  which grows like ``rho(A)^(2s)`` for every ``mu > 0``.
* Oracle (told ``u_k``): ``Y_0 = P_bar``, ``Y_s = q (A Y_(s-1) A' + Q) +
  (1 - q) P_bar``, ``q = 1 - (1 - mu)(1 - gamma_e)``; bounded iff
  ``q rho(A)^2 < 1``.  A floor for every eavesdropper against i.i.d. noise.
* Decoys: the labelled floor ``L_lab(s)``
  (:func:`~eavesguard.models.eavesdroppers.labelled.labelled_floor_series`),
  at least ``K/(K+1) tr Pi_s``: every eavesdropper without the key diverges.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from eavesguard.models.base.errors import SpecError, UnstableSystemError
from eavesguard.models.base.validation import as_positive_int
from eavesguard.models.expectations.steady import (
    SteadyState,
    legit_error_trace,
    legit_loss_probability,
    steady_state,
)
from eavesguard.models.linalg.lyapunov import lyapunov_solution
from eavesguard.models.system.channels import ChannelSpec
from eavesguard.models.system.plant import PlantSpec

__all__ = ["UnstableAnalysis", "ERROR_SCALE_MAX", "HORIZON_MAX", "analyse_unstable",
           "check_horizon", "check_legit_max", "horizon_limit", "mu_max", "naive_error_series",
           "oracle_error_series", "prediction_traces"]

#: Largest expected squared error an unstable-plant computation may reach: far below the
#: float64 maximum (1.8e308), so that squares of Gaussian tails, sums over paths and the
#: decoys' differences stay finite (docs/theory.md §13).
ERROR_SCALE_MAX = 1e280
#: Largest horizon accepted at all (a plant with ``rho(A) = 1`` grows only polynomially).
HORIZON_MAX = 10_000_000


def _compose(first: tuple[np.ndarray, np.ndarray],
             second: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """``(A^(a+b), G_(a+b))``: ``(A^a, G_a)``, ``(A^b, G_b)``; ``G_s = sum_(i<s) A^i Q A'^i``."""
    Pa, Ga = first
    Pb, Gb = second
    return Pb @ Pa, Gb + Pb @ Ga @ Pb.T  # G_(a+b) = G_b + A^b G_a A'^b


def _prediction_trace(ss: SteadyState, s: int) -> float:
    """``tr Pi_s = tr(A^s P_bar A'^s + G_s)`` in ``O(log s)`` products (inf past float64)."""
    A, Q = ss.plant.A, ss.plant.Q
    acc = (np.eye(A.shape[0]), np.zeros_like(Q))
    base = (np.array(A, dtype=float), np.array(Q, dtype=float))
    with np.errstate(over="ignore", invalid="ignore"):
        while s:
            if s & 1:
                acc = _compose(acc, base)
            s >>= 1
            if s:
                base = _compose(base, base)
        P, G = acc
        t = float(np.trace(P @ ss.P_bar @ P.T + G))
    return t if math.isfinite(t) else math.inf


def horizon_limit(ss: SteadyState) -> int:
    """The largest horizon ``T`` whose errors stay in float64: ``tr Pi_T <= ERROR_SCALE_MAX``.

    ``tr Pi_s`` increases with ``s`` (``Pi_s - Pi_(s-1) = A^(s-1)(M - P_bar)A'^(s-1)``,
    ``M >= P_bar``) and grows like ``rho(A)^(2s)``, so bisection; at most
    :data:`HORIZON_MAX`.

    Parameters
    ----------
    ss : SteadyState
        The plant's steady state (the filter's ``P_bar``).

    Returns
    -------
    int
        ``0`` if even ``tr Pi_1`` is too large.
    """
    if _prediction_trace(ss, HORIZON_MAX) <= ERROR_SCALE_MAX:
        return HORIZON_MAX
    lo, hi = 0, 1  # tr Pi_lo fits, tr Pi_hi does not
    while _prediction_trace(ss, hi) <= ERROR_SCALE_MAX:
        lo, hi = hi, 2 * hi
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if _prediction_trace(ss, mid) <= ERROR_SCALE_MAX:
            lo = mid
        else:
            hi = mid
    return lo


def check_horizon(ss: SteadyState, horizon: Any, name: str = "design.horizon") -> int:
    """``horizon`` as an integer ``1 <= T <= horizon_limit(ss)``; one-line refusal otherwise."""
    if getattr(ss.plant, "weighted", False):
        raise SpecError(f"plant '{ss.plant.name}'.W (an error weight) is not supported for an "
                        "unstable plant yet: its errors are judged by tr P; drop W")
    if horizon is None:
        raise SpecError(f"{name} is needed for the unstable plant '{ss.plant.name}' (rho(A) = "
                        f"{ss.plant.spectral_radius:.6g}): an eavesdropper's error grows with the "
                        "steps s since the switch, so give the step T >= 1 at which it is judged")
    T = as_positive_int(horizon, name)
    top = horizon_limit(ss)
    if T > top:
        raise SpecError(f"{name} = {T} is beyond the float64 range for plant '{ss.plant.name}': "
                        f"tr Pi_T grows like rho(A)^(2T) = {ss.plant.spectral_radius:.6g}^(2T) and "
                        f"passes {ERROR_SCALE_MAX:g}; the largest horizon that works is {top}")
    return T


def check_legit_max(ss: SteadyState, legit_max: float | None) -> float | None:
    """``legit_max > tr P_bar`` (the user's error is never below the sensor's, §13)."""
    if legit_max is not None and not legit_max > ss.trace_P_bar:
        raise SpecError(f"design.legit_max = {legit_max:g} is not above tr P_bar = "
                        f"{ss.trace_P_bar:.6g} for plant '{ss.plant.name}' (the user's error "
                        "tr E[P] is never below the sensor's); raise it")
    return legit_max


def mu_max(rho: float, gamma_bar: float) -> float:
    """``mu_max = (rho^-2 - gamma_bar) / (1 - gamma_bar)``: ``J(mu)`` is finite iff ``mu < mu_max``.

    Negative when ``gamma_bar >= rho^-2`` (the user diverges even with no noise);
    ``inf`` for a stable plant with ``gamma_bar < 1`` beyond 1 (every ``mu < 1`` works).
    """
    if gamma_bar >= 1.0:
        return -math.inf
    return (rho ** -2 - gamma_bar) / (1.0 - gamma_bar)


def prediction_traces(ss: SteadyState, steps: int) -> np.ndarray:
    """``tr Pi_s`` for ``s = 0 .. steps - 1`` (``Pi_0 = P_bar``, ``Pi_s = A Pi_(s-1) A' + Q``)."""
    A, Q = ss.plant.A, ss.plant.Q
    out = np.empty(steps)
    Pi = np.array(ss.P_bar, dtype=float)
    for s in range(steps):
        out[s] = np.trace(Pi)
        Pi = A @ Pi @ A.T + Q  # Pi_(s+1)
    return out


def naive_error_series(ss: SteadyState, gamma_e: float, mu: float, steps: int) -> np.ndarray:
    """The naive eavesdropper's expected squared error at ``s = 0 .. steps - 1`` (module notes).

    Parameters
    ----------
    ss : SteadyState
        Steady state with the noise covariance ``Sigma_n``.
    gamma_e : float
        Eavesdropper's loss probability.
    mu : float
        Probability of sending noise.
    steps : int
        Number of values.

    Returns
    -------
    (steps,) ndarray
    """
    A = ss.plant.A
    pi = prediction_traces(ss, steps)  # tr Pi_j
    noise = np.empty(steps)  # tr A^j Sigma_n A'^j
    N = np.array(ss.Sigma_noise, dtype=float)
    for j in range(steps):
        noise[j] = np.trace(N)
        N = A @ N @ A.T
    out = np.empty(steps)
    for s in range(steps):
        ago = np.arange(s)
        w = (1.0 - gamma_e) * gamma_e ** ago  # last packet ago steps before (losses since)
        out[s] = (gamma_e ** s * pi[s]
                  + np.sum(w * ((1.0 - mu) * pi[ago] + mu * (pi[s] + noise[ago]))))
    return out


def oracle_error_series(ss: SteadyState, gamma_e: float, mu: float, steps: int) -> np.ndarray:
    """The oracle's expected error ``tr Y_s``, ``s = 0 .. steps - 1`` (told ``u_k``; SPEC §5).

    ``Y_0 = P_bar``, ``Y_s = q (A Y_(s-1) A' + Q) + (1 - q) P_bar`` with
    ``q = 1 - (1 - mu)(1 - gamma_e)`` the probability that no real estimate
    reaches it in a step.  A floor for every eavesdropper against i.i.d. noise.
    """
    A, Q, Pb = ss.plant.A, ss.plant.Q, ss.P_bar
    q = 1.0 - (1.0 - mu) * (1.0 - gamma_e)
    out = np.empty(steps)
    Y = np.array(Pb, dtype=float)
    for s in range(steps):
        out[s] = np.trace(Y)
        Y = q * (A @ Y @ A.T + Q) + (1.0 - q) * Pb  # Y_(s+1)
    return out


@dataclass(frozen=True)
class UnstableAnalysis:
    """What is bounded and what diverges for an unstable plant at ``mu`` (docs/theory.md §13).

    Attributes
    ----------
    plant : str
        The plant's name.
    stable : bool
        Always ``False`` (the JSON says so).
    spectral_radius, growth_rate : float
        ``rho(A)`` and ``rho(A)^2``, the rate per step at which an unbounded
        error grows.
    trace_P_bar : float
        ``tr P_bar`` (the sensor's error).
    gamma, gamma_bar, gamma_e, mu : float
        Channel and encoding.
    decoys : int or None
        ``K`` for a decoy encoding.
    noise : str
        The noise choice.
    J : float or None
        The user's steady ``tr E[P]`` (Lemma 2), ``None`` when it diverges
        (``a rho(A)^2 >= 1``).
    user_bounded, user_bounded_before : bool
        ``a rho(A)^2 < 1`` under attack; ``gamma rho(A)^2 < 1`` before it.
    mu_max : float
        ``(rho^-2 - gamma_bar) / (1 - gamma_bar)``: ``J`` finite iff ``mu < mu_max``.
    legit_max : float or None
        The absolute budget, when given; ``within_budget`` says whether ``J`` meets it.
    horizon, horizon_max : int
        ``T`` and the largest horizon inside the float64 range.
    steps : list of int
        ``s = 1 .. T``.
    trace_Pi : list of float
        ``tr Pi_s``: the error of an eavesdropper that has received nothing.
    naive_errors : list of float or None
        The naive eavesdropper's error at each ``s`` (i.i.d. noise; ``None`` for decoys).
    oracle_errors : list of float
        The oracle's (told ``u_k``) error at each ``s``: a floor against i.i.d. noise.
    decoy_floors : list of float or None
        ``L_lab(s)`` for decoys (certified floor of every eavesdropper without the key).
    oracle_error, naive_error, decoy_floor : float or None
        The same at the horizon ``T``.
    oracle_bounded : bool
        ``q rho(A)^2 < 1``.
    oracle_steady : float or None
        The oracle's steady error when bounded.
    verdict : str
        Which eavesdroppers stay bounded.
    """

    plant: str
    spectral_radius: float
    growth_rate: float
    trace_P_bar: float
    gamma: float
    gamma_bar: float
    gamma_e: float
    mu: float
    decoys: int | None
    noise: str
    J: float | None
    user_bounded: bool
    user_bounded_before: bool
    mu_max: float
    legit_max: float | None
    within_budget: bool | None
    horizon: int
    horizon_max: int
    oracle_error: float
    oracle_bounded: bool
    oracle_steady: float | None
    naive_error: float | None
    decoy_floor: float | None
    verdict: str
    steps: list = field(repr=False)
    trace_Pi: list = field(repr=False)
    oracle_errors: list = field(repr=False)
    naive_errors: list | None = field(repr=False)
    decoy_floors: list | None = field(repr=False)
    nominal_note: str | None = None
    stable: bool = False

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (no inf or NaN: undefined values are ``None``)."""
        d = {f: getattr(self, f) for f in self.__dataclass_fields__}
        if not math.isfinite(d["mu_max"]):
            d["mu_max"] = None
        return d


def _verdict(user: bool, mu_hi: float, oracle: bool, decoys: int | None) -> str:
    parts = [("user: bounded" if user else "user: DIVERGES") + f" (needs mu < mu_max = "
             f"{mu_hi:.6g})" if math.isfinite(mu_hi) else "user: bounded"]
    if decoys is None:
        parts.append("naive eavesdropper: diverges (meaningless: its error grows with the state "
                     "whatever the packets)")
        parts.append("eavesdropper that knows the scheme: " + (
            "BOUNDED (approaches the oracle: i.i.d. noise is told apart from a growing state, "
            "no lasting privacy)" if oracle else "diverges (even the oracle told u_k does)"))
    else:
        parts.append(f"every eavesdropper without the key: diverges, certified (labelled floor "
                     f"L_lab(s) >= {decoys}/{decoys + 1} tr Pi_s)")
    return "; ".join(parts)


def analyse_unstable(plant: PlantSpec, channel: ChannelSpec, *, mu: float, horizon: Any,
                     noise: object = "paper", decoys: int | None = None,
                     legit_max: float | None = None, ss: SteadyState | None = None,
                     note: str | None = None) -> UnstableAnalysis:
    """The analysis of an unstable plant at ``mu`` up to the horizon ``T`` (module notes).

    Parameters
    ----------
    plant : PlantSpec
        A plant with ``rho(A) >= 1`` whose filter exists.
    channel : ChannelSpec
        i.i.d. channel, point values (take ``channel.nominal()`` of intervals).
    mu : float
        Probability of sending noise (``K / (K + 1)`` for decoys).
    horizon : int
        ``T >= 1``, at most :func:`horizon_limit`.
    noise : {"paper", "decoy"} or (n, n) array_like, optional
        Noise choice (``"matched"`` is undefined for an unstable plant).
    decoys : int, optional
        ``K`` for a decoy encoding.
    legit_max : float, optional
        Absolute user budget (``> tr P_bar``).
    ss : SteadyState, optional
        Precomputed steady state.
    note : str, optional
        Carried to the result (interval channels analysed at their midpoints).

    Returns
    -------
    UnstableAnalysis
    """
    if plant.stable:
        raise SpecError(f"plant '{plant.name}' is stable (rho(A) = {plant.spectral_radius:.6g}); "
                        "use models.expectations.analysis.analyse")
    if plant.Sigma0 is not None:
        raise UnstableSystemError(
            f"plant '{plant.name}'.Sigma0 is not used for an unstable plant: the analysis "
            "starts at the switch with the public branch point (state covariance P_bar one "
            "step before); drop Sigma0")
    channel.require_iid("the analysis of an unstable plant")
    if mu is None:
        raise SpecError("no mu to analyse: set encoding.mu in the spec or pass --mu")
    mu = float(mu)
    ss = ss if ss is not None else steady_state(plant, noise)
    T = check_horizon(ss, horizon)
    check_legit_max(ss, legit_max)
    rho = plant.spectral_radius
    gb, ge, g = float(channel.gamma_bar), float(channel.gamma_e), float(channel.gamma)
    a = float(legit_loss_probability(gb, mu))
    user = a * rho * rho < 1.0
    J = float(legit_error_trace(ss, gb, mu)) if user else None  # Lemma 2's fixed point
    q = 1.0 - (1.0 - mu) * (1.0 - ge)
    oracle = q * rho * rho < 1.0
    oracle_steady = None
    if oracle:
        Y = lyapunov_solution(np.sqrt(q) * plant.A, q * plant.Q + (1.0 - q) * ss.P_bar,
                              name="sqrt(q) A")
        oracle_steady = float(np.trace(Y))
    steps = T + 1
    orc = oracle_error_series(ss, ge, mu, steps)
    naive = None if decoys is not None else naive_error_series(ss, ge, mu, steps)
    floors = None
    if decoys is not None:
        from eavesguard.models.eavesdroppers.labelled import labelled_floor_series
        floors = labelled_floor_series(ss, decoys, ge, steps)
    mu_hi = mu_max(rho, gb)
    return UnstableAnalysis(
        plant=plant.name, spectral_radius=rho, growth_rate=rho * rho,
        trace_P_bar=ss.trace_P_bar, gamma=g, gamma_bar=gb, gamma_e=ge, mu=mu, decoys=decoys,
        noise=str(ss.noise), J=J, user_bounded=user, user_bounded_before=g * rho * rho < 1.0,
        mu_max=mu_hi, legit_max=legit_max,
        within_budget=None if legit_max is None else bool(J is not None and J <= legit_max),
        horizon=T, horizon_max=horizon_limit(ss), oracle_error=float(orc[T]),
        oracle_bounded=oracle, oracle_steady=oracle_steady,
        naive_error=None if naive is None else float(naive[T]),
        decoy_floor=None if floors is None else float(floors[T]),
        verdict=_verdict(user, mu_hi, oracle, decoys),
        steps=list(range(1, steps)), trace_Pi=prediction_traces(ss, steps)[1:].tolist(),
        oracle_errors=orc[1:].tolist(),
        naive_errors=None if naive is None else naive[1:].tolist(),
        decoy_floors=None if floors is None else floors[1:].tolist(), nominal_note=note)
