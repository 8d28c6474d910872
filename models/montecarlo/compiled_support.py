"""What the compiled step loop covers, without loading numba (see :mod:`.compiled`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from eavesguard.models.montecarlo.loop import LoopConfig

__all__ = ["supports"]


def supports(cfg: LoopConfig) -> bool:
    """Whether :mod:`models.montecarlo.compiled` covers ``cfg``: every run.

    Both forms, both channel models, both detectors and weighted errors
    (``W``, docs/theory.md §11.3: ``|F e|^2`` computed element-wise in the same
    order and dtype by both loops), with the same bits as the numpy loop.
    Kept as the one place to say otherwise if a feature reaches the numpy loop first.
    """
    del cfg
    return True
