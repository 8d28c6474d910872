"""Keyed BLAKE2b of 16-byte counters, compiled: the bytes of ``hashlib.blake2b``, faster.

The indicator of :mod:`models.system.indicator` (docs/theory.md §6) hashes one
16-byte counter ``p || c`` (two little-endian 64-bit words) per path and block
of steps under a key and a personalisation.  ``hashlib`` costs about a
microsecond per call in Python; here the BLAKE2b compression (RFC 7693) runs
in a numba loop over the counters.  The chaining value after the key block is
computed once per key (:func:`keyed_state`); each counter then takes one
compression of the final block (byte count ``128 + 16``).  The digests are
the same bytes as ``hashlib`` (tests/models/test_blake2b.py checks them).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from eavesguard.models.base.jit import INLINE, JIT

__all__ = ["keyed_state", "counter_digests", "noise_steps"]

_IV = np.array([0x6A09E667F3BCC908, 0xBB67AE8584CAA73B, 0x3C6EF372FE94F82B,
                0xA54FF53A5F1D36F1, 0x510E527FADE682D1, 0x9B05688C2B3E6C1F,
                0x1F83D9ABFB41BD6B, 0x5BE0CD19137E2179], dtype=np.uint64)
_MASK = (1 << 64) - 1


@nb.njit(**INLINE)
def _rotr(x: np.uint64, r: int) -> np.uint64:
    return (x >> np.uint64(r)) | (x << np.uint64(64 - r))


@nb.njit(**INLINE)
def _g(a, b, c, d, x, y):
    """The mixing function G of RFC 7693, section 3.1 (rotations 32, 24, 16, 63)."""
    a = a + b + x
    d = _rotr(d ^ a, 32)
    c = c + d
    b = _rotr(b ^ c, 24)
    a = a + b + y
    d = _rotr(d ^ a, 16)
    c = c + d
    b = _rotr(b ^ c, 63)
    return a, b, c, d


@nb.njit(**INLINE)
def _round(v, x0, x1, x2, x3, x4, x5, x6, x7, x8, x9, x10, x11, x12, x13, x14, x15):
    """One round of RFC 7693, section 3.2: the columns, then the diagonals, of the
    16-word working vector ``v`` with the message words ``x`` in the round's order."""
    v0, v1, v2, v3, v4, v5, v6, v7, v8, v9, v10, v11, v12, v13, v14, v15 = v
    v0, v4, v8, v12 = _g(v0, v4, v8, v12, x0, x1)
    v1, v5, v9, v13 = _g(v1, v5, v9, v13, x2, x3)
    v2, v6, v10, v14 = _g(v2, v6, v10, v14, x4, x5)
    v3, v7, v11, v15 = _g(v3, v7, v11, v15, x6, x7)
    v0, v5, v10, v15 = _g(v0, v5, v10, v15, x8, x9)
    v1, v6, v11, v12 = _g(v1, v6, v11, v12, x10, x11)
    v2, v7, v8, v13 = _g(v2, v7, v8, v13, x12, x13)
    v3, v4, v9, v14 = _g(v3, v4, v9, v14, x14, x15)
    return v0, v1, v2, v3, v4, v5, v6, v7, v8, v9, v10, v11, v12, v13, v14, v15


