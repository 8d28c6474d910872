"""Steady-state expected error covariances of the user and the eavesdropper.

Lemma 2 (eq:esterrorlegitimatefull) and Lemma 3 (eq:esterroreavesdropperfull)
written as fixed points (docs/theory.md §2).  With ``a = gamma_bar + (1 -
gamma_bar) mu`` the probability that the user gets no estimate in a step,

    E[P]   = X,  X = a (A X A' + Q) + (1 - a) P_bar
    E[P^e] = Y,  Y = gamma_e (A Y A' + Q) + (1 - gamma_e) ((1 - mu) P_bar + mu P_n)

so ``X = L(sqrt(a) A, a Q + (1 - a) P_bar)`` and
``Y = L(sqrt(gamma_e) A, gamma_e Q + (1 - gamma_e)((1 - mu) P_bar + mu P_n))``.
The paper's ``W, S`` / ``W^e, S^e, H^e`` forms and the Markov-chain series
of sec:markov are implemented separately, so that tests can hold the three
against each other.  ``J(mu) = tr X`` (eq:tracelegitimate) and
``J_e(mu) = tr Y`` (eq:treavesdropper).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from eavesguard.models.base.choices import Noise
from eavesguard.models.base.errors import (
    InaccurateSolutionWarning,
    SolverFailure,
    SpecError,
    UnstableSystemError,
)
from eavesguard.models.base.tolerances import TRACE_SENSITIVITY_MAX, TRACE_SENSITIVITY_WARN
from eavesguard.models.base.validation import readonly, require_finite
from eavesguard.models.linalg.lyapunov import ScaledLyapunovTraces, lyapunov_solution
from eavesguard.models.system.encoding import noise_covariance
from eavesguard.models.system.kalman import SteadyStateFilter, steady_state_filter
from eavesguard.models.system.plant import PlantSpec

__all__ = [
    "SteadyState",
    "SeriesResult",
    "steady_state",
    "legit_loss_probability",
    "weighted_trace",
    "expected_legit_covariance",
    "expected_eaves_covariance",
    "paper_legit_covariance",
    "paper_eaves_covariance",
    "legit_covariance_series",
    "eaves_covariance_series",
    "legit_error_trace",
    "eaves_error_trace",
    "mu_open_loop",
    "paper_mu_open_loop",
]


@dataclass(frozen=True)
class SteadyState:
    """The ``mu``-independent matrices of the analysis of one plant.

    Attributes
    ----------
    plant : PlantSpec
        The plant.
    filter : SteadyStateFilter
        The sensor's steady-state Kalman filter.
    P_bar : (n, n) ndarray
        Sensor's a-posteriori steady-state covariance (eq:pbar).
    P_open_loop : (n, n) ndarray
        Open-loop covariance ``P_OP = L(A, Q)`` (eq:openloop).  Undefined for
        an unstable plant (``rho(A) >= 1``, docs/theory.md §13): reading it
        raises :class:`~eavesguard.models.base.errors.UnstableSystemError`
        (one line at the command line), as do ``P_noise`` and the traces.
    Sigma_noise : (n, n) ndarray
        Covariance of the noise packets ``n_k``.
    P_noise : (n, n) ndarray
        ``P_n = P_OP + Sigma_n``, the naive eavesdropper's error covariance
        after it accepts a noise packet (eq:covuppereavesdropper).
    noise : str
        ``"paper"``, ``"matched"`` or ``"matrix"``.
    stable : bool
        Whether ``rho(A) < 1``: ``P_OP`` exists.
    """

    plant: PlantSpec
    filter: SteadyStateFilter
    P_bar: np.ndarray
    _P_open_loop: np.ndarray | None
    _Sigma_noise: np.ndarray | None
    _P_noise: np.ndarray | None
    noise: str
    traces: ScaledLyapunovTraces = field(repr=False, compare=False)

    def trace(self, M: np.ndarray) -> float:
        """``tr(W M)``, the plant's weighted trace (``tr M`` when unweighted, §11.3)."""
        return weighted_trace(self.plant.W, M)

    @property
    def stable(self) -> bool:
        """Whether ``P_OP`` exists (``rho(A) < 1``)."""
        return self._P_open_loop is not None

    def _undefined(self, what: str) -> UnstableSystemError:
        return UnstableSystemError(
            f"{what} is undefined (unstable plant '{self.plant.name}', rho(A) = "
            f"{self.plant.spectral_radius:.6g} >= 1: the state grows without bound); this "
            "computation needs a stable plant; an unstable one is handled by analyse, design, "
            "attack and report, judged at [design] horizon")

    @property
    def P_open_loop(self) -> np.ndarray:
        """``P_OP = L(A, Q)`` (eq:openloop); raises for an unstable plant."""
        if self._P_open_loop is None:
            raise self._undefined("P_OP")
        return self._P_open_loop

    @property
    def Sigma_noise(self) -> np.ndarray:
        """``Sigma_n``; raises for decoys on an unstable plant (their law grows, §13)."""
        if self._Sigma_noise is None:
            raise self._undefined("the decoy tracks' covariance Sigma_n")
        return self._Sigma_noise

    @property
    def P_noise(self) -> np.ndarray:
        """``P_n = P_OP + Sigma_n`` (eq:covuppereavesdropper); raises for an unstable plant."""
        if self._P_noise is None:
            raise self._undefined("P_n = P_OP + Sigma_n")
        return self._P_noise

    @property
    def trace_P_bar(self) -> float:
        """``tr P_bar`` (``tr(W P_bar)`` with a weight)."""
        return self.trace(self.P_bar)

    @property
    def trace_P_open_loop(self) -> float:
        """``tr P_OP`` (``tr(W P_OP)`` with a weight)."""
        return self.trace(self.P_open_loop)

    @property
    def trace_P_noise(self) -> float:
        """``tr P_n`` (``tr(W P_n)`` with a weight)."""
        return self.trace(self.P_noise)


