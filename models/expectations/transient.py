"""Exact expected covariances through the attack and the alarm (docs/theory.md §9).

The time line is the Monte Carlo engine's (:mod:`models.montecarlo.engine`,
:mod:`models.expectations.trajectory`), ``k = 0 .. steps-1``:

* the user's channel drops a packet with probability ``gamma`` for
  ``k < attack_time`` and ``gamma_bar`` from ``attack_time`` on;
* the Shiryaev detector consumes ``lambda_k`` for ``k >= 1`` (``lambda_0``
  is not observed) and alarms at ``tau``, the first ``k >= 1`` with
  ``M_k <= h`` (eq:stop); the encoding (eq:scheme) is on from ``tau + 1``;
* the eavesdropper receives nothing before ``attack_time``, then drops with
  probability ``gamma_e``.

The expectations are over the channels, the indicator **and** the alarm time.

*User.*  Its losses drive both its covariance and the detector.  Given the
outcome ``(lambda_k, u_k)`` the update of ``P_k`` is affine (``P_k = P^s_k``
when the estimate arrives, ``A P_{k-1} A' + Q`` otherwise, eq:estlegitimate)
and the detector's grid cell moves with the same ``lambda_k``
(:class:`models.detection.log_odds_grid.LogOddsGrid`).  So the moments
``X_k(c) = E[P_k 1{L_k in cell c, tau > k}]`` obey, with ``q_k = 1 - P(loss)``
and the unweighted moves ``S_1`` (received) and ``S_0`` (lost) of the grid::

    v_k = q_k S_1 v_{k-1} + (1 - q_k) S_0 v_{k-1}
    X_k = q_k (S_1 v_{k-1}) P^s_k + (1 - q_k) S_0 (A X_{k-1} A' + Q v_{k-1})

(before the alarm the encoding is off, so an arrival is an estimate); the
absorbed rows give ``P(tau = k)`` and ``E[P_k 1{tau = k}]``.  After the
alarm the detector no longer matters and, with ``a_k = 1 - q_k (1 - mu)``::

    W_k = E[P_k 1{tau < k}] = (1 - a_k) P(tau < k) P^s_k
                              + a_k (A E[P_{k-1} 1{tau <= k-1}] A' + Q P(tau < k))

The grid pass (:func:`alarm_stream`) does not depend on ``mu``; the
post-alarm recursion is cheap and is run for many ``mu`` at once.

*Eavesdropper.*  Its channel is independent of the user's losses, hence of
``tau``: ``E[P^e_k] = sum_t P(tau = t) E[P^e_k | tau = t]``, each term the
finite-horizon recursion of :mod:`models.expectations.trajectory` with the encoding on
from ``t + 1``.  That recursion is affine in the encoding indicator, so the
mixture is the same recursion with the noise probability ``mu P(tau < k)``
(computed here in one pass; the tests check it against the explicit mixture).

*Independence shortcut.*  The same substitution for the user (noise with
probability ``mu P(tau < k)``) treats ``P_k`` and ``tau`` as independent; it
is biased, because the alarm comes after a burst of losses, when ``P_k`` is
large (:func:`independent_legit_traces`, for comparison only).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike
from scipy.special import logit

from eavesguard.models.base.errors import SpecError
from eavesguard.models.base.validation import as_positive_int, as_probability, present
from eavesguard.models.detection.log_odds_grid import LogOddsGrid
from eavesguard.models.detection.pair_grid import PairGrid
from eavesguard.models.detection.shiryaev import DetectorParameters
from eavesguard.models.expectations.steady import SteadyState
from eavesguard.models.expectations.trajectory import sensor_covariances

__all__ = ["AlarmStream", "alarm_stream", "check_horizon", "check_transient_size",
           "MAX_TRANSIENT_WORK", "legit_traces", "eaves_traces",
           "independent_legit_traces", "TRANSIENT_GRID", "SURVIVAL_FLOOR"]

#: Default log-odds grid cells of the transient; coarser than the threshold design's 8192:
#: every cell carries an ``n x n`` moment, and on the paper's example the per-step traces
#: at 2048 cells differ from those at 8192 by about 3e-6 (2e-4 relative), far below the
#: standard error of a 10^5-path Monte Carlo (benchmarks/transient.md).
TRANSIENT_GRID = 2048
#: Most work of one grid pass, ``steps x grid cells x n^2``: 200,000 steps of a two-state
#: plant on the default grid.  Measured: 40,000 steps of the paper's plant take 10 s over
#: the start-up with the error estimate (2048 + 1024 + 512 cells), 5.7e7 cell-moments/s.
MAX_TRANSIENT_WORK = 200_000 * TRANSIENT_GRID * 4
TRANSIENT_CELL_RATE = 5.7e7
#: Surviving (not yet alarmed) mass below which the grid pass stops: the remaining
#: contributions are below the rounding of the totals (which are of order one).
SURVIVAL_FLOOR = 1e-18


@dataclass(frozen=True)
class AlarmStream:
    """What the grid pass of the detector gives, independent of ``mu``.

    Attributes
    ----------
    alarm_pmf : (steps,) ndarray
        ``P(tau = k)`` (index ``k``; ``0`` at ``k = 0``).
    survival : (steps,) ndarray
        ``P(tau > k)``.
    alarm_moment, surviving_moment : (steps, n, n) ndarray
        ``E[P_k 1{tau = k}]`` and ``E[P_k 1{tau > k}]`` (encoding still off).
    received : (steps,) ndarray
        ``q_k``, the user's arrival probability at step ``k``.
    state_cov, sensor_cov : (steps, n, n) ndarray
        ``Pi_k`` and ``P^s_k`` (:func:`models.expectations.trajectory.sensor_covariances`).
    attack_time, steps, grid : int
    h, kappa, gamma, gamma_bar : float
    user_prior : (n, n) ndarray or None
        The user's error covariance at ``k = 0`` without a packet (``None``: ``Pi_0``).
        An unstable plant (docs/theory.md §13, "Transient"): ``A X A' + Q`` with ``X``
        the user's steady covariance before the attack, so ``E[P_0] = X``.
    public_branch : bool
        An unstable plant: ``Pi_k`` is the state's covariance given the public branch
        point ``x_s(attack_time - 1)``, and the eavesdropper's error before the attack
        is ``tr Pi_k = tr P_bar`` (it starts from the branch point).
    """

    alarm_pmf: np.ndarray = field(repr=False)
    survival: np.ndarray = field(repr=False)
    alarm_moment: np.ndarray = field(repr=False)
    surviving_moment: np.ndarray = field(repr=False)
    received: np.ndarray = field(repr=False)
    state_cov: np.ndarray = field(repr=False)
    sensor_cov: np.ndarray = field(repr=False)
    attack_time: int
    steps: int
    grid: int
    h: float
    kappa: float
    gamma: float
    gamma_bar: float
    user_prior: np.ndarray | None = field(default=None, repr=False)
    public_branch: bool = False

    @property
    def alarmed_before(self) -> np.ndarray:
        """``P(tau < k)``, the probability that the encoding is on at step ``k``."""
        out = np.zeros(self.steps)
        out[1:] = np.cumsum(self.alarm_pmf)[:-1]
        return out


def check_transient_size(steps: int, n: int, grid: int = TRANSIENT_GRID) -> None:
    """Refuse a transient whose grid pass would not finish in reasonable time, before it starts.

    Every step moves an ``n x n`` moment through each of the ``grid`` cells,
    so the work is ``steps * grid * n^2``; :data:`MAX_TRANSIENT_WORK` is
    200,000 steps of a two-state plant on the default grid (about 30 s, and
    as much again for the grid error estimate).  Memory is small
    (``O(steps n^2)``): time is the limit.

    Raises
    ------
    SpecError
        Naming the horizon, the limit and the longest horizon at this ``n`` and grid.
    """
    work = steps * grid * n * n
    if work > MAX_TRANSIENT_WORK:
        longest = MAX_TRANSIENT_WORK // (grid * n * n)
        raise SpecError(
            f"detector.horizon = {steps:,} steps is too long for the exact transient: "
            f"{steps:,} steps x {grid:,} grid cells x n^2 = {n * n} is {work:.3g}, above the "
            f"limit of {MAX_TRANSIENT_WORK:.3g} (about "
            f"{MAX_TRANSIENT_WORK / TRANSIENT_CELL_RATE:.0f} s at {TRANSIENT_CELL_RATE:.2g} "
            "cell-moments/s); the longest horizon at this plant "
            f"size is {longest:,} steps: lower detector.horizon (the window metrics need only "
            "attack_time + design.window steps)")


def check_horizon(attack_time: int, steps: int) -> tuple[int, int]:
    """Validated ``(attack_time, steps)``: the attack must fall inside the horizon."""
    steps = as_positive_int(steps, "steps", minimum=2)
    attack = as_positive_int(attack_time, "attack_time", minimum=0)
    if attack >= steps:
        raise SpecError(f"attack_time must be inside the horizon: got attack_time = {attack}, "
                        f"steps = {steps}; use a longer horizon (detector.horizon)")
    return attack, steps


def alarm_stream(ss: SteadyState, *, gamma: float, gamma_bar: float, kappa: float, h: float,
                 attack_time: int, steps: int, grid: int = TRANSIENT_GRID,
                 Sigma0: np.ndarray | None = None, sensor: str = "steady",
                 attack_loss: float | None = None,
                 detector_grid: LogOddsGrid | PairGrid | None = None) -> AlarmStream:
    """Propagate the user's covariance jointly with the detector's grid state.

    Parameters
    ----------
    ss : SteadyState
        Plant, sensor filter, noise covariance.
    gamma, gamma_bar : float
        User's dropout probability before and from ``attack_time`` (eq:legitchannel).
    kappa : float
        Rate of the geometric prior of the Shiryaev detector.
    h : float
        Threshold on the no-change posterior (eq:stop), in ``(0, 1)``.
    attack_time, steps : int
        ``Lambda`` and the horizon (``k = 0 .. steps-1``).
    grid : int, optional
        Cells of the log-odds grid (at least 4; default :data:`TRANSIENT_GRID`).
    Sigma0, sensor : optional
        Initial state covariance and sensor filter, as in
        :func:`models.expectations.trajectory.expected_covariance_trajectory`.
    attack_loss : float, optional
        The attack's true dropout probability ``g`` from ``attack_time`` on, when the
        jammer does not jam at the ``gamma_bar`` the detector assumes (default
        ``gamma_bar``; docs/theory.md §12.2).
    detector_grid : optional
        A prebuilt detector grid with the interface of
        :class:`~eavesguard.models.detection.log_odds_grid.LogOddsGrid` (``N``, ``dx``,
        ``start``, ``move``), e.g. the product grid of a robust detector
        (:class:`~eavesguard.models.detection.pair_grid.PairGrid`); then ``kappa``,
        ``h`` and ``gamma_bar`` only label the result.

    Returns
    -------
    AlarmStream
    """
    attack, steps = check_horizon(attack_time, steps)
    check_transient_size(steps, ss.plant.A.shape[0], as_positive_int(grid, "grid", minimum=4))
    params = DetectorParameters(gamma, gamma_bar, kappa)
    c = float(logit(as_probability(h, "h")))
    g = (LogOddsGrid(params, c, as_positive_int(grid, "grid", minimum=4))
         if detector_grid is None else detector_grid)
    A, Q = ss.plant.A, ss.plant.Q
    n = A.shape[0]
    if ss.stable:
        Pi, Ps = sensor_covariances(ss, steps, Sigma0=Sigma0, sensor=sensor)
        prior = Pi[0]
    else:  # docs/theory.md §13, "Transient"
        Pi, Ps, prior = unstable_covariances(ss, steps, attack, params.gamma, Sigma0=Sigma0,
                                             sensor=sensor)
    after = params.gamma_bar if attack_loss is None else as_probability(attack_loss,
                                                                         "attack_loss")
    q = np.where(np.arange(steps) < attack, 1.0 - params.gamma, 1.0 - after)
    pmf, surv = np.zeros(steps), np.zeros(steps)
    alarm_mom, surv_mom = np.zeros((steps, n, n)), np.zeros((steps, n, n))
    P0 = q[0] * Ps[0] + (1.0 - q[0]) * prior  # k = 0: no detector step, no encoding
    surv[0], surv_mom[0] = 1.0, P0
    v, X = np.zeros(g.N), np.zeros((g.N, n, n))
    for lam, mass, mom in ((True, q[1], q[1] * Ps[1]),
                           (False, 1.0 - q[1], (1.0 - q[1]) * (A @ P0 @ A.T + Q))):
        absorbed, weights = g.start(lam) if np.all(g.dx > 0) else (True, None)
        if absorbed:  # alarm at k = 1
            pmf[1] += mass
            alarm_mom[1] += mom
        else:
            weights = present(weights, "the start weights of a window")
            v += mass * weights
            X += weights[:, None, None] * mom
    surv[1], surv_mom[1] = v.sum(), X.sum(axis=0)
    if np.all(g.dx > 0):
        _propagate(g, v, X, A, Q, Ps, q, pmf, surv, alarm_mom, surv_mom)
    return AlarmStream(alarm_pmf=pmf, survival=surv, alarm_moment=alarm_mom,
                       surviving_moment=surv_mom, received=q, state_cov=Pi, sensor_cov=Ps,
                       attack_time=attack, steps=steps, grid=g.N, h=float(h),
                       kappa=params.kappa, gamma=params.gamma, gamma_bar=params.gamma_bar,
                       user_prior=None if ss.stable else prior, public_branch=not ss.stable)


def unstable_covariances(ss: SteadyState, steps: int, attack: int, gamma: float, *,
                         Sigma0: np.ndarray | None = None, sensor: str = "steady"
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``Pi_k``, ``P^s_k`` and the user's prior at ``k = 0`` for an unstable plant.

    docs/theory.md §13, "Transient": the user runs in its steady regime before the attack
    (``gamma rho(A)^2 < 1``, Lemma 2's ``X`` at ``gamma``, ``mu = 0``), so its prior
    at ``k = 0`` is ``A X A' + Q``; the sensor's filter is steady (``P^s_k = P_bar``);
    ``Pi_k = P_bar`` up to ``attack - 1`` (the public branch point) and
    ``Pi_k = A Pi_(k-1) A' + Q`` after it.

    Raises
    ------
    SpecError
        ``Sigma0`` or a time-varying sensor given, the user unbounded before the attack,
        or a horizon whose ``tr Pi_k`` would leave the float64 range.
    """
    from eavesguard.models.expectations.steady import expected_legit_covariance
    from eavesguard.models.expectations.unstable import horizon_limit

    name, rho = ss.plant.name, ss.plant.spectral_radius
    if Sigma0 is not None or sensor != "steady":
        raise SpecError(f"the transient of the unstable plant '{name}' starts from the user's "
                        "steady regime: drop plant.Sigma0 and the time-varying sensor")
    if gamma * rho * rho >= 1.0:
        raise SpecError(f"the user of the unstable plant '{name}' diverges before the attack "
                        f"(gamma rho(A)^2 = {gamma * rho * rho:.4g} >= 1): no transient "
                        "through the attack; a better channel (smaller gamma) is needed")
    top = horizon_limit(ss)
    if steps - attack > top:
        raise SpecError(f"detector.horizon - detector.attack_time = {steps - attack} steps "
                        f"after the attack leave the float64 range for the unstable plant "
                        f"'{name}' (the state's covariance grows like rho(A)^(2k)); at most "
                        f"{top}")
    A, Q = ss.plant.A, ss.plant.Q
    X = expected_legit_covariance(ss, gamma, 0.0)  # Lemma 2 before the attack
    Pi = np.empty((steps,) + A.shape)
    Pi[:max(attack, 1)] = ss.P_bar
    for k in range(max(attack, 1), steps):
        Pi[k] = A @ Pi[k - 1] @ A.T + Q
    Ps = np.broadcast_to(ss.P_bar, Pi.shape).copy()
    return Pi, Ps, A @ X @ A.T + Q


