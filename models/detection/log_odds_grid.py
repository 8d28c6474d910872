"""Grid propagation of the Shiryaev log-odds (docs/theory.md §3 and §9).

The log-odds ``L_k = log(M_k / (1 - M_k))`` of the no-change posterior is a
Markov chain (:mod:`models.detection.shiryaev`)::

    L_k = g(L_{k-1}) + log f0(lambda_k)/f1(lambda_k),   g(L) = log(1-kappa) - log(e^{-L} + kappa)

with two successors per value.  Its exact support has up to ``2^k`` points
that do not collapse onto a lattice, so the probability mass of ``L_k`` is
propagated on a fine grid with absorption at the threshold
``c = log(h / (1 - h))`` (eq:stop: the alarm is raised when ``L_k <= c``):

* ``N`` cell centres ``x_i = c + (i - 1/2) dx``, ``i = 1..N``, the top one at
  the largest reachable value ``L_max = log(1-kappa) - log(kappa) + log f0(1)/f1(1)``,
  so nothing is truncated at the top;
* each centre is mapped exactly through ``g`` and the shift of one outcome; a
  mapped value ``y <= c`` is absorbed (an alarm at this step), otherwise its
  mass is split linearly between the two neighbouring centres (clamped to the
  lowest centre just above ``c``, so the alarm decision is exact for the
  representative point).

:class:`LogOddsGrid` holds the grid and one sparse ``(N + 1, N)`` matrix per
outcome (row 0: absorbed); :mod:`design.threshold.exact` (false alarms and
delays) and :mod:`models.expectations.transient` (the covariances through the alarm) both
propagate with it.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from eavesguard.models.detection.shiryaev import DetectorParameters

__all__ = ["LogOddsGrid", "DEFAULT_GRID"]

#: Default number of grid cells on the log-odds axis.
DEFAULT_GRID = 8192


class LogOddsGrid:
    """Cell-centred grid on ``(c, L_max]`` and its transition matrices.

    Parameters
    ----------
    params : DetectorParameters
        ``gamma``, ``gamma_bar``, ``kappa`` and the recursion constants.
    c : float
        Lower edge: the log-odds threshold ``log(h / (1 - h))`` (mass at or
        below it is absorbed).
    N : int
        Number of cells (at least 4).

    Attributes
    ----------
    dx : float
        Cell width; ``0.0`` when ``L_max <= c`` (every path alarms at ``k = 1``).
    x : (N,) ndarray
        Cell centres (absent when ``dx == 0``).
    """

    def __init__(self, params: DetectorParameters, c: float, N: int) -> None:
        self.params, self.c, self.N = params, float(c), max(int(N), 4)
        top = params.log_odds_max
        if not top > self.c:
            self.dx = 0.0      # every value is at or below the threshold: alarm at k = 1
            return
        self.dx = (top - self.c) / (self.N - 0.5)
        self.x = self.c + (np.arange(1, self.N + 1) - 0.5) * self.dx
        self._mats: dict[float, sp.csr_matrix] = {}
        self._moves: dict[bool, sp.csr_matrix] = {}

    def locate(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Absorbed mask, lower cell index (0-based) and weight of the upper cell."""
        absorbed = y <= self.c
        u = np.clip((y - self.c) / self.dx - 0.5, 0.0, self.N - 1.0)   # fractional cell index
        j = np.minimum(np.floor(u).astype(np.int64), self.N - 2)
        w = u - j
        return absorbed, j, w

    def _parts(self, llr: float, q: float) -> tuple[list, list, list]:
        """Rows, columns and values of one outcome's moves, weighted by ``q``."""
        cells = np.arange(self.N)
        absorbed, j, w = self.locate(self.params.prior_map(self.x) + llr)  # y = g(x) + llr
        keep = ~absorbed
        rows = [np.zeros(int(absorbed.sum()), dtype=np.int64), j[keep] + 1, j[keep] + 2]
        cols = [cells[absorbed], cells[keep], cells[keep]]
        vals = [np.full(int(absorbed.sum()), q), q * (1.0 - w[keep]), q * w[keep]]
        return rows, cols, vals

    def _csr(self, parts: list[tuple[list, list, list]]) -> sp.csr_matrix:
        rows = np.concatenate([r for p in parts for r in p[0]])
        cols = np.concatenate([c for p in parts for c in p[1]])
        vals = np.concatenate([v for p in parts for v in p[2]])
        return sp.csr_matrix((vals, (rows, cols)), shape=(self.N + 1, self.N))

    def matrix(self, received: float) -> sp.csr_matrix:
        """Transition of one step whose observation is ``lambda = 1`` w.p. ``received``.

        An ``(N + 1, N)`` matrix: row 0 collects the absorbed mass (alarms at this
        step), rows ``1..N`` the surviving mass of cells ``0..N-1``.
        """
        if received not in self._mats:
            p = self.params
            self._mats[received] = self._csr([self._parts(p.llr_received, received),
                                              self._parts(p.llr_lost, 1.0 - received)])
        return self._mats[received]

    def move(self, lam: bool) -> sp.csr_matrix:
        """The ``(N + 1, N)`` move of one known outcome (``lam``: packet received), unweighted."""
        if lam not in self._moves:
            p = self.params
            self._moves[lam] = self._csr([self._parts(p.llr_received if lam else p.llr_lost,
                                                      1.0)])
        return self._moves[lam]

    def start(self, lam: bool) -> tuple[bool, np.ndarray]:
        """Where ``L_1`` lands from ``L_0 = +inf`` with outcome ``lam``: absorbed, cell weights."""
        p = self.params
        y = p.log_keep - p.log_kappa + (p.llr_received if lam else p.llr_lost)   # g(+inf) + llr
        absorbed, j, w = self.locate(np.array([y]))
        weights = np.zeros(self.N)
        if not absorbed[0]:
            weights[j[0]] += 1.0 - w[0]
            weights[j[0] + 1] += w[0]
        return bool(absorbed[0]), weights

    def first_step(self, received: float) -> tuple[float, np.ndarray]:
        """Absorbed mass and cell masses after ``k = 1`` (from ``L_0 = +inf``)."""
        absorbed_mass, v = 0.0, np.zeros(self.N)
        for lam, q in ((True, received), (False, 1.0 - received)):
            absorbed, weights = self.start(lam)
            if absorbed:
                absorbed_mass += q
            else:
                v += q * weights
        return absorbed_mass, v
