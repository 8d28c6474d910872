"""Benchmark of the attack table (models.attack_table) against the naive-only simulation.

The whole table (every eavesdropper, encodings ``paper``, ``matched``, ``decoy:4``,
paper plant, ``gamma_e = 0.3``, ``mu = 0.8``) against the same simulation with the
naive eavesdropper only: the same paths, steps, seed, key and engine, in one run.
Each variant runs in its own subprocess, which reports its wall and CPU time and
its peak resident memory (``ru_maxrss``).  The naive-only run goes before and
after the full table and the ratio is to the mean of the two: this machine's
speed drifts by up to 15 % between minutes, and bracketing cancels a drift
that is linear in time.  Goal: all eavesdroppers together at most 5x the
naive-only cost; memory bounded (below 2 GiB).

The table's ratios are printed beside an independent measurement (docs/theory.md
§5: 20,000 paths x 2,000 steps, another program) for a loose comparison; they
are not asserted.

Usage::

    python benchmarks/bench_attack.py              # 100,000 paths x 1,000 steps
    python benchmarks/bench_attack.py --quick      # 4,096 paths x 300 steps
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time

import numpy as np

from eavesguard.models.eavesdroppers.table import simulate_attack
from eavesguard.models.expectations.steady import steady_state
from eavesguard.models.system.plant import PlantSpec

NOISES = ("paper", "matched", "decoy:4")
KEY = "5eed" * 8
GOAL_RATIO = 5.0
GOAL_MEMORY = 2 * 2**30
#: Independent measurement (docs/theory.md §5 table), ratios to tr P_OP, mu = 0.8.
REFERENCE = {
    ("paper", "naive"): 1.062, ("paper", "gated"): 1.000, ("paper", "lr-gated"): 0.912,
    ("paper", "gpb1"): 0.879, ("paper", "mmse"): 0.879, ("paper", "oracle"): 0.810,
    ("matched", "naive"): 1.358, ("matched", "gated"): 1.000, ("matched", "lr-gated"): 1.000,
    ("matched", "gpb1"): 0.956, ("matched", "mmse"): 0.955, ("matched", "oracle"): 0.810,
}


def _phase(args) -> None:
    plant = PlantSpec(A=[[0.5, 0.1], [0.4, 0.6]], C=np.eye(2), Q=0.01, R=0.01, name="paper")
    ss = steady_state(plant)
    eaves = ("naive",) if args.phase == "naive" else None
    t0, c0 = time.perf_counter(), time.process_time()
    tab = simulate_attack(ss, gamma_e=0.3, gamma_bar=0.5, mu=0.8, noises=NOISES,
                          eavesdroppers=eaves, paths=args.paths, steps=args.steps,
                          burn_in=args.burn_in, seed=7, key=KEY,
                          processes=args.processes)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    print(json.dumps({"wall": wall, "cpu": cpu,
                      "rss": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
                      "table": tab.to_dict()}))


def _run(phase: str, args) -> dict:
    cmd = [sys.executable, __file__, "--phase", phase, "--paths", str(args.paths), "--steps",
           str(args.steps), "--burn-in", str(args.burn_in), "--processes", str(args.processes)]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true")
    p.add_argument("--paths", type=int, default=100_000)
    p.add_argument("--steps", type=int, default=1_000)
    p.add_argument("--burn-in", type=int, default=100)
    p.add_argument("--processes", type=int, default=1)
    p.add_argument("--phase", choices=("naive", "all"))
    args = p.parse_args()
    if args.quick:
        args.paths, args.steps = 4096, 300
    if args.phase:
        _phase(args)
        return 0
    before, full, after = _run("naive", args), _run("all", args), _run("naive", args)
    naive = {k: 0.5 * (before[k] + after[k]) for k in ("wall", "cpu", "rss")}
    ratio = full["wall"] / naive["wall"]
    print(f"attack table, paper plant, {args.paths} paths x {args.steps} steps, "
          f"encodings {', '.join(NOISES)}, processes {args.processes}")
    print(f"{'variant':<22}{'wall s':>10}{'cpu s':>10}{'peak RSS MB':>14}")
    for nm, r in (("naive only, before", before), ("all eavesdroppers", full),
                  ("naive only, after", after), ("naive only, mean", naive)):
        print(f"{nm:<22}{r['wall']:>10.1f}{r['cpu']:>10.1f}{r['rss'] / 2**20:>14.0f}")
    print(f"cost ratio (wall) {ratio:.2f}x, cpu {full['cpu'] / naive['cpu']:.2f}x "
          f"(goal <= {GOAL_RATIO:g}x; against the runs before / after: "
          f"{full['cpu'] / before['cpu']:.2f}x / {full['cpu'] / after['cpu']:.2f}x cpu)")
    tab = full["table"]
    print(f"mmse windows: {tab['windows']}")
    print(f"\n{'encoding':<10}{'eavesdropper':<13}{'ratio':>8}{'95% CI':>20}{'indep.':>8}")
    tr = tab["trace_P_open_loop"]
    for c in tab["cells"]:
        ref = REFERENCE.get((c["noise"], c["eavesdropper"]))
        ci = f"[{c['mse_ci'][0] / tr:.4f}, {c['mse_ci'][1] / tr:.4f}]"
        print(f"{c['noise']:<10}{c['eavesdropper']:<13}{c['ratio']:>8.4f}{ci:>20}"
              f"{'' if ref is None else f'{ref:.3f}':>8}")
    print(f"user J / tr P_OP: { {k: round(v / tr, 4) for k, v in tab['J'].items()} }; "
          f"L_K / tr P_OP: { {k: round(v / tr, 4) for k, v in tab['certificate'].items()} }")
    ok = max(ratio, full["cpu"] / naive["cpu"]) <= GOAL_RATIO and full["rss"] <= GOAL_MEMORY
    print("goal met" if ok else "GOAL MISSED")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
