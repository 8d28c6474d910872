"""The numpy eavesdroppers the compiled kernels replaced: an independent reference.

These are the vectorised-over-paths numpy implementations of the ``gated``,
``lr-gated``, ``gpb1`` and ``mmse`` (i.i.d. noise) estimators that
:mod:`eavesguard.models.eavesdroppers.estimators` ran before its per-path loops were
compiled (:mod:`eavesguard.models.eavesdroppers.kernels`).  They compute in log space
where the kernels normalise linear weights, element-wise over arrays where the
kernels loop, so agreement to rounding is a check of both
(tests/models/test_eaves_kernels.py).  ``Tracks`` is the labelled eavesdropper
(docs/theory.md §5.3) element-wise (tests/models/test_attack_labelled.py).  Not the
code under test.
"""

from __future__ import annotations

import math

import numpy as np

from eavesguard.models.eavesdroppers.estimators import (
    _inv_logdet,
    mixture_densities,
    settled_window,
    window_covariances,
)

_LOG2PI = math.log(2.0 * math.pi)


class _Estimator:
    """Base: state for ``P`` paths; ``step`` returns ``(P, variants, n)``."""

    variants = 1

    def __init__(self, model, paths: int) -> None:
        self.model = model
        self.paths = paths


class Gate(_Estimator):
    """Accepts a packet when a test against its own prediction passes, one state per level.

    The prediction ``A^a z_last`` of a real packet has error covariance ``G_a``
    (:func:`window_covariances`), ``a`` the steps since the last accepted packet.
    """

    kind = "gated"

    def __init__(self, model, paths):
        super().__init__(model, paths)
        self._levels = model.gate_levels(self.kind)
        self.variants = self._levels.size
        self.W = settled_window(model.A, model.P_cond)  # the kernel's table
        G = window_covariances(model.A, model.U, model.P_cond, self.W)
        G[0] = G[1]  # never used: ages start at 1
        self.Ginv, self.logdet = _inv_logdet(G)
        Sinv, self.logdet_n = _inv_logdet(model.Sigma_noise[None])
        self.Sinv = Sinv[0]
        self.x = np.zeros((paths, self.variants, model.n))
        self.age = np.full((paths, self.variants), self.W + 1)  # nothing accepted yet

    def levels(self):
        return self._levels

    def _score(self, d: np.ndarray, z: np.ndarray, idx: np.ndarray) -> np.ndarray:
        # Mahalanobis distance d' G_a^-1 d of the packet from the prediction
        return _quad(d, self.Ginv[idx])

    def _passes(self, score):
        return score <= self._levels[None, :]

    def step(self, obs):
        W = self.W
        pred = _apply(self.model.A, self.x)  # A^a z_last
        self.age = np.minimum(self.age + 1, W + 1)
        d = obs.z[:, None, :] - pred
        score = self._score(d, obs.z, self.age)
        acc = obs.received[:, None] & self._passes(score)
        self.x = np.where(acc[:, :, None], obs.z[:, None, :], pred)
        self.age = np.where(acc, 0, self.age)
        return self.x


class LRGate(Gate):
    """Accepts when ``log N(z; A^a z_last, G_a) - log N(z; 0, Sigma_n)`` reaches the level."""

    kind = "lr-gated"

    def _score(self, d, z, idx):
        q_real = _quad(d, self.Ginv[idx]) + self.logdet[idx]
        q_noise = _quad(z, self.Sinv) + self.logdet_n[0]
        return 0.5 * (q_noise[:, None] - q_real)  # log likelihood ratio

    def _passes(self, score):
        return score >= self._levels[None, :]


