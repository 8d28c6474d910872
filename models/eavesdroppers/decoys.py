"""Exchangeable decoy tracks and the certificate ``L_K(s)`` (docs/theory.md §5).

At the switch time ``tau`` the sensor branches ``K`` decoy tracks off its
estimate, ``d_j(tau) = A x_s(tau - 1) + K_f e_j`` and then
``d_j(k + 1) = A d_j(k) + K_f e_j(k + 1)`` with fresh innovations
``e_j ~ N(0, S)``, ``S = C M C' + R``: the law of the real estimate in
innovation form (docs/theory.md §2, fact 6).  Each step a keyed PRF picks one
of the ``K + 1`` tracks uniformly and the sensor sends it, so the share of
non-real packets is ``mu = K / (K + 1)``.

Certificate (docs/theory.md §5): ``s`` steps after the switch every
eavesdropper's expected squared error is at least

    L_K(s) = tr P_bar + K / (K + 1) tr Sigma_s,
    Sigma_s = sum_{i=0..s} A^i K_f S K_f' A'^i  ->  P_OP - P_bar,

the exact error of an eavesdropper that sees every track at every step with
labels.  The oracle (told ``u_k``) is the floor of any encoding with share
``mu``: ``tr Y``, ``Y = q (A Y A' + Q) + (1 - q) P_bar``,
``q = 1 - (1 - mu)(1 - gamma_e)``.
"""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from eavesguard.models.base.choices import Noise
from eavesguard.models.base.errors import SpecError
from eavesguard.models.expectations.steady import SteadyState, legit_error_trace
from eavesguard.models.system.encoding import decoy_mu, parse_decoys
from eavesguard.models.system.indicator import _prf_many, parse_key

__all__ = ["innovation_sum_covariance", "certificate_bound", "certificate_steady",
           "oracle_error", "decoy_mu", "parse_decoys", "KeyedTrackChoice",
           "TRACK_STEPS_PER_BLOCK"]

#: Steps covered by one track-choice PRF call (16 32-bit words of a BLAKE2b-512 digest).
TRACK_STEPS_PER_BLOCK = 16
_PERSON_TRACK = b"eavesguard:trk"


def innovation_sum_covariance(ss: SteadyState, s: int | np.ndarray) -> np.ndarray:
    """``Sigma_s = sum_{i=0..s} A^i K_f S K_f' A'^i`` for one or many ``s >= 0``.

    Parameters
    ----------
    ss : SteadyState
        The plant's steady state (filter gain ``K_f``, innovation covariance ``S``).
    s : int or (k,) array_like of int
        Steps after the switch.

    Returns
    -------
    (n, n) ndarray, or (k, n, n) for an array of ``s``.
    """
    s_arr = np.atleast_1d(np.asarray(s, dtype=np.int64))
    if s_arr.size and s_arr.min() < 0:
        raise SpecError(f"steps after the switch must be >= 0; got {int(s_arr.min())}")
    A, Kf = ss.plant.A, ss.filter.K
    U = Kf @ ss.filter.innovation_cov @ Kf.T  # K_f S K_f' = M - P_bar
    top = int(s_arr.max()) if s_arr.size else 0
    out = np.empty((top + 1,) + A.shape)
    acc, term = np.zeros_like(A), U.copy()
    for i in range(top + 1):  # Sigma_i = Sigma_{i-1} + A^i U A'^i
        acc = acc + term
        out[i] = acc
        term = A @ term @ A.T
    res = out[s_arr]
    return res[0] if np.ndim(s) == 0 else res


def certificate_bound(ss: SteadyState, decoys: int, s: int | np.ndarray) -> np.ndarray | float:
    """``L_K(s) = tr P_bar + K / (K + 1) tr Sigma_s`` (docs/theory.md §5).

    The exact error of the labelled full-information eavesdropper ``s`` steps
    after the switch; a lower bound on every eavesdropper's expected squared error.

    Parameters
    ----------
    ss : SteadyState
    decoys : int
        ``K >= 1``.
    s : int or array_like of int
        Steps after the switch.
    """
    K = parse_decoys(decoys, "decoys")
    Sig = innovation_sum_covariance(ss, s)
    W = ss.plant.W  # tr(W Sigma_s) with the plant's weight (docs/theory.md §11.3)
    tr = (np.trace(Sig, axis1=-2, axis2=-1) if W is None
          else np.einsum("ij,...ji->...", W, Sig))
    val = ss.trace_P_bar + decoy_mu(K) * tr
    return float(val) if np.ndim(val) == 0 else val


