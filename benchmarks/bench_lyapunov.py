"""Benchmark: J and J_e on 10^6 values of mu, fast path vs a scipy loop (issue 2).

Baseline (same run): for each value of ``mu``, ``J`` and ``J_e`` from two
``scipy.linalg.solve_discrete_lyapunov`` calls (the fixed points of docs/theory.md
§2), timed on a subset of the values.  Candidate: the fast path,
``models.expectations.legit_error_trace`` / ``eaves_error_trace`` on all
10^6 values at once (one eigendecomposition of ``A`` and ``O(n^2)`` per
value; for a defective or nearly defective ``A`` a Schur solve at Chebyshev
points and a checked interpolant).  Goals: at least 300 times faster per
value and agreement to 1e-10 (relative) with the baseline, including on a
defective ``A``.  The script prints a table and exits with status 1 if a
goal is missed.

    python benchmarks/bench_lyapunov.py [--quick]
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
import scipy.linalg

from eavesguard.models.expectations.steady import eaves_error_trace, legit_error_trace, steady_state
from eavesguard.models.system.plant import PlantSpec

GAMMA_BAR, GAMMA_E = 0.5, 0.3


def cases(rng: np.random.Generator) -> list[tuple[str, PlantSpec]]:
    out = [("paper plant", PlantSpec(A=[[0.5, 0.1], [0.4, 0.6]], C=np.eye(2), Q=0.01, R=0.01))]
    A = rng.standard_normal((6, 6))
    A *= 0.9 / np.max(np.abs(np.linalg.eigvals(A)))
    out.append(("random, n = 6", PlantSpec(A=A, C=rng.standard_normal((2, 6)), Q=0.01 * np.eye(6),
                                           R=0.01 * np.eye(2))))
    jordan = 0.9 * np.eye(3) + np.diag([1.0, 1.0], 1)  # defective: one Jordan block
    out.append(("Jordan block, n = 3", PlantSpec(A=jordan, C=[[1.0, 0.0, 0.0]], Q=0.01, R=0.01)))
    near = np.array([[0.9, 1.0, 0.0], [0.0, 0.902, 1.0], [0.0, 0.0, 0.904]])
    out.append(("nearly defective, n = 3", PlantSpec(A=near, C=[[1.0, 0.0, 0.0]], Q=0.01,
                                                     R=0.01)))
    return out


def baseline(ss, mu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """J and J_e per value of mu, two scipy Lyapunov solves each (the fixed points)."""
    A, Q, Pb, Pn = ss.plant.A, ss.plant.Q, ss.P_bar, ss.P_noise
    J, Je = np.empty(mu.size), np.empty(mu.size)
    for i, m in enumerate(mu):
        a = GAMMA_BAR + (1 - GAMMA_BAR) * m
        X = scipy.linalg.solve_discrete_lyapunov(np.sqrt(a) * A, a * Q + (1 - a) * Pb)
        U = GAMMA_E * Q + (1 - GAMMA_E) * ((1 - m) * Pb + m * Pn)
        Y = scipy.linalg.solve_discrete_lyapunov(np.sqrt(GAMMA_E) * A, U)
        J[i], Je[i] = np.trace(X), np.trace(Y)
    return J, Je


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="10^5 values, 500 baseline values")
    args = ap.parse_args()
    n_values = 100_000 if args.quick else 1_000_000
    n_loop = 500 if args.quick else 3_000
    rng = np.random.default_rng(0)
    mu = np.linspace(0.0, 0.999, n_values)
    idx = np.linspace(0, n_values - 1, n_loop).astype(int)
    print(f"J and J_e on {n_values} values of mu (gamma_bar = {GAMMA_BAR}, gamma_e = {GAMMA_E}); "
          f"baseline on {n_loop} of them")
    print(f"{'case':<26}{'method':<8}{'fast total s':>13}{'fast s/value':>14}"
          f"{'scipy s/value':>15}{'speed-up':>10}{'max rel err':>13}  verdict")
    ok_all = True
    for name, plant in cases(rng):
        ss = steady_state(plant, "paper")
        legit_error_trace(ss, GAMMA_BAR, mu[:10])  # warm-up
        t0 = time.perf_counter()
        J = legit_error_trace(ss, GAMMA_BAR, mu)
        Je = eaves_error_trace(ss, GAMMA_E, mu)
        fast = time.perf_counter() - t0
        t0 = time.perf_counter()
        Jr, Jer = baseline(ss, mu[idx])
        loop = (time.perf_counter() - t0) / n_loop
        err = max(np.max(np.abs(J[idx] - Jr) / np.abs(Jr)),
                  np.max(np.abs(Je[idx] - Jer) / np.abs(Jer)))
        speed = loop / (fast / n_values)
        fallback_ok = ss.traces.method == "schur" if "defective" in name or "Jordan" in name \
            else True  # a defective A must take the Schur fallback
        ok = speed >= 300 and err <= 1e-10 and fallback_ok
        ok_all &= ok
        print(f"{name:<26}{ss.traces.method:<8}{fast:>13.3f}{fast / n_values:>14.2e}"
              f"{loop:>15.2e}{speed:>10.0f}{err:>13.1e}  {'ok' if ok else 'MISSED'}")
    print("goals (>= 300x per value, <= 1e-10, Schur fallback on defective A):",
          "met" if ok_all else "MISSED")
    return 0 if ok_all else 1


if __name__ == "__main__":
    sys.exit(main())