#: Rows per product in :func:`_rows_matmul`: below the size at which OpenBLAS splits a
#: product over threads (``m n k`` of 2^18 for ``n^2 = 16``).
BLAS_ROWS = 512


def _rows_matmul(X: np.ndarray, M: np.ndarray, out: np.ndarray) -> None:
    """``out = X @ M`` in blocks of :data:`BLAS_ROWS` rows, each on one BLAS thread.

    The grid pass multiplies a tall ``(N, n^2)`` array by a small ``(n^2, n^2)`` one at
    every step.  At ``N = 2048`` and ``n = 4`` OpenBLAS runs each product on every core,
    and on a loaded 2-core machine its threads wait for each other: a pass took 9.7 s,
    against 0.26 s on one thread (``benchmarks/report.md``).  Blocks of rows stay under
    its threading threshold and give the same numbers (each row's product is the same).
    """
    for lo in range(0, X.shape[0], BLAS_ROWS):
        np.matmul(X[lo:lo + BLAS_ROWS], M, out=out[lo:lo + BLAS_ROWS])


def _propagate(g: LogOddsGrid | PairGrid, v: np.ndarray, X: np.ndarray, A: np.ndarray,
               Q: np.ndarray, Ps: np.ndarray, q: np.ndarray, pmf: np.ndarray, surv: np.ndarray,
               alarm_mom: np.ndarray, surv_mom: np.ndarray) -> None:
    """Steps ``k = 2 ..`` of the joint recursion of the module docstring (in place)."""
    N, n = X.shape[0], A.shape[0]
    S1, S0 = g.move(True), g.move(False)
    AA, Qv = np.kron(A, A).T, Q.reshape(1, n * n)  # vec(A X A') = (A kron A) vec(X)
    X = X.reshape(N, n * n)
    block = np.empty((N, 1 + n * n))  # [mass | vec(A P A' + Q) per cell], moved by S0
    for k in range(2, q.size):
        m1 = S1 @ v  # mass after an arrival (row 0: absorbed)
        block[:, 0] = v
        _rows_matmul(X, AA, block[:, 1:])
        block[:, 1:] += v[:, None] * Qv  # no estimate: A P A' + Q, per cell
        lost = S0 @ block  # after a loss: mass and moments
        # an arrival before the alarm is an estimate: P_k = P^s_k (eq:estlegitimate)
        Xk = (q[k] * m1[:, None]) * Ps[k].reshape(1, n * n) + (1.0 - q[k]) * lost[:, 1:]
        vk = q[k] * m1 + (1.0 - q[k]) * lost[:, 0]
        pmf[k], alarm_mom[k] = vk[0], Xk[0].reshape(n, n)  # absorbed: tau = k
        v, X = vk[1:], Xk[1:]
        surv[k], surv_mom[k] = v.sum(), X.sum(axis=0).reshape(n, n)
        if surv[k] < SURVIVAL_FLOOR:
            break  # nothing left to alarm: the rest stays zero


