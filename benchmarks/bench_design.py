"""Benchmark of the design of mu (design/): nominal vs plain grid search, robust, DPP.

Run ``python benchmarks/bench_design.py`` (or ``--quick``).  Measures, in one run:

1. the nominal design ``design_mu`` of the paper example, with the default
   analytic outer search (+ LMI certificates) and with the LMI-driven one
   (``outer="lmi"``: every step DPP LMI re-solves), against a plain grid
   search of ``mu`` over 10^4 points that calls
   ``scipy.linalg.solve_discrete_lyapunov`` for ``J`` and ``J_e`` at each
   point; the error in ``mu`` of the LMI search and of the grid against the
   analytic optimum (bracket 1e-11), and whether each meets the 5x goal;
2. the robust channel-interval design (examples/robust.toml);
3. the cost of a DPP re-solve of the LMIs against rebuilding the problem;
4. the batched grid design over 51 x 51 channels (for studies).

Results are printed as Markdown; benchmarks/design.md records a run.
"""

from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path

import numpy as np
import scipy.linalg

from eavesguard.design import design_mu, design_mu_grid
from eavesguard.design.lmi.problems import EavesLowerLMI, LegitUpperLMI
from eavesguard.models.expectations.steady import steady_state
from eavesguard.models.system.channels import ChannelSpec
from eavesguard.models.system.spec import DesignSpec, load_spec

ROOT = Path(__file__).resolve().parents[1]


def best_of(fn, repeats: int) -> tuple[float, object]:
    """Smallest wall time of ``repeats`` calls, and the result of that call."""
    best, out = np.inf, None
    for _ in range(repeats):
        t = time.perf_counter()
        res = fn()
        dt = time.perf_counter() - t
        if dt < best:
            best, out = dt, res
    return best, out


