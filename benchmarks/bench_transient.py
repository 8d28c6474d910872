"""Benchmark: exact transient expectations vs Monte Carlo, and the joint (mu, h) design.

Run ``python benchmarks/bench_transient.py`` (100,000 paths x 2,000 steps, as the issue
asks) or ``--quick`` (10,000 paths).  In one run:

1. the exact expectations ``E tr P_k``, ``E tr P^e_k`` of the paper's detection example
   (``examples/paper_detection.toml``: ``h = 3e-3``, attack at 700, horizon 2,000), with the
   grid error estimate (grids 2048, 1024, 512), against a Monte Carlo of the whole loop with
   the Shiryaev detector (every CPU, as ``simulate`` runs it by default): the time of each,
   the exact method's error estimate beside the Monte Carlo's standard error, the paths the
   Monte Carlo would need to reach the exact method's error, and the agreement of the two;
2. the joint design ``design_transient`` on the paper's spec (``pfa = 0.01``, window 300).

Goals (exit status 1 when one is missed): the exact expectation at least 10x faster than
the Monte Carlo while its error estimate is at most the Monte Carlo's standard error, the
two agreeing (Bonferroni band per step, 4.5 standard errors on the window averages), and
the joint design in under 30 s.  Results are recorded in ``benchmarks/transient.md``.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time

import numpy as np
from scipy.stats import norm

from eavesguard.design.transient.design import design_transient
from eavesguard.models.expectations.steady import steady_state
from eavesguard.models.expectations.transient_window import transient_expectation
from eavesguard.models.montecarlo.engine import default_processes, simulate
from eavesguard.models.system.spec import load_spec, paper_example_path

KEY = "be" * 32
SPEEDUP_GOAL = 10.0
DESIGN_GOAL_S = 30.0


def _timed(fn):
    t, c = time.perf_counter(), time.process_time()
    out = fn()
    return time.perf_counter() - t, time.process_time() - c, out


def _exact_vs_monte_carlo(paths: int) -> bool:
    spec = load_spec(paper_example_path("paper_detection.toml"))
    det, ch = spec.detector, spec.channel
    ss = steady_state(spec.plant, spec.encoding.noise)
    kw = dict(gamma=ch.gamma, gamma_bar=ch.gamma_bar, gamma_e=ch.gamma_e, mu=spec.encoding.mu,
              kappa=det.kappa, h=det.h, attack_time=det.attack_time)
    window = spec.design.window
    t_exact, c_exact, exact = _timed(lambda: transient_expectation(
        ss, **kw, steps=det.horizon, window=window, error_estimate=True))
    t_mc, c_mc, mc = _timed(lambda: simulate(
        ss, **kw, paths=paths, steps=det.horizon, seed=2024, detector="shiryaev", key=KEY))
    # the window averages from a second, shorter run (J_mc averages k >= burn_in to the end)
    win = simulate(ss, **kw, paths=paths, steps=det.attack_time + window, seed=2025,
                   detector="shiryaev", key=KEY, burn_in=det.attack_time)
    z = norm.ppf(1 - 0.01 / (4 * det.horizon))  # Bonferroni over 2 x steps comparisons
    dev_l = np.abs(mc.mse_legit - exact.trace_legit) / mc.mse_legit_se
    dev_e = np.abs(mc.mse_eaves - exact.trace_eaves) / mc.mse_eaves_se
    z_user = (win.J_mc - exact.user_window_mean) / win.J_mc_se
    z_eaves = (win.J_e_mc - exact.eaves_window_mean) / win.J_e_mc_se
    err = exact.grid_error
    # paths the Monte Carlo would need for a standard error equal to the grid error
    need_u = paths * (win.J_mc_se / max(err["user_window_mean"], 1e-300)) ** 2
    need_e = paths * (win.J_e_mc_se / max(err["eaves_window_mean"], 1e-300)) ** 2
    speedup = t_mc / t_exact
    print("## Exact transient expectation vs Monte Carlo (paper's detection example)\n")
    print(f"mu = {exact.mu:g}, h = {exact.h:g}, kappa = {det.kappa:g}, attack at "
          f"{det.attack_time}, horizon {det.horizon}, window {window}; Monte Carlo "
          f"{paths:,} paths x {det.horizon:,} steps "
          f"({default_processes(paths, det.horizon)} processes)\n")
    print("| computation | wall (s) | CPU of this process (s) |")
    print("|---|---|---|")
    print(f"| exact, grid 2048 + error estimate (1024, 512) | {t_exact:.2f} | {c_exact:.2f} |")
    print(f"| Monte Carlo, {paths:,} paths | {t_mc:.2f} | {c_mc:.2f} (workers not counted) |")
    print(f"\nspeed-up: **{speedup:.1f}x** (goal >= {SPEEDUP_GOAL:g}x)\n")
    print("| quantity | exact | grid error | Monte Carlo | standard error | z |")
    print("|---|---|---|---|---|---|")
    print(f"| user window mean | {exact.user_window_mean:.6g} | {err['user_window_mean']:.2g} | "
          f"{win.J_mc:.6g} | {win.J_mc_se:.2g} | {z_user:+.2f} |")
    print(f"| eavesdropper window mean | {exact.eaves_window_mean:.6g} | "
          f"{err['eaves_window_mean']:.2g} | {win.J_e_mc:.6g} | {win.J_e_mc_se:.2g} | "
          f"{z_eaves:+.2f} |")
    print(f"| per step, largest | | | | median se {np.median(mc.mse_legit_se):.2g} (user) | "
          f"user {dev_l.max():.2f}, eaves {dev_e.max():.2f} (band {z:.2f}) |")
    print(f"\nPaths a Monte Carlo needs for a standard error equal to the grid error: "
          f"{need_u:.3g} (user window mean), {need_e:.3g} (eavesdropper).")
    ok_err = err["user_window_mean"] <= win.J_mc_se and err["eaves_window_mean"] <= win.J_e_mc_se
    ok_agree = max(dev_l.max(), dev_e.max()) <= z and max(abs(z_user), abs(z_eaves)) <= 4.5
    ok = speedup >= SPEEDUP_GOAL and ok_err and ok_agree
    print(f"\ngoal: {'met' if ok else 'MISSED'} (speed-up {speedup:.1f}x, grid error <= "
          f"standard error: {ok_err}, agreement: {ok_agree})\n")
    return ok


def _joint_design() -> bool:
    spec = load_spec(None)
    t, c, d = _timed(lambda: design_transient(spec.plant, spec.channel, spec.design,
                                              detector=spec.detector,
                                              noise=spec.encoding.noise))
    print("## Joint (mu, h) design (paper's spec: pfa = 0.01, window 300)\n")
    print("| step | wall (s) |")
    print("|---|---|")
    for name, value in d.timings.items():
        print(f"| {name} | {value:.2f} |")
    print(f"| total | {t:.2f} (CPU {c:.2f}) |")
    print(f"\n{d.evaluations} thresholds evaluated; mu = {d.mu:.6g}, h = {d.h:.4g} "
          f"(binding {d.binding}, h {d.h_binding}); separate mu = {d.separate.mu:.6g}, "
          f"h = {d.separate.h:.4g}; gain {d.gain:.3g}")
    ok = t < DESIGN_GOAL_S
    print(f"\ngoal: {'met' if ok else 'MISSED'} ({t:.1f} s, goal < {DESIGN_GOAL_S:g} s)\n")
    return ok


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="10,000 paths instead of 100,000")
    args = ap.parse_args()
    paths = 10_000 if args.quick else 100_000
    print(f"# Transient benchmark ({platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} cores, numpy {np.__version__}, load average "
          f"{os.getloadavg()[0]:.1f})\n")
    ok = _exact_vs_monte_carlo(paths)
    ok = _joint_design() and ok
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