@nb.njit(**JIT)
def _compress(h, m, t, final, iv):
    """One BLAKE2b compression (RFC 7693, section 3.2) of the 16-word block ``m`` into ``h``.

    The twelve rounds are written out with the message schedule ``sigma`` of RFC 7693,
    section 2.7 (rounds 10 and 11 repeat 0 and 1), so the working vector lives in
    registers.
    """
    v14 = ~iv[6] if final else iv[6]
    v = (h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], iv[0], iv[1], iv[2], iv[3],
         iv[4] ^ np.uint64(t), iv[5], v14, iv[7])
    v = _round(v, m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7],
               m[8], m[9], m[10], m[11], m[12], m[13], m[14], m[15])  # round 0
    v = _round(v, m[14], m[10], m[4], m[8], m[9], m[15], m[13], m[6],
               m[1], m[12], m[0], m[2], m[11], m[7], m[5], m[3])  # round 1
    v = _round(v, m[11], m[8], m[12], m[0], m[5], m[2], m[15], m[13],
               m[10], m[14], m[3], m[6], m[7], m[1], m[9], m[4])  # round 2
    v = _round(v, m[7], m[9], m[3], m[1], m[13], m[12], m[11], m[14],
               m[2], m[6], m[5], m[10], m[4], m[0], m[15], m[8])  # round 3
    v = _round(v, m[9], m[0], m[5], m[7], m[2], m[4], m[10], m[15],
               m[14], m[1], m[11], m[12], m[6], m[8], m[3], m[13])  # round 4
    v = _round(v, m[2], m[12], m[6], m[10], m[0], m[11], m[8], m[3],
               m[4], m[13], m[7], m[5], m[15], m[14], m[1], m[9])  # round 5
    v = _round(v, m[12], m[5], m[1], m[15], m[14], m[13], m[4], m[10],
               m[0], m[7], m[6], m[3], m[9], m[2], m[8], m[11])  # round 6
    v = _round(v, m[13], m[11], m[7], m[14], m[12], m[1], m[3], m[9],
               m[5], m[0], m[15], m[4], m[8], m[6], m[2], m[10])  # round 7
    v = _round(v, m[6], m[15], m[14], m[9], m[11], m[3], m[0], m[8],
               m[12], m[2], m[13], m[7], m[1], m[4], m[10], m[5])  # round 8
    v = _round(v, m[10], m[2], m[8], m[4], m[7], m[6], m[1], m[5],
               m[15], m[11], m[9], m[14], m[3], m[12], m[13], m[0])  # round 9
    v = _round(v, m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7],
               m[8], m[9], m[10], m[11], m[12], m[13], m[14], m[15])  # round 10
    v = _round(v, m[14], m[10], m[4], m[8], m[9], m[15], m[13], m[6],
               m[1], m[12], m[0], m[2], m[11], m[7], m[5], m[3])  # round 11
    for i in range(8):
        h[i] ^= v[i] ^ v[i + 8]


@nb.njit(**JIT)
def _digests(h0, first, second, words, out, iv):
    """``out[i, :words]``: the first digest words of the counters ``(first[i], second[i])``."""
    h = np.empty(8, dtype=np.uint64)
    m = np.zeros(16, dtype=np.uint64)
    for i in range(first.shape[0]):
        for j in range(8):
            h[j] = h0[j]
        m[0], m[1] = first[i], second[i]
        _compress(h, m, 144, True, iv)  # bytes so far: key block + counter
        for j in range(words):
            out[i, j] = h[j]


_SIGMA = ((0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15),
          (14, 10, 4, 8, 9, 15, 13, 6, 1, 12, 0, 2, 11, 7, 5, 3),
          (11, 8, 12, 0, 5, 2, 15, 13, 10, 14, 3, 6, 7, 1, 9, 4),
          (7, 9, 3, 1, 13, 12, 11, 14, 2, 6, 5, 10, 4, 0, 15, 8),
          (9, 0, 5, 7, 2, 4, 10, 15, 14, 1, 11, 12, 6, 8, 3, 13),
          (2, 12, 6, 10, 0, 11, 8, 3, 4, 13, 7, 5, 15, 14, 1, 9),
          (12, 5, 1, 15, 14, 13, 4, 10, 0, 7, 6, 3, 9, 2, 8, 11),
          (13, 11, 7, 14, 12, 1, 3, 9, 5, 0, 15, 4, 8, 6, 2, 10),
          (6, 15, 14, 9, 11, 3, 0, 8, 12, 2, 13, 7, 1, 4, 10, 5),
          (10, 2, 8, 4, 7, 6, 1, 5, 15, 11, 9, 14, 3, 12, 13, 0))
_LANES = ((0, 4, 8, 12), (1, 5, 9, 13), (2, 6, 10, 14), (3, 7, 11, 15),
          (0, 5, 10, 15), (1, 6, 11, 12), (2, 7, 8, 13), (3, 4, 9, 14))


def _compress_py(h: list[int], m: list[int], t: int, final: bool) -> None:
    """:func:`_compress` in Python integers (once per key: no compiled code to load)."""
    iv = [int(x) for x in _IV]
    v = h[:] + iv
    v[12] ^= t
    if final:
        v[14] ^= _MASK

    def rotr(x: int, r: int) -> int:
        return ((x >> r) | (x << (64 - r))) & _MASK

    for r in range(12):
        s = _SIGMA[r % 10]
        for g, (a, b, c, d) in enumerate(_LANES):
            v[a] = (v[a] + v[b] + m[s[2 * g]]) & _MASK
            v[d] = rotr(v[d] ^ v[a], 32)
            v[c] = (v[c] + v[d]) & _MASK
            v[b] = rotr(v[b] ^ v[c], 24)
            v[a] = (v[a] + v[b] + m[s[2 * g + 1]]) & _MASK
            v[d] = rotr(v[d] ^ v[a], 16)
            v[c] = (v[c] + v[d]) & _MASK
            v[b] = rotr(v[b] ^ v[c], 63)
    for i in range(8):
        h[i] ^= v[i] ^ v[i + 8]


