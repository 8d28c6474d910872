"""False-alarm probability of the hidden-Markov Shiryaev detector by grid propagation
(docs/theory.md §10.3).

Before the change the detector's state ``(u, v, L)`` of
:class:`models.detection.hidden_markov.HmmDetectorModel` is itself a Markov chain: the
next arrival has probability ``P(lambda = 1 | past) = sum_s ((1 - u, u) P0)_s
(1 - l0_s)`` (the pre-change filter ``u`` is the exact predictive law), and
the filter moves deterministically given the arrival.  So the law of the
joint state is propagated on a grid of ``u`` (``nu`` nodes on ``[0, 1]``), ``v``
(``nv`` nodes) and ``L`` (``nl`` cell centres on ``(c, L_top]``,
``c = log(h / (1 - h))``):

* each grid point is mapped exactly through the filter for both arrivals;
  a mapped ``L <= c`` is an alarm (absorbed: a false alarm at this step), so
  the alarm decision is exact for the representative point;
* otherwise its mass is split multilinearly between the 8 surrounding grid
  points (``L`` clamped into ``[lowest centre, L_top]``);
* one step is one sparse matrix-vector product; the first step, from the
  exact initial state ``(pi0_bad, pi0_bad, +inf)``, is mapped exactly.

The discretisation error is estimated, as in :mod:`design.threshold.exact`,
by repeating with half the nodes on every axis; it is an empirical estimate,
not a bound.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from eavesguard.models.base.errors import SpecError
from eavesguard.models.base.records import record_dict
from eavesguard.models.detection.hidden_markov import HmmDetectorModel

__all__ = ["HmmExactFalseAlarm", "hmm_false_alarm_exact", "DEFAULT_HMM_GRID"]

#: Default nodes on the ``u``, ``v`` and ``L`` axes.
DEFAULT_HMM_GRID = (17, 17, 400)


@dataclass(frozen=True)
class HmmExactFalseAlarm:
    """``P(tau < attack_time)`` of the hidden-Markov detector from the grid.

    Attributes
    ----------
    pfa : float
        False-alarm probability on the full grid.
    error : float
        ``|pfa - pfa on the half grid|`` (an estimate, not a bound).
    alarm_pmf : (steps,) ndarray
        ``P(tau = k)``, ``k = 1 .. steps``.
    grid : tuple of int
        ``(nu, nv, nl)``.
    """

    pfa: float
    error: float
    alarm_pmf: np.ndarray = field(metadata={"json": False})
    grid: tuple[int, int, int] = (0, 0, 0)

    def __str__(self) -> str:
        return f"HmmExactFalseAlarm(pfa = {self.pfa:.6g} +/- {self.error:.2g}, grid {self.grid})"

    def to_dict(self) -> dict:
        """JSON-ready form (the per-step pmf left out)."""
        return record_dict(self)


def _top(model: HmmDetectorModel) -> float:
    """A ceiling of ``L``: ``log((1 - kappa)/kappa)`` plus the largest finite one-step
    log-likelihood ratio over the states (values above are clamped to it)."""
    f = np.stack([model.loss, 1.0 - model.loss], axis=-1)  # [c, s, lambda]
    with np.errstate(divide="ignore"):
        ratio = np.log(f[0].max(axis=0)) - np.log(np.where(f[1] > 0, f[1], np.nan).min(axis=0))
    return float(model.log_keep - np.log(model.kappa) + np.nanmax(ratio) + 1.0)


class _Grid:
    def __init__(self, model: HmmDetectorModel, c: float, shape: tuple[int, int, int]):
        self.model, self.c = model, float(c)
        nu, nv, nl = shape
        self.u, self.v = np.linspace(0.0, 1.0, nu), np.linspace(0.0, 1.0, nv)
        top = _top(model)
        if not top > self.c:
            raise SpecError(f"detector threshold log-odds {c:.4g} is above every reachable "
                            f"value ({top:.4g}): the detector alarms at once")
        self.dx = (top - self.c) / nl
        self.L = self.c + (np.arange(nl) + 0.5) * self.dx  # cell centres, top one at ~top
        self.shape = shape

    def deposit(self, state: np.ndarray, weight: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Split ``weight`` of each mapped state over 8 grid points: (indices, weights)."""
        nu, nv, nl = self.shape
        iu, wu = self._axis(state[0], 0.0, 1.0 / (nu - 1), nu)
        iv, wv = self._axis(state[1], 0.0, 1.0 / (nv - 1), nv)
        il, wl = self._axis(np.minimum(state[2], self.L[-1]), self.L[0], self.dx, nl)
        idx, wts = [], []
        for a in (0, 1):
            for b in (0, 1):
                for d in (0, 1):
                    idx.append(((iu + a) * nv + iv + b) * nl + il + d)
                    wts.append(weight * (wu if a else 1 - wu) * (wv if b else 1 - wv)
                               * (wl if d else 1 - wl))
        return np.concatenate(idx), np.concatenate(wts)

    @staticmethod
    def _axis(x: np.ndarray, x0: float, dx: float, n: int) -> tuple[np.ndarray, np.ndarray]:
        t = np.clip((x - x0) / dx, 0.0, n - 1)
        i = np.minimum(np.floor(t).astype(np.int64), n - 2)
        return i, t - i  # lower node and the weight of the upper one

    def arrival_probability(self, u: np.ndarray) -> np.ndarray:
        """``P(lambda = 1 | past)`` under no change, from the pre-change filter ``u``."""
        pred = np.stack([1.0 - u, u], axis=-1) @ self.model.P[0]
        return pred @ (1.0 - self.model.loss[0])

    def transitions(self) -> tuple[sp.csr_matrix, np.ndarray]:
        """Sparse one-step matrix (target x source) and the absorbed mass per source."""
        U, V, L = np.meshgrid(self.u, self.v, self.L, indexing="ij")
        src = np.stack([U.ravel(), V.ravel(), L.ravel()])
        n = src.shape[1]
        p1 = self.arrival_probability(src[0])
        rows, cols, vals, absorbed = [], [], [], np.zeros(n)
        for lam, p in ((True, p1), (False, 1.0 - p1)):
            new = self.model.step(src, np.full(n, lam))
            alarm = new[2] <= self.c  # eq:stop at the mapped point
            absorbed += np.where(alarm, p, 0.0)
            keep = np.flatnonzero(~alarm & (p > 0))
            idx, w = self.deposit(new[:, keep], p[keep])
            rows.append(idx)
            cols.append(np.tile(keep, 8))
            vals.append(w)
        T = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                          shape=(n, n))
        return T, absorbed

    def first_step(self) -> tuple[np.ndarray, float]:
        """Mass after the first observation, from the exact initial state."""
        start = self.model.initial(1)
        mass = np.zeros(int(np.prod(self.shape)))
        alarm = 0.0
        p1 = float(self.arrival_probability(start[0])[0])
        for lam, p in ((True, p1), (False, 1.0 - p1)):
            new = self.model.step(start, np.array([lam]))
            if new[2, 0] <= self.c:
                alarm += p
            elif p > 0:
                idx, w = self.deposit(new, np.array([p]))
                np.add.at(mass, idx, w)
        return mass, alarm


