"""Size limits of the attack table: refused before the pilots, with the largest size that fits.

:func:`check_attack_size` is called by
:func:`models.eavesdroppers.table.simulate_attack` after its arguments are
checked and before any pilot or allocation.  It estimates, from the sizes
alone, the memory of the run (:func:`attack_memory_bytes`, an upper
estimate of the arrays of :mod:`models.eavesdroppers.attack`) and its work
(track-path-steps: every path and step propagates one state per track, the
real one and ``K`` decoys), and refuses a run beyond
:data:`models.montecarlo.limits.MAX_MEMORY_BYTES` or :data:`MAX_ATTACK_WORK`
in one line naming the largest ``paths`` (or ``K``, or window) that would fit.
"""

from __future__ import annotations

from collections.abc import Sequence

from eavesguard.models.base.errors import SpecError
from eavesguard.models.eavesdroppers.attack import BLOCK_PATHS
from eavesguard.models.montecarlo.limits import MAX_MEMORY_BYTES, MAX_STEPS
from eavesguard.models.system.indicator import STEPS_PER_BLOCK

__all__ = ["attack_memory_bytes", "check_attack_size", "MAX_ATTACK_WORK"]

#: Most work per attack table, in track-path-steps (paths x steps x tracks summed over the
#: columns, an i.i.d. column one track, ``decoy:K`` ``K + 1``): about a day at the 2.9e6
#: track-path-steps/s of ``benchmarks/attack.md`` (100,000 x 1,000, paper, matched,
#: decoy:4: 7e8 in 240 s of CPU).
MAX_ATTACK_WORK = 2.5 * 10**11

#: Sets of track assignments a decoy mmse filter may hold per path when not given (the
#: upper end of :data:`models.eavesdroppers.table.HYPOTHESES_LIMIT`).
_HYPOTHESES_BOUND = 1024


def _tracks(decoys: Sequence[int]) -> int:
    """Tracks propagated per path and step over the columns (i.i.d.: 1, decoy:K: K + 1)."""
    return sum(K + 1 for K in decoys)


