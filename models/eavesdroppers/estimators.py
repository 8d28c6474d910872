"""Eavesdroppers who know the scheme (docs/theory.md §5), vectorised over paths.

Every estimator works in innovation form (docs/theory.md §2, fact 6): it
estimates the sensor's estimate ``x_s``, and its squared error is
``tr P_bar + |x_s - x_hat|^2`` because ``x - x_s`` is orthogonal to every
packet.  Each step it sees, per path, whether a packet arrived and the
packet; the oracle is also told whether the packet is real (``u_k``), the
``tracks`` eavesdropper which track it came from, the full-information one
every track at every step, labelled.  An estimator has ``variants`` (the
thresholds of a gate; 1 for the others) and returns ``(paths, variants, n)``.

Names: ``naive`` (eq:esteavesdropper: trusts every packet), ``open-loop``
(ignores them), ``oracle``, ``gated`` (Mahalanobis test against its own
prediction), ``lr-gated`` (likelihood ratio of "estimate" vs "noise"),
``gpb1`` (two-hypothesis moment matching), ``mmse`` (the exact Bayes mixture
over the time of the last real packet; for decoys over which packets share a
track), ``tracks`` and ``full`` (decoys only).  The per-path loops are compiled
(:mod:`models.eavesdroppers.kernels`, :mod:`models.eavesdroppers.decoy_kernel`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from eavesguard.models.base.errors import SpecError
from eavesguard.models.eavesdroppers import kernels
from eavesguard.models.eavesdroppers.decoy_kernel import decoy_mmse_step

__all__ = ["EavesdropperModel", "Observation", "EAVESDROPPERS", "DECOY_ONLY", "LABELLED",
           "make_eavesdropper", "check_eavesdroppers", "window_covariances",
           "settled_window", "mixture_densities", "DECOY_WINDOW_MAX"]

#: Estimators run by ``eavesguard attack`` (in table order).
EAVESDROPPERS = ("naive", "open-loop", "oracle", "gated", "lr-gated", "gpb1", "mmse",
                 "tracks", "full")
#: Estimators that exist only for decoy encodings.
DECOY_ONLY = ("tracks", "full")
#: Estimators told more than a real eavesdropper sees (floors, not attacks).
LABELLED = ("oracle", "tracks", "full")
_LOG2PI = math.log(2.0 * math.pi)


def check_eavesdroppers(names: list[str] | tuple[str, ...]) -> tuple[str, ...]:
    """Validate eavesdropper names; unknown names list the valid ones."""
    for nm in names:
        if nm not in EAVESDROPPERS:
            raise SpecError(f"unknown eavesdropper '{nm}'; valid: {', '.join(EAVESDROPPERS)}")
    if not names:
        raise SpecError(f"give at least one eavesdropper ({', '.join(EAVESDROPPERS)})")
    return tuple(dict.fromkeys(names))


def window_covariances(A: np.ndarray, U: np.ndarray, P_cond: np.ndarray,
                       window: int) -> np.ndarray:
    """``G_a = sum_{i<a} A^i U A'^i`` for ``a = 0 .. window``, then ``G_inf``.

    ``U = K_f S K_f'``; ``G_a`` is the covariance of ``x_s(k) - A^a x_s(k-a)``
    and ``G_inf = P_cond = P_OP - P_bar`` that of ``x_s`` itself.

    Returns
    -------
    (window + 2, n, n) ndarray (``G_0 = 0``, unused).
    """
    n = A.shape[0]
    G = np.zeros((window + 2, n, n))
    term = U.copy()
    for a in range(1, window + 1):
        G[a] = G[a - 1] + term
        term = A @ term @ A.T
    G[window + 1] = P_cond
    return 0.5 * (G + np.swapaxes(G, 1, 2))


def settled_window(A: np.ndarray, P_cond: np.ndarray, rtol: float = 1e-12,
                   limit: int = 4096) -> int:
    """The smallest ``a`` with ``tr(G_inf - G_a) = tr(A^a P_cond A'^a) <= rtol tr P_cond``.

    Beyond it ``G_a`` is ``G_inf`` to ``rtol``: the gates' covariance table, which
    must not depend on the mmse window (nor on which other rows a table has).
    """
    T, ref = P_cond.copy(), rtol * float(np.trace(P_cond))
    for a in range(1, limit + 1):
        T = A @ T @ A.T
        if float(np.trace(T)) <= ref:
            return a
    return limit


#: The decoy mmse filter's window at most (a set of window slots is a 63-bit mask).
DECOY_WINDOW_MAX = 62
#: Relative floor on the eigenvalues of a packet covariance (see :func:`_inv_logdet`).
SINGULAR_FLOOR = 1e-9


def _inv_logdet(G: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inverses and log-determinants of a stack of positive semidefinite matrices.

    With fewer outputs than states the one-step law of the sensor's estimate,
    ``K_f S K_f'``, has rank ``m < n``: its density lives on a subspace.  Each
    matrix gets ``SINGULAR_FLOOR`` times its largest eigenvalue added on the
    diagonal, the density of the limit: a packet whose increment lies in that
    subspace (a real one, up to rounding) becomes overwhelmingly likely, one off
    it (noise) overwhelmingly unlikely, as in the singular law itself.
    """
    scale = np.linalg.eigvalsh(G)[..., -1]
    G = G + (SINGULAR_FLOOR * np.maximum(scale, np.finfo(float).tiny))[..., None, None] \
        * np.eye(G.shape[-1])
    sign, logdet = np.linalg.slogdet(G)
    if np.any(sign <= 0):
        raise SpecError("a covariance of the eavesdropper model is singular; the noise "
                        "covariance must be positive definite")
    return np.linalg.inv(G), logdet


@dataclass(frozen=True)
class EavesdropperModel:
    """What an eavesdropper who knows the scheme knows (Kerckhoffs: all but the key).

    Parameters
    ----------
    A : (n, n) ndarray
        Plant matrix.
    U : (n, n) ndarray
        ``K_f S K_f'``, the covariance of one innovation step of ``x_s``.
    P_cond : (n, n) ndarray
        ``P_OP - P_bar``, the covariance of ``x_s``.
    Sigma_noise : (n, n) ndarray
        Law of a non-real packet (for decoys its marginal law, ``P_OP - P_bar``).
    mu : float
        Share of non-real packets.
    decoys : int
        ``K`` for decoy encodings, 0 otherwise.
    window : int
        Window ``W`` of the mmse mixtures (the gates use :func:`settled_window`).
    thresholds : int
        Number of gate thresholds tried (the best is kept; see ``gated_level``).
    hypotheses : int
        ``M``, the hypotheses kept by the decoy mmse filter (decoys only).
    gated_level, lr_level : float, optional
        A threshold already chosen for ``gated`` / ``lr-gated`` (the attack
        table chooses it on its pilot): the gate then runs that one only.
    """

    A: np.ndarray
    U: np.ndarray
    P_cond: np.ndarray
    Sigma_noise: np.ndarray
    mu: float
    decoys: int = 0
    window: int = 32
    thresholds: int = 9
    hypotheses: int = 32
    gated_level: float | None = None
    lr_level: float | None = None

    @property
    def n(self) -> int:
        """State dimension."""
        return self.A.shape[0]

    def gate_levels(self, kind: str) -> np.ndarray:
        """Thresholds tried by a gate, from "reject every packet" to "accept every packet".

        ``gated``: Mahalanobis distances ``d' G^-1 d`` at chi-square-like
        multiples of ``n``; ``lr-gated``: log likelihood ratios around the
        Bayes point ``log(mu / (1 - mu))``.  A chosen level
        (``gated_level`` / ``lr_level``) is the only one.
        """
        chosen = self.gated_level if kind == "gated" else self.lr_level
        if chosen is not None:
            return np.array([float(chosen)])
        inner = self.thresholds - 2
        if kind == "gated":
            mid = self.n * np.geomspace(0.25, 16.0, inner)
            return np.concatenate([[-np.inf], mid, [np.inf]])  # -inf: reject all; inf: naive
        base = math.log(self.mu / (1.0 - self.mu)) if 0 < self.mu < 1 else 0.0
        mid = base + np.linspace(-6.0, 6.0, inner)
        return np.concatenate([[np.inf], mid, [-np.inf]])  # accept iff log LR >= level


@dataclass
class Observation:
    """What reaches the eavesdroppers at one step, for every path.

    Attributes
    ----------
    received : (P,) bool ndarray
        A packet arrived (eavesdropper's channel).
    z : (P, n) ndarray
        The packet (meaningless where nothing arrived).
    real : (P,) bool ndarray
        The packet is the true estimate (the oracle's extra knowledge).
    track : (P,) int ndarray or None
        Track of the packet (decoys: 0 is real).
    all_tracks : (P, K + 1, n) ndarray or None
        Every track's value (the full-information eavesdropper).
    branch : (P, n) ndarray or None
        The branch point ``x_s(tau - 1)`` of the decoys, given at the switch step
        only (the labelled ``tracks`` eavesdropper is told it, docs/theory.md §5.3).
    """

    received: np.ndarray
    z: np.ndarray
    real: np.ndarray
    track: np.ndarray | None = None
    all_tracks: np.ndarray | None = None
    branch: np.ndarray | None = None


def mixture_densities(model: EavesdropperModel) -> tuple[np.ndarray, np.ndarray]:
    """``G_a^-1`` and ``log sqrt(det(2 pi G_a))`` for ``a = 0 .. W + 1`` (the mmse filters).

    Index ``W + 1`` is ``G_inf``; age 0 is the slot being overwritten, whose
    weight is zero, and gets the values of age 1 (:func:`window_covariances`).
    """
    G = window_covariances(model.A, model.U, model.P_cond, model.window)
    G[0] = G[1]
    inv, logdet = _inv_logdet(G)
    return inv, 0.5 * (logdet + model.n * _LOG2PI)


class _Estimator:
    """Base: state for ``P`` paths; ``step`` returns ``(P, variants, n)``."""

    variants = 1

    def __init__(self, model: EavesdropperModel, paths: int) -> None:
        self.model = model
        self.paths = paths

    def levels(self) -> np.ndarray | None:
        """The variants' thresholds (``None``: one variant)."""
        return None


class _Naive(_Estimator):
    """eq:esteavesdropper: every packet is the estimate; predict otherwise."""

    def __init__(self, model, paths):
        super().__init__(model, paths)
        self.x = np.zeros((paths, model.n))

    def _accept(self, obs: Observation) -> np.ndarray:
        return obs.received

    def step(self, obs: Observation) -> np.ndarray:
        pred = self.x @ self.model.A.T  # x_hat = A x_hat_prev
        self.x = np.where(self._accept(obs)[:, None], obs.z, pred)
        return self.x[:, None, :]


class _Oracle(_Naive):
    """Told ``u_k``: keeps the real packets only (a floor for every eavesdropper)."""

    def _accept(self, obs):
        return obs.received & obs.real


class _OpenLoop(_Estimator):
    """Ignores the packets: ``x_hat = E x_s = 0``, error ``tr P_OP``."""

    def step(self, obs):
        return np.zeros((self.paths, 1, self.model.n))


class _Gate(_Estimator):
    """Accepts a packet when a test against its own prediction passes, one state per level.

    The prediction ``A^a z_last`` of a real packet has error covariance ``G_a``
    (:func:`window_covariances`), ``a`` the steps since the last accepted
    packet; ``gated`` accepts when ``d' G_a^-1 d`` is at most the level
    (kernel :func:`models.eavesdroppers.kernels.gate_step`).
    """

    kind = "gated"

    def __init__(self, model, paths):
        super().__init__(model, paths)
        self._levels = model.gate_levels(self.kind)
        self.variants = self._levels.size
        W = settled_window(model.A, model.P_cond)
        G = window_covariances(model.A, model.U, model.P_cond, W)
        G[0] = G[1]  # never used: ages start at 1
        self.Ginv, self.logdet = _inv_logdet(G)
        self.Sinv, logdet_n = _inv_logdet(model.Sigma_noise[None])
        self.logdet_n = float(logdet_n[0])
        self.x = np.zeros((paths, self.variants, model.n))
        self.age = np.full((paths, self.variants), W + 1, dtype=np.int64)  # none accepted

    def levels(self):
        return self._levels

    def step(self, obs):
        kernels.gate_step(self.model.A, self.Ginv, self.logdet, self.Sinv, self.logdet_n,
                          self._levels, self.kind == "lr-gated", self.x, self.age,
                          _rows(obs.z), obs.received)
        return self.x


class _LRGate(_Gate):
    """Accepts when ``log N(z; A^a z_last, G_a) - log N(z; 0, Sigma_n)`` reaches the level."""

    kind = "lr-gated"


def _rows(z: np.ndarray) -> np.ndarray:
    """``z`` as a C-contiguous float array (what the kernels take)."""
    return np.ascontiguousarray(z, dtype=float)


class _GPB1(_Estimator):
    """Two hypotheses per packet (real / not), merged by moment matching (GPB1).

    Belief ``N(x, Pc)`` on ``x_s``: predict ``x = A x``, ``Pc = A Pc A' + U``;
    a packet is real with posterior ``w = (1-mu) N(z; x, Pc) / ((1-mu) N(z; x, Pc)
    + mu N(z; 0, Sigma_n))``; then ``x <- w z + (1-w) x`` and
    ``Pc <- (1-w) Pc + w (1-w) (z-x)(z-x)'`` (kernel
    :func:`models.eavesdroppers.kernels.gpb1_step`).
    """

    def __init__(self, model, paths):
        super().__init__(model, paths)
        self.x = np.zeros((paths, model.n))
        self.Pc = np.broadcast_to(model.P_cond, (paths, model.n, model.n)).copy()
        self.Sinv, logdet = _inv_logdet(model.Sigma_noise[None])
        self.logdet_n = float(logdet[0])
        mu = model.mu
        self.log_real = math.log1p(-mu)
        self.log_noise = math.log(mu) if mu > 0 else -np.inf

    def step(self, obs):
        m = self.model
        kernels.gpb1_step(m.A, m.U, self.Sinv, self.logdet_n, self.log_real, self.log_noise,
                          self.x, self.Pc, _rows(obs.z), obs.received)
        return self.x[:, None, :]


class _Ring(_Estimator):
    """A ring of ``W + 1`` packet slots, ``A^a z`` per slot, shared by both mmse filters.

    Slot ``k mod (W + 1)`` takes the packet of step ``k`` after its previous
    content, now ``W + 1`` steps old, has left the window, so nothing is shifted.
    Each filter lays out its slots (``self.mean``) as its kernel reads them.
    """

    def __init__(self, model, paths):
        super().__init__(model, paths)
        W = model.window
        self.Ginv, self.half_logdet = mixture_densities(model)
        self.ages = (np.arange(W + 1)[:, None] - np.arange(W + 1)) % (W + 1)  # [slot, j]
        self.k = 0
        self.out = np.zeros((paths, model.n))  # the estimate before any packet

    def _advance(self) -> int:
        """The slot of this step (``self.ages[slot]``: every slot's age; kernels propagate)."""
        k = self.k
        self.k += 1
        return k % (self.model.window + 1)


class _MMSE(_Ring):
    """The exact Bayes eavesdropper for i.i.d. non-real packets (docs/theory.md §5).

    Hypothesis ``H_a``: the last real packet received came ``a`` steps ago
    (``a = 0 .. W``), plus ``H_inf``: none in the window.  Under ``H_a`` the
    law of ``x_s(k)`` is ``N(A^a z_{k-a}, G_a)`` and later packets are noise;
    under ``H_inf`` it is ``N(0, P_OP - P_bar)``.  A received packet ``z``
    moves the weights to ``H_0`` with ``(1 - mu) sum_a w_a N(z; A^a z_{k-a}, G_a)``
    and keeps ``mu N(z; 0, Sigma_n) w_a`` on each old hypothesis.  The
    estimate is ``sum_a w_a A^a z_{k-a}`` (kernel
    :func:`models.eavesdroppers.kernels.mmse_step`).  Decoy encodings use
    :class:`_DecoyMMSE`.
    """

    def __init__(self, model, paths):
        super().__init__(model, paths)
        self.Sinv, ld = _inv_logdet(model.Sigma_noise[None])
        self.half_logdet_n = 0.5 * (float(ld[0]) + model.n * _LOG2PI)
        W, n = model.window, model.n
        self.w = np.zeros((paths, W + 1))
        self.w_inf = np.ones(paths)  # before any packet: H_inf
        self.mean = np.zeros((paths, n, W + 1))  # A^a z per slot, slots last (contiguous loops)
        self.GS = np.ascontiguousarray(self.Ginv[self.ages].transpose(0, 2, 3, 1))  # [slot]
        self.HL = self.half_logdet[self.ages]
        self.Ginf = np.ascontiguousarray(self.Ginv[W + 1:W + 2])
        mu = model.mu
        self.log_real = math.log1p(-mu)
        self.log_noise = math.log(mu) if mu > 0 else -np.inf

    def step(self, obs):
        slot = self._advance()
        kernels.mmse_step(self.model.A, self.GS[slot], self.HL[slot], self.Ginf,
                          float(self.half_logdet[-1]), self.Sinv, self.half_logdet_n,
                          self.log_real, self.log_noise, slot, self.mean, self.w, self.w_inf,
                          _rows(obs.z), obs.received, self.out)
        return self.out[:, None, :]


class _DecoyMMSE(_Ring):
    """The exact Bayes eavesdropper for ``K`` exchangeable decoy tracks (docs/theory.md §5).

    Each received packet belongs to one of the ``K + 1`` tracks (uniform,
    independent of everything); given which packets share a track, the tracks
    are independent Gauss-Markov chains.  A hypothesis is the set of window
    slots that hold the last packet of each track seen in the window (a
    sufficient statistic: the next packet continues one of them, law
    ``N(A^a z_t, G_a)``, or starts an unseen one, law ``N(0, P_OP - P_bar)``).
    Sets reached by different histories are merged; the ``M`` heaviest of the
    ``M (K + 2)`` children are kept (``M = model.hypotheses``, chosen with the
    window on the pilot, :func:`models.eavesdroppers.table.choose_decoy_sizes`).  By
    exchangeability the real track is any of the ``K + 1`` with probability
    ``1 / (K + 1)`` given the sets, so the estimate is
    ``sum_S w_S sum_{t in S} A^a z_t / (K + 1)`` (kernel
    :func:`models.eavesdroppers.decoy_kernel.decoy_mmse_step`).
    """

    def __init__(self, model, paths):
        super().__init__(model, paths)
        M, K = model.hypotheses, model.decoys
        if model.window > DECOY_WINDOW_MAX:
            raise SpecError(f"the mmse window of a decoy encoding must be at most "
                            f"{DECOY_WINDOW_MAX}; got {model.window}")
        self.masks = np.zeros((paths, M), dtype=np.int64)  # start: no track seen
        self.weights = np.zeros((paths, M))
        self.weights[:, 0] = 1.0
        self.nh = np.ones(paths, dtype=np.int64)
        self.mean = np.zeros((paths, model.window + 1, model.n))  # A^a z per slot
        size = 1 << int(math.ceil(math.log2(2 * M * (K + 2))))
        i64 = np.int64  # table keys, places, stamps; dense keys, dense weights
        self.table = (np.zeros(size, dtype=i64), np.zeros(size, dtype=i64),
                      np.zeros(size, dtype=i64), np.zeros(size, dtype=i64), np.zeros(size))

    def step(self, obs):
        slot = self._advance()
        decoy_mmse_step(self.model.A, self.Ginv, self.half_logdet, self.model.decoys + 1,
                        slot, self.ages[slot], self.mean, self.masks, self.weights, self.nh,
                        *self.table, self.k, _rows(obs.z), obs.received, self.out)
        return self.out[:, None, :]


class _Tracks(_Estimator):
    """The labelled eavesdropper: told each packet's track (not which is real) and the
    branch point; averages the track predictions.

    Given the labelled packets the ``K + 1`` tracks are exchangeable, so the
    posterior over the real one is uniform and the estimate is the mean of
    each track's prediction ``A^a z_j``, ``A^s x_s(tau - 1)`` for a track not
    received since the switch.  Its error is exactly ``L_lab(s)``
    (docs/theory.md §5.3, :mod:`models.eavesdroppers.labelled`).
    """

    def __init__(self, model, paths):
        super().__init__(model, paths)
        if model.decoys < 1:
            raise SpecError("the 'tracks' eavesdropper needs a decoy encoding (decoy:K)")
        self.x = np.zeros((paths, model.decoys + 1, model.n))
        self.out = np.empty((paths, model.n))

    def step(self, obs):
        if obs.branch is not None:  # the switch: every track starts at x_s(tau - 1)
            self.x[:] = obs.branch[:, None, :]
        kernels.tracks_step(self.model.A, self.x, _rows(obs.z), obs.received, obs.track,
                            self.out)
        return self.out[:, None, :]


class _Full(_Estimator):
    """Decoys, sees every track at every step, labelled: the mean of the tracks.

    Its error is exactly ``L_K(s)`` (docs/theory.md §5, the certificate).
    """

    def __init__(self, model, paths):
        super().__init__(model, paths)
        self.out = np.empty((paths, model.n))

    def step(self, obs):
        kernels.track_mean(obs.all_tracks, self.out)
        return self.out[:, None, :]


_CLASSES = {"naive": _Naive, "open-loop": _OpenLoop, "oracle": _Oracle, "gated": _Gate,
            "lr-gated": _LRGate, "gpb1": _GPB1, "mmse": _MMSE, "tracks": _Tracks,
            "full": _Full}


def make_eavesdropper(name: str, model: EavesdropperModel, paths: int) -> _Estimator:
    """A fresh estimator ``name`` for ``paths`` paths (see :data:`EAVESDROPPERS`)."""
    check_eavesdroppers([name])
    if name in DECOY_ONLY and model.decoys < 1:
        raise SpecError(f"the '{name}' eavesdropper exists only for decoy encodings (decoy:K)")
    if name == "mmse" and model.decoys >= 1:
        return _DecoyMMSE(model, paths)
    return _CLASSES[name](model, paths)