def _loglik(d: np.ndarray, Pc: np.ndarray) -> np.ndarray:
    """``log N(d; 0, Pc)`` for a stack ``d (P, n)``, ``Pc (P, n, n)``."""
    if d.shape[1] == 2:  # closed form for the common case
        a, b, c = Pc[:, 0, 0], Pc[:, 0, 1], Pc[:, 1, 1]
        det = a * c - b * b
        q = (c * d[:, 0] ** 2 - 2.0 * b * d[:, 0] * d[:, 1] + a * d[:, 1] ** 2) / det
        return -0.5 * (q + np.log(det) + 2 * _LOG2PI)
    q = _quad(d, np.linalg.inv(Pc))
    return -0.5 * (q + np.linalg.slogdet(Pc)[1] + d.shape[1] * _LOG2PI)


class GPB1(_Estimator):
    """Two hypotheses per packet (real / not), merged by moment matching (GPB1).

    Belief ``N(x, Pc)`` on ``x_s``: predict ``x = A x``, ``Pc = A Pc A' + U``;
    a packet is real with posterior ``w = (1-mu) N(z; x, Pc) / ((1-mu) N(z; x, Pc)
    + mu N(z; 0, Sigma_n))``; then ``x <- w z + (1-w) x`` and
    ``Pc <- (1-w) Pc + w (1-w) (z-x)(z-x)'``.
    """

    def __init__(self, model, paths):
        super().__init__(model, paths)
        self.x = np.zeros((paths, model.n))
        self.Pc = np.broadcast_to(model.P_cond, (paths, model.n, model.n)).copy()
        Sinv, logdet = _inv_logdet(model.Sigma_noise[None])
        self.Sinv, self.logdet_n = Sinv[0], float(logdet[0])

    def step(self, obs):
        m, A = self.model, self.model.A
        x = self.x @ A.T
        Pc = _apply(A, _apply(A, self.Pc).swapaxes(1, 2)) + m.U  # A Pc A' + U
        d = obs.z - x
        ll_real = _loglik(d, Pc)
        ll_noise = -0.5 * (_quad(obs.z, self.Sinv) + self.logdet_n + m.n * _LOG2PI)
        w = _posterior_real(m.mu, ll_real, ll_noise)
        w = np.where(obs.received, w, 0.0)
        self.x = x + w[:, None] * d  # w z + (1 - w) x
        self.Pc = ((1.0 - w)[:, None, None] * Pc
                   + (w * (1.0 - w))[:, None, None] * d[:, :, None] * d[:, None, :])
        return self.x[:, None, :]


def _posterior_real(mu: float, ll_real: np.ndarray, ll_noise: np.ndarray) -> np.ndarray:
    """``P(real | z)`` from the two log-likelihoods and the prior share ``1 - mu``."""
    if mu <= 0.0:
        return np.ones_like(ll_real)
    log_odds = math.log1p(-mu) - math.log(mu) + ll_real - ll_noise
    return 0.5 * (1.0 + np.tanh(0.5 * np.clip(log_odds, -700, 700)))  # sigmoid, no overflow


