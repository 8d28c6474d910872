"""Benchmark of the robust (channel-interval) design against the true worst case (issue 14).

Run ``python benchmarks/bench_robust.py`` (or ``--quick``).  Measures, in one run,
for three robust cases (the example spec, where ``J_e(gamma_e)`` is monotone and one
certificate piece suffices; a 4-state plant on the issue's box where the worst
``gamma_e`` is interior and the certificate is subdivided; a random 2-state plant):

1. ``design_mu`` as it is now (true worst case, subdivided certificate);
2. the previous implementation, rebuilt here from the LMI classes it used: the
   outer bisection on the certified bound of one ``Y`` shared by both ends of the
   ``gamma_e`` interval (one DPP re-solve per step, 33 LMI values for the
   verification), the feasible lower end from the joint ``(Y, mu)`` SDP, the same
   certificates at the end;
3. a dense brute force with scipy: 501 values of ``mu`` x (11 of ``gamma_bar`` +
   101 of ``gamma_e``), two ``scipy.linalg.solve_discrete_lyapunov`` calls per point.

Goals (exit 1 when missed): the new design no slower than 2x the previous one on
the common (one-piece) case, and at least 5x faster than the brute force in every
case.  Results are printed as Markdown; benchmarks/robust.md records a run.
"""

from __future__ import annotations

import argparse
import platform
import sys
from pathlib import Path

import numpy as np
import scipy.linalg

from eavesguard.design import design_mu
from eavesguard.design.lmi.problems import (
    EavesLowerLMI,
    LegitUpperLMI,
    RobustConfidentialityLMI,
    cached_lmi,
)
from eavesguard.design.mu.curves import PlantCurves
from eavesguard.design.mu.outer import bisect_supergradient, objective_and_slope, verification_grid
from eavesguard.design.settings import MU_TOL
from eavesguard.models.expectations.analysis import budget_mu
from eavesguard.models.expectations.steady import steady_state
from eavesguard.models.system.channels import ChannelSpec
from eavesguard.models.system.plant import PlantSpec
from eavesguard.models.system.spec import DesignSpec, load_spec

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_design import best_of  # noqa: E402  (the same best-of timer)

ROOT = Path(__file__).resolve().parents[1]


def random_plant(seed: int, n: int) -> PlantSpec:
    """The test suite's random stable plant (tests/conftest.py), rebuilt here."""
    rng = np.random.default_rng(seed)
    rho = rng.uniform(0.2, 0.95)
    A = rng.standard_normal((n, n))
    A *= rho / max(np.max(np.abs(np.linalg.eigvals(A))), 1e-12)
    C = rng.standard_normal((n, n))
    G = rng.standard_normal((n, n))
    H = rng.standard_normal((n, n))
    return PlantSpec(A=A, C=C, Q=G @ G.T / n + 0.05 * np.eye(n), R=H @ H.T / n + 0.05 * np.eye(n),
                     name=f"random{n}x{n}")


