"""Derived numbers and curves the reports print: the crossing of ``J_e`` and ``J``, the edge of
zero false alarms, the worst-case curves over channel intervals.

sec:relative states that for ``gamma_bar = 0.5``, ``gamma_e = 0.3`` the naive
eavesdropper's ``J_e`` (Lemma 3) exceeds the user's ``J`` (Lemma 2) only
beyond ``mu ~ 0.14``, and sec:examples that ``h = 3e-3`` is the edge of zero
false alarms (fig:QCD).  :func:`crossing_mu` and :func:`zero_alarm_edge`
compute these from the models; ``eavesguard reproduce`` prints them next to
the paper's values.  :func:`worst_case_curves` gives ``J`` and ``J_e``
against ``mu`` at the worst channel of an interval (the curves a robust
design is held to), for the report's figure.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import brentq

from eavesguard.models.base.errors import SpecError
from eavesguard.models.expectations.steady import SteadyState, eaves_error_trace, legit_error_trace
from eavesguard.models.system.channels import Interval

__all__ = ["Crossing", "crossing_mu", "EqualTraces", "equal_traces", "ZeroAlarmEdge",
           "zero_alarm_edge", "WorstCaseCurves", "worst_case_curves", "PbarScaleFit",
           "fit_pbar_scale"]


@dataclass(frozen=True)
class Crossing:
    """The first ``mu`` in ``[0, 1]`` where ``J_e(mu) - J(mu)`` changes sign.

    Attributes
    ----------
    mu : float or None
        The crossing (``None``: no sign change on ``[0, 1]``).
    gamma_bar, gamma_e : float
        The channel.
    grid_points : int
        Points of the bracketing grid.
    xtol : float
        ``brentq`` tolerance in ``mu``.
    sign_before : int
        Sign of ``J_e - J`` just below the crossing (``-1``: ``J_e < J``);
        ``0`` when there is no crossing.
    """

    mu: float | None
    gamma_bar: float
    gamma_e: float
    grid_points: int
    xtol: float
    sign_before: int

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {**self.__dict__, "method": "first sign change on a uniform grid of mu, refined "
                "by brentq; J (Lemma 2) and J_e (Lemma 3) from models.expectations"}


def crossing_mu(ss: SteadyState, gamma_bar: float, gamma_e: float, *,
                points: int = 1001, xtol: float = 1e-14) -> Crossing:
    """The ``mu`` where ``J_e(mu) - J(mu)`` first changes sign (sec:relative, fig:relperformance).

    ``J_e`` is affine in ``mu`` and ``J`` convex (docs/theory.md §2), so
    ``J_e - J`` is concave and changes sign at most twice; the first sign
    change on a grid of ``points`` values is refined with ``brentq``.

    Parameters
    ----------
    ss : models.expectations.SteadyState
    gamma_bar, gamma_e : float
        User's dropout probability under attack and the eavesdropper's.
    points : int
        Bracketing grid on ``[0, 1]`` (at least 3).
    xtol : float
        Tolerance of the root.

    Returns
    -------
    Crossing
    """
    if points < 3:
        raise SpecError(f"points must be at least 3; got {points}")

    def diff(m: float) -> float:
        return float(eaves_error_trace(ss, gamma_e, m) - legit_error_trace(ss, gamma_bar, m))

    grid = np.linspace(0.0, 1.0, int(points))
    d = np.asarray(eaves_error_trace(ss, gamma_e, grid)) - np.asarray(
        legit_error_trace(ss, gamma_bar, grid))
    idx = np.nonzero(np.sign(d[:-1]) * np.sign(d[1:]) < 0)[0]
    if idx.size == 0:
        return Crossing(None, float(gamma_bar), float(gamma_e), int(points), float(xtol), 0)
    i = int(idx[0])
    mu = float(brentq(diff, grid[i], grid[i + 1], xtol=xtol))
    return Crossing(mu, float(gamma_bar), float(gamma_e), int(points), float(xtol),
                    int(np.sign(d[i])))


@dataclass(frozen=True)
class EqualTraces:
    """Every ``mu`` in ``[0, 1]`` where ``J_e(mu) = J(mu)`` (the table of fig:relperformance).

    Attributes
    ----------
    mu : tuple of float
        Increasing; a sign change of ``J_e - J`` (refined by ``brentq``) or a
        grid point where ``|J_e - J| <= rtol * J`` (e.g. ``mu = 0`` for equal
        channels, where ``J_e = J`` exactly without a sign change).
    gamma_bar, gamma_e : float
    grid_points : int
    rtol : float
    """

    mu: tuple[float, ...]
    gamma_bar: float
    gamma_e: float
    grid_points: int
    rtol: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {"mu": list(self.mu), "gamma_bar": self.gamma_bar, "gamma_e": self.gamma_e,
                "grid_points": self.grid_points, "rtol": self.rtol,
                "method": "sign changes on a uniform grid refined by brentq, and grid points "
                          "with |J_e - J| <= rtol J"}


def equal_traces(ss: SteadyState, gamma_bar: float, gamma_e: float, *, points: int = 1001,
                 rtol: float = 1e-12) -> EqualTraces:
    """Every ``mu`` in ``[0, 1]`` with ``J_e(mu) = J(mu)`` (Lemmas 2-3; at most two).

    At most two by docs/theory.md §2.

    Parameters
    ----------
    ss : models.expectations.SteadyState
    gamma_bar, gamma_e : float
    points : int
        Grid on ``[0, 1]`` (at least 3).
    rtol : float
        Grid points with ``|J_e - J| <= rtol * J`` count as equal.

    Returns
    -------
    EqualTraces
    """
    if points < 3:
        raise SpecError(f"points must be at least 3; got {points}")
    grid = np.linspace(0.0, 1.0, int(points))
    J = np.asarray(legit_error_trace(ss, gamma_bar, grid))
    d = np.asarray(eaves_error_trace(ss, gamma_e, grid)) - J
    exact = np.abs(d) <= rtol * np.abs(J)
    found = [float(m) for m in grid[exact]]

    def diff(m: float) -> float:
        return float(eaves_error_trace(ss, gamma_e, m) - legit_error_trace(ss, gamma_bar, m))

    for i in np.nonzero(np.sign(d[:-1]) * np.sign(d[1:]) < 0)[0]:
        if not (exact[i] or exact[i + 1]):
            found.append(float(brentq(diff, grid[i], grid[i + 1], xtol=1e-14)))
    return EqualTraces(tuple(sorted(found)), float(gamma_bar), float(gamma_e), int(points),
                       float(rtol))


@dataclass(frozen=True)
class ZeroAlarmEdge:
    """The largest threshold ``h`` without a false alarm on sampled paths (fig:QCD).

    Attributes
    ----------
    h : float
        ``min M_k`` over the paths and ``k < attack_time``: any ``h`` below it
        raises no false alarm on these paths (eq:stop stops at ``M_k <= h``).
    paths : int
        Sampled paths (the edge falls as paths are added).
    attack_time : int
        ``Lambda``.
    path : int
        Index of the path attaining the minimum.
    time : int
        ``k`` (1-based) where it is attained.
    """

    h: float
    paths: int
    attack_time: int
    path: int
    time: int

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {**self.__dict__, "method": "minimum of the sampled no-change posterior before "
                "the attack; depends on the number of paths"}


def zero_alarm_edge(posterior: Any, attack_time: int) -> ZeroAlarmEdge:
    """Edge of zero false alarms: ``min`` of ``M_k`` for ``1 <= k < attack_time`` over the paths.

    Parameters
    ----------
    posterior : (paths, steps) array_like
        No-change posterior (:func:`models.detection.shiryaev.shiryaev_posterior`);
        column ``j`` is time ``k = j + 1``.
    attack_time : int
        ``Lambda >= 2`` (an alarm at ``k < attack_time`` is false).

    Returns
    -------
    ZeroAlarmEdge
    """
    M = np.atleast_2d(np.asarray(posterior, dtype=float))
    if not 2 <= attack_time <= M.shape[1] + 1:
        raise SpecError(f"attack_time must be in [2, {M.shape[1] + 1}] (at least one "
                        f"pre-attack sample); got {attack_time}")
    pre = M[:, : attack_time - 1]
    flat = int(np.argmin(pre))
    p, j = np.unravel_index(flat, pre.shape)
    return ZeroAlarmEdge(h=float(pre[p, j]), paths=int(M.shape[0]),
                         attack_time=int(attack_time), path=int(p), time=int(j) + 1)


@dataclass(frozen=True)
class WorstCaseCurves:
    """``J`` and ``J_e`` against ``mu`` at the worst channel of the intervals (dense evaluation).

    Attributes
    ----------
    mu : (m,) ndarray
    J : (m,) ndarray
        ``max J(gamma_bar, mu)`` over ``points`` values of the ``gamma_bar``
        interval (Lemma 2; ``J`` grows with ``gamma_bar``, so this is its upper end).
    gamma_bar : (m,) ndarray
        Where the maximum is attained, per ``mu``.
    J_e : (m,) ndarray
        ``min J_e(gamma_e, mu)`` over ``points`` values of the ``gamma_e``
        interval (Lemma 3; not monotone in ``gamma_e``: interior minima are found).
    gamma_e : (m,) ndarray
        Where the minimum is attained, per ``mu``.
    mu_open_loop : float
        Smallest ``mu`` with ``J_e >= tr P_OP`` at every ``gamma_e`` of the grid
        (Theorem 1 for the worst eavesdropper channel); NaN if none below 1.
    gamma_bar_interval, gamma_e_interval : (float, float)
    points : int
    """

    mu: np.ndarray
    J: np.ndarray
    gamma_bar: np.ndarray
    J_e: np.ndarray
    gamma_e: np.ndarray
    mu_open_loop: float
    gamma_bar_interval: tuple[float, float]
    gamma_e_interval: tuple[float, float]
    points: int

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {"mu": self.mu, "J": self.J, "gamma_bar": self.gamma_bar, "J_e": self.J_e,
                "gamma_e": self.gamma_e, "mu_open_loop": self.mu_open_loop,
                "gamma_bar_interval": list(self.gamma_bar_interval),
                "gamma_e_interval": list(self.gamma_e_interval), "points": self.points,
                "method": "dense evaluation of Lemmas 2-3 over each interval: max J over "
                          "gamma_bar, min J_e over gamma_e, at every mu"}


def _ends(v: Any) -> tuple[float, float]:
    return (float(v.lo), float(v.hi)) if isinstance(v, Interval) else (float(v), float(v))


def worst_case_curves(ss: SteadyState, gamma_bar: Any, gamma_e: Any, mu: Any, *,
                      points: int = 201) -> WorstCaseCurves:
    """``J`` and ``J_e`` at the worst channel of the intervals, for every ``mu`` (Lemmas 2-3).

    Parameters
    ----------
    ss : models.expectations.SteadyState
    gamma_bar, gamma_e : float or models.channels.Interval
        The user's dropout probability under attack and the eavesdropper's; a
        float is a one-point interval.
    mu : (m,) array_like
        Values of ``mu`` in ``[0, 1]``.
    points : int
        Points per interval (the design's ``WORST_CASE_POINTS`` is 201).

    Returns
    -------
    WorstCaseCurves
    """
    if points < 2:
        raise SpecError(f"points must be at least 2; got {points}")
    mu = np.asarray(mu, dtype=float).ravel()
    gbi, gei = _ends(gamma_bar), _ends(gamma_e)
    gbs = np.linspace(gbi[0], gbi[1], points if gbi[0] < gbi[1] else 1)
    ges = np.linspace(gei[0], gei[1], points if gei[0] < gei[1] else 1)
    G, Mu = np.meshgrid(gbs, mu, indexing="ij")
    Js = np.asarray(legit_error_trace(ss, G.ravel(), Mu.ravel())).reshape(G.shape)
    G, Mu = np.meshgrid(ges, mu, indexing="ij")
    Jes = np.asarray(eaves_error_trace(ss, G.ravel(), Mu.ravel())).reshape(G.shape)
    i, k = np.argmax(Js, axis=0), np.argmin(Jes, axis=0)
    cols = np.arange(mu.size)
    # J_e is affine in mu at each gamma_e (Lemma 3): each g reaches tr P_OP at one mu
    c0 = np.asarray(eaves_error_trace(ss, ges, np.zeros_like(ges)))
    c1 = np.asarray(eaves_error_trace(ss, ges, np.ones_like(ges)))
    tr = ss.trace_P_open_loop
    with np.errstate(divide="ignore", invalid="ignore"):
        mu_g = np.where(c0 >= tr, 0.0, np.where(c1 > tr, (tr - c0) / (c1 - c0), np.inf))
    mop = float(np.max(mu_g))
    return WorstCaseCurves(mu=mu, J=Js[i, cols], gamma_bar=gbs[i], J_e=Jes[k, cols],
                           gamma_e=ges[k], mu_open_loop=mop if mop < 1.0 else float("nan"),
                           gamma_bar_interval=gbi, gamma_e_interval=gei, points=int(points))


@dataclass(frozen=True)
class PbarScaleFit:
    """The one scale of ``P_bar`` that reproduces the paper's printed ``mu_OP``.

    The printed ``mu_OP`` of sec:relative (0.7178, 0.7125, 0.7074 for
    ``gamma_e = 0.7, 0.5, 0.3``) differ from what the stated plant gives
    (0.7342, 0.7292, 0.7244).  With the paper's noise ``Sigma_n = P_bar``,
    ``J_e`` of Lemma 3 is ``tr L(sqrt(gamma_e) A, gamma_e Q + (1 - gamma_e)
    ((1 - mu) P_bar + mu (P_OP + Sigma_n)))``; replacing ``P_bar`` by
    ``s P_bar`` (in both places) makes ``mu_OP`` affine in ``s``, and the
    least-squares ``s`` over the three printed values is
    ``sum b (a - p) / sum b^2`` (docs/theory.md §4.1).

    Attributes
    ----------
    scale : float
        The fitted ``s``.
    trace_P_bar : float
        ``s tr P_bar``: the sensor covariance this suggests the paper used.
    trace_P_bar_computed : float
        ``tr P_bar`` of the stated plant (eq:pbar).
    gamma_e : tuple of float
        The eavesdropper's dropout probabilities of the printed values.
    printed, fitted, computed : tuple of float
        The paper's ``mu_OP``, those at the fitted scale, those at ``s = 1``.
    """

    scale: float
    trace_P_bar: float
    trace_P_bar_computed: float
    gamma_e: tuple[float, ...]
    printed: tuple[float, ...]
    fitted: tuple[float, ...]
    computed: tuple[float, ...]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of the fields."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}

    def __str__(self) -> str:
        pairs = ", ".join(f"{f:.4f} (printed {p:.4f})" for f, p in zip(self.fitted, self.printed,
                                                                       strict=True))
        return (f"one scale of P_bar, s = {self.scale:.4f} (tr P_bar = {self.trace_P_bar:.5f} "
                f"instead of {self.trace_P_bar_computed:.5f}), gives mu_OP = {pairs}")


def fit_pbar_scale(ss: SteadyState, gamma_e: tuple[float, ...],
                   printed: tuple[float, ...]) -> PbarScaleFit:
    """Least-squares scale ``s`` of ``P_bar`` (and ``Sigma_n = P_bar``) for printed ``mu_OP``.

    ``mu_OP(s) = a - s b`` for each ``gamma_e``, with ``T = sqrt(gamma_e) A``,
    ``c = (1 - gamma_e) tr L(T, P_OP)``, ``a = (tr P_OP - tr L(T, gamma_e Q)) / c``
    and ``b = (1 - gamma_e) tr L(T, P_bar) / c`` (Theorem 1 with Lemma 3: ``J_e``
    affine in ``mu`` and in ``s``).

    Parameters
    ----------
    ss : SteadyState
        The paper's plant with ``noise = "paper"``.
    gamma_e, printed : tuple of float
        The channels and the printed ``mu_OP``.

    Returns
    -------
    PbarScaleFit
    """
    from eavesguard.models.linalg.lyapunov import lyapunov_solution

    A, Q = ss.plant.A, ss.plant.Q
    tr_op = ss.trace_P_open_loop
    a, b = [], []
    for ge in gamma_e:
        T = np.sqrt(ge) * A
        c = (1.0 - ge) * np.trace(lyapunov_solution(T, ss.P_open_loop))  # d J_e / d mu
        a.append((tr_op - np.trace(lyapunov_solution(T, ge * Q))) / c)
        b.append((1.0 - ge) * np.trace(lyapunov_solution(T, ss.P_bar)) / c)  # d mu_OP / d s
    a, b, p = np.array(a), np.array(b), np.array(printed, dtype=float)
    s = float(np.sum(b * (a - p)) / np.sum(b * b))  # least squares of a - s b = p
    return PbarScaleFit(scale=s, trace_P_bar=s * ss.trace_P_bar,
                        trace_P_bar_computed=ss.trace_P_bar, gamma_e=tuple(gamma_e),
                        printed=tuple(float(x) for x in p),
                        fitted=tuple(float(x) for x in a - s * b),
                        computed=tuple(float(x) for x in a - b))
