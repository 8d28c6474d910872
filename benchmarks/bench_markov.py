"""Benchmark of the Gilbert-Elliott layer (docs/theory.md §10): coupled Lyapunov vs Monte
Carlo, and the Markov-channel design vs a 10^4-point grid search.

Run ``python benchmarks/bench_markov.py`` (or ``--quick``).  Measures, in one run:

1. the coupled-Lyapunov evaluation of ``J`` and ``J_e`` (one ``2 n^2`` linear
   system each, :mod:`models.expectations.coupled`) against the Monte Carlo of
   the whole loop (:func:`models.montecarlo.engine.simulate` with Gilbert-Elliott
   chains) sized to reach a relative standard error of 1e-3 on both: a pilot
   run sets the paths, the run at that size is timed and its error reported;
   goal 1000x;
2. the design of ``mu`` on ``examples/bursty.toml`` (``design_mu``: exact
   coupled-Lyapunov values in the outer search, both LMI certificates at the
   optimum) against a plain grid search over 10^4 values of ``mu`` with one
   coupled-Lyapunov solve for ``J`` and one for ``J_e`` per value; the error in
   ``mu`` of both against a fine reference; goal 5x at equal accuracy.

Prints Markdown; exits 1 when a goal is missed.  benchmarks/markov.md records a run.
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from pathlib import Path

import cvxpy  # noqa: F401  (imported before timing: "cold" pays the compilation only)
import numpy as np

from eavesguard.design import design_mu
from eavesguard.models.expectations.coupled import (
    markov_eaves_covariances,
    markov_eaves_error_trace,
    markov_legit_covariances,
    markov_legit_error_trace,
)
from eavesguard.models.expectations.steady import steady_state
from eavesguard.models.montecarlo.engine import simulate
from eavesguard.models.system.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from bench_design import best_of  # noqa: E402  (the same best-of timer)

TARGET_RSE = 1e-3


def _mc(ss, chains, mu, paths, steps, burn_in):
    means = [c.mean_loss for c in chains]
    return simulate(ss, gamma=means[0], gamma_bar=means[1], gamma_e=means[2], mu=mu,
                    paths=paths, steps=steps, seed=7, burn_in=burn_in, markov=chains,
                    processes=1)


def lyapunov_vs_montecarlo(spec, quick: bool) -> tuple[list[str], bool]:
    ss = steady_state(spec.plant, spec.encoding.noise)
    ch = spec.channel
    chains = (*ch.user_chains(), ch.eaves_chain())
    mu = spec.encoding.mu
    t_exact, (J, Je) = best_of(lambda: (markov_legit_covariances(ss, chains[1], mu).trace,
                                        markov_eaves_covariances(ss, chains[2], mu).trace), 50)
    steps, burn_in = 1000, 200
    pilot = _mc(ss, chains, mu, 1024, steps, burn_in)
    rse = max(pilot.J_mc_se / pilot.J_mc, pilot.J_e_mc_se / pilot.J_e_mc)
    paths = int(np.ceil(1024 * (rse / TARGET_RSE) ** 2 / 1024) * 1024)
    if quick:
        paths = min(paths, 2048)
    t0 = time.perf_counter()
    r = _mc(ss, chains, mu, paths, steps, burn_in)
    t_mc = time.perf_counter() - t0
    rse_run = max(r.J_mc_se / r.J_mc, r.J_e_mc_se / r.J_e_mc)
    ratio = t_mc / t_exact
    ok = ratio >= 1000 and (quick or rse_run <= TARGET_RSE * 1.05)
    lines = [
        "## 1. Coupled Lyapunov vs Monte Carlo (examples/bursty.toml, mu = "
        f"{mu:g})", "",
        "| method | J | J_e | relative s.e. | time |", "|---|---|---|---|---|",
        f"| coupled Lyapunov (2 solves of size 2n^2) | {J:.7g} | {Je:.7g} | exact | "
        f"{t_exact * 1e3:.3f} ms |",
        f"| Monte Carlo, {paths} paths x {steps} steps (burn-in {burn_in}) | {r.J_mc:.7g} | "
        f"{r.J_e_mc:.7g} | {rse_run:.2e} | {t_mc:.2f} s |", "",
        f"Monte Carlo - exact: J {(r.J_mc - J) / r.J_mc_se:+.2f} s.e., J_e "
        f"{(r.J_e_mc - Je) / r.J_e_mc_se:+.2f} s.e.  Speed-up: **{ratio:.0f}x** "
        f"(goal >= 1000x at relative s.e. <= {TARGET_RSE:g}): "
        f"{'met' if ok else 'MISSED'}.", ""]
    return lines, ok


def grid_search(ss, user, eaves, design, points: int) -> float:
    """Plain grid search: one coupled-Lyapunov solve for J and one for J_e per mu."""
    tr = ss.trace_P_open_loop
    best_mu, best_f = np.nan, -np.inf
    for mu in np.linspace(0.0, 1.0 - 1e-9, points):
        J = markov_legit_covariances(ss, user, mu).trace
        Je = markov_eaves_covariances(ss, eaves, mu).trace
        if J <= design.legit_budget * tr and Je >= (1 + design.eaves_margin) * tr:
            f = Je - J if design.objective == "difference" else (Je - J) / J
            if f > best_f:
                best_mu, best_f = mu, f
    return best_mu


def reference_mu(ss, user, eaves, design) -> float:
    """A fine reference: 2 x 10^6 points of the batched exact traces."""
    mus = np.linspace(0.0, 1.0 - 1e-9, 2_000_001)
    J = markov_legit_error_trace(ss, user, mus)
    Je = markov_eaves_error_trace(ss, eaves, mus)
    tr = ss.trace_P_open_loop
    f = np.where((J <= design.legit_budget * tr) & (Je >= (1 + design.eaves_margin) * tr),
                 Je - J if design.objective == "difference" else (Je - J) / J, -np.inf)
    return float(mus[int(np.argmax(f))])


def design_vs_grid(spec, quick: bool) -> tuple[list[str], bool]:
    ss = steady_state(spec.plant, spec.encoding.noise)
    user, eaves = spec.channel.user_chains()[1], spec.channel.eaves_chain()
    points = 2000 if quick else 10_000
    t_cold0 = time.perf_counter()
    d = design_mu(spec.plants, spec.channel, spec.design, noise=spec.encoding.noise)
    t_cold = time.perf_counter() - t_cold0
    t_warm, d = best_of(lambda: design_mu(spec.plants, spec.channel, spec.design,
                                          noise=spec.encoding.noise), 3)
    t_grid, mu_grid = best_of(lambda: grid_search(ss, user, eaves, spec.design, points), 1)
    ref = reference_mu(ss, user, eaves, spec.design)
    ratio_w, ratio_c = t_grid / t_warm, t_grid / t_cold
    ok = min(ratio_w, ratio_c) >= 5 and abs(d.mu - ref) <= abs(mu_grid - ref) + 1e-6
    lines = [
        "## 2. Markov-channel design vs grid search (examples/bursty.toml)", "",
        "| method | mu | error vs reference | time | speed-up |", "|---|---|---|---|---|",
        f"| design_mu (exact outer search + both LMI certificates), warm | {d.mu:.9f} | "
        f"{abs(d.mu - ref):.1e} | {t_warm:.3f} s | {ratio_w:.1f}x |",
        f"| design_mu, cold (first call: builds and compiles the LMIs) | | | {t_cold:.3f} s | "
        f"{ratio_c:.1f}x |",
        f"| grid search, {points} values of mu, 2 solves each | {mu_grid:.9f} | "
        f"{abs(mu_grid - ref):.1e} | {t_grid:.2f} s | 1x |", "",
        f"Reference: {ref:.9f} (argmax over 2 x 10^6 points).  Goal >= 5x at equal or better "
        f"accuracy: {'met' if ok else 'MISSED'}.", ""]
    return lines, ok


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a short run (goals not all checked)")
    args = parser.parse_args()
    spec = load_spec(ROOT / "examples" / "bursty.toml")
    print(f"# Gilbert-Elliott benchmark ({platform.node()}, {platform.processor() or 'cpu'}, "
          f"{time.strftime('%Y-%m-%d')})\n")
    ok_all = True
    for part in (lyapunov_vs_montecarlo, design_vs_grid):
        lines, ok = part(spec, args.quick)
        print("\n".join(lines))
        ok_all &= ok
    return 0 if ok_all else 1


if __name__ == "__main__":
    sys.exit(main())
