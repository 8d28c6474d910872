"""``eavesguard simulate``: Monte Carlo of the whole loop against the analytic J and J_e."""

from __future__ import annotations

import argparse

from eavesguard.models.base.choices import DetectorKind, Form, KeySource, values
from eavesguard.models.base.run import LOOPS
from eavesguard.reports.cli.usage import add_dask_arguments
from eavesguard.reports.progress import add_progress_argument

HELP = ("Monte Carlo of the closed loop (simulated estimators, not the covariance recursions) "
        "against the analytic J and J_e")

#: How the indicator key was made, in the text output.
_KEY_TEXT = {KeySource.GIVEN: "from --key", KeySource.SPEC: "from encoding.key",
             KeySource.DERIVED: "derived from the seed", KeySource.RANDOM: "drawn at random"}


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``simulate``."""
    p.add_argument("spec", nargs="?", help="TOML spec file (default: built-in paper example)")
    p.add_argument("--paths", type=int, help="independent paths (default: simulation.paths)")
    p.add_argument("--steps", type=int, help="steps per path (default: simulation.steps)")
    p.add_argument("--seed", type=int,
                   help="root seed of the simulation noise (default: simulation.seed)")
    p.add_argument("--mu", type=float, help="noise probability (default: encoding.mu)")
    p.add_argument("--attack-time", type=int, dest="attack_time",
                   help="first attacked step (default: simulation.attack_time)")
    p.add_argument("--detector", choices=values(DetectorKind),
                   help="alarm known at the attack time, or the Shiryaev detector "
                   "(default: simulation.detector)")
    p.add_argument("--burn-in", type=int, dest="burn_in",
                   help="steps left out of the steady-state averages "
                   "(default: simulation.burn_in)")
    p.add_argument("--key", metavar="HEX|random",
                   help="indicator key, hex; 'random' draws a fresh key and prints it so the "
                   "run can be repeated (default: encoding.key, else a key derived from the "
                   "seed, so the same seed gives the same numbers)")
    p.add_argument("--form", choices=values(Form), default=Form.AUTO.value,
                   help="plant side: 'direct' averages |x - x_hat|^2; 'innovation' averages "
                   "tr P_bar + |x_s - x_hat|^2, equal in expectation with less variance "
                   "(the sensor's error is orthogonal to its estimates); 'auto' (default): "
                   "innovation where it applies (steady filter, stationary start, tr P_OP and "
                   "tr P_n within 1e-15..1e15 for its float32 state), else direct")
    p.add_argument("--processes", type=int,
                   help="processes on this machine (default: 1, with a thread per idle CPU "
                   "on the compiled loop; the numpy loop takes the idle CPUs as processes "
                   "for runs of at least 2e7 path-steps); the numbers do not depend on it")
    p.add_argument("--loop", choices=LOOPS, default=None,
                   help="step loop: 'numpy' (the reference), 'compiled' (numba kernels, the "
                   "same numbers, a weight W included) or 'auto' (default: compiled for runs "
                   "of at least 2e7 path-steps)")
    add_dask_arguments(p)
    add_progress_argument(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _check_flags(args: argparse.Namespace, fail) -> None:
    from eavesguard.models.base.validation import as_positive_int

    for flag, val, low in (("--paths", args.paths, 1), ("--steps", args.steps, 1),
                           ("--seed", args.seed, 0), ("--attack-time", args.attack_time, 0),
                           ("--burn-in", args.burn_in, 0), ("--processes", args.processes, 1),
                           ("--workers", args.workers, 1)):
        if val is not None:
            as_positive_int(val, flag, minimum=low)  # one line, also for 400-digit integers
    if args.mu is not None and not 0.0 <= args.mu < 1.0:
        raise fail(f"--mu must be in [0, 1); got {args.mu}")
    if (args.workers is not None or args.scheduler is not None) and args.processes is not None:
        raise fail("--processes runs on this machine, --workers/--scheduler on Dask: give one")


def run(args: argparse.Namespace) -> int:
    """Run ``simulate``."""
    from eavesguard.models.system.spec import load_spec
    from eavesguard.reports.api.commands import simulate
    from eavesguard.reports.api.tables import simulate_tables
    from eavesguard.reports.cli.output import format_table, print_json
    from eavesguard.reports.cli.usage import fail
    from eavesguard.reports.progress import wants_progress

    _check_flags(args, fail)
    spec = load_spec(args.spec)
    sim = spec.simulation
    steps = sim.steps if args.steps is None else args.steps
    burn_in = sim.burn_in if args.burn_in is None else args.burn_in
    if burn_in >= steps:
        b_src = "--burn-in" if args.burn_in is not None else "simulation.burn_in (from the spec)"
        s_src = "--steps" if args.steps is not None else "simulation.steps (from the spec)"
        fix = "lower --burn-in" if args.burn_in is not None else "pass a smaller --burn-in"
        raise fail(f"{b_src} = {burn_in} must be shorter than the run ({s_src} = {steps}); "
                   f"{fix} or raise --steps")
    out = simulate(spec, mu=args.mu, paths=args.paths, steps=args.steps, seed=args.seed,
                   attack_time=args.attack_time, detector=args.detector, burn_in=args.burn_in,
                   key=args.key, form=args.form, processes=args.processes,
                   workers=args.workers, scheduler=args.scheduler, timeout=args.timeout,
                   progress=wants_progress(args), loop=args.loop)
    if args.json:
        print_json(out.to_dict())
        return 0
    if hasattr(out, "eaves"):  # an unstable plant (docs/theory.md §13)
        print(f"eavesguard simulate: {spec.source} (unstable plant: the user's error by its "
              f"recursion, {out.user.paths} paths x {out.user.steps} steps, burn-in "
              f"{out.user.burn_in}; the eavesdroppers from the switch to T = "
              f"{out.eaves.horizon}; seed {out.user.seed})")
        (_, header, rows), = out.tables()
        print(format_table(rows, header=header))
        return 0
    result = out.simulation
    print(f"eavesguard simulate: {spec.source}")
    print(f"{result.paths} paths x {result.steps} steps, seed {result.seed}, burn-in "
          f"{result.burn_in}, attack at k = {result.attack_time}, detector {result.detector}, "
          f"mu = {result.mu:g}, {result.noise} noise, {result.form} form, indicator key "
          f"{_KEY_TEXT[result.key_source]} (fingerprint {result.key_fingerprint})")
    print(f"method: {result.to_dict(series=False)['method']}")
    (_, header, rows), = simulate_tables(out)
    print(format_table(rows, header=header))
    print("a 95 % interval misses the true value in 1 run out of 20; |z| > 4 would point to a "
          "real disagreement")
    if result.ci_note:
        print(f"note: {result.ci_note}")
    if result.nominal_note:
        print(f"note: {result.nominal_note}")
    if result.attack_time > result.burn_in or result.detector != DetectorKind.KNOWN:
        print("note: the averages include steps before the attack or before the alarm, so they "
              "need not equal the steady-state J and J_e under attack")
    if result.detection is not None:
        d = result.detection
        how = ", designed from detector.pfa" if out.h_source.startswith("designed") else ""
        print(f"\ndetection (Shiryaev, h = {result.h:.3g}{how}, kappa = {result.kappa:.3g}): "
              f"{d.detected} detected, {d.false_alarms} false alarms "
              f"({100 * d.false_alarm_rate:.2f} %), {d.never} never")
        if d.delay_mean is not None:
            secs = "" if spec.dt is None else f" (mean {d.delay_mean * spec.dt:.4g} s)"
            print(f"delay after the attack: mean {d.delay_mean:.1f}, median "
                  f"{d.delay_median:.0f}, 10-90 % [{d.delay_p10:.0f}, {d.delay_p90:.0f}] "
                  f"steps{secs}")
    print(f"tr P_OP = {out.trace_P_open_loop:.6g} (open loop)")
    if spec.dt is not None:
        print(f"time: one step is dt = {spec.dt:g} s; {result.steps} steps are "
              f"{result.steps * spec.dt:.6g} s")
    if result.key_source == KeySource.RANDOM:
        print(f"note: the indicator key was drawn at random: {result.key_hex}; repeat this run "
              f"with --seed {result.seed} --key {result.key_hex}")
    return 0
