"""Shiryaev detection on hidden-Markov (Gilbert-Elliott) packet arrivals (docs/theory.md §10.3).

With bursty losses the observations ``lambda_k`` are not i.i.d. before or
after the change, so the no-change posterior of :mod:`models.detection.shiryaev` is
replaced by a forward filter over the joint state ``(c_k, s_k)``: ``c_k = 1``
once the attack has started (``Lambda <= k``, geometric prior with rate
``kappa``), ``s_k`` the user's channel state.  With ``alpha_k(c, s) =
P(c_k = c, s_k = s | lambda_1..k)`` (up to normalisation)::

    alpha_k(0, s) = (1 - kappa) sum_r alpha_(k-1)(0, r) P0[r, s]        f0_s(lambda_k)
    alpha_k(1, s) = [kappa sum_r alpha_(k-1)(0, r) P1[r, s]
                     + sum_r alpha_(k-1)(1, r) P1[r, s]]                 f1_s(lambda_k)

``f0_s(1) = 1 - l_s`` before, ``f1_s(1) = 1 - lbar_s`` after; ``P0, P1`` the
transition matrices (the chain keeps its state at the attack and moves with
the matrix of the regime of step ``k``).  ``alpha_0(0, .) = pi0`` (stationary
start), ``alpha_0(1, .) = 0``.  Each branch ``c`` keeps its state
distribution normalised (``u = P(s = bad | c = 0)``, ``v = P(s = bad | c = 1)``)
and its mass in log space, so the log-odds ``L_k = log M_k - log(1 - M_k)``,
``M_k = sum_s alpha_k(0, s)``, is a difference of log masses: tiny ``kappa``
and long runs keep full precision.  The filter state is ``(u, v, L)``.
The stopping rule is eq:stop, ``tau = inf{k >= 1 : M_k <= h}``.  With ``l_good = l_bad`` (i.i.d.) it
reduces to the recursion of :mod:`models.detection.shiryaev`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import expit

from eavesguard.models.base.errors import SpecError
from eavesguard.models.base.validation import as_probability
from eavesguard.models.system.gilbert_elliott import GilbertElliott

__all__ = ["HmmDetectorModel", "HmmShiryaevRecursion", "hmm_detector_model", "hmm_log_odds",
           "chain_step", "bursty_arrivals"]


@dataclass(frozen=True)
class HmmDetectorModel:
    """Constants of the hidden-Markov Shiryaev filter, in log space.

    Attributes
    ----------
    before, after : GilbertElliott
        The user's chain before and from the attack (point probabilities).
    kappa : float
        Per-step attack probability of the geometric prior.
    P : (2, 2, 2) ndarray
        ``P_c[r, s]`` for ``c = 0`` (before) and ``1`` (after).
    loss : (2, 2) ndarray
        ``l_c,s``, indexed ``[c, s]``.
    pi0 : (2,) ndarray
        Stationary start of the pre-attack chain.
    """

    before: GilbertElliott
    after: GilbertElliott
    kappa: float
    P: np.ndarray
    loss: np.ndarray
    pi0: np.ndarray

    @property
    def log_keep(self) -> float:
        """``log(1 - kappa)``."""
        return math.log1p(-self.kappa)

    def initial(self, paths: int) -> np.ndarray:
        """The filter state before any observation, shape ``(3, paths)``.

        Rows: ``u = P(s = bad | no change)``, ``v = P(s = bad | changed)`` and
        the log-odds ``L = log M / (1 - M)`` (``+inf``: ``M_0 = 1``).
        """
        out = np.empty((3, paths))
        out[0], out[1], out[2] = self.pi0[1], self.pi0[1], np.inf
        return out

    def step(self, state: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """One filter step for every path; ``lam`` is 0/1 of shape ``(paths,)``.

        The two branches ``c = 0, 1`` carry their state distribution in linear
        space (normalised, so nothing underflows) and their masses in log
        space; ``L`` is the difference of the log masses.
        """
        u, v, L = state
        lam = np.asarray(lam, dtype=bool)
        f = np.where(lam, 1.0, 0.0)[None, None, :] * (1.0 - self.loss[:, :, None]) \
            + np.where(lam, 0.0, 1.0)[None, None, :] * self.loss[:, :, None]  # f_c,s(lambda)
        P0, P1 = self.P
        q0 = (1.0 - u, u)
        keep = [(q0[0] * P0[0, s] + q0[1] * P0[1, s]) * f[0, s] for s in (0, 1)]
        enter = [q0[0] * P1[0, s] + q0[1] * P1[1, s] for s in (0, 1)]
        stay = [(1.0 - v) * P1[0, s] + v * P1[1, s] for s in (0, 1)]
        t0, t1 = math.log(self.kappa), -L  # log masses (branch 0 normalised to 1)
        top = np.maximum(t0, t1)
        w0, w1 = np.exp(t0 - top), np.exp(t1 - top)
        new1 = [(w0 * enter[s] + w1 * stay[s]) * f[1, s] for s in (0, 1)]
        K, B = keep[0] + keep[1], new1[0] + new1[1]
        with np.errstate(divide="ignore", invalid="ignore"):
            out = np.empty_like(state)
            out[0] = np.where(K > 0, keep[1] / K, u)
            out[1] = np.where(B > 0, new1[1] / B, v)
            # L' = [log(1 - kappa) + log K] - [top + log B]
            out[2] = self.log_keep + np.log(K) - top - np.log(B)
        return out

    @staticmethod
    def log_odds(state: np.ndarray) -> np.ndarray:
        """``L = log M - log(1 - M)``, the last row of the state."""
        return state[2]


class HmmShiryaevRecursion:
    """Streaming hidden-Markov no-change posterior for many paths (the loop's alarm).

    The interface of :class:`models.detection.shiryaev.ShiryaevRecursion`: :meth:`step`
    takes the arrivals of one step and returns ``M_k`` for every path.

    Parameters
    ----------
    model : HmmDetectorModel
    paths : int
    """

    def __init__(self, *, model: HmmDetectorModel, paths: int) -> None:
        self.model = model
        self.state = model.initial(int(paths))

    def step(self, lam_k: np.ndarray) -> np.ndarray:
        """Consume ``lambda_k`` (0/1 per path); return ``M_k`` per path."""
        self.state = self.model.step(self.state, np.asarray(lam_k, dtype=bool))
        return expit(self.state[2])  # M = 1 / (1 + exp(-L))


def hmm_detector_model(before: GilbertElliott, after: GilbertElliott, *,
                       kappa: float) -> HmmDetectorModel:
    """Validate the chains and ``kappa`` and precompute the filter's log constants.

    Parameters
    ----------
    before, after : GilbertElliott
        The user's chain before and from the attack (point probabilities; see
        :meth:`models.system.channels.ChannelSpec.user_chains`).
    kappa : float
        Per-step attack probability, in ``(0, 1)``.

    Returns
    -------
    HmmDetectorModel
    """
    kp = as_probability(kappa, "detector.kappa")
    for chain in (before, after):
        if chain.is_interval:
            raise SpecError(f"{chain.name} has interval probabilities; the detector needs a "
                            "point chain (its nominal())")
    return HmmDetectorModel(before=before, after=after, kappa=kp,
                            P=np.stack([before.transition_matrix, after.transition_matrix]),
                            loss=np.stack([before.losses, after.losses]),
                            pi0=before.stationary)


def hmm_log_odds(lam: object, model: HmmDetectorModel) -> np.ndarray:
    """The log-odds ``L_k`` of the no-change posterior for observed arrivals.

    Parameters
    ----------
    lam : (paths, steps) or (steps,) array_like of 0/1
        Arrivals ``lambda_1 .. lambda_steps`` (1: received).
    model : HmmDetectorModel
        The filter.

    Returns
    -------
    L : ndarray
        Same shape as ``lam``.
    """
    arr = np.asarray(lam)
    obs = np.atleast_2d(arr)
    if not np.all((obs == 0) | (obs == 1)):
        raise SpecError("arrivals lambda_k must be 0 or 1")
    out = np.empty(obs.shape)
    state = model.initial(obs.shape[0])
    for k in range(obs.shape[1]):
        state = model.step(state, obs[:, k])
        out[:, k] = model.log_odds(state)
    return out.reshape(arr.shape)


def chain_step(rng: np.random.Generator, bad: np.ndarray,
               chain: GilbertElliott) -> tuple[np.ndarray, np.ndarray]:
    """One step of a Gilbert-Elliott chain on many paths: the new state and the arrivals.

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of randomness (two uniforms per path).
    bad : (paths,) ndarray of bool
        ``s_(k-1) = bad``.
    chain : GilbertElliott
        The regime of step ``k`` (point probabilities).

    Returns
    -------
    bad, lam : (paths,) ndarrays of bool
        ``s_k = bad`` and ``lambda_k`` (1: received).
    """
    u = rng.random((2, bad.size))
    bad = np.where(bad, u[0] >= chain.p_bg, u[0] < chain.p_gb)  # s_k from s_(k-1)
    return bad, u[1] >= np.where(bad, chain.loss_bad, chain.loss_good)


def bursty_arrivals(rng: np.random.Generator, before: GilbertElliott, after: GilbertElliott, *,
                    paths: int, steps: int, attack_time: int) -> np.ndarray:
    """Arrivals ``lambda_1 .. lambda_steps`` of the user's Gilbert-Elliott chain.

    ``s_0`` is stationary for ``before``; ``s_k`` moves with the matrix of the
    regime of step ``k`` (``after`` from ``k = attack_time``), and the packet of
    step ``k`` is lost with that regime's loss in ``s_k`` (:func:`chain_step`).

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of randomness.
    before, after : GilbertElliott
        Point chains.
    paths, steps, attack_time : int
        Sizes and the first attacked step (``> steps``: never attacked).

    Returns
    -------
    (paths, steps) ndarray of bool
    """
    bad = rng.random(paths) < before.stationary[1]  # s_0
    lam = np.empty((paths, steps), dtype=bool)
    for j in range(steps):
        bad, lam[:, j] = chain_step(rng, bad, before if j + 1 < attack_time else after)
    return lam
