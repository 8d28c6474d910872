"""``eavesguard design --transient``: the joint ``(mu, h)`` design (docs/theory.md §9)."""

from __future__ import annotations

import argparse

from eavesguard.reports.api.tables import transient_rows

__all__ = ["run_transient", "transient_rows"]


def _text(d, source: str) -> None:
    from eavesguard.reports.cli.output import format_table

    t = d.transient
    print(f"eavesguard design --transient: {source}")
    print(f"joint design of (mu, h) for the {t.window} steps from the attack at k = "
          f"{t.attack_time} (exact metrics, {d.grid}-cell log-odds grid; {d.evaluations} "
          "thresholds evaluated)")
    print(format_table(transient_rows(t, d.separate),
                       header=("quantity", "joint", "separate", "meaning")))
    print(f"\nseparate design: mu from the steady design, h from the false-alarm target; gain "
          f"of the joint design: {d.gain:.6g}")
    print(f"binding: {d.binding}; steady feasible mu [{d.feasible_mu[0]:.6g}, "
          f"{d.feasible_mu[1]:.6g}]; user window budget {d.budget:.6g}")
    print(f"false alarms at h = {d.h:.6g}: sampled {d.pfa_sampled:.4g} ({d.paths} paths, seed "
          f"{d.seed}), upper bound {d.pfa_upper:.4g} at confidence {d.confidence:g} <= target "
          f"{d.pfa_target:g}; exact {t.false_alarm_probability:.4g}; largest admissible h "
          f"{d.h_max:.6g}")
    for note in d.notes:
        print(f"note: {note}")
    print("against the naive eavesdropper of the paper (one that knows the scheme can ignore "
          "the packets, so it never does worse than open loop)")


def run_transient(spec, args: argparse.Namespace) -> int:
    """Run ``design --transient`` on a loaded spec (``--legit-budget``, ``--eaves-margin``)."""
    from eavesguard.reports.api.transient import design_transient
    from eavesguard.reports.cli.output import print_json
    from eavesguard.reports.cli.usage import fail

    if args.no_threshold:
        raise fail("--transient designs h jointly with mu; it cannot be combined with "
                   "--no-threshold")
    for flag in ("objective", "aggregate"):
        if getattr(args, flag) is not None:
            raise fail(f"--transient maximises the window average of E tr P^e - E tr P; "
                       f"--{flag} does not apply")
    from eavesguard.reports.progress import wants_progress

    result = design_transient(spec, legit_budget=args.legit_budget,
                              eaves_margin=args.eaves_margin, progress=wants_progress(args))
    if args.json:
        print_json(result.to_dict())
        return 0
    _text(result.design, spec.source)
    return 0