_LOWER_NOISE = "use a smaller encoding.noise (J_e grows linearly with it)"
_RESCALE_PLANT = "express the plant in other units so that Q, R and the states are smaller"


def steady_state(plant: PlantSpec, noise: object = "paper") -> SteadyState:
    """Compute ``P_bar``, ``P_OP``, ``Sigma_n`` and ``P_n`` for a plant.

    Parameters
    ----------
    plant : PlantSpec
        The plant (eq:lti).
    noise : {"paper", "matched"} or (n, n) array_like, optional
        Noise choice, see :func:`models.system.encoding.noise_covariance`.

    Returns
    -------
    SteadyState
    """
    kf = steady_state_filter(plant)
    if not plant.stable:  # docs/theory.md §13: no P_OP, no P_n; the filter exists
        require_finite([kf.P_bar], "the sensor's P_bar", _RESCALE_PLANT)
        if isinstance(noise, str) and Noise(noise) == Noise.MATCHED:
            raise UnstableSystemError(
                f"encoding.noise = 'matched' (P_OP - P_bar) is undefined for the unstable "
                f"plant '{plant.name}' (rho(A) = {plant.spectral_radius:.6g}); use 'paper' "
                "(P_bar) or a matrix, or decoys")
        label = Noise(noise) if isinstance(noise, str) else "matrix"
        Sigma_n = (None if label == Noise.DECOY  # a decoy's law grows like the state's
                   else readonly(noise_covariance(noise, kf.P_bar, kf.P_bar)))
        return SteadyState(plant=plant, filter=kf, P_bar=kf.P_bar, _P_open_loop=None,
                           _Sigma_noise=Sigma_n, _P_noise=None, noise=label,
                           traces=ScaledLyapunovTraces(plant.A, plant.W))
    P_op = lyapunov_solution(plant.A, plant.Q, name="A")  # P_OP = L(A, Q), eq:openloop
    require_finite([kf.P_bar, P_op, np.trace(P_op)], "the plant's steady-state covariances "
                   "(P_bar, P_OP = L(A, Q))", _RESCALE_PLANT)
    Sigma_n = noise_covariance(noise, kf.P_bar, P_op)
    with np.errstate(over="ignore", invalid="ignore"):  # refused below, in one line
        P_n = P_op + Sigma_n  # eq:covuppereavesdropper, general noise covariance
        tr_n = np.trace(P_n)
    require_finite([P_n, tr_n], "tr P_n = tr(P_OP + Sigma_n), the eavesdropper's "
                   "covariance after a noise packet", _LOWER_NOISE)
    label = Noise(noise) if isinstance(noise, str) else "matrix"  # checked above
    traces = ScaledLyapunovTraces(plant.A, plant.W)
    _check_sensitivity(plant, traces, P_op)
    return SteadyState(plant=plant, filter=kf, P_bar=kf.P_bar, _P_open_loop=readonly(P_op),
                       _Sigma_noise=readonly(Sigma_n), _P_noise=readonly(P_n), noise=label,
                       traces=traces)


