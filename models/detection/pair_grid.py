"""Grid propagation of a pair of recursions driven by one packet stream (docs/theory.md §12.3).

The robust detectors of :mod:`eavesguard.models.detection.robust` keep two
scalar recursions ``x = (x_1, x_2)``, one per loss rate of their grid, both
moved by the same observation ``lambda_k``::

    x_k = phi(x_{k-1}, lambda_k),   alarm when x_k in the alarm region

(an up-set: if ``x`` alarms, so does every point above it in both
coordinates).  ``x_k`` is a Markov chain on the plane with two successors per
point, so its law is propagated as the Shiryaev log-odds is in one dimension
(:mod:`eavesguard.models.detection.log_odds_grid`), on a product grid:

* ``N x N`` cell centres on the detector's box ``[lo_1, hi_1] x [lo_2, hi_2]``
  (centres on the edges; the box holds every surviving point: a point above
  ``hi_j`` alarms, none falls below ``lo_j``); centres inside the alarm region
  carry no mass;
* each live centre is mapped exactly through ``phi``; an image in the alarm
  region is absorbed (an alarm at this step, decided on the exact image),
  otherwise its mass is split bilinearly over the four surrounding centres,
  the share of any centre inside the alarm region moved to the live ones (the
  lower-left one always is, the region being an up-set).

Rows and columns run over the live cells only; row 0 collects the absorbed
mass.  The interface is that of :class:`~eavesguard.models.detection.log_odds_grid.LogOddsGrid`
(``N``, ``dx``, :meth:`PairGrid.matrix`, :meth:`PairGrid.move`,
:meth:`PairGrid.start`, :meth:`PairGrid.first_step`), so the exact false
alarms and delays and the transient's covariance propagation run on either.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
import scipy.sparse as sp

from eavesguard.models.base.errors import SpecError

__all__ = ["PairRecursion", "PairGrid", "PAIR_GRID"]

#: Default cells per axis of the product grid (65,536 cells in all).
PAIR_GRID = 256


class PairRecursion(Protocol):
    """What :class:`PairGrid` needs from a detector with two recursions."""

    @property
    def start(self) -> tuple[float, float]:
        """The pair of statistics before the first observation."""

    def step(self, x1: np.ndarray, x2: np.ndarray, lam: bool) -> tuple[np.ndarray, np.ndarray]:
        """Both recursions after one observation ``lam`` (1: packet received)."""

    def alarmed(self, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
        """Whether each point is in the alarm region."""

    def box(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """``(lo, hi)``: the box holding every surviving point."""


class PairGrid:
    """Product grid on a pair detector's box and its transition matrices.

    Parameters
    ----------
    detector : PairRecursion
        The two recursions, their alarm region and box.
    N : int
        Cells per axis (at least 4).

    Attributes
    ----------
    N : int
        Number of live cells (centres outside the alarm region): the length of
        the mass vectors.
    dx : (2,) ndarray
        Cell widths.
    x : (2, N) ndarray
        Live cell centres.
    """

    def __init__(self, detector: PairRecursion, N: int) -> None:
        side = int(N)
        if side < 4:
            raise SpecError(f"grid must have at least 4 cells per axis; got {N}")
        lo, hi = (np.asarray(v, dtype=float) for v in detector.box())
        if not np.all(hi > lo):
            raise SpecError(f"the detector's box is empty: lo = {lo}, hi = {hi}")
        self.detector, self.side, self.lo = detector, side, lo
        self.dx = (hi - lo) / (side - 1)
        i = np.arange(side)
        x1, x2 = np.meshgrid(lo[0] + i * self.dx[0], lo[1] + i * self.dx[1], indexing="ij")
        live = ~np.asarray(detector.alarmed(x1.ravel(), x2.ravel()), dtype=bool)
        self.index = np.where(live, np.cumsum(live) - 1, -1)  # full cell -> live cell (-1: dead)
        self.x = np.stack([x1.ravel()[live], x2.ravel()[live]])
        self.N = int(live.sum())
        if self.N == 0:
            raise SpecError("every grid cell is inside the alarm region (a threshold so low "
                            "that the detector alarms at k = 1)")
        self._mats: dict[float, sp.csr_matrix] = {}
        self._moves: dict[bool, sp.csr_matrix] = {}

    def _split(self, y1: np.ndarray, y2: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                             np.ndarray]:
        """Absorbed mask, ``(4, m)`` live target cells and weights of the surviving images."""
        s = self.side
        absorbed = np.asarray(self.detector.alarmed(y1, y2), dtype=bool)
        keep = ~absorbed
        u1 = np.clip((y1[keep] - self.lo[0]) / self.dx[0], 0.0, s - 1.0)  # fractional index
        u2 = np.clip((y2[keep] - self.lo[1]) / self.dx[1], 0.0, s - 1.0)
        j1 = np.minimum(np.floor(u1).astype(np.int64), s - 2)
        j2 = np.minimum(np.floor(u2).astype(np.int64), s - 2)
        w1, w2 = u1 - j1, u2 - j2
        full = np.stack([j1 * s + j2, (j1 + 1) * s + j2, j1 * s + j2 + 1, (j1 + 1) * s + j2 + 1])
        w = np.stack([(1 - w1) * (1 - w2), w1 * (1 - w2), (1 - w1) * w2, w1 * w2])
        cells = self.index[full]
        w = np.where(cells >= 0, w, 0.0)                  # no mass inside the alarm region
        total = w.sum(axis=0)
        if not np.all(total > 0):                         # the lower-left centre is live
            raise SpecError("the detector's alarm region is not an up-set (internal error)")
        return absorbed, np.maximum(cells, 0), w / total

    def _parts(self, lam: bool, q: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        cols = np.arange(self.N)
        y1, y2 = self.detector.step(self.x[0], self.x[1], lam)
        absorbed, cells, w = self._split(np.asarray(y1, float), np.asarray(y2, float))
        keep = cols[~absorbed]
        rows = np.concatenate([np.zeros(int(absorbed.sum()), np.int64), (cells + 1).ravel()])
        cc = np.concatenate([cols[absorbed], np.tile(keep, 4)])
        vals = np.concatenate([np.full(int(absorbed.sum()), q), q * w.ravel()])
        return rows, cc, vals

    def _csr(self, parts: list[tuple[np.ndarray, np.ndarray, np.ndarray]]) -> sp.csr_matrix:
        rows, cols, vals = (np.concatenate([p[i] for p in parts]) for i in range(3))
        return sp.csr_matrix((vals, (rows, cols)), shape=(self.N + 1, self.N))

    def matrix(self, received: float) -> sp.csr_matrix:
        """``(N + 1, N)`` transition of a step with ``P(lambda = 1) = received`` (row 0: alarms)."""
        if received not in self._mats:
            self._mats[received] = self._csr([self._parts(True, received),
                                              self._parts(False, 1.0 - received)])
        return self._mats[received]

    def move(self, lam: bool) -> sp.csr_matrix:
        """``(N + 1, N)`` move of one known outcome, unweighted."""
        if lam not in self._moves:
            self._moves[lam] = self._csr([self._parts(lam, 1.0)])
        return self._moves[lam]

    def start(self, lam: bool) -> tuple[bool, np.ndarray]:
        """Where ``x_1`` lands from the detector's start with outcome ``lam``."""
        s1, s2 = self.detector.start
        y1, y2 = self.detector.step(np.array([s1], float), np.array([s2], float), lam)
        absorbed, cells, w = self._split(np.asarray(y1, float), np.asarray(y2, float))
        weights = np.zeros(self.N)
        if not absorbed[0]:
            np.add.at(weights, cells[:, 0], w[:, 0])
        return bool(absorbed[0]), weights

    def first_step(self, received: float) -> tuple[float, np.ndarray]:
        """Absorbed mass and cell masses after ``k = 1``."""
        absorbed_mass, v = 0.0, np.zeros(self.N)
        for lam, q in ((True, received), (False, 1.0 - received)):
            absorbed, weights = self.start(lam)
            if absorbed:
                absorbed_mass += q
            else:
                v += q * weights
        return absorbed_mass, v