def certificate_steady(ss: SteadyState, decoys: int) -> float:
    """``L_K = tr P_bar + K / (K + 1) tr(P_OP - P_bar)``, the limit of ``L_K(s)``.

    ``Sigma_s -> P_OP - P_bar`` because ``P_OP - P_bar`` solves
    ``V = A V A' + K_f S K_f'`` (``A P_bar A' + Q = M`` and ``M - P_bar = K_f S K_f'``).
    """
    K = parse_decoys(decoys, "decoys")
    return ss.trace_P_bar + decoy_mu(K) * (ss.trace_P_open_loop - ss.trace_P_bar)


def oracle_error(ss: SteadyState, gamma_e: float, mu: float | np.ndarray) -> float | np.ndarray:
    """Steady error of the oracle eavesdropper, told ``u_k`` (docs/theory.md §5).

    ``tr Y`` with ``Y = q (A Y A' + Q) + (1 - q) P_bar``,
    ``q = 1 - (1 - mu)(1 - gamma_e)``: the form of the user's error (Lemma 2)
    with the eavesdropper's loss probability.  A floor for every eavesdropper.
    """
    return legit_error_trace(ss, gamma_e, mu)


@dataclass(frozen=True)
class KeyedTrackChoice:
    """The keyed, uniform choice of the track sent at each step (docs/theory.md §5, §6).

    Word ``W(p, k)`` is 32-bit word ``k mod 16`` (little endian) of
    ``BLAKE2b-512(key, person="eavesguard:trk", p || floor(k / 16))``; the track
    is ``floor(W (K + 1) / 2^32)`` in ``0 .. K`` (track 0 is the real estimate).
    Each value has probability within ``1 / 2^32`` of ``1 / (K + 1)``.

    Parameters
    ----------
    key : bytes or str
        The secret shared by sensor and user.
    decoys : int
        ``K >= 1``.
    """

    key: bytes = field(repr=False)
    decoys: int
    _base: Any = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "key", parse_key(self.key))
        object.__setattr__(self, "decoys", parse_decoys(self.decoys, "decoys"))
        object.__setattr__(self, "_base", hashlib.blake2b(
            key=self.key, digest_size=64, person=_PERSON_TRACK))

    def __reduce__(self):
        """Pickle as ``(key, decoys)`` (hash states do not pickle)."""
        return (type(self), (self.key, self.decoys))

    def tracks(self, paths: np.ndarray | range, start: int, count: int) -> np.ndarray:
        """The track index sent at steps ``start .. start+count-1`` of each path.

        Returns
        -------
        (P, count) int64 ndarray with values in ``0 .. K``.
        """
        paths = np.asarray(paths, dtype=np.int64).reshape(-1)
        if count <= 0 or paths.size == 0:
            return np.zeros((paths.size, max(count, 0)), dtype=np.int64)
        b0 = start // TRACK_STEPS_PER_BLOCK
        b1 = (start + count - 1) // TRACK_STEPS_PER_BLOCK + 1
        ctr = np.empty((paths.size, b1 - b0, 2), dtype="<u8")  # counters p || block
        ctr[:, :, 0] = paths[:, None]
        ctr[:, :, 1] = np.arange(b0, b1)[None, :]
        words = np.frombuffer(_prf_many(self._base, ctr), dtype="<u4").reshape(paths.size, -1)
        off = start - b0 * TRACK_STEPS_PER_BLOCK
        w = words[:, off:off + count].astype(np.uint64)
        return ((w * np.uint64(self.decoys + 1)) >> np.uint64(32)).astype(np.int64)


_DECOY_RE = re.compile(r"decoy:(\S+)\Z")


def parse_encoding_name(name: str) -> tuple[str, int | None]:
    """``"paper"`` / ``"matched"`` / ``"decoy:K"`` -> ``(kind, K or None)``.

    Raises
    ------
    SpecError
        Any other name, or a bad ``K``.
    """
    if name in (Noise.PAPER, Noise.MATCHED):
        return str(name), None
    m = _DECOY_RE.match(name)
    if m is None:
        raise SpecError(f"unknown noise '{name}'; valid: paper, matched, decoy:K "
                        "(K >= 1 decoy tracks)")
    try:
        K = int(m.group(1))
    except ValueError:
        raise SpecError(f"noise '{name}': the number of decoys must be an integer >= 1; got "
                        f"{m.group(1)!r}") from None
    return "decoy", parse_decoys(K, f"noise '{name}': decoys")


__all__ += ["parse_encoding_name"]
