"""The keyed pseudo-random indicator ``u_k`` of eq:scheme and eq:muchoice.

The sensor and the legitimate user share a secret key.  For path ``p`` and
step ``k`` both derive a uniform 64-bit word ``W(p, k)`` from a keyed
BLAKE2b PRF (docs/theory.md §6) and set

    u_k = 0  (send noise)  iff  W(p, k) < t,   t = round(mu * 2^64),

an exact Bernoulli(``t / 2^64``) draw: ``P(u_k = 0) = mu`` up to the 2^-64
grid, and exactly 0 for ``mu = 0`` (``t = 0``).  Nothing here uses a
simulation generator; a non-cryptographic generator seeded with a small
integer would let an eavesdropper who learns a few ``u_k`` predict the rest.

The word is the concatenation of two PRF outputs under separate BLAKE2b
personalisations, so that the common case needs one byte per step:

* the high byte ``W >> 56`` is byte ``k mod 64`` of
  ``BLAKE2b-512(key, person="eavesguard:u:hi", p || floor(k / 64))``;
* the low 56 bits are the first 7 bytes (big endian) of
  ``BLAKE2b-64(key, person="eavesguard:u:lo", p || k)``.

``W < t`` is decided by the high byte unless it equals ``t >> 56``
(probability 1/256); only then are the low 56 bits computed.  The result is
the same as comparing the full 64-bit words (:meth:`KeyedIndicator.words`).
``p`` and the block/step counters are little-endian unsigned 64-bit integers.
"""

from __future__ import annotations

import hashlib
import secrets
import struct
from dataclasses import dataclass, field
from fractions import Fraction
from itertools import repeat
from operator import itemgetter
from typing import Any

import numpy as np

from eavesguard.models.base.choices import KeySource
from eavesguard.models.base.errors import SpecError, SpecTypeError
from eavesguard.models.base.validation import as_probability

__all__ = ["KeyedIndicator", "bernoulli_threshold", "parse_key", "random_key",
           "key_from_seed", "resolve_key", "key_fingerprint", "KEY_BYTES", "STEPS_PER_BLOCK",
]

#: Length of a randomly drawn key (bytes).
KEY_BYTES = 32
#: Steps covered by one high-byte PRF call (the BLAKE2b-512 digest length).
STEPS_PER_BLOCK = 64
_MIN_KEY_BYTES = 16
_PERSON_HI = b"eavesguard:u:hi"
_PERSON_LO = b"eavesguard:u:lo"
_PERSON_FP = b"eavesguard:fp"
_LOW_BITS = 56
_LOW_MASK = (1 << _LOW_BITS) - 1
#: Spawn key of the indicator key's stream in a run's ``SeedSequence`` (the generator
#: blocks of :mod:`models.montecarlo.loop` use the one-element keys ``(b,)``).
_KEY_SPAWN = (0x6B6579, 0)


def bernoulli_threshold(mu: float) -> int:
    """The 64-bit threshold ``t = round(mu * 2^64)`` with ``P(W < t) = t / 2^64``.

    Computed exactly from the binary value of ``mu`` (no float rounding);
    ``mu = 0`` gives ``t = 0``, so no step ever sends noise.

    Parameters
    ----------
    mu : float
        Probability of sending noise (eq:muchoice), in ``[0, 1)``.
    """
    m = as_probability(mu, "mu", low_open=False, high_open=True)
    t = Fraction(m) * (1 << 64)
    return min(int(t + Fraction(1, 2)), (1 << 64) - 1)  # round half up, stays < 2^64


def parse_key(key: str | bytes, name: str = "key") -> bytes:
    """The key bytes from a hex string (spec ``encoding.key`` or ``--key``) or bytes.

    Raises
    ------
    SpecError
        Not hex, or shorter than 16 bytes.
    """
    if isinstance(key, (bytes, bytearray)):
        raw = bytes(key)
    elif isinstance(key, str):
        try:
            raw = bytes.fromhex(key)
        except ValueError:
            hint = " (the keyword for a fresh key is 'random', lower case)" \
                if key.strip().lower() == "random" else ""
            raise SpecError(f"{name} must be a hex string (0-9, a-f){hint}; got a string of "
                            f"{len(key)} characters that is not hex") from None
    else:
        raise SpecTypeError(f"{name} must be a hex string or bytes; got {type(key).__name__}")
    if len(raw) < _MIN_KEY_BYTES:
        raise SpecError(f"{name} must hold at least {_MIN_KEY_BYTES} bytes "
                        f"({2 * _MIN_KEY_BYTES} hex digits); got {len(raw)} bytes")
    if len(raw) > 64:
        raise SpecError(f"{name} must hold at most 64 bytes (the BLAKE2b key limit); "
                        f"got {len(raw)} bytes")
    return raw


def random_key() -> bytes:
    """A fresh random key from the operating system (``secrets``), ``KEY_BYTES`` long."""
    return secrets.token_bytes(KEY_BYTES)


