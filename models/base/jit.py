"""The ``numba.njit`` options of the compiled kernels, in one place.

Every kernel is cached on disk (``cache=True``: a first run on a machine compiles,
later processes load), releases the GIL (``nogil=True``: the Monte Carlo runs its
chunks on threads, docs/architecture.md) and keeps numpy's rules for division by zero
and the like (``error_model="numpy"``).  Small helpers are inlined into the kernels
(numba IR): about 18 % faster than calls that pass every array's descriptor
(measured on the attack table).  No fast-math anywhere: the Monte Carlo kernels must
give the numpy loop's bits (docs/numerics.md).
"""

from __future__ import annotations

from typing import Literal, TypedDict

__all__ = ["JitOptions", "JIT", "INLINE"]


class JitOptions(TypedDict, total=False):
    """The keyword arguments of ``numba.njit`` used by eavesguard (typed for the checker)."""

    cache: bool
    nogil: bool
    error_model: Literal["python", "numpy"]
    inline: Literal["never", "always"]


JIT: JitOptions = {"cache": True, "nogil": True, "error_model": "numpy"}
INLINE: JitOptions = {**JIT, "inline": "always"}
