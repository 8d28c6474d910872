"""Benchmark of the refined coupled Lyapunov solve (docs/theory.md §10.2, issue 24).

Run ``python benchmarks/bench_coupled_refine.py``.  In one run, per plant: the plain
``2 n^2`` Kronecker LU solve (the baseline: the former ``markov_legit_covariances``,
its steps inlined)
against ``markov_legit_covariances`` (the refined solve with its proven bound),
best-of timings, and both errors against the 60-digit reference
(tests/hp_reference.py).  Plants: the paper example (well-conditioned: the
refinement is skipped) and the clustered plants n3-s1, n4-s1 of
tests/design/test_coupled_certificates_ill_conditioned.py.  Goal: the
well-conditioned solve at most 3x the baseline; the ill-conditioned within 1e-8.
Prints Markdown; exits 1 when a goal is missed.  benchmarks/coupled_refine.md records a run.
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "benchmarks"), str(ROOT / "tests"), str(ROOT / "tests" / "design")]

from bench_design import best_of  # noqa: E402
from test_coupled_certificates_ill_conditioned import MU, USER, state, truth_J  # noqa: E402

from eavesguard.models.base.errors import InaccurateSolutionWarning  # noqa: E402
from eavesguard.models.expectations.coupled import (  # noqa: E402
    coupled_operator_radius,
    markov_legit_covariances,
)
from eavesguard.models.expectations.steady import steady_state  # noqa: E402
from eavesguard.models.system.spec import load_spec  # noqa: E402


def plain_kronecker(ss) -> float:
    """The baseline: the former ``markov_legit_covariances`` (LU of the Kronecker form).

    The same steps as before issue 24: the operator's radius, ``R`` summed in double, the
    ``2 n^2`` LU solve, its residual in double and the finiteness check.
    """
    A, n, loss, pi = ss.plant.A, ss.plant.n, USER.losses, USER.stationary
    P = USER.transition_matrix
    c = loss + (1.0 - loss) * MU
    if not coupled_operator_radius(A, c, P) < 1.0:
        raise AssertionError("unbounded")
    R = pi[:, None, None] * (c[:, None, None] * ss.plant.Q + (1.0 - c)[:, None, None] * ss.P_bar)
    M = np.eye(2 * n * n) - np.kron(np.diag(c) @ P.T, np.kron(A, A))
    X = np.linalg.solve(M, R.reshape(-1)).reshape(2, n, n)
    X = 0.5 * (X + np.swapaxes(X, 1, 2))
    mixed = np.einsum("rs,rij->sij", P, X)
    res = np.linalg.norm(X - c[:, None, None] * (A @ mixed @ A.T) - R) / np.linalg.norm(X)
    if not (res <= 1e-9 and np.all(np.isfinite(X))):
        raise AssertionError("residual")
    return float(np.trace(X.sum(axis=0)))


def main() -> int:
    rows, ok = [], True
    plants = [("paper", steady_state(load_spec().plant))]
    plants += [(f"n{n}-s{s}", state(n, s, cond)) for n, s, cond in [(3, 1, 1e8), (4, 1, 1e10)]]
    for name, ss in plants:
        truth = truth_J(ss, USER, MU)
        t_base, base = best_of(lambda ss=ss: plain_kronecker(ss), 200)
        with warnings.catch_warnings():
            warnings.simplefilter("error", InaccurateSolutionWarning)
            t_new, new = best_of(lambda ss=ss: markov_legit_covariances(ss, USER, MU).trace, 200)
        e_base, e_new = abs(base / truth - 1), abs(new / truth - 1)
        ratio = t_new / t_base
        ok &= (ratio <= 3.0) if name == "paper" else (e_new <= 1e-8)
        rows.append(f"| {name} | {t_base * 1e3:.3f} ms | {e_base:.2g} | {t_new * 1e3:.3f} ms "
                    f"| {e_new:.2g} | {ratio:.2f}x |")
    print("| plant | Kronecker LU (baseline) | its error | refined | its error | time ratio |")
    print("|---|---|---|---|---|---|")
    print("\n".join(rows))
    print(f"\nGoals (paper <= 3x the baseline; ill-conditioned within 1e-8): "
          f"{'met' if ok else 'MISSED'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
