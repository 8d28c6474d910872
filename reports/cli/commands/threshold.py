"""``eavesguard threshold``: design or evaluate the Shiryaev detector threshold ``h``."""

from __future__ import annotations

import argparse

from eavesguard.models.base.choices import ThresholdMethod, values
from eavesguard.reports.progress import add_progress_argument

HELP = ("detector threshold h from a false-alarm target (sampled Clopper-Pearson or exact grid), "
        "with the detection-delay distribution; gilbert-elliott channels: the hidden-Markov "
        "detector, and the i.i.d. detector's false alarms under the bursts")


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``threshold``."""
    p.add_argument("spec", nargs="?", help="TOML spec with a [detector] section "
                   "(default: built-in paper example)")
    p.add_argument("--pfa", type=float, help="false-alarm target P(tau < attack_time) "
                   "(default: detector.pfa)")
    p.add_argument("--confidence", type=float,
                   help="confidence of the one-sided Clopper-Pearson bound (sampled; with --h "
                        "it only sets the reported bound; default: detector.confidence)")
    p.add_argument("--h", type=float, help="evaluate this threshold instead of designing one")
    p.add_argument("--paths", type=int, help="pre-change paths (sampled; default: detector.paths)")
    p.add_argument("--seed", type=int, help="root seed (sampled; default: detector.seed)")
    p.add_argument("--method", choices=values(ThresholdMethod),
                   help="sampled paths or exact grid propagation (default: detector.method)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--attack-loss", metavar="LO:HI:N",
                   help="also the exact delay when the attack's true loss rate is g != "
                        "gamma_bar: N rates from LO to HI, or one rate, each in (gamma, 1); "
                        "with the critical rate below which the drift points away from an "
                        "alarm")
    add_progress_argument(p)


def _warn(message: str) -> None:
    """One ``eavesguard: warning: ...`` line (the CLI's warning format), every time."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("always")
        warnings.warn(message, UserWarning, stacklevel=3)


def _ignored_flags(args: argparse.Namespace, method: str) -> None:
    """Warn about flags given on the command line that the chosen method does not use."""
    if method != ThresholdMethod.EXACT:
        return
    for flag, value, why in (("--paths", args.paths, "samples no paths"),
                             ("--seed", args.seed, "uses no random numbers"),
                             ("--confidence", args.confidence,
                              "has no sampling error and no confidence bound")):
        if value is not None:
            _warn(f"{flag} {value} has no effect with the exact method (the grid method "
                  f"{why}); drop {flag} or use --method sampled")


#: The flags of the arguments, for the messages of the API (the one validator).
FLAGS = {"pfa": "--pfa", "h": "--h", "confidence": "--confidence", "paths": "--paths",
         "seed": "--seed"}


def run(args: argparse.Namespace) -> int:
    """Run ``threshold``: the API checks every value, naming the flags (:data:`FLAGS`)."""
    from eavesguard.models.system.spec import load_spec
    from eavesguard.reports.api.commands import threshold_named
    from eavesguard.reports.api.tables import threshold_tables
    from eavesguard.reports.cli.output import format_table, print_json
    from eavesguard.reports.progress import wants_progress

    spec = load_spec(args.spec)
    det = spec.detector
    method = args.method or (det.method if det is not None else None)
    result = threshold_named(spec, FLAGS, pfa=args.pfa, h=args.h, confidence=args.confidence,
                             paths=args.paths, seed=args.seed, method=args.method,
                             progress=wants_progress(args) and method == ThresholdMethod.SAMPLED,
                             attack_loss=args.attack_loss)
    _ignored_flags(args, result.threshold.method)
    if args.json:
        print_json(result.to_dict())
        return 0
    design, notes = result.threshold, result.notes
    d = design.delay
    print(f"eavesguard threshold: {spec.source}")
    for n in notes:
        print(f"note: {n}")
    (_, header, rows), = threshold_tables(result)
    print(format_table(rows, header=header))
    if d.never is None:
        what = ("every path false-alarms" if design.method == ThresholdMethod.SAMPLED
                else "the false-alarm probability is 1 (to 1e-12)")
        print("note: the delay statistics are conditional on no false alarm and undefined "
              f"here ({what}); lower h to get detections")
    if result.attack_loss is not None:
        _attack_loss_table(result.attack_loss)
    return 0


def _attack_loss_table(sweep) -> None:
    """Delay against the attack's true loss rate (docs/theory.md §12.1)."""
    from eavesguard.reports.cli.output import format_table

    def num(x, fmt=".4g"):
        return "-" if x is None else format(x, fmt)

    print(f"delay against the attack's true loss rate g (detector designed for gamma_bar; "
          f"exact grid of {sweep.grid} cells, given no false alarm, by k = {sweep.horizon - 1})")
    rows = [(f"{g:.4g}", "toward" if g > sweep.critical_loss else "away", num(d.mean),
             num(d.median), num(d.p90), num(d.never, ".3g"))
            for g, d in zip(sweep.losses, sweep.delay, strict=True)]
    print(format_table(rows, header=("g", "drift", "delay mean", "median", "p90",
                                     "never detected")))
    print(f"critical rate g* = {sweep.critical_loss:.4g}: below it the log-odds drifts away "
          "from an alarm, which then comes only from excursions (delays explode); false "
          f"alarms {sweep.false_alarm_probability:.4g} (exact, the same for every g)")
