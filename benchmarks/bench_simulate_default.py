"""Benchmark: default ``eg.simulate`` against a plain vectorised numpy loop (issue 24).

The paper plant with the paper's spec (``examples/paper.toml``: channel 0.2 / 0.5 /
0.3, ``mu = 0.8``, paper noise, burn-in 100), 100,000 paths x 600 steps, attack at
step 0, known alarm, in one run:

* ``numpy``: :func:`plain_numpy_loop`, written here: the same model (plant, steady
  sensor filter, i.i.d. channels, the encoding, both estimators), all paths at
  once in float64, the indicator from ``rng.random`` (a plain loop would not hash);
* ``default``: ``eg.simulate(spec, paths=..., steps=..., attack_time=0,
  detector="known")`` exactly as a user calls it (no key, ``processes`` not given:
  :func:`models.montecarlo.engine.auto_processes`; compiled loop by
  ``loop="auto"``), timed from the call, so including any worker start and the
  analytic references the command adds;
* ``one``: the same with ``processes=1``.

In each condition ``numpy`` runs once, then ``one``, ``default``, ``default``, ``one``
(so that a load drifting over the run favours neither), and each pair is averaged.

Both conditions in one run: *quiet* (nothing started by the script), then *busy*
(the script starts one process spinning on a core and stops it by its id
afterwards).  Each variant runs in its own interpreter and reports its wall time,
path-steps per second and its peak memory (the largest summed RSS of it and its
worker processes, sampled every 50 ms).  The 1-minute load average and the CPUs
found idle are printed with each measurement: other jobs on a shared machine
move them (and wall times with them; the CPU seconds, of the variant and its
workers, move less).

Goals (exit status 1 when missed): quiet, ``default`` at least 5x ``numpy``;
busy, ``default`` no slower than ``one`` (within 5 % for timing noise).

Usage::

    python benchmarks/bench_simulate_default.py            # 100,000 paths x 600 steps
    python benchmarks/bench_simulate_default.py --quick    # 10,000 paths x 200 steps
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
GOAL_QUIET = 5.0
BUSY_TOLERANCE = 1.05
SEED = 2024
#: The busy process: spins until stopped, or until its parent (this script) is gone.
_SPIN = "import os\nparent = os.getppid()\nwhile os.getppid() == parent:\n    pass\n"


def paper_spec():
    """The paper's spec (examples/paper.toml)."""
    from eavesguard.models.system.spec import load_spec, paper_example_path

    return load_spec(paper_example_path())


def _sqrt_psd(M: np.ndarray) -> np.ndarray:
    w, V = np.linalg.eigh(0.5 * (M + M.T))
    return V * np.sqrt(np.clip(w, 0.0, None))