def _check_sensitivity(plant: PlantSpec, traces: ScaledLyapunovTraces, P_op: np.ndarray) -> None:
    """Warn or refuse when the traces move with the rounding of ``P_OP`` (docs/numerics.md).

    ``tr L(sqrt(g) A, g Q + (1 - g) P_OP) = tr P_OP`` for every ``g`` (``P_OP`` is the
    fixed point); on the double ``P_OP`` the two sides differ by what the trace
    functional makes of its rounding, for nearly parallel eigenvectors of ``A``
    far more than ``eps``: every ``J_e`` (``P_n = P_OP + Sigma_n``) moves as much.
    Only the Schur path is checked (the eigen path has eigenvector condition <= 100).
    """
    if traces.method != "schur":
        return
    g = np.array([0.3, 0.6, 0.9])
    lhs = g * traces.exact_traces(g, plant.Q) + (1.0 - g) * traces.exact_traces(g, P_op)
    tr = weighted_trace(plant.W, P_op)
    dev = float(np.max(np.abs(lhs - tr))) / tr
    cond = float(np.linalg.cond(np.linalg.eig(plant.A)[1]))
    what = (f"the Lyapunov traces of plant '{plant.name}' move by {dev:.2g} relative under "
            f"the rounding of P_OP to double (tr P_OP = {tr:.3g}; A's eigenvectors are nearly "
            f"parallel, condition {cond:.2g})")
    if not dev <= TRACE_SENSITIVITY_MAX:
        raise SolverFailure(f"{what}: J and J_e cannot be computed in double precision; "
                            "rescale or balance the state, or reduce the coupling in A")
    if dev > TRACE_SENSITIVITY_WARN:
        warnings.warn(f"{what}: J_e is accurate only to about that", InaccurateSolutionWarning,
                      stacklevel=3)


def weighted_trace(W: np.ndarray | None, M: np.ndarray) -> float:
    """``tr(W M)`` (docs/theory.md §11.3); ``tr M`` when ``W`` is ``None``."""
    return float(np.trace(M)) if W is None else float(np.sum(W * M.T))


def _closed_probability(x: object, name: str) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    if np.any(~np.isfinite(arr)) or np.any(arr < 0) or np.any(arr > 1):
        raise SpecError(f"{name} must be in [0, 1]; got {x}")
    return arr


def legit_loss_probability(gamma_bar: float | np.ndarray, mu: float | np.ndarray) -> np.ndarray:
    """``a = gamma_bar + (1 - gamma_bar) mu``: no estimate reaches the user in a step.

    ``1 - a = (1 - gamma_bar)(1 - mu)`` is the return probability of the
    legitimate Markov chain of sec:markov.

    Parameters
    ----------
    gamma_bar : float or ndarray
        User's dropout probability under attack, in ``[0, 1]``.
    mu : float or ndarray
        Probability of sending noise, in ``[0, 1]``.

    Returns
    -------
    a : ndarray
        Broadcast shape of the inputs.
    """
    gb = _closed_probability(gamma_bar, "gamma_bar")
    m = _closed_probability(mu, "mu")
    return gb + (1.0 - gb) * m