def _as_mus(mu: ArrayLike) -> np.ndarray:
    mus = np.atleast_1d(np.asarray(mu, dtype=float))
    if mus.ndim != 1 or not np.all((mus >= 0.0) & (mus < 1.0)):
        bad = mus[~((mus >= 0.0) & (mus < 1.0))]
        raise SpecError(f"mu must be in [0, 1); got {bad.ravel()[0] if bad.size else mu!r}")
    return mus


def legit_traces(stream: AlarmStream, ss: SteadyState, mu: ArrayLike) -> np.ndarray:
    """Exact ``E tr P_k`` for each ``mu`` (the post-alarm recursion of the module docstring).

    Parameters
    ----------
    stream : AlarmStream
        The grid pass at the threshold ``h``.
    ss : SteadyState
        The same plant.
    mu : float or (M,) array_like
        Noise probabilities once the encoding is on, in ``[0, 1)``.

    Returns
    -------
    (M, steps) ndarray
    """
    mus = _as_mus(mu)
    A, Q = ss.plant.A, ss.plant.Q
    n2 = A.size
    AA = np.kron(A, A).T  # vec(A Z A') = (A kron A) vec(Z), on rows
    on = stream.alarmed_before
    Ps = stream.sensor_cov.reshape(-1, n2)
    fixed = _stack_traces(ss, stream.alarm_moment + stream.surviving_moment)
    alarm = stream.alarm_moment.reshape(-1, n2)
    W = ss.plant.W  # tr(W Z) = vec(Z) . vec(W'): the weight of docs/theory.md §11.3
    diag = np.eye(A.shape[0]).reshape(n2) if W is None else np.ascontiguousarray(W.T).reshape(n2)
    out = np.empty((mus.size, stream.steps))
    Z = np.zeros((mus.size, n2))  # vec E[P_{k-1} 1{tau <= k-1}], one row per mu
    for k in range(stream.steps):
        a = (1.0 - stream.received[k] * (1.0 - mus))[:, None]  # no estimate once encoded
        # W_k = (1 - a) P(tau < k) P^s_k + a (A Z A' + Q P(tau < k))
        W = (1.0 - a) * (on[k] * Ps[k]) + a * (Z @ AA + on[k] * Q.reshape(n2))
        out[:, k] = W @ diag
        Z = W + alarm[k]
    return out + fixed  # + tr E[P_k 1{tau = k}] + tr E[P_k 1{tau > k}]