def plain_numpy_loop(ss, *, gamma_bar: float, gamma_e: float, mu: float, paths: int,
                     steps: int, burn_in: int, seed: int) -> dict:
    """The loop of :func:`eavesguard.models.montecarlo.engine.simulate`, attack at 0,
    known alarm, written plainly: all paths at once, shape ``(paths, n)``, float64.

    ``x+ = A x + w``, ``y = C x + v``, steady filter ``x_s = x_p + K (y - C x_p)``,
    ``x_p = A x_s``; stationary start; the user takes ``x_s`` when the packet arrives
    (``1 - gamma_bar``) and is no noise (``1 - mu``), else predicts; the eavesdropper
    copies what arrives (``1 - gamma_e``: the estimate or a noise packet
    ``N(0, Sigma_n)``), else predicts.  Returns ``J``, ``J_e`` (time averages over
    ``k >= burn_in``, mean over paths) with their standard errors.
    """
    rng = np.random.default_rng(seed)
    A, C, K = ss.plant.A, ss.plant.C, ss.filter.K
    LQ, LR = _sqrt_psd(ss.plant.Q), np.linalg.cholesky(ss.plant.R)
    Ln = _sqrt_psd(ss.Sigma_noise)
    n, m = A.shape[0], C.shape[0]
    xs = rng.standard_normal((paths, n)) @ _sqrt_psd(ss.P_open_loop - ss.P_bar).T
    x = xs + rng.standard_normal((paths, n)) @ _sqrt_psd(ss.P_bar).T
    xh_l, xh_e = np.zeros((paths, n)), np.zeros((paths, n))
    acc_l, acc_e = np.zeros(paths), np.zeros(paths)
    for k in range(steps):
        if k > 0:
            x = x @ A.T + rng.standard_normal((paths, n)) @ LQ.T
            y = x @ C.T + rng.standard_normal((paths, m)) @ LR.T
            xp = xs @ A.T
            xs = xp + (y - xp @ C.T) @ K.T
            xh_l, xh_e = xh_l @ A.T, xh_e @ A.T
        got = rng.random(paths) >= gamma_bar
        got_e = rng.random(paths) >= gamma_e
        noise = rng.random(paths) < mu
        packet = rng.standard_normal((paths, n)) @ Ln.T
        xh_l = np.where((got & ~noise)[:, None], xs, xh_l)
        xh_e = np.where(got_e[:, None], np.where(noise[:, None], packet, xs), xh_e)
        if k >= burn_in:
            acc_l += ((x - xh_l) ** 2).sum(axis=1)
            acc_e += ((x - xh_e) ** 2).sum(axis=1)
    avg = steps - burn_in
    out = {}
    for name, acc in (("J", acc_l / avg), ("J_e", acc_e / avg)):
        out[name], out[name + "_se"] = float(acc.mean()), float(acc.std(ddof=1) / np.sqrt(paths))
    return out


def _variant(name: str, paths: int, steps: int) -> dict:
    """Run one variant here; its figures."""
    sys.path.insert(0, str(HERE))
    from bench_montecarlo import _TreeMonitor

    import eavesguard as eg
    from eavesguard.models.expectations.steady import steady_state

    spec = paper_spec()
    ch = spec.channel.nominal().mean_losses()
    monitor = _TreeMonitor()
    monitor.start()
    cpu0 = _cpu_seconds()
    t0 = time.perf_counter()
    ran = (1, 1)
    if name == "numpy":
        ss = steady_state(spec.plant, spec.encoding.noise)
        r = plain_numpy_loop(ss, gamma_bar=ch.gamma_bar, gamma_e=ch.gamma_e,
                             mu=spec.encoding.mu, paths=paths, steps=steps,
                             burn_in=spec.simulation.burn_in, seed=SEED)
        J, Je = r["J"], r["J_e"]
    else:
        kw = {} if name == "default" else {"processes": 1}
        res = eg.simulate(spec, paths=paths, steps=steps, attack_time=0, detector="known", **kw)
        J, Je = res.simulation.J_mc, res.simulation.J_e_mc
        ran = (res.simulation.execution.processes, res.simulation.execution.threads)
    wall = time.perf_counter() - t0
    cpu = _cpu_seconds() - cpu0
    monitor.stop.set()
    monitor.join()
    return {"variant": name, "seconds": wall, "rate": paths * steps / wall, "cpu_s": cpu,
            "J": J, "J_e": Je, "peak_mb": monitor.peak, "processes": ran[0],
            "threads": ran[1]}


