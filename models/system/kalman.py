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

from eavesguard.models.base.errors import SolverFailure
from eavesguard.models.base.tolerances import RESIDUAL_RTOL, TINY
from eavesguard.models.base.validation import readonly
from eavesguard.models.system.plant import PlantSpec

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
    """Measurement update ``P = M - M C' (C M C' + R)^-1 C M`` and gain ``K = P C' R^-1``.

    In information form through square roots, never by the subtraction:
    with ``R = L_R L_R'``, ``M = L L'`` and ``G = L_R^-1 C L = U diag(s) V'``,
    ``P = (M^-1 + C' R^-1 C)^-1 = (L V) diag(1 / (1 + s^2)) (L V)'``, a sum of PSD
    terms with no cancellation however large ``M`` is against ``P`` (docs/numerics.md).
    """
    L = _psd_sqrt(M)
    LR = np.linalg.cholesky(R)
    Cw = scipy.linalg.solve_triangular(LR, C, lower=True)  # whitened C: R^-1/2 C
    _, sv, Vt = np.linalg.svd(Cw @ L)  # full V: n x n
    d = np.ones(L.shape[1])
    d[:sv.size] = 1.0 / (1.0 + sv * sv)
    F = L @ Vt.T
    P = (F * d) @ F.T
    P = 0.5 * (P + P.T)
    K = scipy.linalg.solve_triangular(LR, Cw @ P, lower=True, trans="T").T  # P C' R^-1
    return P, K


def _psd_sqrt(M: np.ndarray) -> np.ndarray:
    """A square root ``L L' = M`` of a PSD matrix (Cholesky, or eigen for a singular one)."""
    try:
        return np.linalg.cholesky(0.5 * (M + M.T))
    except np.linalg.LinAlgError:
        w, V = np.linalg.eigh(0.5 * (M + M.T))
        return V * np.sqrt(np.maximum(w, 0.0))


def _relative(R: np.ndarray, X: np.ndarray) -> float:
    return float(np.linalg.norm(R) / max(float(np.linalg.norm(X)), TINY))


#: Riccati-iteration steps allowed to polish the DARE solution after the solver.
_POLISH_STEPS = 50


def _riccati_step(A, C, Q, R, M) -> np.ndarray:
    P, _ = _posterior(M, C, R)  # measurement update
    M = A @ P @ A.T + Q  # time update
    return 0.5 * (M + M.T)


def _dare_residual(A, C, Q, R, M) -> float:
    """``|A P(M) A' + Q - M| / |M|`` with the stable update :func:`_posterior`."""
    return _relative(_riccati_step(A, C, Q, R, M) - M, M)


def _normalised(plant: PlantSpec) -> tuple[np.ndarray, np.ndarray, float]:
    """``(Cs, Qs, q)``: the filtering DARE with ``R = I`` and ``Q`` of unit size.

    The DARE's solution is unchanged by whitening the output (``C -> L_R^-1 C``,
    ``R -> I``) and ``M(Q, C, I) = q M(Q / q, sqrt(q) C, I)``; so the solver sees
    data of unit scale whatever the units and the conditioning of ``R``.
    """
    LR = np.linalg.cholesky(plant.R)
    Cw = scipy.linalg.solve_triangular(LR, plant.C, lower=True)
    q = float(np.max(np.abs(plant.Q)))
    return np.sqrt(q) * Cw, plant.Q / q, q


def steady_state_filter(plant: PlantSpec) -> SteadyStateFilter:
    """Compute the sensor's steady-state filter (eq:pbar), with residual checks.

    The DARE is solved on normalised data (:func:`_normalised`: whitened output,
    unit-size ``Q``), polished by Riccati iterations while its residual
    decreases, and the measurement update is taken in information form
    (:func:`_posterior`), so that valid plants with ``Q``, ``R`` anywhere in
    the accepted range and ill-conditioned covariances keep their accuracy
    (docs/numerics.md).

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
        If the DARE or the ``P_bar`` fixed point residual exceeds ``RESIDUAL_RTOL``.
    """
    A = plant.A
    Cs, Qs, q = _normalised(plant)
    Is = np.eye(Cs.shape[0])
    try:
        Ms = scipy.linalg.solve_discrete_are(A.T, Cs.T, Qs, Is)  # filtering DARE (dual)
        Ms = 0.5 * (Ms + Ms.T)
        res = _dare_residual(A, Cs, Qs, Is, Ms)
    except (np.linalg.LinAlgError, ValueError):
        Ms, res = Qs.copy(), np.inf  # Riccati iteration from Q alone
    if not np.isfinite(res):
        Ms, res = Qs.copy(), _dare_residual(A, Cs, Qs, Is, Qs)
    steps = _POLISH_STEPS if res < 1e-3 else 2000  # far off: iterate (a contraction)
    for _ in range(steps):
        nxt = _riccati_step(A, Cs, Qs, Is, Ms)
        nres = _dare_residual(A, Cs, Qs, Is, nxt)
        if not nres < res:
            break
        Ms, res = nxt, nres
    M = q * Ms
    S = plant.C @ M @ plant.C.T + plant.R
    P_bar, K = _posterior(M, plant.C, plant.R)
    P_again, _ = _posterior(A @ P_bar @ A.T + plant.Q, plant.C, plant.R)  # time update is M
    pbar_res = _relative(P_again - P_bar, P_bar)
    if not (res <= RESIDUAL_RTOL and pbar_res <= RESIDUAL_RTOL):
        raise SolverFailure(f"steady-state Kalman filter of plant '{plant.name}' does not check: "
                            f"DARE residual {res:.3g}, P_bar residual {pbar_res:.3g} (relative, "
                            f"above {RESIDUAL_RTOL:g}); the Riccati equation is too "
                            "ill-conditioned in double precision: rescale the state or the outputs")
    return SteadyStateFilter(M=readonly(M), P_bar=readonly(P_bar), K=readonly(K),
                             innovation_cov=readonly(S), dare_residual=res,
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
