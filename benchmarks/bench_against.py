"""Benchmark of the designs against a scheme-aware eavesdropper (design/against/).

Run ``python benchmarks/bench_against.py`` (or ``--quick``).  Measures, in one run:

1. the certified design (``design --against certified``, the integer ``K`` on the
   labelled floor, docs/theory.md §5.4) against a brute force that evaluates every
   ``K`` within the budget with ``scipy.linalg.solve_discrete_lyapunov`` for ``J``
   and for the floor, on the paper example, the robust example (intervals), a
   slow plant (``rho(A) = 0.995``, hundreds of admissible ``K``) and the
   three-plant example; both must give the same ``K``;
2. ``design --against mmse`` at its default sizes (2000 paths x 200 steps) on the
   built-in example, in a fresh process as a user runs it (the compiled kernels
   are cached on disk), with the candidates measured and the estimate it prints
   for the spec's own ``[simulation]`` size.

Results are printed as Markdown; benchmarks/against.md records a run.  Exits 1 when the
certified design and the brute force disagree, or when the mmse design takes longer than
``MMSE_GOAL_S``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import scipy.linalg

from eavesguard.design.against.certified import design_certified
from eavesguard.models.expectations.steady import steady_state
from eavesguard.models.system.channels import ChannelSpec
from eavesguard.models.system.interval import Interval
from eavesguard.models.system.plant import PlantSpec
from eavesguard.models.system.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
#: design --against mmse at its defaults on the built-in example: "about a minute".
MMSE_GOAL_S = 90.0


def _J(ss, gamma_bar: float, mu: float) -> float:
    a = gamma_bar + (1.0 - gamma_bar) * mu  # Lemma 2's arrival share
    return float(np.trace(scipy.linalg.solve_discrete_lyapunov(
        np.sqrt(a) * ss.plant.A, a * ss.plant.Q + (1.0 - a) * ss.P_bar)))


def _floor(ss, K: int, gamma_e: float) -> float:
    p = (1.0 - gamma_e) / (K + 1.0)  # docs/theory.md §5.3
    V = scipy.linalg.solve_discrete_lyapunov(np.sqrt(1.0 - p) * ss.plant.A,
                                             p * (ss.P_open_loop - ss.P_bar))
    return ss.trace_P_open_loop - float(np.trace(V)) / (K + 1.0)


def brute_force(states, gamma_bar, gamma_e, budget: float, grid: int) -> int:
    """Every K within the budget; J at the worst gamma_bar, the floor on a gamma_e grid."""
    gbs = [gamma_bar.hi] if isinstance(gamma_bar, Interval) else [gamma_bar]
    ges = (np.linspace(gamma_e.lo, gamma_e.hi, grid) if isinstance(gamma_e, Interval)
           else [gamma_e])
    best, arg, K = -np.inf, None, 1
    while True:
        mu = K / (K + 1.0)
        Js = [max(_J(ss, g, mu) for g in gbs) for ss in states]
        if any(J > budget * ss.trace_P_open_loop for J, ss in zip(Js, states, strict=True)):
            return arg
        Ls = [min(_floor(ss, K, g) for g in ges) for ss in states]
        v = min(L - J for L, J in zip(Ls, Js, strict=True))
        if v > best:
            best, arg = v, K
        K += 1


def certified_rows(quick: bool) -> tuple[list[str], bool]:
    slow = PlantSpec(A=np.array([[0.995, 0.05], [0.0, 0.9]]), C=np.array([[1.0, 0.0]]),
                     Q=0.01 * np.eye(2), R=np.array([[0.1]]), name="slow")
    cases = [("paper example", [load_spec(None).plant], load_spec(None).channel, 0.9),
             ("robust example (intervals)", [load_spec(ROOT / "examples/robust.toml").plant],
              load_spec(ROOT / "examples/robust.toml").channel, 0.9),
             ("slow plant rho(A) = 0.995", [slow], ChannelSpec(0.2, 0.5, 0.3), 0.97),
             ("three plants (min)", list(load_spec(ROOT / "examples/multiplant.toml").plants),
              load_spec(ROOT / "examples/multiplant.toml").channel, 0.95)]
    if quick:
        cases = cases[:2]
    rows = ["| case | K (design) | K (brute force) | design | brute force | speed-up |",
            "|---|---|---|---|---|---|"]
    ok = True
    for name, plants, ch, budget in cases:
        states = [steady_state(p) for p in plants]
        design_certified(states, ch, legit_budget=budget)  # warm
        t = time.perf_counter()
        d = design_certified(states, ch, legit_budget=budget)
        t_d = time.perf_counter() - t
        t = time.perf_counter()
        K = brute_force(states, ch.gamma_bar, ch.gamma_e, budget, grid=401)
        t_b = time.perf_counter() - t
        ok &= K == d.decoys
        rows.append(f"| {name} | {d.decoys} | {K} | {t_d * 1e3:.1f} ms | {t_b * 1e3:.0f} ms | "
                    f"{t_b / t_d:.2g}x |")
    return rows, ok


def mmse_row() -> tuple[list[str], float]:
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    t = time.perf_counter()
    cmd = [sys.executable, "-c", "from eavesguard._console import entry_point; "
           "raise SystemExit(entry_point())", "design", "--against", "mmse", "--json",
           "--no-compare"]
    out = subprocess.run(cmd, capture_output=True, text=True, env=env, check=True)
    wall = time.perf_counter() - t
    d = json.loads(out.stdout)
    tr = d["trace_P_open_loop"]
    rows = ["| quantity | value |", "|---|---|",
            f"| wall time (fresh process) | {wall:.1f} s |",
            f"| Monte Carlo search | {d['seconds']:.1f} s |",
            f"| candidates measured | {len(d['candidates'])} |",
            f"| size | {d['paths']} paths x {d['steps']} steps |",
            f"| chosen | {d['encoding']}, mu = {d['mu']:.4g}, J = {d['J'] / tr:.4f} tr P_OP, "
            f"MMSE {d['eaves_error'] / tr:.4f} tr P_OP |",
            f"| estimate printed for {d['larger_run'][0]} x {d['larger_run'][1]} (the spec's "
            f"size) | {d['larger_run_seconds'] / 60:.0f} min |"]
    return rows, wall


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="two certified cases, no mmse run")
    args = ap.parse_args()
    print(f"# designs against a scheme-aware eavesdropper ({platform.node()}, "
          f"{time.strftime('%Y-%m-%d %H:%M')}, load average {os.getloadavg()[0]:.1f})\n")
    rows, ok = certified_rows(args.quick)
    print("## certified design vs brute force over K\n")
    print("\n".join(rows))
    wall = 0.0
    if not args.quick:
        mrows, wall = mmse_row()
        print("\n## design --against mmse at its defaults (built-in example)\n")
        print("\n".join(mrows))
    missed = (not ok) or wall > MMSE_GOAL_S
    print(f"\ngoals: same K as the brute force ({'met' if ok else 'MISSED'}); mmse design "
          f"within {MMSE_GOAL_S:.0f} s ({'met' if wall <= MMSE_GOAL_S else 'MISSED'})")
    return 1 if missed else 0


if __name__ == "__main__":
    raise SystemExit(main())