def expected_legit_covariance(ss: SteadyState, gamma_bar: float, mu: float) -> np.ndarray:
    """``lim E[P_k]`` of Lemma 2 as the fixed point ``X = a (A X A' + Q) + (1 - a) P_bar``.

    Parameters
    ----------
    ss : SteadyState
        Plant matrices.
    gamma_bar : float
        User's dropout probability under attack, in ``[0, 1]``.
    mu : float
        Probability of sending noise, in ``[0, 1]``.

    Returns
    -------
    X : (n, n) ndarray
    """
    a = float(legit_loss_probability(gamma_bar, mu))
    U = a * ss.plant.Q + (1.0 - a) * ss.P_bar  # X = a A X A' + (a Q + (1 - a) P_bar)
    return lyapunov_solution(np.sqrt(a) * ss.plant.A, U, name="sqrt(a) A")


def _eaves_rhs(ss: SteadyState, gamma_e: float, mu: float) -> np.ndarray:
    received = (1.0 - mu) * ss.P_bar + mu * ss.P_noise  # estimate or noise accepted
    return gamma_e * ss.plant.Q + (1.0 - gamma_e) * received


def expected_eaves_covariance(ss: SteadyState, gamma_e: float, mu: float) -> np.ndarray:
    """``lim E[P^e_k]`` of Lemma 3 as the fixed point
    ``Y = gamma_e (A Y A' + Q) + (1 - gamma_e)((1 - mu) P_bar + mu P_n)``.

    Parameters
    ----------
    ss : SteadyState
        Plant matrices.
    gamma_e : float
        Eavesdropper's dropout probability, in ``[0, 1]``.
    mu : float
        Probability of sending noise, in ``[0, 1]``.

    Returns
    -------
    Y : (n, n) ndarray
    """
    ge = float(_closed_probability(gamma_e, "gamma_e"))
    m = float(_closed_probability(mu, "mu"))
    return lyapunov_solution(np.sqrt(ge) * ss.plant.A, _eaves_rhs(ss, ge, m),
                             name="sqrt(gamma_e) A")


def paper_legit_covariance(ss: SteadyState, gamma_bar: float, mu: float) -> np.ndarray:
    """Lemma 2 in the paper's form, eq:esterrorlegitimatefull.

    ``(1 - gamma_bar)(1 - mu) W + (gamma_bar + (1 - gamma_bar) mu) S`` with
    ``W = L(sqrt(a) A, P_bar)`` and ``S = L(sqrt(a) A, Q)``.

    Parameters
    ----------
    ss : SteadyState
        Plant matrices and noise covariance (:func:`steady_state`).
    gamma_bar : float
        User's dropout probability under attack, in ``[0, 1]``.
    mu : float
        Probability of sending noise, in ``[0, 1]``.

    Returns
    -------
    (n, n) ndarray
    """
    a = float(legit_loss_probability(gamma_bar, mu))
    T = np.sqrt(a) * ss.plant.A
    W = lyapunov_solution(T, ss.P_bar, name="sqrt(a) A")
    S = lyapunov_solution(T, ss.plant.Q, name="sqrt(a) A")
    return (1.0 - gamma_bar) * (1.0 - mu) * W + a * S