def grid_search(ss, gamma_bar: float, gamma_e: float, design: DesignSpec, points: int) -> float:
    """Plain grid search: two scipy Lyapunov solves per value of mu."""
    A, Q, P, Pn = ss.plant.A, ss.plant.Q, ss.P_bar, ss.P_noise
    tr = ss.trace_P_open_loop
    best_mu, best_f = np.nan, -np.inf
    for mu in np.linspace(0.0, 1.0 - 1e-9, points):
        a = gamma_bar + (1 - gamma_bar) * mu
        J = np.trace(scipy.linalg.solve_discrete_lyapunov(np.sqrt(a) * A, a * Q + (1 - a) * P))
        U = gamma_e * Q + (1 - gamma_e) * ((1 - mu) * P + mu * Pn)
        Je = np.trace(scipy.linalg.solve_discrete_lyapunov(np.sqrt(gamma_e) * A, U))
        if J <= design.legit_budget * tr and Je >= (1 + design.eaves_margin) * tr:
            f = Je - J if design.objective == "difference" else (Je - J) / J
            if f > best_f:
                best_mu, best_f = mu, f
    return best_mu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats")
    args = parser.parse_args()
    rep = 3 if args.quick else 15
    spec = load_spec(None)
    ss = steady_state(spec.plant)
    rows = []
    print(f"# bench_design ({'quick' if args.quick else 'full'}); {platform.processor() or 'cpu'}, "
          f"python {platform.python_version()}, numpy {np.__version__}\n")

    # 1. nominal design vs grid search, three channels of the paper (gamma_bar = 0.5)
    design_mu(spec.plant, spec.channel, spec.design)  # warm-up: imports cvxpy, first compile
    design_mu(spec.plant, spec.channel, spec.design, outer="lmi")
    for gamma_e, objective in ((0.7, "difference"), (0.3, "difference"), (0.5, "difference"),
                               (0.3, "relative")):
        ch = ChannelSpec(0.2, 0.5, gamma_e)
        des = DesignSpec(legit_budget=0.9, objective=objective)
        t_design, d = best_of(lambda ch=ch, des=des: design_mu(spec.plant, ch, des), rep)
        t_lmi, dl = best_of(lambda ch=ch, des=des: design_mu(spec.plant, ch, des, outer="lmi"),
                            rep)
        t_grid, mu_grid = best_of(lambda g=gamma_e, des=des: grid_search(ss, 0.5, g, des, 10_000),
                                  1 if args.quick else 2)
        mu_ref = d.mu  # bracket 1e-11; agrees with fine brute force to 1e-6 (tests)
        rows.append((f"gamma_e = {gamma_e}, {objective} ({d.binding})", t_design, t_lmi, t_grid,
                     abs(dl.mu - mu_ref), abs(mu_grid - mu_ref), dl.lmi_counts))
    from eavesguard.design.lmi import problems as lmi_mod

    cold = {}
    for outer in ("analytic", "lmi"):
        ts = []
        for _ in range(rep):
            lmi_mod._LOCAL.cache.clear()  # no compiled LMI problem kept
            t = time.perf_counter()
            dc = design_mu(spec.plant, spec.channel, spec.design, outer=outer)
            ts.append(time.perf_counter() - t)
        cold[outer] = (min(ts), dc.lmi_counts)
    print("## Nominal design vs plain grid search (10^4 mu values, 2 scipy solves each)\n")
    print("Paper plant, gamma_bar = 0.5, legit_budget 0.9. `analytic`: the default outer search "
          "(analytic traces) + 2 LMI certificates; `lmi`: `design_mu(..., outer=\"lmi\")`, "
          "every outer step two DPP LMI re-solves. Error in mu against the analytic optimum "
          "(bracket 1e-11).\n")
    print("| case | analytic [ms] | lmi [ms] | grid search [ms] | speed-up analytic | "
          "speed-up lmi | >= 5x (analytic / lmi) | lmi error in mu | grid error in mu | "
          "lmi solves (outer) / compilations |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name, td, tl, tg, err_l, err_g, c in rows:
        print(f"| {name} | {td * 1e3:.2f} | {tl * 1e3:.2f} | {tg * 1e3:.0f} | {tg / td:.0f}x | "
              f"{tg / tl:.0f}x | {'yes' if tg / td >= 5 else 'NO'} / "
              f"{'yes' if tg / tl >= 5 else 'NO'} | {err_l:.1e} | {err_g:.1e} | "
              f"{c['solves']} ({c['outer_solves']}) / {c['compilations']} |")
    tg0 = rows[1][3]  # the paper case (gamma_e = 0.3, difference)
    print(f"\nAbove, design_mu re-solves LMIs compiled for the plant by an earlier call (DPP "
          f"cache). With the cache emptied first (cold: build + compile every LMI), the paper "
          f"case takes {cold['analytic'][0] * 1e3:.1f} ms with `analytic` "
          f"({cold['analytic'][1]['compilations']} compilations, {tg0 / cold['analytic'][0]:.0f}x "
          f"faster than the grid search) and {cold['lmi'][0] * 1e3:.1f} ms with `lmi` "
          f"({cold['lmi'][1]['compilations']} compilations in "
          f"{cold['lmi'][1]['solves']} solves, {tg0 / cold['lmi'][0]:.0f}x), best of {rep}.")
    print("\nBoth design_mu searches are within 1e-6 in mu (tests against brute force); the "
          "grid's error is up to half its spacing, 5e-5, so the comparison favours the grid.\n")

    # 2. robust design
    rspec = load_spec(ROOT / "examples" / "robust.toml")
    design_mu(rspec.plant, rspec.channel, rspec.design)
    t_rob, dr = best_of(lambda: design_mu(rspec.plant, rspec.channel, rspec.design), rep)
    mspec = load_spec(ROOT / "examples" / "multiplant.toml")
    t_multi, dm = best_of(lambda: design_mu(mspec.plants, mspec.channel, mspec.design), rep)
    print("## Robust and multi-plant designs\n")
    print("| case | time [ms] | outer [ms] | certificates + worst case [ms] | notes |")
    print("|---|---|---|---|---|")
    print(f"| robust, gamma_bar in [0.4, 0.6], gamma_e in [0.2, 0.6] | {t_rob * 1e3:.1f} | "
          f"{dr.timings['outer'] * 1e3:.1f} | {dr.timings['certificate'] * 1e3:.1f} | "
          f"J_e gap {dr.worst_case.J_e_gap:.1e} ({len(dr.certificate.pieces.pieces)} "
          f"certificate pieces), {dr.binding} binds; mu_open_loop true "
          f"{dr.worst_case.mu_open_loop:.5f}, certified from "
          f"{dr.worst_case.mu_open_loop_certified:.5f}, gap "
          f"{dr.worst_case.mu_open_loop_gap:.1e} |")
    print(f"| 3 plants, nominal, aggregate min | {t_multi * 1e3:.1f} | "
          f"{dm.timings['outer'] * 1e3:.1f} | {dm.timings['certificate'] * 1e3:.1f} | "
          f"{dm.binding} of '{dm.binding_plant}' binds |\n")

    # 3. DPP re-solve vs rebuilt problem
    print("## DPP re-solve vs rebuilt problem (Clarabel)\n")
    print("| LMI | re-solve [ms] | rebuild + solve [ms] | ratio |")
    print("|---|---|---|---|")
    mus = np.linspace(0.75, 0.85, 20 if not args.quick else 8)
    for label, build, call in (
            ("J upper bound, 1 vertex", lambda: LegitUpperLMI(ss),
             lambda lmi, m: lmi.solve((0.5 + 0.5 * m,))),
            ("J upper bound, 2 vertices", lambda: LegitUpperLMI(ss, vertices=2),
             lambda lmi, m: lmi.solve((0.4 + 0.6 * m, 0.6 + 0.4 * m))),
            ("J_e lower bound, 2 vertices", lambda: EavesLowerLMI(ss, vertices=2),
             lambda lmi, m: lmi.solve((0.2, 0.6), m))):
        lmi = build()
        call(lmi, 0.8)  # first solve compiles
        t0 = time.perf_counter()
        for m in mus:
            call(lmi, m)
        t_re = (time.perf_counter() - t0) / mus.size
        t0 = time.perf_counter()
        for m in mus:
            call(build(), m)
        t_rb = (time.perf_counter() - t0) / mus.size
        print(f"| {label} | {t_re * 1e3:.2f} | {t_rb * 1e3:.2f} | {t_rb / t_re:.1f}x |")

    # 4. batched grid design
    gb = np.linspace(0.3, 0.8, 51)
    ge = np.linspace(0.1, 0.8, 51)
    t_g, g = best_of(lambda: design_mu_grid(spec.plant, gamma_bar=gb, gamma_e=ge,
                                            design=spec.design), rep)
    feas = int(np.sum(g.binding != "infeasible"))
    print(f"\n## Batched grid design\n\n51 x 51 point channels: {t_g * 1e3:.1f} ms in all "
          f"({t_g / gb.size / ge.size * 1e6:.1f} us per cell, {feas} feasible cells, "
          f"{g.iterations} bisection steps).")


if __name__ == "__main__":
    main()