def _propagate(model: HmmDetectorModel, c: float, steps: int,
               shape: tuple[int, int, int]) -> np.ndarray:
    grid = _Grid(model, c, shape)
    T, absorbed = grid.transitions()
    mass, first = grid.first_step()
    pmf = np.empty(steps)
    pmf[0] = first
    for k in range(1, steps):
        pmf[k] = absorbed @ mass  # alarm at step k + 1
        mass = T @ mass
    return pmf


def hmm_false_alarm_exact(model: HmmDetectorModel, h: float, *, steps: int,
                          grid: tuple[int, int, int] = DEFAULT_HMM_GRID,
                          error_estimate: bool = True) -> HmmExactFalseAlarm:
    """``P(tau <= steps)`` under no change, by grid propagation of ``(u, v, L)``.

    Parameters
    ----------
    model : HmmDetectorModel
        The hidden-Markov filter.
    h : float
        Threshold on the no-change posterior (eq:stop), in ``(0, 1)``.
    steps : int
        Pre-change observations (``attack_time - 1``).
    grid : (nu, nv, nl), optional
        Nodes per axis; the error estimate repeats with about half of each.
    error_estimate : bool, optional
        Run the half grid (else ``error`` is ``nan``).

    Returns
    -------
    HmmExactFalseAlarm
    """
    c = float(np.log(h) - np.log1p(-h))
    pmf = _propagate(model, c, steps, grid)
    error = float("nan")
    if error_estimate:
        half = tuple(max(3, (g + 1) // 2) for g in grid)
        error = abs(float(pmf.sum()) - float(_propagate(model, c, steps, half).sum()))  # type: ignore[arg-type]
    return HmmExactFalseAlarm(pfa=float(pmf.sum()), error=error,
                              alarm_pmf=pmf, grid=tuple(grid))  # type: ignore[arg-type]
