"""``eavesguard jam``: the jammer chooses how hard to jam (docs/theory.md §12)."""

from __future__ import annotations

import argparse

HELP = ("delay, false alarms and leakage against the loss rate the jammer chooses, for the "
        "Shiryaev detector and the robust mixture and GLR detectors; the jammer's best rate")


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``jam``."""
    p.add_argument("spec", nargs="?", help="TOML spec with a [detector] section "
                   "(default: built-in paper example)")
    p.add_argument("--attack-loss", required=True, metavar="LO:HI:N",
                   help="the user's loss rates under attack the jammer may choose: N evenly "
                        "spaced from LO to HI, or one rate; each in (gamma, 1)")
    p.add_argument("--detector", default="shiryaev",
                   help="shiryaev (designed for channel.gamma_bar), mixture or glr (robust "
                        "over channel.gamma_bar = [lo, hi], else over LO..HI), a comma list, "
                        "or all (default: shiryaev)")
    p.add_argument("--mu", type=float, help="noise probability (default: encoding.mu)")
    p.add_argument("--window", type=int, help="window of the metrics from the attack "
                   "(default: design.window)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _num(x, fmt: str = ".4g") -> str:
    return "-" if x is None else format(x, fmt)


def _text(result) -> None:
    from eavesguard.reports.cli.output import format_table

    print(f"eavesguard jam: {result.source}")
    print(f"mu = {result.mu:.6g}, window of {result.window} steps from the attack; leakage "
          f"and errors against the {result.eavesdropper}")
    for d in result.detectors:
        print(f"{d['label']}: {d['threshold_name']} = {d['threshold']:.6g}, false alarms "
              f"{d['false_alarm_probability']:.4g} (exact), critical loss rate "
              f"{d['critical_loss']:.4g}, jammer's best loss rate {d['best_loss']:.4g}, "
              f"worst mean delay {_num(d['worst_mean_delay'])} steps")
    rows = [(r["detector"], f"{r['loss']:.4g}", f"{r['gamma_e']:.4g}", _num(r["mean_delay"]),
             _num(r["never_detected"], ".3g"), f"{r['false_alarm_probability']:.4g}",
             f"{r['leakage']:.5g}", f"{r['exposed_steps']:.4g}",
             f"{r['user_window_mean']:.5g}", f"{r['eaves_window_mean']:.5g}")
            for r in result.rows]
    print(format_table(rows, header=("detector", "g", "gamma_e(g)", "mean delay", "never",
                                     "P(false alarm)", "leakage", "exposed", "user E tr P",
                                     "eaves E tr P^e")))
    for note in result.notes:
        print(f"note: {note}")
    print(f"critical loss rate g* = {result.critical_loss:.4g} (first detector: below it the "
          f"statistic drifts away from an alarm); jammer's best g = {result.best_loss:.4g} "
          "(largest leakage); delays exact (grid), given no false alarm, over the detected "
          "mass by the horizon")


def run(args: argparse.Namespace) -> int:
    """Run ``jam``."""
    from eavesguard.models.system.spec import load_spec
    from eavesguard.reports.api.jam import jam
    from eavesguard.reports.cli.output import print_json
    from eavesguard.reports.cli.usage import fail

    if args.mu is not None and not 0.0 <= args.mu < 1.0:
        raise fail(f"--mu must be in [0, 1); got {args.mu}")
    if args.window is not None and args.window < 1:
        raise fail(f"--window must be a positive integer; got {args.window}")
    spec = load_spec(args.spec)
    result = jam(spec, attack_loss=args.attack_loss, detector=args.detector, mu=args.mu,
                 window=args.window)
    if args.json:
        print_json(result.to_dict())
        return 0
    _text(result)
    return 0
