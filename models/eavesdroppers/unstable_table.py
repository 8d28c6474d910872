"""The attack table of an unstable plant: errors against ``s`` up to the horizon (§13).

Every encoding (column) and eavesdropper (row) on common random numbers:
the same plant, sensor and eavesdropper-channel draws for every column.  The
paths start one step before the switch with the public branch point
``x_s(tau - 1) = 0`` (docs/theory.md §13), so every error stays below
``tr Pi_T`` and the horizon is checked against the float64 range
(:func:`~eavesguard.models.expectations.unstable.check_horizon`).

Columns:

* ``iid`` -- the scheme of eq:scheme with i.i.d. noise ``N(0, Sigma_n)`` at
  ``mu``, ``u_k`` from the keyed PRF.  Rows: ``naive`` (trusts every packet),
  ``mmse`` (the exact MMSE eavesdropper: a mixture over the time ``t`` of the
  last real packet, every ``t`` since the switch kept, so no window; SPEC §5
  and docs/theory.md §5.1), ``oracle`` (told ``u_k``, measured), ``prior``
  (ignores every packet: ``tr Pi_s``).
* ``decoy:K`` -- ``K`` exchangeable decoy tracks branched at the switch
  (docs/theory.md §5), the keyed track choice.  Rows: ``naive`` (trusts every
  packet), ``labelled`` (told each packet's track and the branch point: the
  mean of its track predictions, whose error is ``L_lab(s)`` exactly), ``prior``.

Analytic companions: the naive and oracle closed forms and the labelled
floor ``L_lab(s)`` (a floor for every eavesdropper without the key).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from eavesguard.models.base.errors import SpecError
from eavesguard.models.base.validation import as_positive_int, as_probability
from eavesguard.models.eavesdroppers.decoys import KeyedTrackChoice
from eavesguard.models.eavesdroppers.labelled import labelled_floor_series
from eavesguard.models.expectations.steady import SteadyState
from eavesguard.models.expectations.unstable import (
    check_horizon,
    naive_error_series,
    oracle_error_series,
    prediction_traces,
)
from eavesguard.models.linalg.factor import psd_factor
from eavesguard.models.montecarlo.stats import t_quantile
from eavesguard.models.system.encoding import parse_decoys
from eavesguard.models.system.indicator import KeyedIndicator, parse_key

__all__ = ["UnstableAttackRow", "UnstableAttackTable", "simulate_unstable_attack",
           "mmse_has_density",
           "IID_ROWS", "DECOY_ROWS"]

#: Eavesdroppers of the i.i.d.-noise column and of a decoy column.
IID_ROWS = ("naive", "mmse", "oracle", "prior")
DECOY_ROWS = ("naive", "labelled", "prior")
CONFIDENCE = 0.95


@dataclass(frozen=True)
class UnstableAttackRow:
    """One eavesdropper against one encoding, at every ``s = 1 .. T``.

    Attributes
    ----------
    column, eavesdropper : str
        The encoding (``"iid"`` or ``"decoy:K"``) and the eavesdropper.
    mean, half_width : (T,) ndarray
        Mean squared error over paths at each ``s`` and the half width of its
        95 % interval (Student t over paths).
    analytic : (T,) ndarray or None
        The closed form where there is one (naive, oracle, prior, labelled).
    at_horizon : float
        ``mean[T - 1]``.
    growth_rate : float
        Measured growth per step: ``(mean[T-1] / mean[T//2 - 1])^(1 / (T - T//2))``
        (``rho(A)^2`` for an error that diverges, 1 for a bounded one).
    """

    column: str
    eavesdropper: str
    mean: np.ndarray = field(repr=False)
    half_width: np.ndarray = field(repr=False)
    analytic: np.ndarray | None = field(repr=False)
    at_horizon: float
    growth_rate: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {"column": self.column, "eavesdropper": self.eavesdropper,
                "at_horizon": self.at_horizon, "growth_rate": self.growth_rate,
                "mean": self.mean.tolist(), "half_width": self.half_width.tolist(),
                "analytic": None if self.analytic is None else self.analytic.tolist()}


@dataclass(frozen=True)
class UnstableAttackTable:
    """The attack table of an unstable plant (module notes).

    Attributes
    ----------
    plant : str
    rows : tuple of UnstableAttackRow
    horizon : int
        ``T``.
    paths, seed : int
        Paths and the seed of the plant, sensor and channel draws.
    key_fingerprint : str
        Which key drew ``u_k`` and the tracks.
    mu, gamma_e : float
    decoys : int or None
    growth_rate : float
        ``rho(A)^2``.
    decoy_floor : (T,) ndarray or None
        ``L_lab(s)``.
    """

    plant: str
    rows: tuple[UnstableAttackRow, ...]
    horizon: int
    paths: int
    seed: int
    key_fingerprint: str
    mu: float
    gamma_e: float
    decoys: int | None
    growth_rate: float
    decoy_floor: np.ndarray | None = field(repr=False)

    def row(self, column: str, eavesdropper: str) -> UnstableAttackRow:
        """The row of one eavesdropper against one encoding."""
        for r in self.rows:
            if r.column == column and r.eavesdropper == eavesdropper:
                return r
        raise SpecError(f"no row {eavesdropper!r} in column {column!r}; rows: "
                        + ", ".join(f"{r.column}/{r.eavesdropper}" for r in self.rows))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {"plant": self.plant, "stable": False, "horizon": self.horizon,
                "paths": self.paths, "seed": self.seed, "key_fingerprint": self.key_fingerprint,
                "mu": self.mu, "gamma_e": self.gamma_e, "decoys": self.decoys,
                "growth_rate": self.growth_rate,
                "decoy_floor": None if self.decoy_floor is None else self.decoy_floor.tolist(),
                "rows": [r.to_dict() for r in self.rows]}


def mmse_has_density(ss: SteadyState) -> bool:
    """Whether the mmse row can run: ``K_f S K_f'`` and ``Sigma_n`` positive definite."""
    kf = ss.filter
    U = kf.K @ kf.innovation_cov @ kf.K.T
    for M in (U, np.asarray(ss.Sigma_noise)):
        w = np.linalg.eigvalsh(0.5 * (M + M.T))
        if not w[0] > 1e-12 * max(w[-1], 1e-300):
            return False
    return True


def _gauss_terms(C: np.ndarray, what: str) -> tuple[np.ndarray, float]:
    """``(C^-1, 0.5 log det C)``; refuses a singular covariance (no density)."""
    w = np.linalg.eigvalsh(0.5 * (C + C.T))
    if not w[0] > 1e-12 * max(w[-1], 1e-300):
        raise SpecError(f"the mmse eavesdropper needs {what} positive definite (a density for "
                        f"each packet); its smallest eigenvalue is {w[0]:.3g}: measure more "
                        "outputs (C of full row rank n) or give a definite noise matrix")
    return np.linalg.inv(C), 0.5 * float(np.sum(np.log(w)))


class _Mmse:
    """The exact MMSE eavesdropper against i.i.d. noise, every hypothesis since the switch.

    Hypothesis ``t``: the last real packet received was at step ``t`` (``t = 0``:
    none since the switch; then ``z_0`` is the public branch point ``0``).
    Given it the next real packet is ``N(A^j z_t, G_j)``, ``G_j = sum_(i<j) A^i
    K_f S K_f' A'^i``, ``j`` steps later; a noise packet is ``N(0, Sigma_n)``
    whatever ``t``.  The estimate is ``sum_t w_t A^(s-t) z_t``.
    """

    def __init__(self, ss: SteadyState, mu: float, paths: int, steps: int):
        A = ss.plant.A
        n = A.shape[0]
        kf = ss.filter
        U = kf.K @ kf.innovation_cov @ kf.K.T
        U = 0.5 * (U + U.T)
        _gauss_terms(U, "K_f S K_f' (the real estimate's step)")  # refuses a singular one
        floor = float(np.linalg.eigvalsh(U)[0])  # G_j >= U: every eigenvalue at least this
        G, self.Ginv, self.half_logdet = np.zeros((n, n)), [None], [0.0]
        for _ in range(steps):
            G = A @ G @ A.T + U  # G_j = A G_(j-1) A' + K_f S K_f'
            # G_j's spread grows like rho(A)^(2j): its small eigenvalues are clamped at the
            # proved floor (only old hypotheses, of weight ~ q^j, are affected)
            w, V = np.linalg.eigh(0.5 * (G + G.T))
            w = np.maximum(w, floor)
            self.Ginv.append((V / w) @ V.T)
            self.half_logdet.append(0.5 * float(np.sum(np.log(w))))
        self.Ninv, self.noise_half_logdet = _gauss_terms(np.array(ss.Sigma_noise),
                                                         "the noise covariance Sigma_n")
        self.A, self.mu = A, mu
        self.pred = np.zeros((paths, steps + 1, n))  # A^(s - t) z_t
        self.lw = np.full((paths, steps + 1), -np.inf)
        self.lw[:, 0] = 0.0  # at the switch: the branch point, with certainty
        self.s = 0

    def step(self, z: np.ndarray, got: np.ndarray) -> np.ndarray:
        """Advance to the next step with packet ``z`` where ``got``; return the estimate."""
        self.s += 1
        s, H = self.s, self.s  # hypotheses t = 0 .. s - 1 alive before this packet
        self.pred[:, :H] = self.pred[:, :H] @ self.A.T  # predictions to step s
        if np.any(got):
            idx = np.nonzero(got)[0]
            zz = z[idx]
            d = zz[:, None, :] - self.pred[idx, :H]  # residual under "real" per hypothesis
            ages = s - np.arange(H)  # j = s - t
            ll = np.empty((idx.size, H))
            for t in range(H):  # log N(z; A^j z_t, G_j)
                Gi = self.Ginv[ages[t]]
                ll[:, t] = (-0.5 * np.einsum("pi,ij,pj->p", d[:, t], Gi, d[:, t])
                            - self.half_logdet[ages[t]])
            lw = self.lw[idx, :H]
            log_real = math.log1p(-self.mu) if self.mu < 1 else -math.inf  # P(u_k = 1)
            log_noise = math.log(self.mu) if self.mu > 0 else -math.inf  # P(u_k = 0)
            # "z is real": a new hypothesis t = s, weighted by the evidence of every old one
            real = np.logaddexp.reduce(lw + ll, axis=1) + log_real
            noise = (-0.5 * np.einsum("pi,ij,pj->p", zz, self.Ninv, zz)
                     - self.noise_half_logdet)  # log N(z; 0, Sigma_n), whatever t
            keep = lw + log_noise + noise[:, None]  # "z is noise": every t stays
            new = np.concatenate([keep, real[:, None]], axis=1)
            new -= np.max(new, axis=1, keepdims=True)  # normalised: the best is 0
            self.lw[idx, :H + 1] = new
            self.pred[idx, H] = zz
        self.lw[~got, H] = -np.inf
        w = np.exp(self.lw[:, :H + 1])
        w /= np.sum(w, axis=1, keepdims=True)
        return np.einsum("pt,pti->pi", w, self.pred[:, :H + 1])


def _draws(ss: SteadyState) -> tuple[np.ndarray, ...]:
    A, C = ss.plant.A, ss.plant.C
    return (A, C, psd_factor(ss.plant.Q), np.linalg.cholesky(ss.plant.R),
            ss.filter.K, psd_factor(ss.P_bar))


def _stats(sq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-step mean and 95 % half width of ``(T, paths)`` squared errors."""
    q = t_quantile(sq.shape[1], CONFIDENCE)
    scale = np.max(sq, axis=1, keepdims=True)  # errors near 1e280 would overflow squared
    scale = np.where(scale > 0, scale, 1.0)
    u = sq / scale
    return ((u.mean(axis=1) * scale[:, 0]),
            q * u.std(axis=1, ddof=1) * scale[:, 0] / np.sqrt(sq.shape[1]))


def _growth(mean: np.ndarray) -> float:
    T = mean.size
    h = T // 2
    if T < 2 or not (mean[h - 1] > 0 and mean[-1] > 0):
        return float("nan")
    return float((mean[-1] / mean[h - 1]) ** (1.0 / (T - h)))


def simulate_unstable_attack(ss: SteadyState, *, gamma_e: float, mu: float, horizon: int,
                             paths: int, seed: int, key: bytes | str,
                             decoys: int | None = None, iid: bool = True,
                             mmse: bool = True) -> UnstableAttackTable:
    """Measure every eavesdropper against each encoding up to the horizon (module notes).

    Parameters
    ----------
    ss : SteadyState
        The plant and its filter; ``ss.Sigma_noise`` is the i.i.d. column's noise.
    gamma_e : float
        Eavesdropper's loss probability.
    mu : float
        Noise probability of the i.i.d. column.
    horizon : int
        ``T``, at most :func:`~eavesguard.models.expectations.unstable.horizon_limit`.
    paths : int
        Paths (``>= 2``).
    seed : int
        Seed of the plant, sensor, decoy and channel draws.
    key : bytes or str
        Key of ``u_k`` and of the track choice.
    decoys : int, optional
        ``K``: add a ``decoy:K`` column.
    iid, mmse : bool
        Whether to run the i.i.d. column and its mmse row (the slowest).

    Returns
    -------
    UnstableAttackTable
    """
    T = check_horizon(ss, horizon, "horizon")
    ge = as_probability(gamma_e, "gamma_e", low_open=False)
    m = as_probability(mu, "mu", low_open=False)
    paths = as_positive_int(paths, "paths", minimum=2)
    K = None if decoys is None else parse_decoys(decoys, "decoys")
    if not iid and K is None:
        raise SpecError("nothing to simulate: give decoys or keep the i.i.d. column")
    key = parse_key(key)
    rng = np.random.default_rng(seed)
    A, C, LQ, LR, Kf, LP = _draws(ss)
    n, p_idx = A.shape[0], np.arange(paths)
    x = rng.standard_normal((paths, n)) @ LP.T  # x(tau - 1), branch point x_s(tau - 1) = 0
    xs = np.zeros((paths, n))
    sq: dict[tuple[str, str], np.ndarray] = {}
    cols = []
    if iid:
        cols += [("iid", r) for r in IID_ROWS if mmse or r != "mmse"]
        noise_mask = KeyedIndicator(key, m).noise_mask(p_idx, 0, T)
        LN = _psd(np.asarray(ss.Sigma_noise))  # n ~ N(0, Sigma_n)
        naive_i, oracle_i = np.zeros((paths, n)), np.zeros((paths, n))
        filt = _Mmse(ss, m, paths, T) if mmse else None
    if K is not None:
        dname = f"decoy:{K}"
        cols += [(dname, r) for r in DECOY_ROWS]
        track = KeyedTrackChoice(key, K).tracks(p_idx, 0, T)
        LS = np.linalg.cholesky(ss.filter.innovation_cov)
        d = np.zeros((paths, K, n))  # decoys, from the branch point
        last = np.zeros((paths, K + 1, n))  # the labelled eavesdropper's track predictions
        naive_d = np.zeros((paths, n))
    for c in cols:
        sq[c] = np.empty((T, paths))
    for k in range(T):
        x = x @ A.T + rng.standard_normal((paths, n)) @ LQ.T  # x+ = A x + w
        y = x @ C.T + rng.standard_normal((paths, C.shape[0])) @ LR.T  # y = C x + v
        pred = xs @ A.T
        xs = pred + (y - pred @ C.T) @ Kf.T  # the sensor's filter (eq:pbar)
        got = rng.random(paths) >= ge  # the eavesdropper's channel, common to every column
        if K is not None:
            e = rng.standard_normal((paths, K, LS.shape[0])) @ LS.T @ Kf.T  # K_f e_j
            d = d @ A.T + e
        if iid:
            real = ~noise_mask[:, k]
            z = np.where(real[:, None], xs, rng.standard_normal((paths, n)) @ LN.T)
            naive_i = np.where(got[:, None], z, naive_i @ A.T)
            oracle_i = np.where((got & real)[:, None], xs, oracle_i @ A.T)
            sq[("iid", "naive")][k] = np.sum((x - naive_i) ** 2, axis=1)
            sq[("iid", "oracle")][k] = np.sum((x - oracle_i) ** 2, axis=1)
            sq[("iid", "prior")][k] = np.sum(x ** 2, axis=1)
            if filt is not None:
                sq[("iid", "mmse")][k] = np.sum((x - filt.step(z, got)) ** 2, axis=1)
        if K is not None:
            tracks = np.concatenate([xs[:, None, :], d], axis=1)  # track 0 is real
            z = tracks[p_idx, track[:, k]]
            naive_d = np.where(got[:, None], z, naive_d @ A.T)
            last = last @ A.T
            hit = np.nonzero(got)[0]
            last[hit, track[hit, k]] = z[hit]
            sq[(dname, "naive")][k] = np.sum((x - naive_d) ** 2, axis=1)
            sq[(dname, "labelled")][k] = np.sum((x - last.mean(axis=1)) ** 2, axis=1)
            sq[(dname, "prior")][k] = np.sum(x ** 2, axis=1)
    # "prior" for every column; the other analytic series per (column, eavesdropper)
    analytic: dict[str | tuple[str, str], np.ndarray] = {
        "prior": prediction_traces(ss, T + 1)[1:]}
    if iid:
        analytic[("iid", "naive")] = naive_error_series(ss, ge, m, T + 1)[1:]
        analytic[("iid", "oracle")] = oracle_error_series(ss, ge, m, T + 1)[1:]
    floor = None
    if K is not None:
        floor = labelled_floor_series(ss, K, ge, T + 1)[1:]
        analytic[(dname, "labelled")] = floor
    rows = []
    for c in cols:
        mean, hw = _stats(sq[c])
        exact = analytic.get("prior") if c[1] == "prior" else analytic.get(c)
        rows.append(UnstableAttackRow(column=c[0], eavesdropper=c[1], mean=mean, half_width=hw,
                                      analytic=exact, at_horizon=float(mean[-1]),
                                      growth_rate=_growth(mean)))
    rho = ss.plant.spectral_radius
    return UnstableAttackTable(plant=ss.plant.name, rows=tuple(rows), horizon=T, paths=paths,
                               seed=int(seed),
                               key_fingerprint=KeyedIndicator(key, m).fingerprint, mu=m,
                               gamma_e=ge, decoys=K, growth_rate=rho * rho, decoy_floor=floor)


def _psd(M: np.ndarray) -> np.ndarray:
    w, V = np.linalg.eigh(0.5 * (M + M.T))
    return V * np.sqrt(np.clip(w, 0.0, None))
