"""What the compiled step loop covers, without loading numba (see :mod:`.compiled`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from eavesguard.models.montecarlo.loop import LoopConfig

__all__ = ["supports"]


def supports(cfg: LoopConfig) -> bool:
    """Whether :mod:`models.montecarlo.compiled` covers ``cfg``: all but weighted errors.

    Errors weighted by ``W`` (docs/theory.md §11.3) stay on the numpy loop, whose
    ``einsum`` may fuse multiply-adds that the kernels would not reproduce bit for bit.
    """
    return cfg.W_factor is None
