"""Benchmark of the Monte Carlo engine (models.montecarlo) against two baselines.

Path-steps per second for the paper plant (sec:relative, mu = 0.8, alarm
known, attacked throughout), in one run:

* ``engine-default``: :func:`models.montecarlo.engine.simulate` exactly as a user calls it:
  no key (derived from the seed), ``processes`` not given (every CPU for a run this
  long), innovation form, keyed BLAKE2b indicator, chunks of 4,096 paths; timed from the
  call, so including the start of the worker interpreters (goal: >= 5x ``numpy``);
* ``engine``: the same in one process (``processes=1``; goal >= 3x ``numpy``);
* ``engine-2``: one process with two worker threads;
* ``engine-direct``: one process, ``form="direct"``;
* ``numpy``: a plain vectorised numpy loop written here, all paths at once
  (direct simulation of x, filter, channels, indicator from ``rng.random``);
* ``python``: a per-path Python loop (numpy 2x2 algebra per step), on fewer paths.

Each variant runs in its own subprocess, which reports its peak resident
memory (``ru_maxrss``, and the peak of the summed RSS of it and its worker
processes, sampled every 50 ms from ``/proc``) and its CPU time (``per CPU-s``
counts the main process only).

``--pairs K`` runs ``numpy`` and ``engine-default`` K times more, alternately, and
also reports the median of the K paired ratios (the load of a shared machine moves
between runs).  The script exits 1 when a goal is missed.

Usage::

    python benchmarks/bench_montecarlo.py            # 100,000 paths x 1,000 steps
    python benchmarks/bench_montecarlo.py --quick    # 10,000 paths x 200 steps
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

from eavesguard.models.expectations.steady import (  # noqa: E402
    eaves_error_trace,
    legit_error_trace,
    steady_state,
)
from eavesguard.models.system.plant import PlantSpec  # noqa: E402

CH = {"gamma": 0.2, "gamma_bar": 0.5, "gamma_e": 0.3}
MU = 0.8
KEY = "5eed" * 8


def paper_ss():
    plant = PlantSpec(A=[[0.5, 0.1], [0.4, 0.6]], C=np.eye(2), Q=0.01, R=0.01, name="paper")
    return steady_state(plant, "paper")


def _sqrt_psd(M):
    w, V = np.linalg.eigh(0.5 * (M + M.T))
    return V * np.sqrt(np.clip(w, 0.0, None))


def plain_numpy(ss, paths, steps, seed, burn_in):
    """Straightforward vectorised loop over steps, all paths at once, shape (paths, n)."""
    rng = np.random.default_rng(seed)
    A, C, K = ss.plant.A, ss.plant.C, ss.filter.K
    LQ, LR = np.linalg.cholesky(ss.plant.Q), np.linalg.cholesky(ss.plant.R)
    Ln = _sqrt_psd(ss.Sigma_noise)
    n, m = A.shape[0], C.shape[0]
    xs = rng.standard_normal((paths, n)) @ _sqrt_psd(ss.P_open_loop - ss.P_bar).T
    x = xs + rng.standard_normal((paths, n)) @ _sqrt_psd(ss.P_bar).T
    xh_l = np.zeros((paths, n))
    xh_e = np.zeros((paths, n))
    acc_l, acc_e = np.zeros(paths), np.zeros(paths)
    mse_l, mse_e = np.empty(steps), np.empty(steps)
    for k in range(steps):
        if k > 0:
            x = x @ A.T + rng.standard_normal((paths, n)) @ LQ.T
            y = x @ C.T + rng.standard_normal((paths, m)) @ LR.T
            xp = xs @ A.T
            xs = xp + (y - xp @ C.T) @ K.T
            pred_l, pred_e = xh_l @ A.T, xh_e @ A.T
        else:
            pred_l, pred_e = np.zeros((paths, n)), np.zeros((paths, n))
        lam = rng.random(paths) >= CH["gamma_bar"]
        lam_e = rng.random(paths) >= CH["gamma_e"]
        noise = rng.random(paths) < MU
        packet = rng.standard_normal((paths, n)) @ Ln.T
        xh_l = np.where((lam & ~noise)[:, None], xs, pred_l)
        xh_e = np.where(lam_e[:, None], np.where(noise[:, None], packet, xs), pred_e)
        el = ((x - xh_l) ** 2).sum(axis=1)
        ee = ((x - xh_e) ** 2).sum(axis=1)
        mse_l[k], mse_e[k] = el.mean(), ee.mean()
        if k >= burn_in:
            acc_l += el
            acc_e += ee
    return float(acc_l.mean() / (steps - burn_in)), float(acc_e.mean() / (steps - burn_in))


def per_path_python(ss, paths, steps, seed, burn_in):
    """One path at a time, one step at a time."""
    rng = np.random.default_rng(seed)
    A, C, K = ss.plant.A, ss.plant.C, ss.filter.K
    LQ, LR = np.linalg.cholesky(ss.plant.Q), np.linalg.cholesky(ss.plant.R)
    Ln = _sqrt_psd(ss.Sigma_noise)
    Le, Lp = _sqrt_psd(ss.P_open_loop - ss.P_bar), _sqrt_psd(ss.P_bar)
    n, m = A.shape[0], C.shape[0]
    tot_l = tot_e = 0.0
    for _ in range(paths):
        xs = Le @ rng.standard_normal(n)
        x = xs + Lp @ rng.standard_normal(n)
        xh_l = np.zeros(n)
        xh_e = np.zeros(n)
        for k in range(steps):
            if k > 0:
                x = A @ x + LQ @ rng.standard_normal(n)
                y = C @ x + LR @ rng.standard_normal(m)
                xp = A @ xs
                xs = xp + K @ (y - C @ xp)
                xh_l, xh_e = A @ xh_l, A @ xh_e
            else:
                xh_l, xh_e = np.zeros(n), np.zeros(n)
            lam = rng.random() >= CH["gamma_bar"]
            lam_e = rng.random() >= CH["gamma_e"]
            noise = rng.random() < MU
            if lam and not noise:
                xh_l = xs
            if lam_e:
                xh_e = Ln @ rng.standard_normal(n) if noise else xs
            if k >= burn_in:
                tot_l += float((x - xh_l) @ (x - xh_l))
                tot_e += float((x - xh_e) @ (x - xh_e))
    return tot_l / paths / (steps - burn_in), tot_e / paths / (steps - burn_in)


def _tree_rss_mb():
    """Resident memory of this process and all its descendants (Linux ``/proc``), in MB."""
    parent, rss = {}, {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/status") as f:
                fields = dict(line.split(":", 1) for line in f if ":" in line)
        except OSError:
            continue
        parent[int(entry)] = int(fields.get("PPid", "0"))
        rss[int(entry)] = int(fields.get("VmRSS", "0 kB").split()[0])
    me, total = os.getpid(), 0
    for pid in rss:
        p = pid
        while p not in (0, 1, me) and p in parent:
            p = parent[p]
        if p == me:
            total += rss[pid]
    return total / 1024


class _TreeMonitor(threading.Thread):
    """Samples :func:`_tree_rss_mb` every 50 ms; ``peak`` is the largest sum seen."""

    def __init__(self):
        super().__init__(daemon=True)
        self.peak, self.stop = 0.0, threading.Event()

    def run(self):
        while not self.stop.is_set():
            self.peak = max(self.peak, _tree_rss_mb())
            self.stop.wait(0.05)


def run_variant(name, paths, steps, seed, burn_in):
    """Run one variant in this process; return its figures as a dict."""
    ss = paper_ss()
    use0 = resource.getrusage(resource.RUSAGE_SELF)
    cpu0 = use0.ru_utime + use0.ru_stime
    monitor = _TreeMonitor()
    monitor.start()
    t0 = time.perf_counter()
    if name.startswith("engine"):
        from eavesguard.models.montecarlo.engine import simulate

        if name == "engine-default":  # as a user calls it: no key, no processes
            from eavesguard.models.montecarlo.engine import default_processes

            r = simulate(ss, **CH, mu=MU, paths=paths, steps=steps, seed=seed, burn_in=burn_in)
            procs = default_processes(paths, steps)
        else:
            form = "direct" if name == "engine-direct" else "auto"
            workers = 2 if name == "engine-2" else 1
            r = simulate(ss, **CH, mu=MU, paths=paths, steps=steps, seed=seed, burn_in=burn_in,
                         key=KEY, form=form, workers=workers, processes=1)
            procs = 1
        J, Je, extra = r.J_mc, r.J_e_mc, {"form": r.form, "J_mc_se": r.J_mc_se,
                                          "J_e_mc_se": r.J_e_mc_se, "processes": procs,
                                          "key_source": r.key_source}
    elif name == "numpy":
        (J, Je), extra = plain_numpy(ss, paths, steps, seed, burn_in), {}
    elif name == "python":
        (J, Je), extra = per_path_python(ss, paths, steps, seed, burn_in), {}
    else:
        raise SystemExit(f"unknown variant {name!r}")
    dt = time.perf_counter() - t0
    monitor.stop.set()
    monitor.join()
    use = resource.getrusage(resource.RUSAGE_SELF)
    cpu = use.ru_utime + use.ru_stime - cpu0
    return {"variant": name, "paths": paths, "steps": steps, "seconds": dt, "cpu_seconds": cpu,
            "path_steps_per_s": paths * steps / dt, "path_steps_per_cpu_s": paths * steps / cpu,
            "peak_rss_mb": use.ru_maxrss / 1024,  # ru_maxrss is in kilobytes on Linux
            "peak_tree_rss_mb": max(monitor.peak, use.ru_maxrss / 1024),  # with workers
            "J_mc": J, "J_e_mc": Je, **extra}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="10,000 paths x 200 steps")
    p.add_argument("--paths", type=int)
    p.add_argument("--steps", type=int)
    p.add_argument("--python-paths", type=int, help="paths of the per-path loop")
    p.add_argument("--variant", help=argparse.SUPPRESS)  # internal: run one variant
    p.add_argument("--json", action="store_true", help="print the results as JSON")
    p.add_argument("--pairs", type=int, default=0,
                   help="extra alternating numpy / engine-default runs (median ratio)")
    a = p.parse_args(argv)
    paths = a.paths or (10_000 if a.quick else 100_000)
    steps = a.steps or (200 if a.quick else 1_000)
    burn_in = steps // 10
    if a.variant:
        py_paths = paths
        print(json.dumps(run_variant(a.variant, py_paths, steps, 1, burn_in)))
        return 0
    py_paths = a.python_paths or (20 if a.quick else 100)
    results = []
    load = os.getloadavg()
    def run(name, n_paths):
        cmd = [sys.executable, __file__, "--variant", name, "--paths", str(n_paths),
               "--steps", str(steps)]
        out = json.loads(subprocess.run(cmd, check=True, capture_output=True,
                                        text=True).stdout)
        print(f"  {name:14s} {out['path_steps_per_s']:12.4g} path-steps/s  "
              f"{out['seconds']:8.2f} s  peak RSS {out['peak_tree_rss_mb']:7.1f} MB  "
              f"load {os.getloadavg()[0]:.2f}", file=sys.stderr)
        return out

    for name, np_ in (("engine-default", paths), ("engine", paths), ("engine-2", paths),
                      ("engine-direct", paths), ("numpy", paths), ("python", py_paths)):
        results.append(run(name, np_))
    paired = []
    for _ in range(a.pairs):
        base, fast = run("numpy", paths), run("engine-default", paths)
        paired.append(fast["path_steps_per_s"] / base["path_steps_per_s"])
    load_after = os.getloadavg()
    ss = paper_ss()
    by = {r["variant"]: r for r in results}
    summary = {
        "paths": paths, "steps": steps, "burn_in": burn_in, "cpus": os.cpu_count(),
        "load_average_before": load[0], "load_average_after": load_after[0],
        "J": legit_error_trace(ss, CH["gamma_bar"], MU),
        "J_e": eaves_error_trace(ss, CH["gamma_e"], MU),
        "speedup_vs_numpy": by["engine"]["path_steps_per_s"] / by["numpy"]["path_steps_per_s"],
        "speedup_vs_python": by["engine"]["path_steps_per_s"] / by["python"]["path_steps_per_s"],
        "two_workers_speedup_vs_numpy": (by["engine-2"]["path_steps_per_s"]
                                         / by["numpy"]["path_steps_per_s"]),
        "default_speedup_vs_numpy": (by["engine-default"]["path_steps_per_s"]
                                     / by["numpy"]["path_steps_per_s"]),
        "default_processes": by["engine-default"]["processes"],
        "paired_default_speedups": paired,
        "paired_default_speedup_median": float(np.median(paired)) if paired else None,
        "direct_speedup_vs_numpy": (by["engine-direct"]["path_steps_per_s"]
                                    / by["numpy"]["path_steps_per_s"]),
        "results": results,
    }
    if a.json:
        print(json.dumps(summary, indent=2))
    else:
        print(f"paper plant, mu = {MU}, {paths} paths x {steps} steps (per-path loop: "
              f"{py_paths} paths); analytic J = {summary['J']:.6g}, J_e = {summary['J_e']:.6g}")
        print(f"load average (1 min) before / after: {load[0]:.2f} / {load_after[0]:.2f} on "
              f"{os.cpu_count()} CPUs")
        print(f"{'variant':14s} {'path-steps/s':>14s} {'per CPU-s':>12s} {'seconds':>9s} "
              f"{'peak RSS MB':>12s} {'J_mc':>10s} {'J_e_mc':>10s}")
        for r in results:
            print(f"{r['variant']:14s} {r['path_steps_per_s']:14.4g} "
                  f"{r['path_steps_per_cpu_s']:12.4g} {r['seconds']:9.2f} "
                  f"{r['peak_tree_rss_mb']:12.1f} {r['J_mc']:10.6g} {r['J_e_mc']:10.6g}")
        print(f"engine-default / numpy = {summary['default_speedup_vs_numpy']:.2f}x "
              f"({summary['default_processes']} processes; goal >= 5)")
        if paired:
            print(f"paired runs engine-default / numpy: "
                  f"{', '.join(f'{x:.2f}x' for x in paired)} (median "
                  f"{summary['paired_default_speedup_median']:.2f}x)")
        print(f"engine / numpy  = {summary['speedup_vs_numpy']:.2f}x (one process; goal >= 3)")
        print(f"engine-2 / numpy = {summary['two_workers_speedup_vs_numpy']:.2f}x (two threads)")
        print(f"engine / python = {summary['speedup_vs_python']:.0f}x (goal >= 100)")
        print(f"engine-direct / numpy = {summary['direct_speedup_vs_numpy']:.2f}x")
    goals = {"engine-default >= 5x numpy": summary["default_speedup_vs_numpy"] >= 5,
             "engine >= 3x numpy": summary["speedup_vs_numpy"] >= 3,
             "engine >= 100x python": summary["speedup_vs_python"] >= 100}
    missed = [g for g, ok in goals.items() if not ok]
    if missed:
        print(f"goal missed: {'; '.join(missed)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
