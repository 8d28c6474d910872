"""Steady-state expectations over Gilbert-Elliott channels: coupled Lyapunov equations.

With a Markov loss chain the covariances ``P_k`` (user) and ``P^e_k``
(eavesdropper) follow a Markov jump linear system.  The joint second
moments ``X_s = lim E[P_k 1{s_k = s}]`` satisfy (docs/theory.md §10)

    X_s = c_s A (sum_r p_rs X_r) A' + pi_s (c_s Q + (1 - c_s) V)

with ``c_s`` the probability of no usable packet in state ``s`` and ``V`` what
a usable packet gives: ``c_s = l_s + (1 - l_s) mu``, ``V = P_bar`` for the
user (Lemma 2); ``c_s = l_s``, ``V = (1 - mu) P_bar + mu P_n`` for the
eavesdropper (Lemma 3).  ``J = tr(X_good + X_bad)``.  One linear system of
size ``2 n^2`` (Kronecker form) solves them; the fixed-point iteration is
the series form, with a rigorous bound on its tail.  They are finite iff the
coupled operator ``X -> (c_s A (sum_r p_rs X_r) A')_s`` has spectral radius
``rho(diag(c) P') rho(A)^2 < 1``.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from eavesguard.models.base.errors import InaccurateSolutionWarning, SolverFailure, SpecError
from eavesguard.models.base.records import record_dict
from eavesguard.models.base.tolerances import (
    EIGVEC_COND_MAX,
    LYAPUNOV_WARN_RTOL,
    RESIDUAL_RTOL,
    STABILITY_MARGIN,
    TINY,
)
from eavesguard.models.base.validation import require_finite, spectral_radius
from eavesguard.models.expectations.steady import SeriesResult, SteadyState, weighted_trace
from eavesguard.models.linalg.coupled import refined_coupled
from eavesguard.models.linalg.doubled import dd_add, dd_scale
from eavesguard.models.system.gilbert_elliott import GilbertElliott

__all__ = [
    "CoupledLyapunov",
    "UnboundedExpectationError",
    "coupled_operator_radius",
    "solve_coupled_lyapunov",
    "coupled_lyapunov_series",
    "markov_legit_covariances",
    "markov_eaves_covariances",
    "markov_legit_error_trace",
    "markov_eaves_error_trace",
    "markov_mu_open_loop",
    "markov_legit_series",
    "markov_eaves_series",
]


class UnboundedExpectationError(SpecError):
    """The coupled Lyapunov equations have no bounded solution (docs/theory.md §10)."""


@dataclass(frozen=True)
class CoupledLyapunov:
    """Solution of the coupled Lyapunov equations of one channel.

    Attributes
    ----------
    X : (S, n, n) ndarray
        ``X[s] = lim E[P 1{s_k = s}]``, one matrix per channel state.
    stationary : (S,) ndarray
        Stationary distribution of the chain.
    spectral_radius : float
        ``rho`` of the coupled operator; the expectations are finite iff it is ``< 1``.
    residual : float
        Relative residual of the coupled equations after the solve.
    """

    X: np.ndarray
    stationary: np.ndarray
    spectral_radius: float
    residual: float
    weight: np.ndarray | None = field(default=None, repr=False, metadata={"json": False})

    @property
    def margin(self) -> float:
        """Boundedness margin ``1 - rho`` (positive: finite expectations)."""
        return 1.0 - self.spectral_radius

    @property
    def total(self) -> np.ndarray:
        """``lim E[P] = sum_s X_s``."""
        return self.X.sum(axis=0)

    @property
    def trace(self) -> float:
        """``J = tr sum_s X_s`` (``tr(W sum_s X_s)`` with the plant's weight, §11.3)."""
        return weighted_trace(self.weight, self.total)

    def conditional(self) -> np.ndarray:
        """``E[P | s] = X_s / pi_s`` (``nan`` for a state of probability 0)."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return self.X / self.stationary[:, None, None]

    def __str__(self) -> str:
        return f"CoupledLyapunov(trace = {self.trace:.6g}, rho = {self.spectral_radius:.4g})"

    def to_dict(self) -> dict:
        """JSON-ready form (the fields, and the margin)."""
        return {**record_dict(self), "margin": self.margin}


def coupled_operator_radius(A: np.ndarray, c: np.ndarray, P: np.ndarray) -> float:
    """``rho`` of ``X -> (c_s A (sum_r P[r, s] X_r) A')_s``: ``rho(diag(c) P') rho(A)^2``.

    The operator is ``(diag(c) P') kron (A kron A)`` on the stacked ``vec X_s``,
    whose eigenvalues are products of the factors' eigenvalues.
    """
    return spectral_radius(np.diag(c) @ P.T) * spectral_radius(A) ** 2


def _operator(A: np.ndarray, c: np.ndarray, P: np.ndarray, X: np.ndarray) -> np.ndarray:
    mixed = np.einsum("rs,rij->sij", P, X)  # sum_r p_rs X_r
    return c[:, None, None] * (A @ mixed @ A.T)  # c_s A (.) A'


def _check_bounded(rho: float, what: str, c: np.ndarray, P: np.ndarray, A: np.ndarray) -> None:
    if not rho < 1.0 - STABILITY_MARGIN:
        raise UnboundedExpectationError(
            f"{what} is unbounded: the coupled Lyapunov operator has spectral radius "
            f"rho(diag(c) P') rho(A)^2 = {spectral_radius(np.diag(c) @ P.T):.6g} x "
            f"{spectral_radius(A):.6g}^2 = {rho:.6g} >= 1 (the expectation is finite iff this "
            "is below 1)")


def solve_coupled_lyapunov(A: np.ndarray, c: np.ndarray, P: np.ndarray, R: np.ndarray, *,
                           what: str = "the expectation") -> tuple[np.ndarray, float, float]:
    """Solve ``X_s = c_s A (sum_r P[r, s] X_r) A' + R_s`` as one linear system.

    Parameters
    ----------
    A : (n, n) ndarray
        Plant matrix.
    c : (S,) ndarray
        Per-state factors (no-packet probabilities).
    P : (S, S) ndarray
        Transition matrix ``P[r, s] = P(s | r)``.
    R : (S, n, n) ndarray or (hi, lo) pair of them
        Right-hand sides (a double-double pair is refined against exactly).
    what : str, optional
        What is solved, for messages.

    Returns
    -------
    X : (S, n, n) ndarray
    rho : float
        Spectral radius of the coupled operator.
    residual : float
        Relative residual.

    Raises
    ------
    UnboundedExpectationError
        If ``rho >= 1`` (the series diverges).
    SolverFailure
        If the residual exceeds ``RESIDUAL_RTOL``.
    """
    S, n = len(c), A.shape[0]
    rho = coupled_operator_radius(A, c, P)
    _check_bounded(rho, what, c, P, A)
    M = np.eye(S * n * n) - np.kron(np.diag(c) @ P.T, np.kron(A, A))  # I - T, Kronecker form
    # solve for R / 2^e (exact, the same bits) so that huge covariances cannot overflow
    hi, lo = R if isinstance(R, tuple) else (np.asarray(R, dtype=float), np.zeros(np.shape(R)))
    scale = 2.0 ** np.floor(np.log2(max(float(np.max(np.abs(hi))), TINY)))
    Rs = (hi / scale, lo / scale)
    lu = scipy.linalg.lu_factor(M)
    X = scipy.linalg.lu_solve(lu, Rs[0].reshape(-1)).reshape(S, n, n)
    X, res, bound = refined_coupled(np.asarray(A, dtype=float), np.asarray(c, dtype=float),
                                    np.asarray(P, dtype=float), Rs,
                                    0.5 * (X + np.swapaxes(X, 1, 2)), lu)
    X = require_finite(X * scale, what, "use a smaller encoding.noise")
    if not res <= RESIDUAL_RTOL:
        raise SolverFailure(f"coupled Lyapunov solve for {what} has relative residual {res:.3g} "
                            f"> {RESIDUAL_RTOL:g}; the chain is too close to unbounded")
    if not bound <= LYAPUNOV_WARN_RTOL:
        txt = f"{bound:.3g}" if np.isfinite(bound) else "inf (no digit is proven)"
        warnings.warn(f"coupled Lyapunov solve for {what}: relative error at most {txt} "
                      f"(a bound from the residual in double-double; above "
                      f"{LYAPUNOV_WARN_RTOL:g}): A is so ill-conditioned (eigenvectors "
                      "nearly parallel) that double precision cannot do better",
                      InaccurateSolutionWarning, stacklevel=2)
    return X, rho, res


def coupled_lyapunov_series(A: np.ndarray, c: np.ndarray, P: np.ndarray, R: np.ndarray,
                            bound: np.ndarray, *, rtol: float = 1e-13,
                            max_terms: int = 200_000) -> SeriesResult:
    """The series ``X = sum_j T^j(R)`` by fixed-point iteration, with a tail bound.

    ``T`` is a positive operator, so the partial sums increase to ``X``; for
    any ``B >= X`` the tail after ``N`` terms is ``T^N(X) <= T^N(B)``, whose
    trace is the returned bound.

    Parameters
    ----------
    A, c, P, R
        As for :func:`solve_coupled_lyapunov`.
    bound : (S, n, n) ndarray
        A known upper bound ``B >= X`` (e.g. ``pi_s P_OP`` for the user).
    rtol : float, optional
        Stop when the tail bound is below ``rtol`` times the partial trace.
    max_terms : int, optional
        Cap on the terms.

    Returns
    -------
    SeriesResult
        ``value`` of shape ``(S, n, n)``.
    """
    rho = coupled_operator_radius(A, c, P)
    _check_bounded(rho, "the series", c, P, A)
    total, term, tail = np.zeros_like(R), np.array(R, dtype=float), np.array(bound, dtype=float)
    for k in range(1, max_terms + 1):
        total += term  # partial sum of T^j(R)
        term = _operator(A, c, P, term)
        tail = _operator(A, c, P, tail)  # T^k(B) bounds the neglected tail
        bound_tr = float(np.trace(tail.sum(axis=0)))
        if bound_tr <= rtol * float(np.trace(total.sum(axis=0))):
            return SeriesResult(value=total, trace_bound=bound_tr, terms=k)
    return SeriesResult(value=total, trace_bound=bound_tr, terms=max_terms)


def _point(chain: GilbertElliott) -> GilbertElliott:
    if chain.is_interval:
        raise SpecError(f"{chain.name} has interval probabilities; expectations need a point "
                        "chain (its nominal() or one of its vertices())")
    return chain


def _legit_data(ss: SteadyState, chain: GilbertElliott, mu: float):
    ch = _point(chain)
    pi, loss = ch.stationary, ch.losses
    c = loss + (1.0 - loss) * mu  # no estimate: lost, or noise (eq:scheme)
    R = _dd_rhs([(pi * c, ss.plant.Q), (pi * (1.0 - c), ss.P_bar)])
    bound = pi[:, None, None] * ss.P_open_loop  # P_k <= P_OP on every path
    return c, ch.transition_matrix, R, bound, pi


def _dd_rhs(terms: list) -> tuple[np.ndarray, np.ndarray]:
    """``R_s = sum_k a_ks M_k`` in double-double (``M_k >= 0``; issue 24).

    Summed in double, ``(1 - l) P_n + l Q`` with ``cond(P_n) = 1e12`` rounds by
    ``eps |P_n|``, which is not small against ``R`` in the Loewner order and is
    amplified by an ill-conditioned ``A``.  The rounding of each coefficient
    ``a_ks`` only scales a positive term (a relative error ``eps`` of the result).
    """
    mats = [np.asarray(M, dtype=float) for _, M in terms]
    # by 2^-e (exact) first: Dekker's splitting multiplies by 2^27 + 1 and would overflow
    top = max(float(np.max(np.abs(M))) for M in mats)
    scale = 2.0 ** np.floor(np.log2(top)) if np.isfinite(top) and top > TINY else 1.0
    acc = None
    for (a, _), M in zip(terms, mats, strict=True):
        term = dd_scale(np.asarray(a, dtype=float)[:, None, None],
                        (M[None] / scale, np.zeros((1,) + M.shape)))
        acc = term if acc is None else dd_add(acc, term)
    assert acc is not None  # at least one term
    with np.errstate(over="ignore"):  # an overflow is refused by the solve's finiteness check
        return acc[0] * scale, acc[1] * scale


def _noise_ratio(ss: SteadyState) -> float:
    L = np.linalg.cholesky(ss.P_open_loop)
    W = np.linalg.solve(L, np.linalg.solve(L, ss.Sigma_noise).T)
    return max(float(np.max(np.linalg.eigvalsh(0.5 * (W + W.T)))), 0.0)


def _eaves_data(ss: SteadyState, chain: GilbertElliott, mu: float):
    ch = _point(chain)
    pi, loss = ch.stationary, ch.losses
    w = pi * (1.0 - loss)  # estimate or noise accepted: (1 - mu) P_bar + mu P_n
    R = _dd_rhs([(pi * loss, ss.plant.Q), (w * (1.0 - mu), ss.P_bar), (w * mu, ss.P_noise)])
    bound = pi[:, None, None] * (1.0 + mu * _noise_ratio(ss)) * ss.P_open_loop
    return loss, ch.transition_matrix, R, bound, pi


def _solved(ss: SteadyState, data: tuple, what: str) -> CoupledLyapunov:
    c, P, R, _, pi = data
    X, rho, res = solve_coupled_lyapunov(ss.plant.A, c, P, R, what=what)
    return CoupledLyapunov(X=X, stationary=pi, spectral_radius=rho, residual=res,
                           weight=ss.plant.W)


def markov_legit_covariances(ss: SteadyState, chain: GilbertElliott,
                             mu: float) -> CoupledLyapunov:
    """The user's ``X_s = lim E[P_k 1{s_k = s}]`` under a Markov channel (Lemma 2's analogue).

    Parameters
    ----------
    ss : SteadyState
        Plant matrices (:func:`models.expectations.steady.steady_state`).
    chain : GilbertElliott
        The user's chain under attack (point probabilities).
    mu : float
        Probability of sending noise, in ``[0, 1]``.

    Returns
    -------
    CoupledLyapunov
    """
    return _solved(ss, _legit_data(ss, chain, mu), "the user's E[P]")


def markov_eaves_covariances(ss: SteadyState, chain: GilbertElliott,
                             mu: float) -> CoupledLyapunov:
    """The eavesdropper's ``Y_s = lim E[P^e_k 1{s_k = s}]`` (Lemma 3's analogue).

    Parameters
    ----------
    ss : SteadyState
        Plant matrices and noise covariance.
    chain : GilbertElliott
        The eavesdropper's chain (point probabilities).
    mu : float
        Probability of sending noise, in ``[0, 1]``.

    Returns
    -------
    CoupledLyapunov
    """
    return _solved(ss, _eaves_data(ss, chain, mu), "the eavesdropper's E[P^e]")


def markov_legit_series(ss: SteadyState, chain: GilbertElliott, mu: float,
                        **options) -> SeriesResult:
    """The user's ``X_s`` by the series (iteration) form, tail bounded by ``T^N(pi P_OP)``."""
    c, P, R, bound, _ = _legit_data(ss, chain, mu)
    return coupled_lyapunov_series(ss.plant.A, c, P, R[0] + R[1], bound, **options)


