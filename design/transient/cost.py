"""Progress of the joint ``(mu, h)`` design, in units of its expected cost (docs/theory.md §9.6).

The design's work is known before it starts: the sampled threshold design,
:data:`~eavesguard.design.transient.design.H_DECADES` x
:data:`~eavesguard.design.transient.design.H_POINTS_PER_DECADE` + 1 scanned
thresholds and ``2 + H_REFINE_STEPS`` golden-section ones (one grid pass each),
and the two final expectations with their grid error estimates and the sampled
false alarms.  :class:`TransientProgress` weights each by its cost, measured on the
paper example (a grid pass 0.44 s, the threshold 1.6 passes, each expectation 4.5
passes) and scaled with the plant size, the grid and the sampled paths, so that a
bar's estimate is honest on a 4-state plant as on the paper's.
"""

from __future__ import annotations

from collections.abc import Callable

__all__ = ["TransientProgress", "THRESHOLD_PASSES", "EXPECTATION_PASSES"]

#: The sampled threshold design (and, at the end, the sampled false alarms) in grid passes
#: of the paper example (20,000 paths x 700 steps against 1,000 steps x 2,048 cells, n = 2).
THRESHOLD_PASSES = 1.6
#: One final expectation with its grid error estimate, in grid passes.
EXPECTATION_PASSES = 4.5
_PAPER_SAMPLED, _PAPER_PASS = 20_000 * 700, 1_000 * 2_048 * 8


class TransientProgress:
    """``progress(done, total, part)`` of :func:`design_transient`, in tenths of a grid pass.

    Parameters
    ----------
    progress : callable or None
        The callback (``None``: every call does nothing).
    evaluations : int
        Grid passes of the search (scan and refinement).
    n, steps, grid : int
        Plant size, steps of a pass and grid cells: the cost of a pass is
        ``steps x grid x (n^2 + 4)`` (the moments moved through the grid and the
        overhead of a step, fitted on the 2- and 4-state plants of
        ``benchmarks/report.md``).
    paths, attack_time : int
        The sampled threshold design's size (its cost: ``paths x attack_time``).
    """

    def __init__(self, progress: Callable[[int, int, str], None] | None, *, evaluations: int,
                 n: int, steps: int, grid: int, paths: int, attack_time: int) -> None:
        pass_cost = steps * grid * (n * n + 4) / _PAPER_PASS
        sampled = THRESHOLD_PASSES * paths * attack_time / _PAPER_SAMPLED / pass_cost
        self.threshold = max(1, round(10 * sampled))
        self.expectations = max(1, round(10 * 2 * EXPECTATION_PASSES)) + self.threshold
        self.progress, self.done = progress, 0
        self.total = self.threshold + 10 * evaluations + self.expectations

    def advance(self, units: int, part: str) -> None:
        """Count ``units`` done and name the ``part`` that follows."""
        self.done = min(self.done + units, self.total)
        if self.progress is not None:
            self.progress(self.done, self.total, part)

    def start(self) -> None:
        """The first call: nothing done, the total known."""
        if self.progress is not None:
            self.progress(0, self.total, "steady design and threshold")

    def finish(self) -> None:
        """The last call: everything done."""
        self.done = self.total
        if self.progress is not None:
            self.progress(self.total, self.total, "done")