def paper_eaves_covariance(ss: SteadyState, gamma_e: float, mu: float) -> np.ndarray:
    """Lemma 3 in the paper's form, eq:esterroreavesdropperfull.

    ``(1 - gamma_e)(1 - mu) W^e + gamma_e S^e + (1 - gamma_e) mu H^e`` with
    ``W^e = L(sqrt(gamma_e) A, P_bar)``, ``S^e = L(sqrt(gamma_e) A, Q)`` and
    ``H^e = L(sqrt(gamma_e) A, P_n)``.

    Parameters
    ----------
    ss : SteadyState
        Plant matrices and noise covariance (:func:`steady_state`).
    gamma_e : float
        Eavesdropper's dropout probability, in ``[0, 1]``.
    mu : float
        Probability of sending noise, in ``[0, 1]``.

    Returns
    -------
    (n, n) ndarray
    """
    T = np.sqrt(gamma_e) * ss.plant.A
    We = lyapunov_solution(T, ss.P_bar, name="sqrt(gamma_e) A")
    Se = lyapunov_solution(T, ss.plant.Q, name="sqrt(gamma_e) A")
    He = lyapunov_solution(T, ss.P_noise, name="sqrt(gamma_e) A")
    return (1.0 - gamma_e) * (1.0 - mu) * We + gamma_e * Se + (1.0 - gamma_e) * mu * He


@dataclass(frozen=True)
class SeriesResult:
    """A Markov-chain series truncated after ``terms`` terms.

    Attributes
    ----------
    value : (n, n) ndarray
        The truncated sum.
    trace_bound : float
        Rigorous bound on the trace of the neglected tail:
        ``0 <= tr(limit) - tr(value) <= trace_bound`` (the tail is PSD).
    terms : int
        Number of terms summed.
    """

    value: np.ndarray
    trace_bound: float
    terms: int


def _terms_for(rate: float, rtol: float, max_terms: int) -> int:
    if rate <= 0:
        return 1
    return int(min(max_terms, max(1, np.ceil(np.log(rtol) / np.log(rate)))))


def legit_covariance_series(ss: SteadyState, gamma_bar: float, mu: float, *,
                            terms: int | None = None, rtol: float = 1e-14,
                            max_terms: int = 100_000) -> SeriesResult:
    """Lemma 2 by the Markov-chain series of sec:markov, truncated.

    ``sum_j pi_j E[P | G = j]`` with ``pi_j = (1 - a) a^j`` and
    ``E[P | G = j] = A^j P_bar A'^j + sum_{i<j} A^i Q A'^i``.  Every
    conditional term is at most ``P_OP`` (``P_bar <= P_OP``), so the tail after
    ``N`` terms has trace at most ``a^N tr P_OP``.  For ``a = 1`` (``gamma_bar
    = 1`` or ``mu = 1``) the chain has no stationary distribution and the
    limit is ``P_OP``, returned with ``terms = 0``.

    Parameters
    ----------
    terms : int, optional
        Number of terms; default: enough for a tail below ``rtol * tr P_OP``.
    """
    a = float(legit_loss_probability(gamma_bar, mu))
    if a == 1.0:  # no stationary distribution; the limit is P_OP (sec:markov)
        return SeriesResult(value=np.array(ss.P_open_loop), trace_bound=0.0, terms=0)
    N = terms if terms is not None else _terms_for(a, rtol, max_terms)
    A, Q = ss.plant.A, ss.plant.Q
    cond = np.array(ss.P_bar, dtype=float)  # E[P | G = 0]
    total = np.zeros_like(cond)
    weight = 1.0 - a  # pi_0
    for _ in range(N):
        total += weight * cond
        cond = A @ cond @ A.T + Q  # one more dropout: E[P | G = j + 1]
        weight *= a
    return SeriesResult(value=total, trace_bound=a**N * ss.trace_P_open_loop, terms=N)


