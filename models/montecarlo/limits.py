"""Size limits of a Monte Carlo run: steps, path-steps and memory.

:func:`check_run_size` refuses, before any work, a run of
:func:`models.montecarlo.engine.simulate` whose steps, simulated path-steps (whole
blocks of :data:`models.montecarlo.loop.BLOCK_PATHS` paths) or estimated
memory (:func:`run_memory_bytes`, the arrays of :mod:`models.montecarlo.loop`)
exceed the limits below, with a message naming the field and the fix.
"""

from __future__ import annotations

from eavesguard.models.base.errors import SpecError
from eavesguard.models.montecarlo.loop import BLOCK_PATHS
from eavesguard.models.system.indicator import STEPS_PER_BLOCK

__all__ = ["run_memory_bytes", "check_run_size", "MAX_STEPS", "MAX_PATH_STEPS",
           "MAX_MEMORY_BYTES"]

#: Longest path: the per-step statistics take memory and time in proportion to ``steps``.
MAX_STEPS = 10**8
#: Most work per run, simulated path-steps (whole blocks of paths x steps; about 20 hours
#: at 1.4e7 path-steps/s).
MAX_PATH_STEPS = 10**12
#: Most memory a run may need (:func:`run_memory_bytes`).
MAX_MEMORY_BYTES = 4 * 2**30



def run_memory_bytes(*, paths: int, steps: int, n: int, m: int, blocks_per_chunk: int,
                     concurrent: int = 1, keep_paths: int = 0, shiryaev: bool = False,
                     time_varying: bool = False) -> dict[str, int]:
    """Bytes a run needs, by part (upper estimate of the arrays of models.montecarlo_loop).

    * per path (O(paths)): the per-path averages of both estimators in the
      chunks' outputs, their concatenation, the division by the averaging
      length and the variance (7 float64), and the alarm times for Shiryaev;
    * per step (O(blocks x steps)): four per-block sums in the chunks' outputs
      and again in their concatenation (8 float64 per block and step), a few
      (steps,) results, and the time-varying gains;
    * per chunk (O(chunk x n)): the state stack, temporaries and one block of
      ``STEPS_PER_BLOCK`` steps of draws and masks, for each chunk running at once;
    * kept paths (O(keep_paths x steps)).
    """
    n_blocks = -(-paths // BLOCK_PATHS)
    chunk = blocks_per_chunk * BLOCK_PATHS
    draws = STEPS_PER_BLOCK * ((3 * n + m) * 4 + 8 * 8)  # float32 normals, bool + float masks
    return {
        "per path": paths * (56 + (24 if shiryaev else 0)),
        "per step": steps * (64 * n_blocks + 12 * 8 + (8 * n * m if time_varying else 0)),
        "per chunk": concurrent * chunk * (draws + 8 * (16 * n + 2 * m + 12)),
        "kept paths": keep_paths * steps * 64 + (16 * n * n * steps if keep_paths else 0),
    }


def check_run_size(*, paths: int, steps: int, extra_bytes: int = 0, **memory_args) -> int:
    """Refuse runs beyond :data:`MAX_STEPS`, :data:`MAX_PATH_STEPS` or :data:`MAX_MEMORY_BYTES`.

    ``memory_args`` go to :func:`run_memory_bytes`; ``extra_bytes`` is memory
    the caller needs besides (e.g. an analytic trajectory over the steps).

    Returns
    -------
    int
        The estimated bytes.

    Raises
    ------
    SpecError
        Naming the field, the limit and the fix.
    """
    if steps > MAX_STEPS:
        raise SpecError(f"steps = {steps:,} is above the limit of {MAX_STEPS:,} steps per path "
                        "(the per-step statistics take memory and time in proportion to steps); "
                        "lower steps (--steps or simulation.steps): the steady-state averages "
                        "settle within a few hundred steps")
    simulated = -(-paths // BLOCK_PATHS) * BLOCK_PATHS  # whole blocks (padded)
    work = simulated * steps
    if work > MAX_PATH_STEPS:
        blocks = "" if simulated == paths else f" (paths {paths:,} run as {simulated:,}, " \
            f"whole blocks of {BLOCK_PATHS})"
        raise SpecError(f"paths x steps = {simulated:,} x {steps:,} = {work:.3g} path-steps"
                        f"{blocks} is above the limit of {MAX_PATH_STEPS:.0e} per run (about 20 "
                        f"hours at 1.4e7 path-steps/s); at most "
                        f"{MAX_PATH_STEPS // steps // BLOCK_PATHS * BLOCK_PATHS:,} paths fit at "
                        f"{steps:,} steps: lower paths or steps (--paths, --steps or "
                        "simulation.paths, simulation.steps)")
    parts = run_memory_bytes(paths=paths, steps=steps, **memory_args)
    if extra_bytes:
        parts["the caller's reserve"] = extra_bytes
    total = sum(parts.values())
    if total > MAX_MEMORY_BYTES:
        big = max(parts, key=parts.__getitem__)
        raise SpecError(f"the run needs about {total / 2**30:.3g} GiB of memory (most of it "
                        f"{big}: {parts[big] / 2**30:.3g} GiB), above the limit of "
                        f"{MAX_MEMORY_BYTES / 2**30:g} GiB; lower paths (--paths or "
                        "simulation.paths) or steps (--steps or simulation.steps), or split the "
                        "run into several seeds"
                        f"{_largest_paths(paths, steps, extra_bytes, memory_args)}")
    return total


def _largest_paths(paths: int, steps: int, extra_bytes: int, memory_args: dict) -> str:
    """``"; at most N paths fit at S steps"`` by bisection on the memory estimate, or ``""``."""
    def fits(p: int) -> bool:
        return sum(run_memory_bytes(paths=p, steps=steps, **memory_args).values()) \
            + extra_bytes <= MAX_MEMORY_BYTES

    lo, hi = 0, paths
    while lo < hi:
        mid = (lo + hi + 1) // 2
        lo, hi = (mid, hi) if fits(mid) else (lo, mid - 1)
    return f"; at most {lo:,} paths fit at {steps:,} steps" if lo >= 1 else ""
