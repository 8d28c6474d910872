"""Derived numbers of the paper's examples: the crossing of ``J_e`` and ``J``, the edge of zero
false alarms.

sec:relative states that for ``gamma_bar = 0.5``, ``gamma_e = 0.3`` the naive
eavesdropper's ``J_e`` (Lemma 3) exceeds the user's ``J`` (Lemma 2) only
beyond ``mu ~ 0.14``, and sec:examples that ``h = 3e-3`` is the edge of zero
false alarms (fig:QCD).  :func:`crossing_mu` and :func:`zero_alarm_edge`
compute these from the models; ``eavesguard reproduce`` prints them next to
the paper's values.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import brentq

from models.errors import SpecError
from models.expectations import SteadyState, eaves_error_trace, legit_error_trace

__all__ = ["Crossing", "crossing_mu", "EqualTraces", "equal_traces", "ZeroAlarmEdge",
           "zero_alarm_edge"]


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

    ``J_e`` is affine in ``mu`` and ``J`` convex (SPEC section 2), so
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
    """Every ``mu`` in ``[0, 1]`` with ``J_e(mu) = J(mu)`` (Lemmas 2-3; at most two, SPEC 2).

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
        No-change posterior (:func:`models.detector.shiryaev_posterior`);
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
