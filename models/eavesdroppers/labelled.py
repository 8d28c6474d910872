"""The labelled eavesdropper's exact error ``L_lab(s)``, a certificate (docs/theory.md §5.3).

The *labelled eavesdropper* receives what a real eavesdropper receives (at
most one packet a step, lost with probability ``gamma_e``) and is also told
the track of each received packet (not which track is real) and the branch
point ``x_s(tau - 1)``.  It knows more than any eavesdropper without the key,
so its MMSE error is a floor for all of them, and it is exact for it:
``s = k - tau + 1`` steps after the switch ``tau`` (``s = 0`` is the branch
point itself, ``s = 1`` the step of the switch),

    L_lab(s) = tr Pi_s - tr Vbar_s / (K + 1),
    Pi_0 = P_bar,      Pi_s = A Pi_(s-1) A' + Q,
    Sigma_(-1) = 0,    Sigma_m = A Sigma_(m-1) A' + K_f S K_f',
    Vbar_0 = 0,        Vbar_s = (1 - p) A Vbar_(s-1) A' + p Sigma_(s-1),

with ``p = (1 - gamma_e) / (K + 1)`` the probability that one given track is
received at a step; in steady state ``L_lab = tr P_OP - tr V / (K + 1)``,
``V = (1 - p) A V A' + p (P_OP - P_bar)``.  Over a Gilbert-Elliott
eavesdropper channel the receipt of a track is Markov-modulated and
``Vbar`` becomes one recursion per channel state, coupled by the chain
(docs/theory.md §5.3, "Gilbert-Elliott channels").

The weaker *full-information* floor ``L_K(s)`` (every track at every step,
labelled; :mod:`models.eavesdroppers.decoys`) is ``L_lab`` with ``p = 1``.
"""

from __future__ import annotations

import itertools
import math
import warnings
from typing import Any, NamedTuple

import numpy as np
import scipy.linalg
from scipy.optimize import minimize, minimize_scalar

from eavesguard.models.base.errors import InaccurateSolutionWarning, SolverFailure, SpecError
from eavesguard.models.base.tolerances import LYAPUNOV_WARN_RTOL
from eavesguard.models.base.validation import as_positive_int, as_probability
from eavesguard.models.eavesdroppers.decoys import certificate_bound, certificate_steady
from eavesguard.models.expectations.steady import SteadyState
from eavesguard.models.linalg.doubled import EPS, dd_add, two_sum
from eavesguard.models.linalg.proven import (
    DD,
    DDScalar,
    ProvenTrace,
    dd_mul,
    dd_pair,
    proven_coupled_trace,
)
from eavesguard.models.system.encoding import parse_decoys
from eavesguard.models.system.gilbert_elliott import GilbertElliott
from eavesguard.models.system.interval import Interval

__all__ = ["labelled_floor", "labelled_floor_series", "worst_labelled_floor",
           "settling_steps", "full_information_floor", "full_information_floor_series",
           "track_receipt", "WorstLabelledFloor", "SETTLING_RTOL", "SETTLING_MAX_STEPS",
           "WORST_GRID"]

#: Default tolerance of :func:`settling_steps`: ``|L_lab(s) - L_lab| <= 1 %`` of ``L_lab``.
SETTLING_RTOL = 0.01
#: :func:`settling_steps` gives up after this many steps (``rho(A)`` too close to one).
SETTLING_MAX_STEPS = 1_000_000
#: Points per interval of the dense grid of :func:`worst_labelled_floor`.
WORST_GRID = 129
#: Points per interval dimension of a Gilbert-Elliott box (``9^4`` points for four intervals).
WORST_GRID_BOX = 9


class WorstLabelledFloor(NamedTuple):
    """The smallest labelled floor over a channel interval and where it is.

    Attributes
    ----------
    value : float
        ``min L_lab`` over the interval (steady state).
    gamma_e : float or GilbertElliott
        The eavesdropper channel attaining it (a point channel).
    """

    value: float
    gamma_e: Any


