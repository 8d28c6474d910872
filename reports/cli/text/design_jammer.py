"""Text of ``eavesguard design --against-jammer`` (docs/theory.md §12.5)."""

from __future__ import annotations

import argparse
from typing import Any


def _row(c: Any) -> tuple:
    def num(x, fmt=".6g"):
        return "-" if x is None else format(x, fmt)

    thr = "-" if c.threshold is None else f"{c.threshold_name} = {c.threshold:.4g}"
    worst = "infeasible" if c.mu is None else f"{c.worst_objective:.6g}"
    leak = "-" if c.mu is None else f"{max(c.leakage):.5g}"
    cost = "-" if c.mu is None else f"{max(c.false_alarm_cost):.4g}"
    return (c.label, thr, num(c.mu), worst, num(c.worst_loss, ".4g"), leak, cost)


def run_against_jammer(spec: Any, args: argparse.Namespace) -> int:
    """Run ``design --against-jammer`` and print its result (or its JSON)."""
    from eavesguard.reports.api.jam import design_against_jammer
    from eavesguard.reports.cli.output import format_table, print_json

    result = design_against_jammer(spec, attack_loss=args.attack_loss,
                                   detector=args.jam_detector or "all",
                                   legit_budget=args.legit_budget)
    if args.json:
        print_json(result.to_dict())
        return 0
    d = result.design
    print(f"eavesguard design --against-jammer: {spec.source}")
    print(f"jammer's rates g: {', '.join(f'{g:.4g}' for g in d.losses)}; eavesdropper's loss "
          f"gamma_e(g): {', '.join(f'{e:.4g}' for e in d.gamma_e)}; window of {d.window} "
          f"steps; user budget {d.budget:.6g} (window mean of E tr P at every g)")
    rows = [_row(c) for c in (*d.candidates, d.always_on)]
    print(format_table(rows, header=("detector", "threshold", "mu", "worst objective",
                                     "worst g", "largest leakage", "cost before attack")))
    b = d.best
    print(f"design: {b.label}, {b.threshold_name} = {b.threshold:.6g}, mu = {b.mu:.6g}: "
          f"worst-case window objective (E tr P^e - E tr P) {b.worst_objective:.6g} at g = "
          f"{b.worst_loss:.4g}")
    print(f"always-on encoding (the covert-jammer limit): {d.always_on.worst_objective:.6g}, "
          f"gain of the design over it {d.gain_over_always_on:.4g}; its cost before the "
          "attack is the user's extra error summed over the pre-attack steps")
    for note in d.notes:
        print(f"note: {note}")
    print(f"against the {d.eavesdropper}; {d.evaluations} exact grid passes")
    return 0