def eaves_covariance_series(ss: SteadyState, gamma_e: float, mu: float, *,
                            terms: int | None = None, rtol: float = 1e-14,
                            max_terms: int = 100_000) -> SeriesResult:
    """Lemma 3 by the Markov-chain series of sec:markov, truncated.

    Pairs of states ``(2j, 2j + 1)``, ``j`` dropouts after an estimate or a
    noise packet, with ``pi_2j = gamma_e^j (1 - gamma_e)(1 - mu)`` and
    ``pi_2j+1 = gamma_e^j (1 - gamma_e) mu``.  After a noise packet the
    conditional covariance is ``P_OP + A^j Sigma_n A'^j <= (1 + c) P_OP`` in
    trace, with ``c = lambda_max(P_OP^-1 Sigma_n)``, so the tail after ``N``
    pairs has trace at most ``gamma_e^N (1 + mu c) tr P_OP``.

    Parameters
    ----------
    ss : SteadyState
        Plant matrices and noise covariance (:func:`steady_state`).
    gamma_e : float
        Eavesdropper's dropout probability, in ``[0, 1]``.
    mu : float
        Probability of sending noise, in ``[0, 1]``.
    terms : int, optional
        Number of pairs of terms; default: enough for a tail below ``rtol * tr P_OP``.
    rtol, max_terms : float, int, optional
        Target relative tail and a cap on the terms.

    Returns
    -------
    SeriesResult
    """
    ge = float(_closed_probability(gamma_e, "gamma_e"))
    m = float(_closed_probability(mu, "mu"))
    if ge == 1.0:  # no packet ever: the limit is P_OP (sec:markov)
        return SeriesResult(value=np.array(ss.P_open_loop), trace_bound=0.0, terms=0)
    N = terms if terms is not None else _terms_for(ge, rtol, max_terms)
    A, Q = ss.plant.A, ss.plant.Q
    est = np.array(ss.P_bar, dtype=float)  # E[P^e | G^e = 0]
    noi = np.array(ss.P_noise, dtype=float)  # E[P^e | G^e = 1]
    total = np.zeros_like(est)
    weight = 1.0 - ge
    for _ in range(N):
        total += weight * ((1.0 - m) * est + m * noi)
        est = A @ est @ A.T + Q  # dropout after an estimate
        noi = A @ noi @ A.T + Q  # dropout after a noise packet
        weight *= ge
    L = np.linalg.cholesky(ss.P_open_loop)
    c = float(np.max(np.linalg.eigvalsh(np.linalg.solve(L, np.linalg.solve(L, ss.Sigma_noise).T))))
    bound = ge**N * (1.0 + m * max(c, 0.0)) * ss.trace_P_open_loop
    return SeriesResult(value=total, trace_bound=bound, terms=N)


def legit_error_trace(ss: SteadyState, gamma_bar: float | np.ndarray,
                      mu: float | np.ndarray) -> np.ndarray | float:
    """``J(mu) = tr lim E[P_k]`` (eq:tracelegitimate), vectorised over ``mu``.

    ``J = a t_Q(a) + (1 - a) t_Pbar(a)`` with ``t_U(a) = tr L(sqrt(a) A, U)``,
    evaluated for all values at once from one decomposition of ``A``.

    Parameters
    ----------
    gamma_bar : float or ndarray
        User's dropout probability under attack, in ``[0, 1]``.
    mu : float or ndarray
        Noise probability, in ``[0, 1]``; broadcast against ``gamma_bar``.

    Returns
    -------
    J : float or ndarray
        A float for scalar inputs, else the broadcast shape.
    """
    a = legit_loss_probability(gamma_bar, mu)
    t_q = ss.traces.traces(a, ss.plant.Q)
    t_p = ss.traces.traces(a, ss.P_bar)
    J = a * t_q + (1.0 - a) * t_p  # tr(a S + (1 - a) W)
    require_finite(J, "the user's J", _RESCALE_PLANT)
    return float(J) if J.ndim == 0 else J


