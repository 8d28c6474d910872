"""Benchmark: weighted errors (``plant.W``) on the numpy step loop against the compiled one.

A 2-state weighted spec: the paper's spec (``examples/paper.toml``) with the full
rank-one weight ``W = [[1, 2], [2, 4]]`` (the error of ``x1 + 2 x2``,
docs/theory.md §11.3), 20,000 paths x 500 steps, attack at step 0, known alarm, in
one run and one process:

* ``numpy``: the reference loop (``loop="numpy"``), which every weighted run took
  before the kernels covered ``W``;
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
checks that ``numpy``, ``einsum`` and ``compiled`` give the same ``J_mc`` and ``J_e_mc``
bit for bit (exit status 1 otherwise) and prints the 1-minute load average and the CPU
seconds with each measurement (on a shared machine the CPU seconds move less).

Each variant is timed twice: ``eg.simulate`` as a user calls it (with the steady
state, the analytic references and the summary), then the step loop alone
(``models.montecarlo.engine.simulate`` on the steady state prepared once), the
same run (the script checks the same ``J_mc``).

Goal (exit status 1 when missed): the compiled loop at least 1.5x the numpy loop in
wall time, loop alone (the unweighted compiled loop measured 1.7x the numpy loop in
CPU time, issue 24, benchmarks/montecarlo.md).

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


def _timed(call) -> tuple[object, float, float]:
    """``call()``, its wall and CPU seconds."""
    t0, c0 = time.perf_counter(), time.process_time()
    out = call()
    return out, time.perf_counter() - t0, time.process_time() - c0


def _run(name: str, cases: dict, paths: int, steps: int) -> dict:
    """One variant: ``eg.simulate`` as a user calls it, then the step loop alone
    (``models.montecarlo.engine.simulate`` on the prepared steady state)."""
    import eavesguard as eg
    from eavesguard.models.montecarlo.engine import simulate

    loop = "numpy" if name in ("numpy", "einsum") else "compiled"
    spec, ss = cases["plain" if name == "unweighted" else "weighted"]
    load = os.getloadavg()[0]
    _use_einsum(name == "einsum")
    one_core = eg.Execution(processes=1, threads=1, loop=loop)
    api, wall, cpu = _timed(lambda: eg.simulate(
        spec, paths=paths, steps=steps, seed=SEED, attack_time=0, detector="known",
        execution=one_core).simulation)
    ch = spec.channel.nominal().mean_losses()
    res, loop_s, loop_cpu = _timed(lambda: simulate(
        ss, gamma=ch.gamma, gamma_bar=ch.gamma_bar, gamma_e=ch.gamma_e, mu=spec.encoding.mu,
        paths=paths, steps=steps, seed=SEED, attack_time=0, detector="known",
        burn_in=spec.simulation.burn_in, execution=one_core))
    assert api.execution.loop == res.execution.loop == loop
    assert (api.J_mc, api.J_e_mc) == (res.J_mc, res.J_e_mc)  # the same run twice
    row = {"variant": name, "seconds": wall, "cpu_s": cpu, "loop_s": loop_s,
           "loop_cpu_s": loop_cpu, "J": res.J_mc, "J_e": res.J_e_mc, "load": load}
    print(f"  {name:10s} eg.simulate {wall:6.2f} s (CPU {cpu:5.2f} s)  loop {loop_s:6.2f} s "
          f"(CPU {loop_cpu:5.2f} s, {paths * steps / loop_s:.3g} path-steps/s)  "
          f"J_mc {res.J_mc:.6f}  J_e_mc {res.J_e_mc:.6f}  (load {load:.2f})", flush=True)
    return row


def _summary(runs: dict) -> float:
    """Print the ratios (means of the two runs of each variant); the loop's speed-up."""
    mean = {name: {key: float(np.mean([r[key] for r in rows]))
                   for key in ("seconds", "cpu_s", "loop_s", "loop_cpu_s")}
            for name, rows in runs.items()}
    for key, label in (("loop_s", "loop"), ("seconds", "eg.simulate")):
        cpu = "loop_cpu_s" if key == "loop_s" else "cpu_s"
        n, e, c, u = (mean[name] for name in ("numpy", "einsum", "compiled", "unweighted"))
        print(f"{label}: compiled {n[key] / c[key]:.2f}x numpy ({n[key]:.2f} s vs "
              f"{c[key]:.2f} s; CPU {n[cpu] / c[cpu]:.2f}x), {e[key] / c[key]:.2f}x the former "
              f"einsum loop (CPU {e[cpu] / c[cpu]:.2f}x); numpy / einsum time "
              f"{n[key] / e[key]:.3f}; weighted / unweighted compiled time "
              f"{c[key] / u[key]:.3f}", flush=True)
    return mean["numpy"]["loop_s"] / mean["compiled"]["loop_s"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="4,000 paths x 200 steps")
    args = ap.parse_args(argv)
    paths, steps = (4_000, 200) if args.quick else (20_000, 500)
    import eavesguard as eg
    from eavesguard.models.expectations.steady import steady_state

    cases = {}
    for name, weighted in (("weighted", True), ("plain", False)):
        spec = weighted_spec(weighted)
        cases[name] = (spec, steady_state(spec.plant, spec.encoding.noise))
    t0 = time.perf_counter()
    eg.simulate(cases["weighted"][0], paths=1100, steps=20, burn_in=0, seed=1, loop="compiled",
                processes=1)
    print(f"warm-up (load or compile the kernels): {time.perf_counter() - t0:.1f} s", flush=True)
    print(f"weighted spec W = {W}, {paths:,} paths x {steps:,} steps, one process, one thread:")
    names = ("numpy", "einsum", "compiled", "unweighted")
    runs: dict[str, list[dict]] = {name: [] for name in names}
    for name in names + names[::-1]:
        runs[name].append(_run(name, cases, paths, steps))
    same = all((r["J"], r["J_e"]) == (runs["numpy"][0]["J"], runs["numpy"][0]["J_e"])
               for r in runs["numpy"] + runs["einsum"] + runs["compiled"])
    ratio = _summary(runs)
    print(f"same bits on the numpy, einsum and compiled loops: {same}", flush=True)
    ok = same and ratio >= GOAL
    if not ok:
        print(f"MISSED: goal loop compiled >= {GOAL}x numpy with the same bits", file=sys.stderr)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