def attack_memory_bytes(*, paths: int, steps: int, n: int, m: int, decoys: Sequence[int],
                        rows: int, blocks_per_task: int = 4, concurrent: int = 1,
                        window: int | None = None,
                        hypotheses: int | None = None) -> dict[str, int]:
    """Bytes an attack table needs, by part (an upper estimate, before any allocation).

    Parameters
    ----------
    paths, steps : int
        Monte Carlo size.
    n, m : int
        State and measurement dimensions.
    decoys : sequence of int
        ``K`` of each column (0 for an i.i.d. column).
    rows : int
        Eavesdroppers per column.
    blocks_per_task, concurrent : int
        Blocks of :data:`BLOCK_PATHS` paths per task, tasks running at once.
    window, hypotheses : int, optional
        The mmse window and the decoy filter's sets, when given.

    Returns
    -------
    dict
        ``"per path"`` (each path's averages, three copies: the block's sums,
        the task's and the table's concatenations), ``"per step"`` (the
        fixed-point sums of every block of a task and of every task's output),
        ``"decoy tracks"`` (one batch of standard normals per decoy track and
        the tracks' states, per running task), ``"mmse filters"`` (a window of
        states, or the decoy filter's sets, per path of a running task).
    """
    cells = rows * len(decoys)
    n_blocks = -(-paths // BLOCK_PATHS)
    n_tasks = -(-n_blocks // blocks_per_task)
    K = max(decoys, default=0)
    batch = STEPS_PER_BLOCK * BLOCK_PATHS * 8  # one float64 per path and step of a batch
    W = window or 0
    M = hypotheses or (_HYPOTHESES_BOUND if K else 0)
    return {
        "per path": paths * cells * 8 * 3,
        "per step": steps * cells * 16 * (blocks_per_task + n_tasks),
        "decoy tracks": concurrent * (batch * (2 * m + n + K * m)
                                      + BLOCK_PATHS * (K + 1) * (3 * n + m) * 8 * 4),
        "mmse filters": concurrent * BLOCK_PATHS * len(decoys) * 8 * (
            W * (n + n * n + 2) + M * (n + n * n + 4)),
    }


def _largest(fits, start: int) -> int:
    """The largest ``x`` in ``[0, start]`` with ``fits(x)`` (``fits`` monotone, ``fits(0)``)."""
    lo, hi = 0, start
    while lo < hi:
        mid = (lo + hi + 1) // 2
        lo, hi = (mid, hi) if fits(mid) else (lo, mid - 1)
    return lo


def check_attack_size(*, paths: int, steps: int, n: int, m: int, decoys: Sequence[int],
                      rows: int, **memory_args) -> int:
    """Refuse an attack table beyond the work or memory limits; return the estimated bytes.

    Raises
    ------
    SpecError
        Naming what is too large, the limit, and the largest ``paths`` at
        these steps (or the largest ``K``, or window) that would fit.
    """
    if steps > MAX_STEPS:
        raise SpecError(f"steps = {steps:,} is above the limit of {MAX_STEPS:,} steps per "
                        "path; lower --steps (simulation.steps)")
    simulated = -(-paths // BLOCK_PATHS) * BLOCK_PATHS
    tracks = _tracks(decoys)
    work = simulated * steps * tracks

    def memory(p: int, ds: Sequence[int] = decoys, **kw) -> int:
        return sum(attack_memory_bytes(paths=p, steps=steps, n=n, m=m, decoys=ds, rows=rows,
                                       **{**memory_args, **kw}).values())

    def paths_fit(p: int) -> bool:
        padded = -(-p // BLOCK_PATHS) * BLOCK_PATHS
        return padded * steps * tracks <= MAX_ATTACK_WORK and memory(p) <= MAX_MEMORY_BYTES

    def decoys_fit(k: int) -> bool:
        ds = [min(d, k) for d in decoys]
        return simulated * steps * _tracks(ds) <= MAX_ATTACK_WORK \
            and memory(paths, ds) <= MAX_MEMORY_BYTES

    def fix() -> str:
        """The largest paths when one block fits, else the largest K at these paths."""
        if paths_fit(min(paths, BLOCK_PATHS)):
            best = _largest(paths_fit, paths)
            return (f"at most {best:,} paths fit at {steps:,} steps; lower --paths "
                    "(simulation.paths) or --steps, or split the table over several seeds")
        K = max(decoys, default=0)
        k = _largest(decoys_fit, K) if K else 0
        if k >= 1:
            return (f"at most decoy:{k:,} fits at {paths:,} paths x {steps:,} steps (got "
                    f"decoy:{K:,}); use fewer decoy tracks (--noise decoy:K)")
        return "not even one block of paths fits; lower --steps (simulation.steps)"

    if work > MAX_ATTACK_WORK:
        padded = "" if simulated == paths else f" (run as {simulated:,}: whole blocks)"
        raise SpecError(
            f"the attack table is {paths:,} paths{padded} x {steps:,} steps x {tracks:,} "
            f"tracks = "
            f"{work:.3g} track-path-steps, above the limit of {MAX_ATTACK_WORK:.2g} (about a "
            f"day); {fix()}")
    parts = attack_memory_bytes(paths=paths, steps=steps, n=n, m=m, decoys=decoys, rows=rows,
                                **memory_args)
    total = sum(parts.values())
    if total > MAX_MEMORY_BYTES:
        big = max(parts, key=parts.__getitem__)
        head = (f"the attack table needs about {total / 2**30:.3g} GiB of memory (most of it "
                f"{big}: {parts[big] / 2**30:.3g} GiB), above the limit of "
                f"{MAX_MEMORY_BYTES / 2**30:g} GiB; ")
        if big == "mmse filters" and memory_args.get("window"):
            W = memory_args["window"]
            best = _largest(lambda w: memory(paths, window=w) <= MAX_MEMORY_BYTES, W)
            raise SpecError(head + f"at most --window {best:,} fits (got {W:,}); use a shorter "
                            "--window, or leave it out (chosen on a pilot)")
        raise SpecError(head + fix())
    return total