class MMSE(_Estimator):
    """The i.i.d. mmse filter of :class:`models.eavesdroppers.estimators._MMSE` (same hypotheses),
    in log scale over whole arrays: each weight kept as a logarithm, every branch
    summed by log-sum-exp, every slot propagated."""

    def __init__(self, model, paths):
        super().__init__(model, paths)
        W, n = model.window, model.n
        self.Ginv, self.half_logdet = mixture_densities(model)
        Sinv, ld = _inv_logdet(model.Sigma_noise[None])
        self.Sinv, self.half_logdet_n = Sinv[0], 0.5 * (float(ld[0]) + n * _LOG2PI)
        self.mean = np.zeros((paths, W + 1, n))  # A^a z_{k-a} per slot
        self.logw = np.full((paths, W + 1), -np.inf)
        self.logw_inf = np.zeros(paths)  # before any packet: H_inf
        self.k = 0
        mu = model.mu
        self.log_real = math.log1p(-mu)
        self.log_noise = math.log(mu) if mu > 0 else -np.inf

    def step(self, obs):
        W, A, k = self.model.window, self.model.A, self.k
        slot = k % (W + 1)
        ages = (k - np.arange(W + 1)) % (W + 1)  # steps since each slot's packet
        self.k += 1
        mean = _apply(A, self.mean)  # every hypothesis predicts: A^(a+1) z
        logw = self.logw
        logw_inf = np.logaddexp(self.logw_inf, logw[:, slot])  # W + 1 steps old: H_inf
        logw[:, slot] = -np.inf
        z = obs.z
        ll = -0.5 * _quad(z[:, None, :] - mean, self.Ginv[ages]) - self.half_logdet[ages]
        ll_inf = -0.5 * _quad(z, self.Ginv[W + 1]) - self.half_logdet[W + 1]
        ll_noise = self.log_noise - 0.5 * _quad(z, self.Sinv) - self.half_logdet_n
        new0 = self.log_real + _logsumexp(logw + ll, logw_inf + ll_inf)
        rest, rest_inf = logw + ll_noise[:, None], logw_inf + ll_noise
        total = np.logaddexp(new0, _logsumexp(rest, rest_inf))
        rec = obs.received
        logw = np.where(rec[:, None], rest - total[:, None], logw)
        logw[:, slot] = np.where(rec, new0 - total, -np.inf)
        self.logw_inf = np.where(rec, rest_inf - total, logw_inf)
        self.logw = logw
        mean[:, slot] = z
        self.mean = mean
        w = np.exp(logw)
        out = np.empty((z.shape[0], 1, z.shape[1]))
        for i in range(z.shape[1]):  # sum_a w_a A^a z_{k-a}
            out[:, 0, i] = np.einsum("pa,pa->p", w, mean[..., i])
        return out


def _apply(A: np.ndarray, X: np.ndarray) -> np.ndarray:
    """``A x`` for every vector on the last axis of ``X``, element-wise (small ``n``)."""
    n = A.shape[0]
    out = np.empty_like(X)
    for i in range(n):
        acc = A[i, 0] * X[..., 0]
        for j in range(1, n):
            acc += A[i, j] * X[..., j]
        out[..., i] = acc
    return out


def _quad(d: np.ndarray, Ginv: np.ndarray) -> np.ndarray:
    """``d' G^-1 d`` on the last axis; ``Ginv`` is ``(n, n)`` or one per slot ``(S, n, n)``.

    Written element-wise over the ``n (n + 1) / 2`` distinct terms (faster
    than ``einsum`` for the small ``n`` of a plant).
    """
    n = d.shape[-1]
    q = Ginv[..., 0, 0] * d[..., 0] ** 2
    for i in range(n):
        for j in range(i, n):
            if i == j == 0:
                continue
            c = Ginv[..., i, j] * (1.0 if i == j else 2.0)
            q += c * d[..., i] * d[..., j]
    return q


def _logsumexp(X: np.ndarray, x_inf: np.ndarray) -> np.ndarray:
    """``log(sum_a exp X[:, a] + exp x_inf)`` per row (rows hold at least one finite value)."""
    m = np.maximum(np.max(X, axis=1), x_inf)
    return m + np.log(np.sum(np.exp(X - m[:, None]), axis=1) + np.exp(x_inf - m))


class Tracks(_Estimator):
    """The labelled eavesdropper (docs/theory.md §5.3), element-wise over paths and tracks.

    Told each received packet's track and, at the switch, the branch point:
    every track starts there, is predicted by ``A`` each step, reset to the
    packet when received, and the estimate is the mean over tracks.
    """

    def __init__(self, model, paths):
        super().__init__(model, paths)
        self.x = np.zeros((paths, model.decoys + 1, model.n))

    def step(self, obs):
        if obs.branch is not None:
            self.x = np.repeat(obs.branch[:, None, :], self.model.decoys + 1, axis=1)
        self.x = np.einsum("ij,ptj->pti", self.model.A, self.x)  # every track predicted
        hit = np.nonzero(obs.received)[0]
        self.x[hit, obs.track[hit]] = obs.z[hit]  # the received one reset
        return self.x.mean(axis=1)[:, None, :]