def key_from_seed(seed: int) -> bytes:
    """The ``KEY_BYTES``-long key a run with root seed ``seed`` uses when given none.

    Drawn from ``SeedSequence(seed, spawn_key=(0x6B6579, 0))``, a stream
    apart from every generator block of the simulation, so the same seed gives
    the same key and the same numbers on every run.  Such a key is as secret
    as the seed, which is right for a reproducible study and wrong for a
    deployed sensor (which needs :func:`random_key`).
    """
    state = np.random.SeedSequence(seed, spawn_key=_KEY_SPAWN).generate_state(KEY_BYTES // 4)
    return state.astype("<u4").tobytes()


def resolve_key(key: str | bytes | None, seed: int) -> tuple[bytes, str]:
    """The key of a run and how it was made (a :class:`~models.base.choices.KeySource`).

    Parameters
    ----------
    key : str, bytes or None
        ``None``: derived from ``seed`` (:func:`key_from_seed`); ``"random"``:
        a fresh random key; otherwise a key for :func:`parse_key`.
    seed : int
        Root seed of the run.

    Returns
    -------
    (bytes, str)
        The key and ``"derived from seed"``, ``"random"`` or ``"given"``.
    """
    if key is None:
        return key_from_seed(seed), KeySource.DERIVED
    if isinstance(key, str) and key == KeySource.RANDOM:  # the keyword exactly, as documented
        return random_key(), KeySource.RANDOM
    return parse_key(key, "key"), KeySource.GIVEN


def key_fingerprint(key: bytes) -> str:
    """A 16-hex-digit fingerprint of ``key`` for reports; the key itself is never printed."""
    return hashlib.blake2b(key, digest_size=8, person=_PERSON_FP).hexdigest()


def _prf_many(base: Any, counters: np.ndarray) -> bytes:
    """Digests of ``base`` (a keyed BLAKE2b state) updated with each 16-byte counter.

    ``counters`` is a ``<u8`` array whose last axis holds the two counter words.

    Same bytes as ``blake2b(counter, key=..., digest_size=..., person=...)``
    per counter; copying the prepared state skips parsing the parameters and
    the key on every call (about 10 % faster), and the iteration runs at C
    level (``map``), with no Python frame per call.
    """
    blake = type(base)
    states = list(map(blake.copy, repeat(base, counters.size // 2)))
    any(map(blake.update, states, map(itemgetter(0), struct.iter_unpack(
        "16s", counters.tobytes()))))  # update returns None: consumes every state
    return b"".join(map(blake.digest, states))


@dataclass(frozen=True)
class KeyedIndicator:
    """The indicator ``u_k`` of eq:scheme for many paths, from a secret key.

    Parameters
    ----------
    key : bytes
        Secret shared by the sensor and the legitimate user (16 to 64 bytes).
    mu : float
        Probability ``P(u_k = 0)`` of sending noise (eq:muchoice), in ``[0, 1)``.

    Attributes
    ----------
    threshold : int
        ``t = round(mu * 2^64)``; ``u_k = 0`` iff ``W(p, k) < t``.
    fingerprint : str
        :func:`key_fingerprint` of the key, safe to report.
    """

    key: bytes = field(repr=False)
    mu: float
    threshold: int = field(init=False)
    fingerprint: str = field(init=False)
    _base_hi: Any = field(init=False, repr=False, compare=False)
    _base_lo: Any = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "key", parse_key(self.key))
        object.__setattr__(self, "mu", as_probability(self.mu, "mu", low_open=False))
        object.__setattr__(self, "threshold", bernoulli_threshold(self.mu))
        object.__setattr__(self, "fingerprint", key_fingerprint(self.key))
        # keyed, personalised BLAKE2b states before any counter; copied per call
        object.__setattr__(self, "_base_hi", hashlib.blake2b(
            key=self.key, digest_size=64, person=_PERSON_HI))
        object.__setattr__(self, "_base_lo", hashlib.blake2b(
            key=self.key, digest_size=8, person=_PERSON_LO))

    def __reduce__(self):
        """Pickle as ``(key, mu)`` (hash states do not pickle; worker processes rebuild them)."""
        return (type(self), (self.key, self.mu))

    def _high_bytes(self, paths: np.ndarray, start: int, count: int,
                    compiled: bool = False) -> np.ndarray:
        """High bytes ``W(p, k) >> 56`` for ``paths`` x ``start .. start+count-1``."""
        b0, b1 = start // STEPS_PER_BLOCK, (start + count - 1) // STEPS_PER_BLOCK + 1
        ctr = np.empty((len(paths), b1 - b0, 2), dtype="<u8")  # counters p || block
        ctr[:, :, 0] = np.asarray(paths)[:, None]
        ctr[:, :, 1] = np.arange(b0, b1)[None, :]
        if compiled:
            arr = self._compiled_digests(ctr, 64).reshape(len(paths), -1)
        else:
            arr = np.frombuffer(_prf_many(self._base_hi, ctr), dtype=np.uint8).reshape(
                len(paths), -1)
        off = start - b0 * STEPS_PER_BLOCK
        return arr[:, off:off + count]

    def _compiled_digests(self, ctr: np.ndarray, digest_size: int) -> np.ndarray:
        """:func:`_prf_many` by :mod:`models.system.blake2b` (the same bytes, compiled)."""
        from eavesguard.models.system.blake2b import counter_digests
        return counter_digests(self._compiled_state(digest_size), ctr[..., 0], ctr[..., 1],
                               digest_size)

    def _compiled_state(self, digest_size: int) -> np.ndarray:
        """The keyed BLAKE2b chaining value of the high (64) or low (8) digests, cached."""
        from eavesguard.models.system.blake2b import keyed_state
        states = self.__dict__.setdefault("_compiled_states", {})
        if digest_size not in states:
            states[digest_size] = keyed_state(self.key, digest_size,
                                              _PERSON_HI if digest_size == 64 else _PERSON_LO)
        return states[digest_size]

    def _low_bits(self, path: int, step: int) -> int:
        d = hashlib.blake2b(struct.pack("<QQ", path, step), key=self.key, digest_size=8,
                            person=_PERSON_LO).digest()
        return int.from_bytes(d[:7], "big")

    def _low_bits_many(self, paths: np.ndarray, steps: np.ndarray,
                       compiled: bool = False) -> np.ndarray:
        ctr = np.empty((paths.size, 2), dtype="<u8")  # counters p || k
        ctr[:, 0], ctr[:, 1] = paths, steps
        raw = (self._compiled_digests(ctr, 8) if compiled
               else np.frombuffer(_prf_many(self._base_lo, ctr), dtype=np.uint8))
        d = raw.reshape(-1).view(">u8")
        return d >> np.uint64(8)  # first 7 bytes, big endian

    def noise_mask(self, paths: np.ndarray | range, start: int, count: int, *,
                   compiled: bool = False) -> np.ndarray:
        """Where ``u_k = 0`` (noise is sent), for global path indices and a step range.

        Parameters
        ----------
        paths : (P,) array_like of int
            Global path indices ``p`` (each path has its own sequence).
        start, count : int
            Steps ``k = start .. start + count - 1``.
        compiled : bool, optional
            Hash with the compiled BLAKE2b of :mod:`models.system.blake2b`
            (the same bytes as ``hashlib``, several times faster on many paths).

        Returns
        -------
        (P, count) bool ndarray
            ``True`` where ``W(p, k) < t``.
        """
        paths = np.asarray(paths, dtype=np.int64).reshape(-1)
        if count <= 0 or paths.size == 0 or self.threshold == 0:
            return np.zeros((paths.size, max(count, 0)), dtype=bool)
        hi = self._high_bytes(paths, start, count, compiled)
        t_hi, t_lo = self.threshold >> _LOW_BITS, self.threshold & _LOW_MASK
        out = hi < t_hi  # decided by the high byte
        ti, tj = np.nonzero(hi == t_hi)  # ties (probability 1/256): compare the low 56 bits
        if ti.size:
            out[ti, tj] = self._low_bits_many(paths[ti], start + tj, compiled) < t_lo
        return out

    def noise_steps(self, paths: np.ndarray | range, start: int, count: int, *,
                    compiled: bool = False) -> np.ndarray:
        """:meth:`noise_mask` step-major, ``(count, P)``: the layout of the Monte Carlo loop.

        With ``compiled``, hashed and compared in one compiled pass
        (:func:`models.system.blake2b.noise_steps`; the same booleans).
        """
        paths = np.asarray(paths, dtype=np.int64).reshape(-1)
        if not compiled or count <= 0 or paths.size == 0 or self.threshold == 0:
            return np.ascontiguousarray(self.noise_mask(paths, start, count).T)
        from eavesguard.models.system.blake2b import noise_steps
        return noise_steps(self._compiled_state(64), self._compiled_state(8), paths, start,
                           count, self.threshold)

    def u(self, paths: np.ndarray | range, start: int, count: int) -> np.ndarray:
        """The indicator ``u_k`` (1: estimate, 0: noise) as a ``(P, count)`` uint8 array."""
        return (~self.noise_mask(paths, start, count)).astype(np.uint8)

    def words(self, paths: np.ndarray | range, start: int, count: int) -> np.ndarray:
        """The full 64-bit words ``W(p, k)`` (slow: two PRF calls per word; for checks).

        Returns
        -------
        (P, count) uint64 ndarray
        """
        paths = np.asarray(paths, dtype=np.int64).reshape(-1)
        hi = self._high_bytes(paths, start, count).astype(np.uint64)
        lo = np.array([[self._low_bits(int(p), start + j) for j in range(count)]
                       for p in paths], dtype=np.uint64).reshape(paths.size, count)
        return (hi << np.uint64(_LOW_BITS)) | lo
