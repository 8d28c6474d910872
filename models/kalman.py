"""The sensor's Kalman filter: steady state (eq:pbar) and time-varying.

python-control's ``dlqe`` and scipy's ``solve_discrete_are`` return the
**a-priori** (one-step prediction) covariance ``M``.  The paper's ``P_bar`` is
the **a-posteriori** (filtered) covariance,
``P_bar = M - M C' (C M C' + R)^-1 C M``; eq:pbar as printed has transpose
typos (``C A P A' C`` for ``C A P A' C'``), this is what it means.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .errors import SolverFailure
from .plant import PlantSpec
from .tolerances import RESIDUAL_RTOL, TINY
from .validation import readonly

__all__ = ["SteadyStateFilter", "steady_state_filter", "time_varying_posteriors"]


@dataclass(frozen=True)
class SteadyStateFilter:
    """Steady-state Kalman filter of the sensor.

    Attributes
    ----------
    M : (n, n) ndarray
        A-priori steady-state covariance, the stabilising solution of the
        filtering DARE ``M = A M A' - A M C' (C M C' + R)^-1 C M A' + Q``.
    P_bar : (n, n) ndarray
        A-posteriori covariance (the paper's ``P_bar``, eq:pbar).
    K : (n, m) ndarray
        Filter gain ``K = M C' (C M C' + R)^-1``: ``x_s = x_pred + K (y - C x_pred)``.
    innovation_cov : (m, m) ndarray
        ``C M C' + R``, the covariance of the i.i.d. innovations.
    dare_residual : float
        Relative residual of the DARE at ``M``.
    pbar_residual : float
        Relative residual of the a-posteriori fixed point
        ``P_bar = M1 - M1 C' (C M1 C' + R)^-1 C M1`` with ``M1 = A P_bar A' + Q``.
    """

    M: np.ndarray
    P_bar: np.ndarray
    K: np.ndarray
    innovation_cov: np.ndarray
    dare_residual: float
    pbar_residual: float


def _posterior(M: np.ndarray, C: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    S = C @ M @ C.T + R  # innovation covariance
    K = np.linalg.solve(S, C @ M).T  # M C' S^-1 (S, M symmetric)
    P = M - K @ C @ M  # measurement update
    return 0.5 * (P + P.T), K


def _relative(R: np.ndarray, X: np.ndarray) -> float:
    return float(np.linalg.norm(R) / max(np.linalg.norm(X), TINY))


#: Riccati-iteration steps allowed to polish the DARE solution after the solver.
_POLISH_STEPS = 50


def _riccati_step(A, C, Q, R, M) -> np.ndarray:
    P, _ = _posterior(M, C, R)  # measurement update
    M = A @ P @ A.T + Q  # time update
    return 0.5 * (M + M.T)


def _dare_residual(A, C, Q, R, M) -> float:
    S = C @ M @ C.T + R
    res = A @ M @ A.T - A @ M @ C.T @ np.linalg.solve(S, C @ M @ A.T) + Q - M
    return _relative(res, M)


def steady_state_filter(plant: PlantSpec) -> SteadyStateFilter:
    """Compute the sensor's steady-state filter (eq:pbar), with residual checks.

    The DARE is solved for unit-scale noise (it is homogeneous in ``(Q, R)``)
    and the solution polished by Riccati iterations while its residual
    decreases, so the result does not depend on the units of the plant.

    Parameters
    ----------
    plant : PlantSpec
        The plant.

    Returns
    -------
    SteadyStateFilter

    Raises
    ------
    SolverFailure
        If the DARE residual exceeds ``RESIDUAL_RTOL``.
    """
    A, C, Q, R = plant.A, plant.C, plant.Q, plant.R
    # The filtering DARE is homogeneous: M(s Q, s R) = s M(Q, R).  Solve it for unit-scale
    # noise so that the solver's absolute tolerances do not depend on the user's units.
    scale = max(float(np.max(np.abs(Q))), float(np.max(np.abs(R))))
    Qs, Rs = Q / scale, R / scale
    try:
        Ms = scipy.linalg.solve_discrete_are(A.T, C.T, Qs, Rs)  # filtering DARE (dual)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise SolverFailure(f"the Riccati equation of plant '{plant.name}' could not be solved "
                            f"({exc}); check that Q and R are well scaled") from None
    Ms = 0.5 * (Ms + Ms.T)
    res = _dare_residual(A, C, Qs, Rs, Ms)
    for _ in range(_POLISH_STEPS):  # Riccati iteration: a contraction near the solution
        nxt = _riccati_step(A, C, Qs, Rs, Ms)
        nres = _dare_residual(A, C, Qs, Rs, nxt)
        if not nres < res:
            break
        Ms, res = nxt, nres
    M = scale * Ms
    S = C @ M @ C.T + R
    dare_res = res
    P_bar, K = _posterior(M, C, R)
    M_next = A @ P_bar @ A.T + Q  # time update of P_bar is M again
    P_again, _ = _posterior(M_next, C, R)
    pbar_res = _relative(P_again - P_bar, P_bar)
    if not (dare_res <= RESIDUAL_RTOL and pbar_res <= RESIDUAL_RTOL):
        raise SolverFailure(f"steady-state Kalman filter of plant '{plant.name}' does not check: "
                            f"DARE residual {dare_res:.3g}, P_bar residual {pbar_res:.3g}")
    return SteadyStateFilter(M=readonly(M), P_bar=readonly(P_bar), K=readonly(K),
                             innovation_cov=readonly(S), dare_residual=dare_res,
                             pbar_residual=pbar_res)


def time_varying_posteriors(plant: PlantSpec, steps: int, Sigma0: np.ndarray) -> np.ndarray:
    """A-posteriori covariances ``P^s_k``, ``k = 0..steps-1``, of the filter started at ``Sigma0``.

    The a-priori covariance at ``k = 0`` is ``Sigma0`` (the prior of ``x_0``);
    ``P^s_k`` converges to ``P_bar`` exponentially fast.

    Parameters
    ----------
    plant : PlantSpec
        The plant.
    steps : int
        Number of steps.
    Sigma0 : (n, n) ndarray
        Prior covariance of ``x_0`` (the a-priori covariance at ``k = 0``).

    Returns
    -------
    P : (steps, n, n) ndarray
    """
    A, C, Q, R = plant.A, plant.C, plant.Q, plant.R
    out = np.empty((steps, plant.n, plant.n))
    M = np.asarray(Sigma0, dtype=float)
    for k in range(steps):
        out[k], _ = _posterior(M, C, R)  # measurement update at time k
        M = A @ out[k] @ A.T + Q  # time update to k + 1
        if k >= 1 and np.array_equal(out[k], out[k - 1]):
            out[k + 1:] = out[k]  # a floating-point fixed point repeats exactly
            break
    return out
