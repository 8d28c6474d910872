"""Expected covariances step by step over Gilbert-Elliott channels (docs/theory.md §10.2).

The time-varying form of the coupled equations: with ``X_s(k) = E[P_k 1{s_k = s}]``
and ``q(k)`` the state distribution,

    X_s(k) = sum_r p_rs(k) [c_s(k) (A X_r(k-1) A' + q_r(k-1) Q) + (1 - c_s(k)) q_r(k-1) V]

on the time line of :mod:`models.montecarlo.loop` (regime of step ``k``,
stationary start, no packet before ``k = 0`` so ``P_(-1) = P_OP``; the
encoding is on from ``attack_time``, the eavesdropper listens from then on and
has ``P^e = P_OP`` before).  It is the exact expectation of a Monte Carlo run
with the known alarm, so the run's averages can be held against it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from eavesguard.models.expectations.steady import SteadyState, weighted_trace
from eavesguard.models.system.gilbert_elliott import GilbertElliott

__all__ = ["MarkovTrajectory", "markov_covariance_trajectory"]


@dataclass(frozen=True)
class MarkovTrajectory:
    """``tr E[P_k]`` and ``tr E[P^e_k]`` for ``k = 0 .. steps - 1``.

    Attributes
    ----------
    trace_legit, trace_eaves : (steps,) ndarray
    """

    trace_legit: np.ndarray = field(repr=False)
    trace_eaves: np.ndarray = field(repr=False)

    def mean(self, burn_in: int) -> tuple[float, float]:
        """Averages over ``k >= burn_in`` (what a run estimates)."""
        return (float(np.mean(self.trace_legit[burn_in:])),
                float(np.mean(self.trace_eaves[burn_in:])))


def _step(A, Q, X, q, P, c, V):
    """One step of the joint recursion: returns ``(X(k), q(k))``."""
    prior = A @ X @ A.T + q[:, None, None] * Q  # E[(A P A' + Q) 1{s_(k-1) = r}]
    pushed = np.einsum("rs,rij->sij", P, prior)
    q_new = q @ P
    X_new = c[:, None, None] * pushed + ((1.0 - c) * q_new)[:, None, None] * V
    return X_new, q_new


def markov_covariance_trajectory(ss: SteadyState, before: GilbertElliott,
                                 after: GilbertElliott, eaves: GilbertElliott, *, mu: float,
                                 steps: int, attack_time: int) -> MarkovTrajectory:
    """Exact ``tr E[P_k]``, ``tr E[P^e_k]`` of a run with the known alarm.

    Parameters
    ----------
    ss : SteadyState
    before, after : GilbertElliott
        The user's chain before and from ``attack_time`` (point chains).
    eaves : GilbertElliott
        The eavesdropper's chain (stationary; listens from ``attack_time``).
    mu : float
        Noise probability once the encoding is on (from ``attack_time``).
    steps, attack_time : int

    Returns
    -------
    MarkovTrajectory
    """
    A, Q, P_bar, P_op = ss.plant.A, ss.plant.Q, ss.P_bar, ss.P_open_loop
    W = ss.plant.W
    q = before.stationary.copy()
    X = q[:, None, None] * P_op  # P_(-1) = P_OP: nothing received before k = 0
    Y, qe = None, eaves.stationary
    V_e = (1.0 - mu) * P_bar + mu * ss.P_noise
    out_l, out_e = np.empty(steps), np.empty(steps)
    for k in range(steps):
        ch = before if k < attack_time else after
        m = mu if k >= attack_time else 0.0
        c = ch.losses + (1.0 - ch.losses) * m
        P = ch.transition_matrix if k > 0 else np.eye(2)  # s_0 is the stationary start
        X, q = _step(A, Q, X, q, P, c, P_bar)
        out_l[k] = weighted_trace(W, X.sum(axis=0))  # tr(W .), docs/theory.md §11.3
        if k < attack_time:
            out_e[k] = weighted_trace(W, P_op)
            continue
        if Y is None:
            Y = qe[:, None, None] * P_op  # before listening: open loop
        Y, _ = _step(A, Q, Y, qe, eaves.transition_matrix, eaves.losses, V_e)
        out_e[k] = weighted_trace(W, Y.sum(axis=0))
    return MarkovTrajectory(trace_legit=out_l, trace_eaves=out_e)