def eaves_error_trace(ss: SteadyState, gamma_e: float | np.ndarray,
                      mu: float | np.ndarray) -> np.ndarray | float:
    """``J_e(mu) = tr lim E[P^e_k]`` (eq:treavesdropper), affine in ``mu``.

    ``J_e = gamma_e t_Q + (1 - gamma_e)((1 - mu) t_Pbar + mu t_Pn)`` with
    ``t_U = tr L(sqrt(gamma_e) A, U)``.

    Parameters
    ----------
    ss : SteadyState
        Plant matrices and noise covariance (:func:`steady_state`).
    gamma_e : float or ndarray
        Eavesdropper's dropout probability, in ``[0, 1]``.
    mu : float or ndarray
        Probability of sending noise, in ``[0, 1]``.

    Returns
    -------
    J_e : float or ndarray
        A float for scalar inputs, else the broadcast shape.
    """
    ge = _closed_probability(gamma_e, "gamma_e")
    m = _closed_probability(mu, "mu")
    t_q = ss.traces.traces(ge, ss.plant.Q)  # tr S^e
    t_p = ss.traces.traces(ge, ss.P_bar)  # tr W^e
    t_n = ss.traces.traces(ge, ss.P_noise)  # tr H^e
    Je = ge * t_q + (1.0 - ge) * ((1.0 - m) * t_p + m * t_n)
    require_finite(Je, "the eavesdropper's J_e", _LOWER_NOISE)
    return float(Je) if np.ndim(Je) == 0 else Je


def mu_open_loop(ss: SteadyState, gamma_e: float | np.ndarray) -> np.ndarray | float:
    """``mu_OP`` of Theorem 1: the ``mu`` with ``J_e(mu_OP) = tr P_OP``.

    ``J_e`` is affine in ``mu``, so ``mu_OP = (tr P_OP - J_e(0)) / (J_e(1) - J_e(0))``.
    ``J_e(1) - tr P_OP = (1 - gamma_e) tr L(sqrt(gamma_e) A, Sigma_n) > 0``
    for any nonzero noise, so ``mu_OP`` lies in ``[0, 1)``.

    Parameters
    ----------
    ss : SteadyState
        Plant matrices and noise covariance (:func:`steady_state`).
    gamma_e : float or ndarray
        Eavesdropper's dropout probability, in ``[0, 1]``.

    Returns
    -------
    mu_OP : float or ndarray

    Raises
    ------
    SpecError
        If the noise covariance is zero (no ``mu`` reaches open loop).
    """
    j0 = np.asarray(eaves_error_trace(ss, gamma_e, 0.0))
    j1 = np.asarray(eaves_error_trace(ss, gamma_e, 1.0))
    slope = j1 - j0
    if np.any(slope <= 0) or np.any(j1 <= ss.trace_P_open_loop):
        hint = ("with 'paper' noise Sigma_n = P_bar, which is almost zero for this almost "
                "noiseless sensor; use encoding.noise = 'matched' or a larger matrix"
                if ss.noise == Noise.PAPER else "use a larger encoding.noise")
        raise SpecError(f"the noise covariance (encoding.noise '{ss.noise}', tr Sigma_n = "
                        f"{float(np.trace(ss.Sigma_noise)):.3g}) is too small to push the "
                        f"eavesdropper above tr P_OP = {ss.trace_P_open_loop:.3g}: no mu reaches "
                        f"open loop; {hint}")
    out = (ss.trace_P_open_loop - j0) / slope
    return float(out) if out.ndim == 0 else out


def paper_mu_open_loop(ss: SteadyState, gamma_e: float) -> float:
    """``mu_OP`` by the formula printed in Theorem 1.

    ``(gamma_e (tr S^e - tr W^e) + tr W^e - tr P_OP) / ((gamma_e - 1)(tr H^e - tr W^e))``.

    Parameters
    ----------
    ss : SteadyState
        Plant matrices and noise covariance (:func:`steady_state`).
    gamma_e : float
        Eavesdropper's dropout probability, in ``(0, 1)``.

    Returns
    -------
    float
    """
    T = np.sqrt(gamma_e) * ss.plant.A
    tW = ss.trace(lyapunov_solution(T, ss.P_bar, name="sqrt(gamma_e) A"))
    tS = ss.trace(lyapunov_solution(T, ss.plant.Q, name="sqrt(gamma_e) A"))
    tH = ss.trace(lyapunov_solution(T, ss.P_noise, name="sqrt(gamma_e) A"))
    num = gamma_e * (tS - tW) + tW - ss.trace_P_open_loop
    return float(num / ((gamma_e - 1.0) * (tH - tW)))
