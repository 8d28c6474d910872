"""Benchmark: exact delay against the jammer's loss rate vs Monte Carlo, and the minimax design.

Run ``python benchmarks/bench_jammer.py`` (``--quick``: fewer Monte Carlo pilot paths).

1. The built-in example's Shiryaev detector (``gamma = 0.2``, designed for
   ``gamma_bar = 0.5``, ``h = 0.788``, attack at 700, horizon 8,000) against
   ``g = 0.3 .. 0.5`` (5 rates): the exact sweep
   (:func:`eavesguard.design.threshold.attack_loss.shiryaev_loss_sweep`, 8192 cells, with
   its half-grid error estimate) against a Monte Carlo of the toolkit's recursion (the
   vectorised numpy loop of ``ShiryaevRecursion``, about 4e7 path-steps/s on this kind of
   machine).  *Equal precision*: the Monte Carlo's standard error of each mean delay equal
   to the exact method's error estimate; the paths it needs, ``(sd / error)^2``, come from
   a pilot run, and its time is the pilot's time per path times those paths.  A second,
   looser comparison asks the Monte Carlo for 1 % of each mean delay.
2. The same for the robust GLR over ``[0.3, 0.5]`` (256 x 256 product grid).
3. ``design --against-jammer`` on a small spec (Shiryaev, mixture, GLR, three rates).

Goals (exit status 1 when missed): the exact sweep at least 10x faster than the Monte Carlo
at equal precision (1 and 2), and the exact delays inside 4.5 standard errors of the pilot.
Results are recorded in ``benchmarks/jammer.md``.
"""

from __future__ import annotations

import argparse
import math
import platform
import sys
import time

import numpy as np

from eavesguard.design.threshold.attack_loss import shiryaev_loss_sweep
from eavesguard.design.threshold.robust import robust_loss_sweep
from eavesguard.models.detection.robust import GridGLR, alarm_times
from eavesguard.models.detection.shiryaev import (
    DetectorParameters,
    ShiryaevRecursion,
    channel_outcomes,
    log_odds_threshold,
)

SPEEDUP_GOAL = 10.0
LOSSES = np.linspace(0.3, 0.5, 5)
ATTACK, HORIZON = 700, 8000


def _shiryaev_mc(g: float, paths: int, seed: int) -> np.ndarray:
    """Delays of the recursion on ``paths`` paths with loss ``g`` after the attack (-1: none,
    or a false alarm)."""
    rng = np.random.default_rng(seed)
    rec = ShiryaevRecursion(gamma=0.2, gamma_bar=0.5, kappa=5e-6, paths=paths)
    c = log_odds_threshold(0.788)
    tau = np.full(paths, -1)
    alive = np.ones(paths, dtype=bool)
    chunk = 500
    for start in range(1, HORIZON, chunk):
        steps = min(chunk, HORIZON - start)
        lam = channel_outcomes(rng, gamma=0.2, gamma_bar=g, paths=paths, steps=steps,
                               change_time=ATTACK, first_time=start)
        for j in range(steps):
            rec.step(lam[:, j])
            hit = alive & (rec.log_odds <= c)
            tau[hit] = start + j
            alive &= ~hit
        if not alive.any():
            break
    return tau


def _compare(name: str, exact_time: float, sweep, simulate, pilot: int) -> bool:
    print(f"\n{name}: exact sweep over g = {', '.join(f'{g:.3g}' for g in LOSSES)} in "
          f"{exact_time:.2f} s (grid {sweep.grid}, error estimate from half the cells)")
    print(f"{'g':>5} {'exact mean':>11} {'error est.':>10} {'MC mean':>9} {'MC s.e.':>8} "
          f"{'z':>6} {'MC s/path':>10} {'paths eq.':>11} {'MC s eq.':>10} {'MC s 1%':>9}")
    mc_equal = mc_loose = 0.0
    agree = True
    for i, g in enumerate(LOSSES):
        t0 = time.perf_counter()
        tau = simulate(float(g), pilot, 100 + i)
        per_path = (time.perf_counter() - t0) / pilot
        d = tau[tau >= ATTACK] - ATTACK
        sd, mean = float(d.std(ddof=1)), float(d.mean())
        se = sd / math.sqrt(d.size)
        exact, err = float(sweep.mean_delay[i]), float(sweep.mean_delay_error[i])
        z = (mean - exact) / se
        agree &= abs(z) < 4.5
        need = (sd / max(err, 1e-12)) ** 2                    # se = error estimate
        loose = (sd / (0.01 * exact)) ** 2                     # se = 1 % of the mean
        mc_equal += need * per_path
        mc_loose += loose * per_path
        print(f"{g:5.3f} {exact:11.3f} {err:10.2g} {mean:9.2f} {se:8.2f} {z:6.2f} "
              f"{per_path:10.2e} {need:11.3g} {need * per_path:10.3g} {loose * per_path:9.3g}")
    print(f"Monte Carlo at equal precision: {mc_equal:.3g} s ({mc_equal / exact_time:.3g}x the "
          f"exact sweep); at 1 % of each mean: {mc_loose:.3g} s "
          f"({mc_loose / exact_time:.3g}x); exact inside 4.5 s.e. of the pilot: {agree}")
    return agree and mc_equal / exact_time >= SPEEDUP_GOAL


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="1,000 pilot paths per g")
    args = parser.parse_args()
    pilot = 1000 if args.quick else 4000
    print(f"eavesguard bench_jammer: python {platform.python_version()}, numpy "
          f"{np.__version__}, {platform.machine()}; pilot {pilot} paths per g")
    params = DetectorParameters(0.2, 0.5, 5e-6)
    t0 = time.perf_counter()
    sweep = shiryaev_loss_sweep(params, 0.788, LOSSES, attack_time=ATTACK, horizon=HORIZON)
    ok = _compare("shiryaev (gamma_bar = 0.5, h = 0.788)", time.perf_counter() - t0, sweep,
                  _shiryaev_mc, pilot)
    glr = GridGLR(0.2, (0.3, 0.5), b=8.9867)
    t0 = time.perf_counter()
    gsweep = robust_loss_sweep(glr, LOSSES, attack_time=ATTACK, horizon=2500)

    def glr_mc(g: float, paths: int, seed: int) -> np.ndarray:
        return alarm_times(glr, gamma=0.2, attack_loss=g, attack_time=ATTACK, steps=2499,
                           paths=paths, rng=np.random.default_rng(seed))

    ok &= _compare("glr on [0.3, 0.5] (b = 8.9867)", time.perf_counter() - t0, gsweep, glr_mc,
                   pilot)
    from eavesguard.models.system.spec import Spec
    from eavesguard.reports.api.jam import design_against_jammer

    doc = {"plant": {"A": [[0.5, 0.1], [0.4, 0.6]], "C": 1.0, "Q": 0.01, "R": 0.01},
           "channel": {"gamma": 0.2, "gamma_bar": [0.3, 0.5], "gamma_e": 0.3,
                       "gamma_e_passive": 0.6},
           "design": {"window": 60, "legit_budget": 0.95},
           "detector": {"kappa": 1e-3, "attack_time": 150, "horizon": 500, "pfa": 0.05,
                        "paths": 4000}}
    t0 = time.perf_counter()
    r = design_against_jammer(Spec.from_dict(doc))
    print(f"\ndesign --against-jammer (small spec, three detectors, three rates): "
          f"{time.perf_counter() - t0:.1f} s, {r.design.evaluations} grid passes; "
          f"timings {', '.join(f'{k} {v:.1f}' for k, v in r.design.timings.items())}")
    print(r)
    print("goals met" if ok else "GOAL MISSED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
