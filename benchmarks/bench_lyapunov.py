"""Benchmark: trace L(sqrt(a) A, U) for many a, fast evaluation vs a scipy loop.

Baseline (same run): one ``scipy.linalg.solve_discrete_lyapunov`` per value of
``a``.  Candidate: :class:`models.lyapunov.ScaledLyapunovTraces` (one
decomposition, then O(n^2) per value; Schur fallback for defective ``A``).

    python benchmarks/bench_lyapunov.py [--quick]
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np
import scipy.linalg

from models.lyapunov import ScaledLyapunovTraces


def best_of(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    # scipy warns (rightly) that I - T (x) T is ill-conditioned for the Jordan block near a_max.
    warnings.simplefilter("ignore", scipy.linalg.LinAlgWarning)
    rng = np.random.default_rng(0)
    n_values = 10_000 if args.quick else 100_000
    n_loop = 200 if args.quick else 2_000
    print(f"{'case':<22}{'n':>4}{'values':>9}{'scipy loop s/value':>20}{'fast s/value':>14}"
          f"{'speed-up':>10}{'max rel err':>13}")
    cases = [("paper plant", np.array([[0.5, 0.1], [0.4, 0.6]]))]
    for n in (10, 50):
        A = rng.standard_normal((n, n))
        cases.append((f"random n={n}", 0.9 * A / np.max(np.abs(np.linalg.eigvals(A)))))
    cases.append(("Jordan block n=6", 0.9 * np.eye(6) + np.diag(np.ones(5), 1)))
    for name, A in cases:
        n = A.shape[0]
        G = rng.standard_normal((n, n))
        U = G @ G.T + np.eye(n)
        ev = ScaledLyapunovTraces(A)
        a = np.linspace(0.0, 0.99 * min(ev.a_max, 1.0 / 0.81), n_values)
        count = n_values if ev.method == "eigen" else max(n_values // 100, 100)
        fast = best_of(lambda: ev.traces(a[:count], U), 3) / count  # noqa: B023
        idx = np.linspace(0, n_values - 1, n_loop).astype(int)
        loop = best_of(lambda: [np.trace(scipy.linalg.solve_discrete_lyapunov(  # noqa: B023
            np.sqrt(x) * A, U)) for x in a[idx]], 1) / n_loop  # noqa: B023
        ref = np.array([np.trace(scipy.linalg.solve_discrete_lyapunov(np.sqrt(x) * A, U))
                        for x in a[idx[:50]]])
        err = np.max(np.abs(ev.traces(a[idx[:50]], U) - ref) / np.abs(ref))
        print(f"{name + ' (' + ev.method + ')':<22}{n:>4}{count:>9}{loop:>20.3e}{fast:>14.3e}"
              f"{loop / fast:>10.0f}{err:>13.1e}")


if __name__ == "__main__":
    main()
