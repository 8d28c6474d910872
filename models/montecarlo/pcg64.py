"""numpy's ``PCG64`` in numba: the same 64-bit words, drawn straight into the loop's arrays.

The compiled Monte Carlo loop (:mod:`models.montecarlo.compiled`) draws the words of
each generator block (:mod:`models.montecarlo.loop`) here instead of through
``bit_generator.random_raw``: the same words in the same order (tests check them
against numpy), compared with the channel thresholds or turned into the
Box-Muller uniforms as they are drawn, without a temporary array per call.

The generator (numpy's ``pcg64.h``, O'Neill's PCG XSL RR 128/64): the 128-bit state
steps ``s <- s M + inc (mod 2^128)`` and each word is
``rotr64(hi(s) ^ lo(s), hi(s) >> 58)`` of the new state.  A state is held as four
64-bit words ``(s_hi, s_lo, inc_hi, inc_lo)``; the 128-bit product is one LLVM
``i128`` multiplication (:func:`_step`).
"""

from __future__ import annotations

import numba as nb
import numpy as np
from llvmlite import ir  # type: ignore[import-untyped]
from numba import types
from numba.extending import intrinsic

from eavesguard.models.base.jit import INLINE, JIT

__all__ = ["states_of", "fill_words", "fill_received", "fill_uniforms"]

_MULT_HI, _MULT_LO = 2549297995355413924, 4865540595714422341  # numpy's multiplier


@intrinsic
def _step(typingctx, s_hi, s_lo, inc_hi, inc_lo):
    """``s M + inc (mod 2^128)`` as ``(hi, lo)``, in ``i128``."""
    sig = types.UniTuple(types.uint64, 2)(types.uint64, types.uint64, types.uint64,
                                          types.uint64)

    def codegen(context, builder, signature, args):
        i128 = ir.IntType(128)
        wide = [builder.zext(a, i128) for a in args]
        shift = ir.Constant(i128, 64)
        s = builder.or_(builder.shl(wide[0], shift), wide[1])
        inc = builder.or_(builder.shl(wide[2], shift), wide[3])
        mult = ir.Constant(i128, (_MULT_HI << 64) | _MULT_LO)
        new = builder.add(builder.mul(s, mult), inc)
        hi = builder.trunc(builder.lshr(new, shift), ir.IntType(64))
        lo = builder.trunc(new, ir.IntType(64))
        return context.make_tuple(builder, signature.return_type, (hi, lo))
    return sig, codegen


@nb.njit(**INLINE)
def _output(hi, lo):
    """The XSL RR output of a state: ``rotr64(hi ^ lo, hi >> 58)``."""
    x, r = hi ^ lo, hi >> np.uint64(58)
    return (x >> r) | (x << ((np.uint64(64) - r) & np.uint64(63)))


@nb.njit(**JIT)
def fill_words(states, out):
    """``out[b]`` (any shape, C order): the next words of generator ``b``, as
    ``random_raw(out[b].shape)`` would give them."""
    for b in range(states.shape[0]):
        hi, lo, ihi, ilo = states[b, 0], states[b, 1], states[b, 2], states[b, 3]
        flat = out[b].reshape(-1)
        for i in range(flat.size):
            hi, lo = _step(hi, lo, ihi, ilo)  # type: ignore[call-arg]
            flat[i] = _output(hi, lo)
        states[b, 0], states[b, 1] = hi, lo


@nb.njit(**JIT)
def fill_received(states, thresholds, out):
    """``out[b, j, i] = word >= thresholds[j]``: the arrivals ``(nb, count, B)`` of
    ``random_raw((count, B)) >= thresholds[:, None]`` per generator block ``b``."""
    for b in range(states.shape[0]):
        hi, lo, ihi, ilo = states[b, 0], states[b, 1], states[b, 2], states[b, 3]
        for j in range(out.shape[1]):
            t = thresholds[j]
            for i in range(out.shape[2]):
                hi, lo = _step(hi, lo, ihi, ilo)  # type: ignore[call-arg]
                out[b, j, i] = _output(hi, lo) >= t
        states[b, 0], states[b, 1] = hi, lo


@nb.njit(**JIT)
def fill_uniforms(states, u1, theta):
    """The Box-Muller uniforms of :meth:`models.montecarlo.loop._Blocks.normals`,
    ``(nb, half)`` float32 each: per word, ``u1 = (lo32 + 0.5) 2^-32`` in ``(0, 1]``
    and ``theta = hi32 (2 pi 2^-32)``, rounded as numpy rounds them in float32."""
    scale = np.float32(2.0**-32)
    angle = np.float32(2.0 * np.pi * 2.0**-32)
    for b in range(states.shape[0]):
        hi, lo, ihi, ilo = states[b, 0], states[b, 1], states[b, 2], states[b, 3]
        for i in range(u1.shape[1]):
            hi, lo = _step(hi, lo, ihi, ilo)  # type: ignore[call-arg]
            w = _output(hi, lo)
            a = np.float32(np.uint32(w & np.uint64(0xFFFFFFFF)))
            u1[b, i] = (a + np.float32(0.5)) * scale
            theta[b, i] = np.float32(np.uint32(w >> np.uint64(32))) * angle
        states[b, 0], states[b, 1] = hi, lo


def states_of(generators: list[np.random.Generator]) -> np.ndarray:
    """``(nb, 4)`` uint64 states ``(s_hi, s_lo, inc_hi, inc_lo)`` of numpy ``PCG64`` generators."""
    out = np.empty((len(generators), 4), dtype=np.uint64)
    mask = (1 << 64) - 1
    for b, g in enumerate(generators):
        st = g.bit_generator.state["state"]
        out[b] = (st["state"] >> 64, st["state"] & mask, st["inc"] >> 64, st["inc"] & mask)
    return out