def previous_design(plant: PlantSpec, gb: tuple, ge: tuple, design: DesignSpec) -> float:
    """The previous robust design (module docstring, 2.); returns its mu."""
    ss = steady_state(plant)
    tr = ss.trace_P_open_loop
    curves = PlantCurves(ss)
    y = cached_lmi(EavesLowerLMI, ss, vertices=2)
    conf = cached_lmi(RobustConfidentialityLMI, ss, vertices=2)
    cache: dict[float, tuple[float, float]] = {}

    def eaves(mu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        out = []
        for m in np.atleast_1d(mu):
            if float(m) not in cache:
                b = y.solve(ge, float(m))
                cache[float(m)] = (b.J_e_lower, b.slope)
            out.append(cache[float(m)])
        v = np.array(out)
        return v[:, 0], v[:, 1]

    def slope(mu: np.ndarray) -> np.ndarray:
        J, dJ = curves.J(gb[1], mu)
        Je, dJe = eaves(mu)
        return objective_and_slope(design.objective, J, dJ, Je, dJe)[1]

    def value(mu: np.ndarray) -> np.ndarray:
        J, dJ = curves.J(gb[1], mu)
        Je, dJe = eaves(mu)
        return objective_and_slope(design.objective, J, dJ, Je, dJe)[0]

    lo, _ = conf.solve(ge, (1 + design.eaves_margin) * tr)
    lo = min(max(lo, 0.0), 1.0)
    hi = float(budget_mu(ss, np.array([gb[1]]), np.array([design.legit_budget * tr]))[0])
    if lo > hi:
        return float("nan")
    mu, _, _ = bisect_supergradient(slope, np.array([lo]), np.array([hi]), tol=MU_TOL)
    verification_grid(value, lo, hi, float(mu[0]), points=33)
    cached_lmi(LegitUpperLMI, ss, vertices=2).solve(tuple(g + (1 - g) * float(mu[0]) for g in gb))
    y.solve(ge, float(mu[0]))
    return float(mu[0])


def brute_force(plant: PlantSpec, gb: tuple, ge: tuple, design: DesignSpec, *, mus: int = 501,
                gbs: int = 11, ges: int = 101) -> tuple[float, float]:
    """Dense brute force with scipy (module docstring, 3.): ``(mu, worst-case objective)``."""
    ss = steady_state(plant)
    A, Q, P, Pn = ss.plant.A, ss.plant.Q, ss.P_bar, ss.P_noise
    tr = ss.trace_P_open_loop
    best = (float("nan"), -np.inf)
    for mu in np.linspace(0.0, 1.0 - 1e-9, mus):
        J = -np.inf
        for g in np.linspace(gb[0], gb[1], gbs):
            a = g + (1 - g) * mu
            J = max(J, np.trace(scipy.linalg.solve_discrete_lyapunov(np.sqrt(a) * A,
                                                                     a * Q + (1 - a) * P)))
        Je = np.inf
        for g in np.linspace(ge[0], ge[1], ges):
            U = g * Q + (1 - g) * ((1 - mu) * P + mu * Pn)
            Je = min(Je, np.trace(scipy.linalg.solve_discrete_lyapunov(np.sqrt(g) * A, U)))
        if J <= design.legit_budget * tr and Je >= (1 + design.eaves_margin) * tr:
            f = Je - J if design.objective == "difference" else (Je - J) / J
            if f > best[1]:
                best = (float(mu), float(f))
    return best


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats, smaller brute force")
    args = parser.parse_args()
    rep = 2 if args.quick else 7
    spec = load_spec(ROOT / "examples" / "robust.toml")
    cases = [
        ("examples/robust.toml (monotone J_e)", spec.plant, (0.4, 0.6), (0.2, 0.6), spec.design),
        ("4-state, issue's box, interior worst gamma_e", random_plant(14, 4), (0.4062, 0.5844),
         (0.3681, 0.8556), DesignSpec(legit_budget=0.9)),
        ("random 2-state", random_plant(101, 2), (0.3, 0.5), (0.2, 0.7),
         DesignSpec(legit_budget=0.97)),
    ]
    print(f"# bench_robust ({'quick' if args.quick else 'full'}); "
          f"{platform.processor() or 'cpu'}, python {platform.python_version()}, "
          f"numpy {np.__version__}\n")
    print("| case | new [ms] | pieces (solves) | previous [ms] | new / previous | brute force [s] "
          "| brute / new | new mu | previous mu | brute mu | worst-case objective: new, brute |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    ok = True
    for k, (name, plant, gb, ge, des) in enumerate(cases):
        ch = ChannelSpec(0.1, list(gb), list(ge))
        design_mu(plant, ch, des)  # warm-up: compile the LMIs of this plant
        previous_design(plant, gb, ge, des)
        t_new, d = best_of(lambda p=plant, c=ch, e=des: design_mu(p, c, e), rep)
        t_old, mu_old = best_of(lambda p=plant, a=gb, b=ge, e=des: previous_design(p, a, b, e),
                                rep)
        kw = {"mus": 201, "ges": 51} if args.quick else {}
        t_bf, (mu_bf, f_bf) = best_of(lambda p=plant, a=gb, b=ge, e=des, k=kw: brute_force(
            p, a, b, e, **k), 1)
        pieces = d.certificate.pieces
        ratio_old, ratio_bf = t_new / t_old, t_bf / t_new
        common = k == 0
        ok &= ratio_bf >= 5 and (ratio_old <= 2 or not common)
        print(f"| {name} | {t_new * 1e3:.1f} | {len(pieces.pieces)} ({pieces.solves}) | "
              f"{t_old * 1e3:.1f} | {ratio_old:.2f}{' (goal <= 2)' if common else ''} | "
              f"{t_bf:.2f} | {ratio_bf:.0f}x | {d.mu:.6f} | {mu_old:.6f} | {mu_bf:.6f} | "
              f"{d.objective:.6g}, {f_bf:.6g} |")
    print("\nnew: `design_mu` (true worst case; certificate subdivided to 1e-6). previous: the "
          "shared-Y search rebuilt from the same LMI classes (NaN mu: it declared the case "
          "infeasible). brute force: its best grid point, up to half its mu spacing (1e-3) "
          "from the optimum, so its objective may sit slightly below the design's.")
    print("\ngoals:", "met" if ok else "MISSED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
