"""Benchmark: weighted errors (``plant.W``) on the numpy step loop against the compiled one.

A 2-state weighted spec: the paper's spec (``examples/paper.toml``) with the full
rank-one weight ``W = [[1, 2], [2, 4]]`` (the error of ``x1 + 2 x2``,
docs/theory.md §11.3), 20,000 paths x 500 steps, attack at step 0, known alarm, in
one run and one process:

* ``numpy``: ``eg.simulate(spec, loop="numpy", processes=1)``, the reference loop
  (every weighted run took it before the kernels covered ``W``), timed from the
  call as a user makes it (so with the analytic references it adds);
* ``einsum``: the numpy loop with its former weighted product,
  ``np.einsum("ij,sjbk->sibk", F, e)`` (patched in by this script: the loop as every
  weighted run took it before this change);
* ``compiled``: the same with ``loop="compiled"`` and one thread
  (``execution=eg.Execution(processes=1, threads=1, loop=...)`` for both), so both
  use one core;
* ``unweighted``: the compiled loop on the same spec without ``W`` (the cost of the
  weight in the kernels).

The kernels are loaded (and, on a fresh machine, compiled) by a small warm-up run
first.  Then ``numpy``, ``einsum``, ``compiled``, ``unweighted`` and back in reverse
order (ABBA: a drifting load favours none); each pair is averaged.  The script
checks that ``numpy`` and ``compiled`` give the same ``J_mc`` and ``J_e_mc`` bit for
bit (exit status 1 otherwise) and prints the 1-minute load average and the CPU
seconds with each measurement (on a shared machine the CPU seconds move less).

Goal (exit status 1 when missed): ``compiled`` at least 1.5x ``numpy`` in wall time
(the unweighted compiled loop measured 1.7x the numpy loop in CPU time, issue 24,
benchmarks/montecarlo.md).

Usage::

    python benchmarks/bench_weighted_loop.py            # 20,000 paths x 500 steps
    python benchmarks/bench_weighted_loop.py --quick    # 4,000 paths x 200 steps
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

GOAL = 1.5
SEED = 2024
W = [[1.0, 2.0], [2.0, 4.0]]


def weighted_spec(weighted: bool = True):
    """The paper's spec, with the weight ``W`` in ``[plant]`` (or without)."""
    import tomllib

    import eavesguard as eg
    from eavesguard.models.system.spec import paper_example_path

    doc = tomllib.loads(paper_example_path().read_text())
    if weighted:
        doc["plant"]["W"] = W
    return eg.Spec.from_dict(doc)


_WEIGH = None  # the numpy loop's own weighted product, kept while einsum is patched in


def _use_einsum(on: bool) -> None:
    """Put the former ``einsum`` product into the numpy loop (``on``), or its own back."""
    global _WEIGH
    from eavesguard.models.montecarlo.loop import _Chunk

    if _WEIGH is None:
        _WEIGH = _Chunk._weigh

    def einsum_weigh(self, err):
        self.sq[:] = np.einsum("ij,sjbk->sibk", self.Fw, err)
        return self.sq

    _Chunk._weigh = einsum_weigh if on else _WEIGH


def _run(name: str, specs: dict, paths: int, steps: int) -> dict:
    """One timed ``eg.simulate`` of a variant; its figures."""
    import eavesguard as eg

    loop = "numpy" if name in ("numpy", "einsum") else "compiled"
    spec = specs["plain" if name == "unweighted" else "weighted"]
    load = os.getloadavg()[0]
    _use_einsum(name == "einsum")
    t0, c0 = time.perf_counter(), time.process_time()
    one_core = eg.Execution(processes=1, threads=1, loop=loop)
    res = eg.simulate(spec, paths=paths, steps=steps, seed=SEED, attack_time=0,
                      detector="known", execution=one_core).simulation
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    assert res.execution.loop == loop
    row = {"variant": name, "seconds": wall, "cpu_s": cpu, "rate": paths * steps / wall,
           "J": res.J_mc, "J_e": res.J_e_mc, "load": load}
    print(f"  {name:10s} {wall:7.2f} s  {row['rate']:.3g} path-steps/s  CPU {cpu:6.2f} s  "
          f"J_mc {res.J_mc:.6f}  J_e_mc {res.J_e_mc:.6f}  (load {load:.2f})", flush=True)
    return row


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="4,000 paths x 200 steps")
    args = ap.parse_args(argv)
    paths, steps = (4_000, 200) if args.quick else (20_000, 500)
    import eavesguard as eg

    specs = {"weighted": weighted_spec(), "plain": weighted_spec(False)}
    t0 = time.perf_counter()
    eg.simulate(specs["weighted"], paths=1100, steps=20, burn_in=0, seed=1, loop="compiled",
                processes=1)
    print(f"warm-up (load or compile the kernels): {time.perf_counter() - t0:.1f} s", flush=True)
    print(f"weighted spec W = {W}, {paths:,} paths x {steps:,} steps, one process, one thread:")
    names = ("numpy", "einsum", "compiled", "unweighted")
    runs: dict[str, list[dict]] = {name: [] for name in names}
    for name in names + names[::-1]:
        runs[name].append(_run(name, specs, paths, steps))
    mean = {name: float(np.mean([r["seconds"] for r in rows])) for name, rows in runs.items()}
    same = all((r["J"], r["J_e"]) == (runs["numpy"][0]["J"], runs["numpy"][0]["J_e"])
               for r in runs["numpy"] + runs["compiled"])
    cpu = {name: float(np.mean([r["cpu_s"] for r in rows])) for name, rows in runs.items()}
    ratio = mean["numpy"] / mean["compiled"]
    print(f"compiled {ratio:.2f}x numpy (means of two runs: {mean['numpy']:.2f} s vs "
          f"{mean['compiled']:.2f} s; CPU {cpu['numpy'] / cpu['compiled']:.2f}x), "
          f"{mean['einsum'] / mean['compiled']:.2f}x the former einsum loop (CPU "
          f"{cpu['einsum'] / cpu['compiled']:.2f}x); numpy / einsum time "
          f"{mean['numpy'] / mean['einsum']:.3f}; weighted / unweighted compiled time "
          f"{mean['compiled'] / mean['unweighted']:.3f}; same bits on both loops: {same}",
          flush=True)
    ok = same and ratio >= GOAL
    if not ok:
        print(f"MISSED: goal compiled >= {GOAL}x numpy with the same bits", file=sys.stderr)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