def track_receipt(gamma_e: Any, decoys: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """How one given track reaches the eavesdropper: per-state receipt probabilities.

    Each step the keyed choice sends one of the ``K + 1`` tracks uniformly,
    independently of the channel, so a given track is received in channel
    state ``c`` with probability ``q_c = (1 - l_c) / (K + 1)`` (``l_c`` the
    loss probability in that state).

    Parameters
    ----------
    gamma_e : float or GilbertElliott
        The eavesdropper's loss probability (i.i.d.), or a point
        Gilbert-Elliott chain (docs/theory.md §10).
    decoys : int
        ``K >= 1``.

    Returns
    -------
    q : (S,) ndarray
        Receipt probability of one track in each channel state (``S = 1`` i.i.d.).
    P : (S, S) ndarray
        Transition matrix ``P[r, c] = P(c_k = c | c_(k-1) = r)``.
    pi : (S,) ndarray
        Stationary distribution (the chain's law at the switch).

    Examples
    --------
    >>> q, P, pi = track_receipt(0.3, 4)  # (1 - 0.3) / 5
    >>> q.round(6), P, pi
    (array([0.14]), array([[1.]]), array([1.]))
    """
    K = parse_decoys(decoys, "decoys")
    if isinstance(gamma_e, GilbertElliott):
        if gamma_e.is_interval:
            raise SpecError(f"{gamma_e.name} has interval probabilities; the labelled floor "
                            "needs a point chain (use worst_labelled_floor for the box)")
        return ((1.0 - gamma_e.losses) / (K + 1), gamma_e.transition_matrix,
                gamma_e.stationary)
    if isinstance(gamma_e, Interval):
        raise SpecError(f"gamma_e is the interval {gamma_e}; the labelled floor needs a point "
                        "value (use worst_labelled_floor for the interval)")
    ge = as_probability(gamma_e, "gamma_e", low_open=False, high_open=False)
    return np.array([(1.0 - ge) / (K + 1)]), np.ones((1, 1)), np.ones(1)


def _innovation_step(ss: SteadyState) -> np.ndarray:
    kf = ss.filter
    U = kf.K @ kf.innovation_cov @ kf.K.T  # K_f S K_f' = M - P_bar
    return 0.5 * (U + U.T)


def labelled_floor(ss: SteadyState, decoys: int, gamma_e: Any) -> float:
    """Steady error of the labelled eavesdropper, ``L_lab = tr P_OP - tr V / (K + 1)``.

    i.i.d. channel: ``V = (1 - p) A V A' + p (P_OP - P_bar)``,
    ``p = (1 - gamma_e) / (K + 1)``.  Gilbert-Elliott channel:
    ``V = sum_c V_c`` with the coupled equations
    ``V_c = (1 - q_c) A (sum_r P[r, c] V_r) A' + q_c pi_c (P_OP - P_bar)``
    (docs/theory.md §5.3).  A floor on the steady expected squared error of
    every eavesdropper without the key (labelled eavesdropper: told each
    received packet's track and the branch point; certified).  The value
    returned is proven not above the exact ``L_lab`` of the double ``A``,
    ``Q``, ``P_bar`` (and ``W``), with ``P_OP = L(A, Q)`` exact
    (``_proven_floor``, docs/numerics.md); within about ``1e-13`` of it on
    well-conditioned plants.

    Parameters
    ----------
    ss : SteadyState
        The plant's steady state.
    decoys : int
        ``K >= 1`` decoy tracks (``mu = K / (K + 1)``).
    gamma_e : float or GilbertElliott
        Eavesdropper's loss probability in ``[0, 1]``, or a point chain.

    Returns
    -------
    float

    Examples
    --------
    >>> from eavesguard.models.system.spec import load_spec
    >>> from eavesguard.models.expectations.steady import steady_state
    >>> ss = steady_state(load_spec().plant)
    >>> round(labelled_floor(ss, 4, 0.3) / ss.trace_P_open_loop, 4)
    0.9621
    """
    K = parse_decoys(decoys, "decoys")
    track_receipt(gamma_e, K)  # validates the channel (a point value or point chain)
    losses, P, shat, s = _exact_chain(gamma_e)
    return _proven_floor(ss, K, losses, P, shat, s)


def _exact_chain(gamma_e: Any) -> tuple[np.ndarray, DD, DD, DDScalar]:
    """``(l, P, s pi, s)``: losses, transitions and ``s pi`` exactly in double-double.

    i.i.d.: one state, ``s = 1``.  Gilbert-Elliott: ``P = [[1 - p_gb, p_gb], [p_bg,
    1 - p_bg]]`` (``1 - p`` exact by ``two_sum``) and ``s pi = (p_bg, p_gb)``,
    ``s = p_gb + p_bg``, so that the stationary law enters without a rounded division.
    """
    if isinstance(gamma_e, GilbertElliott):
        gb, bg = float(gamma_e.p_gb), float(gamma_e.p_bg)
        (a, da), (b, db) = two_sum(1.0, -gb), two_sum(1.0, -bg)
        P = (np.array([[a, gb], [bg, b]]), np.array([[da, 0.0], [0.0, db]]))
        hi, lo = two_sum(gb, bg)
        return gamma_e.losses, P, dd_pair(np.array([bg, gb])), (float(hi), float(lo))
    ge = as_probability(gamma_e, "gamma_e", low_open=False, high_open=False)
    return np.array([ge]), dd_pair(np.ones((1, 1))), dd_pair(np.ones(1)), (1.0, 0.0)


def _col(x: DD) -> DD:
    return x[0][:, None, None], x[1][:, None, None]


def _sym(M: np.ndarray) -> DD:
    """``(M + M') / 2`` exactly, as double-double (``two_sum`` then a halving)."""
    hi, lo = two_sum(np.asarray(M, dtype=float), np.asarray(M, dtype=float).T)
    return 0.5 * hi, 0.5 * lo


def _proven_floor(ss: SteadyState, K: int, losses: np.ndarray, P: DD, shat: DD,
                  s: DDScalar) -> float:
    """``L_lab`` rounded down from proven bounds (docs/theory.md §5.3, docs/numerics.md).

    With ``P_OP = L(A, Q)`` exactly, ``V_c = pi_c P_OP - Y_c`` where ``Y`` solves the
    user-like equations ``Y_c = (1 - q_c) A (sum_r P[r, c] Y_r) A' + pi_c ((1 - q_c) Q
    + q_c P_bar)`` (substitute and use ``pi P = pi``), so

        L_lab = K / (K + 1) tr P_OP + tr sum_c Y_c / (K + 1),

    two positive terms without the cancellation of ``P_OP - P_bar``.  Both traces come
    with proven error bounds (:mod:`models.linalg.proven`); the floor is their lower
    ends, lowered by the rounding of the last operations and rounded toward ``-inf``.
    Proven for the double ``A``, ``Q``, ``P_bar`` and ``W`` the steady state holds
    (``P_OP`` exact from ``A`` and ``Q``, not the stored one).
    """
    schur = scipy.linalg.schur(np.asarray(ss.plant.A, dtype=float).astype(complex),
                               output="complex")
    op = _trace_open_loop(ss, schur)
    y = _trace_y(ss, K, losses, P, shat, schur)
    if not (np.isfinite(op.err) and np.isfinite(y.err)):
        raise SolverFailure("the labelled floor has no proven digit: the plant's Lyapunov "
                            "solves are too ill-conditioned (eigenvectors of A nearly parallel)")
    t_op, t_y = op.value - op.err, (y.value - y.err) / s[0]  # tr Y = tr Z / s
    value = (K * t_op + t_y) / (K + 1)  # L_lab = K/(K+1) tr P_OP + tr Y/(K+1)
    margin = 8 * EPS * (K * abs(t_op) + abs(t_y)) / (K + 1)  # the last roundings, s_lo
    lost = (K * op.err + y.err / s[0]) / (K + 1)
    if lost > LYAPUNOV_WARN_RTOL * abs(value):
        warnings.warn(f"labelled floor lowered by {lost / abs(value):.3g} relative to stay a "
                      "proven floor (the Lyapunov solves of an ill-conditioned A prove no more)",
                      InaccurateSolutionWarning, stacklevel=3)
    return float(np.nextafter(value - margin, -np.inf))


def _trace_open_loop(ss: SteadyState, schur: tuple) -> ProvenTrace:
    """``tr(W P_OP)``, ``P_OP = L(A, Q)`` exactly, refined from the stored ``P_OP``."""
    Q = _sym(ss.plant.Q)
    one = dd_pair(np.ones(1))
    return proven_coupled_trace(ss.plant.A, (1.0, 0.0), one, dd_pair(np.ones((1, 1))),
                                (Q[0][None], Q[1][None]), ss.plant.W, schur=schur,
                                X0=ss.P_open_loop)


def _trace_y(ss: SteadyState, K: int, losses: np.ndarray, P: DD, shat: DD,
             schur: tuple) -> ProvenTrace:
    """``tr(W sum_c Z_c)``, ``Z = s Y``, from the equations times ``s (K + 1)``.

    ``(K + 1) Z_c = (K + l_c) A (sum_r P[r, c] Z_r) A' + (s pi)_c ((K + l_c) Q
    + (1 - l_c) P_bar)``: ``K + l_c`` and ``1 - l_c`` are exact by ``two_sum``; the
    right-hand side is formed in double-double, its rounding bounded by ``F_err``.
    """
    Q, Pb = _sym(ss.plant.Q), _sym(ss.P_bar)
    e = two_sum(float(K), losses)  # K + l_c
    f = two_sum(1.0, -losses)  # 1 - l_c
    inner = dd_add(dd_mul(_col(e), (Q[0][None], Q[1][None])),
                   dd_mul(_col(f), (Pb[0][None], Pb[1][None])))
    F = dd_mul(_col(shat), inner)
    F_err = 32 * EPS * EPS * float(np.max(np.abs(shat[0]) * (
        np.abs(e[0]) * np.linalg.norm(Q[0]) + np.abs(f[0]) * np.linalg.norm(Pb[0]))))
    return proven_coupled_trace(ss.plant.A, (float(K + 1), 0.0), e, P, F, ss.plant.W,
                                F_err=F_err, schur=schur)


class _Series:
    """The recursions of ``L_lab(s)`` one step at a time (docs/theory.md §5.3)."""

    def __init__(self, ss: SteadyState, decoys: int, gamma_e: Any) -> None:
        self.K = parse_decoys(decoys, "decoys")
        self.q, self.P, self.pi = track_receipt(gamma_e, self.K)
        self.A, self.Q, self.U = ss.plant.A, ss.plant.Q, _innovation_step(ss)
        self.trace = ss.trace  # tr(W .) with the plant's weight (docs/theory.md §11.3)
        n = self.A.shape[0]
        self.Pi = np.array(ss.P_bar, dtype=float)  # Pi_0 = P_bar
        self.Sig = np.zeros((n, n))  # Sigma_(s-1), Sigma_(-1) = 0
        self.V = np.zeros((self.q.size, n, n))  # Vbar_0 = 0, one per channel state
        self.s = 0

    def value(self) -> float:
        """``L_lab(s) = tr Pi_s - tr Vbar_s / (K + 1)`` at the current ``s``."""
        return float(self.trace(self.Pi) - self.trace(self.V.sum(axis=0)) / (self.K + 1))

    def advance(self) -> None:
        """``s -> s + 1``."""
        A = self.A
        self.s += 1
        self.Sig = A @ self.Sig @ A.T + self.U  # Sigma_(s-1) = A Sigma_(s-2) A' + K_f S K_f'
        mixed = np.einsum("rc,rij->cij", self.P, self.V)  # sum_r P[r, c] Vbar_(s-1)^r
        # Vbar_s^c = (1 - q_c) A (.) A' + q_c pi_c Sigma_(s-1)
        self.V = ((1.0 - self.q)[:, None, None] * (A @ mixed @ A.T)
                  + (self.q * self.pi)[:, None, None] * self.Sig[None])
        self.Pi = A @ self.Pi @ A.T + self.Q  # Pi_s = A Pi_(s-1) A' + Q


def labelled_floor_series(ss: SteadyState, decoys: int, gamma_e: Any,
                          steps: int) -> np.ndarray:
    """``L_lab(s)`` for ``s = 0 .. steps - 1``, ``s = k - tau + 1`` steps after the switch.

    ``s = 0`` is the step before the switch (the branch point ``x_s(tau - 1)``,
    which the labelled eavesdropper is told: ``L_lab(0) = tr P_bar``); ``s = 1``
    is the switch step ``k = tau`` (its packet, if received, already used).
    The recursions are those of the module docstring (docs/theory.md §5.3);
    over a Gilbert-Elliott channel the chain is stationary at the switch.

    Parameters
    ----------
    ss : SteadyState
    decoys : int
        ``K >= 1``.
    gamma_e : float or GilbertElliott
        Eavesdropper's loss probability, or a point chain.
    steps : int
        Number of values.

    Returns
    -------
    (steps,) ndarray
        Expected squared error of the labelled eavesdropper (certified floor of
        every eavesdropper without the key) at each ``s``.

    Examples
    --------
    >>> from eavesguard.models.system.spec import load_spec
    >>> from eavesguard.models.expectations.steady import steady_state
    >>> ss = steady_state(load_spec().plant)
    >>> (labelled_floor_series(ss, 4, 0.3, 4) / ss.trace_P_open_loop).round(4)
    array([0.2825, 0.6209, 0.766 , 0.849 ])
    """
    steps = as_positive_int(steps, "steps")
    rec = _Series(ss, decoys, gamma_e)
    out = np.empty(steps)
    for s in range(steps):
        out[s] = rec.value()
        rec.advance()
    return out


def settling_steps(ss: SteadyState, decoys: int, gamma_e: Any, rtol: float = SETTLING_RTOL,
                   *, max_steps: int = SETTLING_MAX_STEPS) -> int:
    """The first ``s`` from which ``L_lab(s)`` stays within ``rtol`` of its limit.

    ``s = k - tau + 1`` as in :func:`labelled_floor_series`.  Certified:
    ``L_lab(s) - L_lab = tr(V - Vbar_s) / (K + 1) - tr(P_OP - Pi_s)``, and both
    terms are non-negative and non-increasing in ``s`` (``Pi_s`` and
    ``Vbar_s`` increase to their limits, docs/theory.md §5.3), so once both
    are below ``rtol L_lab`` no later ``s`` leaves the band.

    Parameters
    ----------
    ss : SteadyState
    decoys : int
    gamma_e : float or GilbertElliott
    rtol : float, optional
        Relative band, in ``(0, 1)`` (default 1 %).
    max_steps : int, optional
        Give up after this many steps.

    Returns
    -------
    int
        The smallest ``s`` with ``|L_lab(s') - L_lab| <= rtol L_lab`` for every ``s' >= s``.

    Raises
    ------
    SpecError
        ``rtol`` outside ``(0, 1)``, or not settled within ``max_steps``.

    Examples
    --------
    >>> from eavesguard.models.system.spec import load_spec
    >>> from eavesguard.models.expectations.steady import steady_state
    >>> ss = steady_state(load_spec().plant)
    >>> settling_steps(ss, 4, 0.3)
    8
    """
    rtol = as_probability(rtol, "rtol")
    limit = labelled_floor(ss, decoys, gamma_e)
    rec = _Series(ss, decoys, gamma_e)
    K = rec.K
    band = rtol * limit
    tr_op = ss.trace_P_open_loop
    tr_V = (tr_op - limit) * (K + 1)
    last_out = -1  # last s outside the band
    while rec.s <= max_steps:
        val = rec.value()
        if abs(val - limit) > band:
            last_out = rec.s
        gap_pi = tr_op - ss.trace(rec.Pi)  # tr(P_OP - Pi_s) >= 0, falling
        gap_v = (tr_V - ss.trace(rec.V.sum(axis=0))) / (K + 1)  # falling
        if max(gap_pi, gap_v) <= band:
            return last_out + 1
        rec.advance()
    raise SpecError(f"L_lab(s) is not within {rtol:g} of its limit after {max_steps} steps "
                    "(rho(A) too close to 1); give a larger max_steps")


def full_information_floor(ss: SteadyState, decoys: int) -> float:
    """``L_K = tr P_bar + K / (K + 1) tr(P_OP - P_bar)``: the weaker full-information floor.

    The exact error of an eavesdropper that sees every track at every step,
    labelled (docs/theory.md §5): ``L_lab`` with ``p = 1``.  Every
    eavesdropper's error is above it, but far less tightly than above
    :func:`labelled_floor`.

    Examples
    --------
    >>> from eavesguard.models.system.spec import load_spec
    >>> from eavesguard.models.expectations.steady import steady_state
    >>> ss = steady_state(load_spec().plant)
    >>> round(full_information_floor(ss, 4) / ss.trace_P_open_loop, 4)
    0.8565
    """
    return certificate_steady(ss, decoys)


def full_information_floor_series(ss: SteadyState, decoys: int, steps: int) -> np.ndarray:
    """``L_K(s)`` for ``s = 0 .. steps - 1``, ``s = k - tau + 1`` (:func:`labelled_floor_series`).

    ``L_K(0) = tr P_bar`` (the branch point); ``L_K(s) = tr P_bar + K / (K + 1)
    tr Sigma_(s-1)`` after (:func:`models.eavesdroppers.decoys.certificate_bound`
    counts from the switch, ``s - 1``).

    Examples
    --------
    >>> from eavesguard.models.system.spec import load_spec
    >>> from eavesguard.models.expectations.steady import steady_state
    >>> ss = steady_state(load_spec().plant)
    >>> (full_information_floor_series(ss, 4, 3) / ss.trace_P_open_loop).round(4)
    array([0.2825, 0.561 , 0.6835])
    """
    steps = as_positive_int(steps, "steps")
    out = np.empty(steps)
    out[0] = ss.trace_P_bar
    if steps > 1:
        out[1:] = certificate_bound(ss, decoys, np.arange(steps - 1))
    return out


# -- the worst case over a channel interval ------------------------------------------------------

_GE_FIELDS = ("loss_good", "loss_bad", "p_gb", "p_bg")


def _worst_interval(ss, K, box: Interval, grid: int) -> WorstLabelledFloor:
    lo = as_probability(box.lo, "gamma_e interval lower end", low_open=False, high_open=False)
    hi = as_probability(box.hi, "gamma_e interval upper end", low_open=False, high_open=False)
    g = np.linspace(lo, hi, grid)
    vals = np.array([labelled_floor(ss, K, float(x)) for x in g])
    i = int(np.argmin(vals))
    best = (float(vals[i]), float(g[i]))
    a, b = g[max(i - 1, 0)], g[min(i + 1, grid - 1)]
    if b > a:  # refine inside the bracket of grid neighbours
        res = minimize_scalar(lambda x: labelled_floor(ss, K, float(x)), bounds=(a, b),
                              method="bounded", options={"xatol": 1e-10 * max(hi - lo, 1e-12)})
        if res.fun < best[0]:
            best = (float(res.fun), float(res.x))
    return WorstLabelledFloor(*best)


def _worst_box(ss, K, chain: GilbertElliott, grid: int) -> WorstLabelledFloor:
    ranges: list[tuple[float, float]] = []
    for f in _GE_FIELDS:
        v = getattr(chain, f)
        ranges.append((v.lo, v.hi) if isinstance(v, Interval) else (v, v))
    free = [i for i, r in enumerate(ranges) if r[1] > r[0]]

    def make(x: np.ndarray) -> GilbertElliott:
        vals = [r[0] for r in ranges]
        for i, xi in zip(free, x, strict=True):
            vals[i] = float(np.clip(xi, *ranges[i]))
        loss_good, loss_bad, p_gb, p_bg = vals
        return GilbertElliott(loss_good, loss_bad, p_gb, p_bg, name=chain.name)

    def value(x: np.ndarray) -> float:
        try:
            return labelled_floor(ss, K, make(x))
        except SpecError:  # a reducible corner (p_gb = p_bg = 0) has no stationary law
            return math.inf

    axes = [np.linspace(*ranges[i], grid) for i in free]
    best_x, best_v = None, math.inf
    for pt in itertools.product(*axes):
        v = value(np.array(pt))
        if v < best_v:
            best_x, best_v = np.array(pt), v
    if best_x is None:
        raise SpecError(f"{chain.name}: no point of the box has a stationary law")
    res = minimize(value, best_x, method="L-BFGS-B", bounds=[ranges[i] for i in free])
    if res.fun < best_v:
        best_x, best_v = res.x, float(res.fun)
    return WorstLabelledFloor(float(best_v), make(best_x))


def worst_labelled_floor(ss: SteadyState, decoys: int, gamma_e_interval: Any, *,
                         grid: int | None = None) -> WorstLabelledFloor:
    """The smallest steady labelled floor over a channel interval, computed (not assumed at an end).

    ``tr A^n X A'^n`` need not fall with ``n`` for a non-normal ``A``, so
    ``L_lab`` need not be monotone in ``gamma_e`` (docs/theory.md §5.3): a
    dense grid (both ends included), then a bounded local refinement
    (Brent) between the best grid point's neighbours.  A Gilbert-Elliott
    chain with interval probabilities: a grid over its box, then L-BFGS-B
    from the best point.

    Parameters
    ----------
    ss : SteadyState
    decoys : int
        ``K >= 1``.
    gamma_e_interval : Interval, float or GilbertElliott
        The eavesdropper's loss probability interval ``[lo, hi]``; a point
        value or point chain is returned as is.
    grid : int, optional
        Grid points per interval (default :data:`WORST_GRID`, or
        :data:`WORST_GRID_BOX` per dimension of a box).

    Returns
    -------
    WorstLabelledFloor
        ``(value, gamma_e)``: the floor and the channel attaining it.

    Examples
    --------
    >>> from eavesguard.models.system.spec import load_spec
    >>> from eavesguard.models.expectations.steady import steady_state
    >>> ss = steady_state(load_spec().plant)
    >>> value, at = worst_labelled_floor(ss, 2, Interval(0.2, 0.4))
    >>> round(at, 6)
    0.2
    """
    K = parse_decoys(decoys, "decoys")
    if isinstance(gamma_e_interval, Interval):
        n = as_positive_int(grid if grid is not None else WORST_GRID, "grid", minimum=2)
        return _worst_interval(ss, K, gamma_e_interval, n)
    if isinstance(gamma_e_interval, GilbertElliott) and gamma_e_interval.is_interval:
        n = as_positive_int(grid if grid is not None else WORST_GRID_BOX, "grid", minimum=2)
        return _worst_box(ss, K, gamma_e_interval, n)
    return WorstLabelledFloor(labelled_floor(ss, K, gamma_e_interval), gamma_e_interval)
