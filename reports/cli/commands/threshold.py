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


def run(args: argparse.Namespace) -> int:
    """Run ``threshold``."""
    from eavesguard.design.threshold.design import check_work
    from eavesguard.models.base.validation import as_positive_int, as_probability
    from eavesguard.models.system.spec import load_spec
    from eavesguard.reports.api.commands import threshold
    from eavesguard.reports.api.tables import threshold_tables
    from eavesguard.reports.cli.output import format_table, print_json
    from eavesguard.reports.cli.usage import fail
    from eavesguard.reports.progress import wants_progress

    if args.pfa is not None and args.h is not None:
        raise fail("give --pfa (a false-alarm target) or --h (a fixed threshold), not both")
    pfa = None if args.pfa is None else as_probability(args.pfa, "--pfa")
    h = None if args.h is None else as_probability(args.h, "--h")
    paths = None if args.paths is None else as_positive_int(args.paths, "--paths")
    seed = None if args.seed is None else as_positive_int(args.seed, "--seed", minimum=0)
    confidence = (None if args.confidence is None
                  else as_probability(args.confidence, "--confidence"))
    spec = load_spec(args.spec)
    det = spec.detector
    if det is None:
        raise fail(f"spec '{spec.source}' has no [detector] section; add one with kappa, "
                   "attack_time, horizon and pfa (or h)")
    method = ThresholdMethod(args.method or det.method)
    sampled = method == ThresholdMethod.SAMPLED
    _ignored_flags(args, method)
    if sampled and paths is not None:                        # the size limit, naming --paths
        check_work(steps=det.horizon - 1, steps_name="detector.horizon", value=det.horizon,
                   paths=paths, paths_name="--paths")
    if pfa is None and h is None and det.pfa is None and det.h is None:
        raise fail(f"no threshold: give --pfa or --h, or pfa or h in the [detector] section of "
                   f"'{spec.source}'")
    result = threshold(spec, pfa=pfa, h=h, confidence=confidence, paths=paths, seed=seed,
                       method=method, progress=wants_progress(args) and sampled)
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
    return 0
