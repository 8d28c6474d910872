"""Benchmark: a robustness study in-process vs on a Dask LocalCluster of 2 workers.

Run ``python benchmarks/bench_study.py`` (``--quick``: the 50 x 50 grid only, fewer
repeats).  Prints a Markdown table; the results are recorded in
``benchmarks/study.md``.  Timings are wall-clock medians; the LocalCluster start-up
is timed separately from the studies run on it.  Every Dask result is checked to be
identical to the in-process one.
"""

from __future__ import annotations

import argparse
import logging
import os
import platform
import statistics
import time

import numpy as np


def _time(fn, repeats: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), out


def main() -> None:
    """Run the benchmark and print a Markdown table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="50 x 50 only, 3 repeats")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()

    from distributed import Client, LocalCluster

    from eavesguard.design.studies.channel_grid import run_study
    from eavesguard.models.system.spec import load_spec

    spec = load_spec(None)
    sizes = [50] if args.quick else [50, 200, 500]
    repeats = 3 if args.quick else 5
    grids = {n: (np.linspace(0.25, 0.95, n), np.linspace(0.05, 0.95, n)) for n in sizes}
    local = {}
    for n, (gb, ge) in grids.items():  # in-process first, with no idle workers around
        local[n] = _time(lambda gb=gb, ge=ge: run_study(spec.plant, gamma_bar=gb, gamma_e=ge,
                                                         gamma=0.2, design=spec.design), repeats)
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    cluster = LocalCluster(n_workers=args.workers, processes=True, threads_per_worker=1,
                           host="127.0.0.1", dashboard_address=None, silence_logs=logging.ERROR)
    client = Client(cluster)
    client.run(lambda: __import__("eavesguard.design.mu.design"))  # warm the workers' imports
    start = time.perf_counter() - t0
    rows = []
    try:
        for n, (gb, ge) in grids.items():
            t_local, r_local = local[n]
            t_dask, r_dask = _time(lambda gb=gb, ge=ge: run_study(
                spec.plant, gamma_bar=gb, gamma_e=ge, gamma=0.2, design=spec.design,
                client=client), repeats)
            same = all(np.array_equal(getattr(r_local, k), getattr(r_dask, k), equal_nan=True)
                       for k in ("mu_open_loop", "mu", "J", "J_e"))
            rows.append((n, t_local, t_dask, r_dask.tasks, same))
    finally:
        client.close()
        cluster.close()
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}; LocalCluster({args.workers} workers) start-up "
          f"{start:.2f} s (not included below); median of {repeats} runs; load average "
          f"{load:.1f} at the start (other jobs share the cores)\n")
    print("| grid | cells | in-process (s) | Dask, 2 workers (s) | Dask incl. start-up (s) "
          "| tasks | identical |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for n, tl, td, tasks, same in rows:
        print(f"| {n} x {n} | {n * n} | {tl:.3f} | {td:.3f} | {td + start:.2f} | {tasks} "
              f"| {'yes' if same else 'NO'} |")


if __name__ == "__main__":
    main()