def _shortcut_recursion(stream: AlarmStream, ss: SteadyState, mus: np.ndarray, *,
                        eaves: bool, gamma_e: float = 1.0) -> np.ndarray:
    """The recursion of :mod:`models.expectations.trajectory`, noise probability ``mu P(tau < k)``.

    """
    A, Q = ss.plant.A, ss.plant.Q
    Pi, Ps, on = stream.state_cov, stream.sensor_cov, stream.alarmed_before
    out = np.empty((mus.size, stream.steps))
    start = Pi[0] if stream.user_prior is None or eaves else stream.user_prior
    Y = np.broadcast_to(start, (mus.size,) + A.shape)
    for k in range(stream.steps):
        pred = Y if k == 0 else A @ Y @ A.T + Q  # no usable packet (Pi_0 at k = 0)
        noise = (mus * on[k])[:, None, None]  # P(noise sent at k)
        if not eaves:  # user: E of eq:estlegitimate
            p_est = stream.received[k] * (1.0 - noise)
            Y = p_est * Ps[k] + (1.0 - p_est) * pred
        elif k < stream.attack_time:  # no eavesdropper channel before Lambda
            Y = np.broadcast_to(Pi[k], Y.shape) if stream.public_branch else pred
        else:  # E of eq:esteavesdropper, a noise packet gives Pi_k + Sigma_n
            recv = (1.0 - noise) * Ps[k] + noise * (Pi[k] + ss.Sigma_noise)
            Y = (1.0 - gamma_e) * recv + gamma_e * pred
        out[:, k] = _stack_traces(ss, Y)
    return out


