"""Benchmark: sampled vs exact false-alarm curves and threshold designs (paper's example).

Run ``python benchmarks/bench_threshold.py`` (100,000 paths x 699 pre-change steps, as the
issue asks) or ``--quick`` (10,000 paths).  Prints a Markdown report; the results are
recorded in ``benchmarks/threshold.md``.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

from eavesguard.design.threshold.design import (
    false_alarm_curve,
    simulate_pre_change,
    threshold_design,
)
from eavesguard.models.detection.shiryaev import DetectorParameters
from eavesguard.models.system.spec import load_spec, paper_example_path

PAPER = dict(gamma=0.2, gamma_bar=0.3)


def _timed(fn, repeat: int = 1):
    best, out = float("inf"), None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="10,000 paths instead of 100,000")
    ap.add_argument("--paths", type=int, help="override the number of paths")
    args = ap.parse_args()
    paths = args.paths or (10_000 if args.quick else 100_000)
    det = load_spec(paper_example_path("paper_detection.toml")).detector
    params = DetectorParameters(0.2, 0.3, det.kappa)
    steps = det.attack_time - 1
    h_curve = np.array([0.01, 0.03, 0.1, 0.2, 0.35, 0.5, 0.7, 0.82, 0.9, 0.95, 0.99])

    print(f"# Threshold benchmark ({paths} paths; {platform.processor() or platform.machine()},"
          f" {os.cpu_count()} cores, numpy {np.__version__})\n")

    # 1. Sampled PFA(h) curve: one pre-change simulation serves every h.
    t_sim, sample = _timed(lambda: simulate_pre_change(
        params, paths=paths, steps=steps, rng=np.random.default_rng(np.random.SeedSequence(0)
                                                                     .spawn(2)[0]), seed=0))
    h_dense = np.geomspace(1e-3, 0.999, 200)
    t_cdf, _ = _timed(lambda: false_alarm_curve(h_dense, **PAPER, kappa=det.kappa,
                                                attack_time=det.attack_time, sample=sample),
                      repeat=3)
    sampled = false_alarm_curve(h_curve, **PAPER, kappa=det.kappa, attack_time=det.attack_time,
                                sample=sample, confidence=0.975)
    rate = paths * steps / t_sim
    # 2. Exact PFA(h) curve at the same thresholds (three grids each, for the error estimate).
    t_exact_curve, exact = _timed(lambda: false_alarm_curve(
        h_curve, **PAPER, kappa=det.kappa, attack_time=det.attack_time, method="exact"))
    print("## PFA(h) = P(tau < 700), sampled vs exact\n")
    print("| h | sampled | 95% two-sided CP | exact | exact grid error | z |")
    print("|---|---|---|---|---|---|")
    for i, h in enumerate(h_curve):
        lo, hi = sampled.pfa_lower[i], sampled.pfa_upper[i]
        se = np.sqrt(max(exact.pfa[i] * (1 - exact.pfa[i]), 1e-300) / paths)
        z = (sampled.pfa[i] - exact.pfa[i]) / se
        print(f"| {h:g} | {sampled.pfa[i]:.5g} | [{lo:.3g}, {hi:.3g}] | {exact.pfa[i]:.5g} | "
              f"{exact.pfa_error[i]:.1g} | {z:+.1f} |")
    print("\nz = (sampled - exact) / binomial standard error; the rows share one sample.")
    print()
    print("| computation | time (s) |")
    print("|---|---|")
    print(f"| sampled: simulate {paths} paths x {steps} steps (running minima) | {t_sim:.3f} "
          f"({rate:.3g} path-steps/s) |")
    print(f"| sampled: PFA at 200 thresholds from the running minima | {t_cdf:.4f} |")
    print(f"| exact: PFA at {h_curve.size} thresholds (grids 8192, 4096, 2048 each) | "
          f"{t_exact_curve:.3f} |")
    print(f"| exact: per threshold | {t_exact_curve / h_curve.size:.4f} |\n")

    # 3. The paper's example: h = 3e-3, false alarms and the delay distribution.
    print("## The paper's example (h = 3e-3): PFA and delay distribution\n")
    t_s, s = _timed(lambda: threshold_design(det, **PAPER, paths=paths, seed=2024))
    t_e, e = _timed(lambda: threshold_design(det, **PAPER, method="exact"), repeat=3)
    t_sp, sp = _timed(lambda: threshold_design(det, **PAPER, pfa=0.01, paths=paths, seed=1))
    t_ep, ep = _timed(lambda: threshold_design(det, **PAPER, pfa=0.01, method="exact"))
    print("| run | h | pfa | pfa upper / error | delay mean | median | p10 | p90 | never |"
          " time (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name, r, t in (("sampled, h = 3e-3", s, t_s), ("exact, h = 3e-3", e, t_e),
                       ("sampled, pfa = 0.01", sp, t_sp), ("exact, pfa = 0.01", ep, t_ep)):
        bound = (f"{r.pfa_upper:.3g} (CP 95%)" if r.pfa_upper is not None
                 else f"+/- {r.pfa_error:.1g}")
        d = r.delay
        print(f"| {name} | {r.h:.4g} | {r.pfa:.3g} | {bound} | {d.mean:.2f} | {d.median:g} | "
              f"{d.p10:g} | {d.p90:g} | {d.never:.4g} | {t:.3f} |")
    print()
    print(f"Speed-up of exact over sampled ({paths} paths): {t_s / t_e:.1f}x at h = 3e-3 "
          f"(PFA + delay), {t_sp / t_ep:.1f}x for the pfa = 0.01 design, "
          f"{t_sim / (t_exact_curve / h_curve.size):.1f}x for PFA at one threshold.")
    if s.delay_samples is not None and s.delay_samples.size:
        print(f"\nP(delay <= 79): sampled {np.mean(s.delay_samples <= 79):.2g}, "
              f"exact {e.delay_pmf[:80].sum():.2g} (the paper's single run: delay 79).")


if __name__ == "__main__":
    main()