def _cpu_seconds() -> float:
    """CPU time of this process and its finished children (worker processes), seconds."""
    me, kids = (resource.getrusage(who) for who in (resource.RUSAGE_SELF,
                                                    resource.RUSAGE_CHILDREN))
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def _measure(name: str, paths: int, steps: int) -> dict:
    """One variant in a fresh interpreter, with the load around it."""
    from eavesguard.models.base.executors import idle_cpus

    load, idle = os.getloadavg()[0], idle_cpus(0.2)
    proc = subprocess.run([sys.executable, __file__, "--variant", name, "--paths", str(paths),
                           "--steps", str(steps)], capture_output=True, text=True, check=True)
    row = json.loads(proc.stdout.strip().splitlines()[-1])
    row.update(load=load, idle_cpus=idle)
    print(f"  {name:8s} {row['seconds']:7.2f} s  {row['rate']:.3g} path-steps/s  "
          f"CPU {row['cpu_s']:6.2f} s  peak {row['peak_mb']:6.0f} MB  "
          f"J {row['J']:.5f}  naive J_e {row['J_e']:.5f}  "
          f"{row['processes']}p x {row['threads']}t  (load {load:.2f}, idle CPUs {idle:.2f})",
          flush=True)
    return row


def _condition(label: str, paths: int, steps: int) -> dict:
    """``numpy`` once, then ``one``, ``default``, ``default``, ``one`` (ABBA: a drifting load
    biases neither); the two runs of each are averaged."""
    print(f"{label}:", flush=True)
    rows = {"numpy": _measure("numpy", paths, steps)}
    runs: dict[str, list[dict]] = {"one": [], "default": []}
    for name in ("one", "default", "default", "one"):
        runs[name].append(_measure(name, paths, steps))
    for name, pair in runs.items():
        rows[name] = {key: float(np.mean([r[key] for r in pair])) for key in pair[0]
                      if key != "variant"}
        rows[name]["runs_seconds"] = [r["seconds"] for r in pair]
        rows[name]["x_numpy"] = rows["numpy"]["seconds"] / rows[name]["seconds"]
    print(f"  default {rows['default']['x_numpy']:.2f}x numpy, one process "
          f"{rows['one']['x_numpy']:.2f}x (means of two runs); default / one process time "
          f"{rows['default']['seconds'] / rows['one']['seconds']:.3f}; CPU-time ratio "
          f"numpy / one process {rows['numpy']['cpu_s'] / rows['one']['cpu_s']:.2f}x",
          flush=True)
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="10,000 paths x 200 steps")
    ap.add_argument("--paths", type=int, default=None)
    ap.add_argument("--steps", type=int, default=None)
    ap.add_argument("--variant", choices=("numpy", "default", "one"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    paths = args.paths or (10_000 if args.quick else 100_000)
    steps = args.steps or (200 if args.quick else 600)
    if args.variant:
        print(json.dumps(_variant(args.variant, paths, steps)))
        return 0
    print(f"default eg.simulate vs a plain numpy loop: paper plant, {paths:,} paths x "
          f"{steps:,} steps, attack at 0, known alarm ({os.cpu_count()} CPUs)")
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))  # stop the spinner on SIGTERM too
    quiet = _condition("quiet (nothing started by this script)", paths, steps)
    busy_proc = subprocess.Popen([sys.executable, "-c", _SPIN])
    try:
        time.sleep(1.0)
        busy = _condition(f"one core busy (process {busy_proc.pid} spinning)", paths, steps)
    finally:
        busy_proc.terminate()
        busy_proc.wait()
    ok_quiet = quiet["default"]["x_numpy"] >= GOAL_QUIET
    ok_busy = busy["default"]["seconds"] <= BUSY_TOLERANCE * busy["one"]["seconds"]
    print(json.dumps({"paths": paths, "steps": steps, "quiet": quiet, "busy": busy}))
    print(f"goal quiet: default >= {GOAL_QUIET}x numpy: "
          f"{quiet['default']['x_numpy']:.2f}x {'met' if ok_quiet else 'MISSED'}")
    print(f"goal busy: default <= {BUSY_TOLERANCE} x one process: "
          f"{busy['default']['seconds'] / busy['one']['seconds']:.3f} "
          f"{'met' if ok_busy else 'MISSED'}")
    if args.quick:
        return 0  # a smoke run: too short for the goals
    return 0 if ok_quiet and ok_busy else 1


if __name__ == "__main__":
    sys.exit(main())
