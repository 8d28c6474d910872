"""``eavesguard simulate``: Monte Carlo of the whole loop against the analytic J and J_e."""

from __future__ import annotations

import argparse
import contextlib
import sys
import time

HELP = ("Monte Carlo of the closed loop (simulated estimators, not the covariance recursions) "
        "against the analytic J and J_e")

#: How the indicator key was made, in the text output.
_KEY_TEXT = {"given": "from --key", "spec": "from encoding.key",
             "derived from seed": "derived from the seed", "random": "drawn at random"}
#: Runs at least this long (path-steps) show a progress bar.
PROGRESS_MIN_WORK = 2_000_000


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
    p.add_argument("--detector", choices=("known", "shiryaev"),
                   help="alarm known at the attack time, or the Shiryaev detector "
                   "(default: simulation.detector)")
    p.add_argument("--burn-in", type=int, dest="burn_in",
                   help="steps left out of the steady-state averages "
                   "(default: simulation.burn_in)")
    p.add_argument("--key", metavar="HEX|random",
                   help="indicator key, hex; 'random' draws a fresh key and prints it so the "
                   "run can be repeated (default: encoding.key, else a key derived from the "
                   "seed, so the same seed gives the same numbers)")
    p.add_argument("--form", choices=("auto", "direct", "innovation"), default="auto",
                   help="plant side: 'direct' averages |x - x_hat|^2; 'innovation' averages "
                   "tr P_bar + |x_s - x_hat|^2, equal in expectation with less variance "
                   "(docs/theory.md §2, fact 6); 'auto' (default): innovation where it applies "
                   "(steady "
                   "filter, stationary start)")
    p.add_argument("--processes", type=int,
                   help="worker processes on this machine (default: every CPU for runs of "
                   "at least 2e7 path-steps, else 1); the numbers do not depend on it")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="N",
                       help="run the chunks on a local Dask cluster of N worker processes "
                       "(same numbers as in-process)")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="run the chunks on the Dask scheduler at ADDRESS (tcp://host:port; "
                       "its workers need eavesguard installed)")
    p.add_argument("--timeout", type=float, default=10.0,
                   help="seconds to wait for the Dask scheduler (default 10)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.add_argument("--json", action="store_true", help="print one JSON object")


class _ProgressBar:
    """A one-line textual bar on stderr, redrawn with ``\\r`` at most 5 times a second."""

    def __init__(self, stream, width: int = 30) -> None:
        self.stream, self.width = stream, width
        self.start = self.last = time.monotonic()

    def __call__(self, done: int, total: int) -> None:
        now = time.monotonic()
        if done < total and now - self.last < 0.2:
            return
        self.last = now
        frac = done / total
        fill = int(round(self.width * frac))
        eta = (now - self.start) * (1 - frac) / frac if frac > 0 else 0.0
        self.stream.write(f"\rsimulate [{'#' * fill}{'.' * (self.width - fill)}] "
                          f"{100 * frac:5.1f}%  eta {eta:5.1f} s")
        if done >= total:
            self.stream.write("\n")
        self.stream.flush()


def _check_flags(args: argparse.Namespace, fail) -> None:
    for flag, val, low in (("--paths", args.paths, 1), ("--steps", args.steps, 1),
                           ("--seed", args.seed, 0), ("--attack-time", args.attack_time, 0),
                           ("--burn-in", args.burn_in, 0), ("--processes", args.processes, 1),
                           ("--workers", args.workers, 1)):
        if val is not None and val < low:
            raise fail(f"{flag} must be an integer >= {low}; got {val}")
    if args.mu is not None and not 0.0 <= args.mu < 1.0:
        raise fail(f"--mu must be in [0, 1); got {args.mu}")
    if (args.workers is not None or args.scheduler is not None) and args.processes is not None:
        raise fail("--processes runs on this machine, --workers/--scheduler on Dask: give one")


def _h_from_spec(spec, sim_detector: str):
    """``h`` for the Shiryaev detector: the spec's, or designed from ``detector.pfa``."""
    det = spec.detector
    if sim_detector != "shiryaev" or det is None or det.h is not None or det.pfa is None:
        return None
    from eavesguard.design.threshold import threshold_design

    ch = spec.channel.nominal()
    return threshold_design(det, gamma=ch.gamma, gamma_bar=ch.gamma_bar).h


def _z(mc: float, se: float | None, ref: float | None) -> float | None:
    """``(mc - ref) / se``, the deviation in standard errors (``None`` if undefined)."""
    return None if se is None or ref is None or se == 0 else (mc - ref) / se


def _mapper(args: argparse.Namespace):
    """A Dask mapper for ``--workers`` / ``--scheduler``, else no mapper (``None``)."""
    if args.workers is None and args.scheduler is None:
        return contextlib.nullcontext(None)
    from eavesguard.design.distributed import dask_mapper

    return dask_mapper(workers=args.workers, scheduler=args.scheduler, timeout=args.timeout)


def run(args: argparse.Namespace) -> int:
    """Run ``simulate``."""
    from eavesguard.models.expectations import eaves_error_trace, legit_error_trace, steady_state
    from eavesguard.models.montecarlo import simulate_spec
    from eavesguard.models.specfile import load_spec
    from eavesguard.models.trajectory import expected_covariance_trajectory

    from .cli import fail
    from .output import format_table, print_json

    _check_flags(args, fail)
    spec = load_spec(args.spec)
    spec.channel.require_iid("eavesguard simulate")
    sim = spec.simulation
    steps = sim.steps if args.steps is None else args.steps
    burn_in = sim.burn_in if args.burn_in is None else args.burn_in
    if burn_in >= steps:
        b_src = "--burn-in" if args.burn_in is not None else "simulation.burn_in (from the spec)"
        s_src = "--steps" if args.steps is not None else "simulation.steps (from the spec)"
        fix = "lower --burn-in" if args.burn_in is not None else "pass a smaller --burn-in"
        raise fail(f"{b_src} = {burn_in} must be shorter than the run ({s_src} = {steps}); "
                   f"{fix} or raise --steps")
    paths = sim.paths if args.paths is None else args.paths
    detector = sim.detector if args.detector is None else args.detector
    show = not args.no_progress and paths * steps >= PROGRESS_MIN_WORK and (
        not args.json or sys.stderr.isatty())
    designed_h = _h_from_spec(spec, detector)
    n = spec.plant.A.shape[0]
    # the analytic trajectory below (known alarm): four (steps, n, n) float64 arrays
    reserve = 4 * 8 * n * n * steps if detector == "known" else 0
    with _mapper(args) as mapper:
        result = simulate_spec(spec, mu=args.mu, paths=paths, steps=steps, seed=args.seed,
                               attack_time=args.attack_time, detector=detector,
                               burn_in=burn_in, key=args.key, h=designed_h, form=args.form,
                               processes=args.processes, mapper=mapper,
                               memory_reserve=reserve,
                               progress=_ProgressBar(sys.stderr) if show else None)
    ss = steady_state(spec.plant, spec.encoding.noise)
    J = float(legit_error_trace(ss, result.gamma_bar, result.mu))
    Je = float(eaves_error_trace(ss, result.gamma_e, result.mu))
    # The expected value of this run's averages over k >= burn_in (known alarm only).
    J_run = Je_run = None
    if result.detector == "known":
        tr = expected_covariance_trajectory(
            ss, gamma=result.gamma, gamma_bar=result.gamma_bar, gamma_e=result.gamma_e,
            mu=result.mu, steps=steps, attack_time=result.attack_time,
            Sigma0=spec.plant.Sigma0, sensor=result.sensor)
        J_run = float(tr.trace_legit[burn_in:].mean())
        Je_run = float(tr.trace_eaves[burn_in:].mean())

    def inside(ci, value):
        return None if ci is None or value is None else bool(ci[0] <= value <= ci[1])

    # With the Shiryaev alarm the run's expectation has no closed form: no verdict.
    ref_l = None if result.detector != "known" else J_run
    ref_e = None if result.detector != "known" else Je_run
    if args.json:
        out = result.to_dict(series=False)
        out.update(J=J, J_e=Je, J_run_expected=J_run, J_e_run_expected=Je_run,
                   J_z=_z(result.J_mc, result.J_mc_se, ref_l),
                   J_e_z=_z(result.J_e_mc, result.J_e_mc_se, ref_e),
                   J_inside_ci=inside(result.J_mc_ci, ref_l),
                   J_e_inside_ci=inside(result.J_e_mc_ci, ref_e),
                   trace_P_open_loop=ss.trace_P_open_loop, source=spec.source,
                   h_source=None if result.h is None else (
                       "detector.h" if designed_h is None else "designed from detector.pfa"))
        print_json(out)
        return 0

    def ci_text(ci):
        return "-" if ci is None else f"[{ci[0]:.6g}, {ci[1]:.6g}]"

    def yes_no(flag):
        return "-" if flag is None else ("yes" if flag else "NO")

    print(f"eavesguard simulate: {spec.source}")
    print(f"{result.paths} paths x {result.steps} steps, seed {result.seed}, burn-in "
          f"{result.burn_in}, attack at k = {result.attack_time}, detector {result.detector}, "
          f"mu = {result.mu:g}, {result.noise} noise, {result.form} form, indicator key "
          f"{_KEY_TEXT[result.key_source]} (fingerprint {result.key_fingerprint})")
    print(f"method: {result.to_dict(series=False)['method']}")
    ref_name = "this run's expectation"
    def z_text(mc, se, ref):
        z = _z(mc, se, ref)
        return "-" if z is None else f"{z:+.2f}"

    rows = [("J (user)", result.J_mc, ci_text(result.J_mc_ci), J, "-" if J_run is None else J_run,
             yes_no(inside(result.J_mc_ci, ref_l)), z_text(result.J_mc, result.J_mc_se, ref_l)),
            ("J_e (naive eavesdropper)", result.J_e_mc, ci_text(result.J_e_mc_ci), Je,
             "-" if Je_run is None else Je_run, yes_no(inside(result.J_e_mc_ci, ref_e)),
             z_text(result.J_e_mc, result.J_e_mc_se, ref_e))]
    print(format_table(rows, header=("quantity", "Monte Carlo", "95% CI", "analytic (steady)",
                                     "analytic (this run)", f"inside CI ({ref_name})",
                                     "(MC - analytic) / se")))
    print("a 95 % interval misses the true value in 1 run out of 20; |z| > 4 would point to a "
          "real disagreement")
    if result.ci_note:
        print(f"note: {result.ci_note}")
    if result.nominal_note:
        print(f"note: {result.nominal_note}")
    if result.attack_time > result.burn_in or result.detector != "known":
        print("note: the averages include steps before the attack or before the alarm, so they "
              "need not equal the steady-state J and J_e under attack")
    if result.detection is not None:
        d = result.detection
        how = "" if designed_h is None else ", designed from detector.pfa"
        print(f"\ndetection (Shiryaev, h = {result.h:.3g}{how}, kappa = {result.kappa:.3g}): "
              f"{d.detected} detected, {d.false_alarms} false alarms "
              f"({100 * d.false_alarm_rate:.2f} %), {d.never} never")
        if d.delay_mean is not None:
            print(f"delay after the attack: mean {d.delay_mean:.1f}, median "
                  f"{d.delay_median:.0f}, 10-90 % [{d.delay_p10:.0f}, {d.delay_p90:.0f}] steps")
    print(f"tr P_OP = {ss.trace_P_open_loop:.6g} (open loop)")
    if result.key_source == "random":
        print(f"note: the indicator key was drawn at random: {result.key_hex}; repeat this run "
              f"with --seed {result.seed} --key {result.key_hex}")
    return 0