def markov_eaves_series(ss: SteadyState, chain: GilbertElliott, mu: float,
                        **options) -> SeriesResult:
    """The eavesdropper's ``Y_s`` by the series form, tail bounded by
    ``T^N(pi (1 + mu c) P_OP)``, ``c = lambda_max(P_OP^-1 Sigma_n)``."""
    c, P, R, bound, _ = _eaves_data(ss, chain, mu)
    return coupled_lyapunov_series(ss.plant.A, c, P, R[0] + R[1], bound, **options)


def _well_conditioned(A: np.ndarray) -> bool:
    """Eigenvectors of ``A`` within ``EIGVEC_COND_MAX``: the plain Kronecker solve is accurate."""
    cond = np.linalg.cond(np.linalg.eig(A)[1])
    return bool(np.isfinite(cond) and cond <= EIGVEC_COND_MAX)


def markov_legit_error_trace(ss: SteadyState, chain: GilbertElliott,
                             mu: float | np.ndarray) -> float | np.ndarray:
    """``J(mu) = tr sum_s X_s`` under a Markov channel, for one or many ``mu``.

    Parameters
    ----------
    ss : SteadyState
        Plant matrices.
    chain : GilbertElliott
        The user's chain under attack.
    mu : float or ndarray
        Noise probabilities in ``[0, 1]``.

    Returns
    -------
    float or ndarray

    Notes
    -----
    Arrays are solved as batches of the ``2 n^2`` Kronecker systems when ``A``
    has well-conditioned eigenvectors; otherwise each ``mu`` goes through the
    refined single-``mu`` path (:func:`markov_legit_covariances`, with its residual
    check and proven bound, docs/theory.md §10.2).
    """
    mus = np.asarray(mu, dtype=float)
    if mus.ndim == 0:
        return markov_legit_covariances(ss, chain, float(mus)).trace
    flat = mus.ravel()
    A, n = ss.plant.A, ss.plant.n
    P = _legit_data(ss, chain, 0.0)[1]  # checks the chain is a point chain
    if not _well_conditioned(A):  # the batched Kronecker solve would lose digits (issue 24)
        return np.array([markov_legit_covariances(ss, chain, float(x)).trace
                         for x in flat]).reshape(mus.shape)
    loss, pi = chain.losses, chain.stationary
    kron_aa = np.kron(A, A)
    size = 2 * n * n
    out = np.empty(flat.size)
    step = max(1, int(4e6 // size**2))  # batches of about 32 MB
    for i in range(0, flat.size, step):
        m = flat[i:i + step]
        cs = loss[None, :] + (1.0 - loss[None, :]) * m[:, None]  # c_s(mu)
        if np.max(cs) * spectral_radius(A) ** 2 >= 1.0 - STABILITY_MARGIN:
            return np.array([markov_legit_covariances(ss, chain, float(x)).trace
                             for x in flat]).reshape(mus.shape)  # the checked path raises
        T = np.einsum("ks,rs,ij->ksirj", cs, P, kron_aa).reshape(m.size, size, size)
        rhs = pi[None, :, None, None] * (cs[:, :, None, None] * ss.plant.Q
                                         + (1.0 - cs)[:, :, None, None] * ss.P_bar)
        X = np.linalg.solve(np.eye(size) - T, rhs.reshape(m.size, size, 1))[..., 0]
        Xs = X.reshape(m.size, 2, n, n)
        W = ss.plant.W  # tr(W (X_g + X_b)), docs/theory.md §11.3
        out[i:i + step] = (np.einsum("ksii->k", Xs) if W is None
                           else np.einsum("ij,ksji->k", W, Xs))
    return out.reshape(mus.shape)


def markov_eaves_error_trace(ss: SteadyState, chain: GilbertElliott,
                             mu: float | np.ndarray) -> float | np.ndarray:
    """``J_e(mu)`` under a Markov channel: affine in ``mu`` (docs/theory.md §10).

    The coupled operator of the eavesdropper does not involve ``mu`` and the
    right-hand side is affine in it, so two solves give every ``mu``.

    Parameters
    ----------
    ss : SteadyState
        Plant matrices and noise covariance.
    chain : GilbertElliott
        The eavesdropper's chain.
    mu : float or ndarray
        Noise probabilities in ``[0, 1]``.

    Returns
    -------
    float or ndarray
    """
    j0 = markov_eaves_covariances(ss, chain, 0.0).trace
    j1 = markov_eaves_covariances(ss, chain, 1.0).trace
    out = j0 + np.asarray(mu, dtype=float) * (j1 - j0)
    return float(out) if np.ndim(out) == 0 else out


def never_receives(chain: GilbertElliott) -> str:
    """The message for an eavesdropper chain that loses every packet (stationary loss 1)."""
    return (f"{chain.name} loses every packet (stationary loss 1, loss = "
            f"[{chain.loss_good:g}, {chain.loss_bad:g}]): that eavesdropper never receives one, "
            "so J_e = tr P_OP for every mu and no mu_OP exists (it is already at open loop "
            "without noise); give the eavesdropper a channel that receives something")


def markov_mu_open_loop(ss: SteadyState, chain: GilbertElliott) -> float:
    """``mu_OP`` (Theorem 1) under a Markov eavesdropper channel: ``J_e(mu_OP) = tr P_OP``.

    Parameters
    ----------
    ss : SteadyState
        Plant matrices and noise covariance.
    chain : GilbertElliott
        The eavesdropper's chain.

    Returns
    -------
    float

    Raises
    ------
    SpecError
        If even ``mu = 1`` leaves the eavesdropper below ``tr P_OP``.
    """
    if not chain.is_interval and bool(np.all(chain.losses == 1.0)):
        raise SpecError(never_receives(chain))
    j0 = markov_eaves_covariances(ss, chain, 0.0).trace
    j1 = markov_eaves_covariances(ss, chain, 1.0).trace
    if not j1 > ss.trace_P_open_loop or not j1 > j0:
        raise SpecError(f"the noise covariance (encoding.noise '{ss.noise}') is too small to push "
                        f"the eavesdropper on {chain.name} above tr P_OP = "
                        f"{ss.trace_P_open_loop:.3g} (J_e(1) = {j1:.3g}): no mu reaches open "
                        "loop; use a larger encoding.noise")
    return float((ss.trace_P_open_loop - j0) / (j1 - j0))