def _stack_traces(ss: SteadyState, X: np.ndarray) -> np.ndarray:
    """``tr(W X_i)`` for a stack of matrices (``tr X_i`` when the plant is unweighted)."""
    W = ss.plant.W
    return np.trace(X, axis1=1, axis2=2) if W is None else np.einsum("ij,kji->k", W, X)


def eaves_traces(stream: AlarmStream, ss: SteadyState, mu: ArrayLike, *,
                 gamma_e: float) -> np.ndarray:
    """Exact ``E tr P^e_k`` for each ``mu``: the finite-horizon recursion mixed over ``tau``.

    Parameters
    ----------
    stream : AlarmStream
    ss : SteadyState
    mu : float or (M,) array_like
    gamma_e : float
        Eavesdropper's dropout probability from ``attack_time`` (eq:eavesdropperchannel).

    Returns
    -------
    (M, steps) ndarray
        Affine in ``mu`` at every step (the law of ``tau`` does not depend on ``mu``).
    """
    ge = as_probability(gamma_e, "gamma_e", low_open=False, high_open=False)
    return _shortcut_recursion(stream, ss, _as_mus(mu), eaves=True, gamma_e=ge)


def independent_legit_traces(stream: AlarmStream, ss: SteadyState,
                             mu: ArrayLike) -> np.ndarray:
    """The user's ``E tr P_k`` if ``P_k`` and ``tau`` were independent (biased; comparison only).

    Returns
    -------
    (M, steps) ndarray
    """
    return _shortcut_recursion(stream, ss, _as_mus(mu), eaves=False)