def keyed_state(key: bytes, digest_size: int, person: bytes) -> np.ndarray:
    """The chaining value of keyed, personalised BLAKE2b after its key block (8 words)."""
    h = [int(x) for x in _IV]
    p = person.ljust(16, b"\0")
    h[0] ^= 0x01010000 ^ (len(key) << 8) ^ digest_size
    h[6] ^= int.from_bytes(p[:8], "little")
    h[7] ^= int.from_bytes(p[8:], "little")
    block = [int.from_bytes(key.ljust(128, b"\0")[8 * i:8 * i + 8], "little") for i in range(16)]
    _compress_py(h, block, 128, False)
    return np.array(h, dtype=np.uint64)


def counter_digests(h0: np.ndarray, first: np.ndarray, second: np.ndarray,
                    digest_size: int) -> np.ndarray:
    """Digests of the 16-byte counters ``first[i] || second[i]`` as ``(N, digest_size)`` bytes.

    ``h0`` from :func:`keyed_state` with the same ``digest_size`` (a multiple of 8).
    """
    words = digest_size // 8
    first = np.ascontiguousarray(first, dtype=np.uint64).reshape(-1)
    second = np.ascontiguousarray(second, dtype=np.uint64).reshape(-1)
    out = np.empty((first.size, words), dtype="<u8")
    _digests(h0, first, second, words, out, _IV)
    return out.view(np.uint8)


@nb.njit(**JIT)
def _noise_steps(h_hi, h_lo, iv, paths, start, count, t_hi, t_lo, out):
    """``out[j, i] = W(paths[i], start + j) < t`` (see :func:`noise_steps`).

    Per block of 64 steps: the digests of every path, then the comparisons step by
    step, so that each row of ``out`` is written in order."""
    P = paths.shape[0]
    dig = np.empty((P, 8), dtype=np.uint64)
    m = np.zeros(16, dtype=np.uint64)
    for b in range(start // 64, (start + count - 1) // 64 + 1):
        _digests(h_hi, paths.astype(np.uint64), np.full(P, np.uint64(b)), 8, dig, iv)
        for k in range(max(start, 64 * b), min(start + count, 64 * b + 64)):
            off = k - 64 * b
            word, shift = off >> 3, np.uint64(8 * (off & 7))
            row = out[k - start]
            for i in range(P):
                byte = (dig[i, word] >> shift) & np.uint64(0xFF)
                row[i] = byte < t_hi
                if byte == t_hi:  # a tie (1/256): the low 56 bits decide
                    row[i] = _low_bits(h_lo, iv, m, np.uint64(paths[i]), np.uint64(k)) < t_lo


@nb.njit(**JIT)
def _low_bits(h_lo, iv, m, p, k):
    """The first 7 bytes (big endian) of the 8-byte digest of ``p || k`` under ``h_lo``."""
    g = h_lo.copy()
    m[0], m[1] = p, k
    _compress(g, m, 144, True, iv)
    low = np.uint64(0)
    for q in range(7):
        low = (low << np.uint64(8)) | ((g[0] >> np.uint64(8 * q)) & np.uint64(0xFF))
    return low


def noise_steps(h_hi: np.ndarray, h_lo: np.ndarray, paths: np.ndarray, start: int,
                count: int, threshold: int) -> np.ndarray:
    """The indicator's noise mask ``(count, P)``, step-major, hashed and compared in one pass.

    ``W(p, k) < threshold`` for the words of docs/theory.md §6: the high byte is byte
    ``k mod 64`` of the 64-byte digest of ``p || k // 64`` under ``h_hi`` (the keyed
    state of :func:`keyed_state`, digest size 64); on a tie with the threshold's high
    byte, the low 56 bits are the first 7 bytes (big endian) of the 8-byte digest of
    ``p || k`` under ``h_lo``.  The same booleans as
    :meth:`models.system.indicator.KeyedIndicator.noise_mask` (transposed), without its
    intermediate arrays.
    """
    out = np.empty((count, paths.size), dtype=np.bool_)
    _noise_steps(h_hi, h_lo, _IV, np.ascontiguousarray(paths, dtype=np.int64), start, count,
                 np.uint64(threshold >> 56), np.uint64(threshold & ((1 << 56) - 1)), out)
    return out
