"""``eavesguard design``: design ``mu`` (and the detector threshold ``h``) for a spec."""

from __future__ import annotations

import argparse

from eavesguard.models.base.choices import (
    Against,
    Aggregate,
    ChannelModel,
    Objective,
    Outer,
    values,
)
from eavesguard.reports.cli.text.guarantees import print_guarantees
from eavesguard.reports.progress import add_progress_argument

HELP = "design mu (and h when [detector] has a pfa target) for a spec (default: paper example)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``design``."""
    p.add_argument("spec", nargs="?", help="TOML spec file (default: built-in paper example)")
    p.add_argument("--objective", choices=values(Objective),
                   help="override design.objective")
    p.add_argument("--legit-budget", type=float, help="override design.legit_budget")
    p.add_argument("--eaves-margin", type=float, help="override design.eaves_margin")
    p.add_argument("--aggregate", choices=values(Aggregate), help="override design.aggregate")
    p.add_argument("--outer", choices=values(Outer), default=Outer.ANALYTIC.value,
                   help="outer search in mu: analytic traces (default) or LMI re-solves "
                        "(point channels)")
    p.add_argument("--no-threshold", action="store_true",
                   help="design mu only, even if [detector] has a pfa target")
    p.add_argument("--transient", action="store_true",
                   help="design (mu, h) jointly for the window through the attack "
                        "(needs detector.pfa)")
    p.add_argument("--against-jammer", action="store_true",
                   help="(mu, h, detector) against the worst jammer: the worst window "
                        "objective over the jammer's loss rates")
    p.add_argument("--attack-loss", metavar="LO:HI:N",
                   help="with --against-jammer: the jammer's loss rates (default: the ends "
                        "and midpoint of channel.gamma_bar = [lo, hi])")
    p.add_argument("--jam-detector", metavar="LIST",
                   help="with --against-jammer: shiryaev, mixture, glr, a comma list or all "
                        "(default: all)")
    p.add_argument("--against", choices=values(Against),
                   help="override design.against: the eavesdropper designed against (naive: "
                   "the paper's; mmse: measured; certified: decoys, any eavesdropper)")
    p.add_argument("--eaves-share", type=float,
                   help="override design.eaves_share: against certified, bound on the "
                   "eavesdropper's share of the user's gain, in (0, 1]")
    p.add_argument("--paths", type=int, help="against mmse: Monte Carlo paths "
                   "(default: 2000, about a minute on the paper example)")
    p.add_argument("--steps", type=int, help="against mmse: steps (default: 200)")
    p.add_argument("--no-compare", action="store_true",
                   help="skip the naive / measured MMSE / certified eavesdroppers beside the "
                   "design (saves its short Monte Carlo)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_progress_argument(p)


def _text(d, source: str, guarantees=None) -> None:
    from eavesguard.reports.api.tables import design_tables
    from eavesguard.reports.cli.output import format_table

    print(f"eavesguard design: {source}")
    kind = "robust (channel intervals)" if d.robust else "nominal"
    if len(d.plants) > 1:
        kind += f", {len(d.plants)} plants, aggregate '{d.aggregate}'"
    print(f"design: {kind}; objective '{d.objective_name}'; noise '{d.noise}'")
    print_guarantees(guarantees)  # the guarantee that holds first (docs/theory.md §5.4)
    print()
    for i, (title, header, rows) in enumerate(design_tables(d)):
        if i:
            print(f"\n{title}:")
        print(format_table(rows, header=header))
    if d.threshold is not None:
        t = d.threshold
        print(f"\ndetector threshold h = {t.h:.6g} ({t.method}; false alarms before the attack: "
              f"{t.pfa:.4g}" + (f", upper bound {t.pfa_upper:.4g} at confidence "
                                f"{t.confidence:g}" if t.pfa_upper is not None else "")
              + (f"); detection delay mean {t.delay.mean:.4g}, median {t.delay.median:.4g}"
                 if t.delay.mean is not None else
                 "); detection delay undefined (no path detected without a false alarm)"))
    for note in d.notes:
        print(f"note: {note}")
    print("J_e above: the naive eavesdropper of the paper (one that knows the scheme can "
          "ignore the packets, so it never does worse than open loop)")


def run(args: argparse.Namespace) -> int:
    """Run ``design``."""
    from eavesguard.models.system.spec import load_spec
    from eavesguard.reports.api.commands import design
    from eavesguard.reports.cli.output import print_json
    from eavesguard.reports.cli.usage import fail
    from eavesguard.reports.progress import wants_progress

    spec = load_spec(args.spec)
    if any(not p.stable for p in spec.plants):  # no P_OP: docs/theory.md §13
        return _run_unstable(spec, args, print_json)
    if args.against_jammer:
        from eavesguard.reports.cli.text.design_jammer import run_against_jammer

        return run_against_jammer(spec, args)
    against = args.against or spec.design.against
    if args.transient:
        if against != "naive":
            raise fail(f"--transient designs (mu, h) against the naive eavesdropper of the "
                       f"paper (its window metrics); against = "
                       f"'{against}' does not apply: drop --against, or set design.against = "
                       "'naive'")
        spec.channel.require_iid("eavesguard design --transient")
        from eavesguard.reports.cli.text.design_transient import run_transient

        return run_transient(spec, args)
    result = design(spec, objective=args.objective, legit_budget=args.legit_budget,
                    eaves_margin=args.eaves_margin, aggregate=args.aggregate, outer=args.outer,
                    threshold=not args.no_threshold, against=args.against,
                    eaves_share=args.eaves_share, paths=args.paths, steps=args.steps,
                    progress=wants_progress(args), compare=not args.no_compare)
    if against != "naive":  # a scheme-aware eavesdropper (docs/theory.md §5.4)
        from eavesguard.reports.cli.text.design_against import render_against

        render_against(result, json=args.json)
        return 0
    if args.json:
        print_json(result.to_dict())
        return 0
    _TEXT[spec.channel.model](result.design, spec.source, result.guarantees)
    return 0


def _run_unstable(spec, args, print_json) -> int:
    """``design`` of an unstable plant: ``mu`` or ``K`` under legit_max, judged at the horizon."""
    from eavesguard.reports.api.commands import design_unstable_spec
    from eavesguard.reports.cli.output import format_table

    if args.transient:
        from eavesguard.models.base.errors import SpecError
        from eavesguard.reports.api.transient import UNSTABLE_JOINT
        raise SpecError(UNSTABLE_JOINT)
    result = design_unstable_spec(spec, against=args.against, objective=args.objective,
                                  legit_budget=args.legit_budget,
                                  eaves_margin=args.eaves_margin)
    if args.json:
        print_json(result.to_dict())
        return 0
    d = result.design
    print(f"eavesguard design: {spec.source} (unstable plant, judged at T = {d.horizon})")
    (_, header, rows), = result.tables()
    print(format_table(rows, header=header))
    for note in d.notes:
        print(f"note: {note}")
    return 0


def _text_markov(d, source: str, guarantees=None) -> None:
    """Text output of a Gilbert-Elliott design (docs/theory.md §10.4)."""
    from eavesguard.reports.api.tables import markov_design_tables
    from eavesguard.reports.cli.output import format_table

    print(f"eavesguard design: {source} (gilbert-elliott channels, coupled-Lyapunov LMIs)")
    print(f"mu = {d.mu:.6g}  ({d.objective} = {d.value:.6g}; binding: {d.binding}; feasible "
          f"[{d.feasible[0]:.6g}, {d.feasible[1]:.6g}]; {d.evaluations} evaluations)")
    print_guarantees(guarantees)  # the guarantee that holds first (docs/theory.md §5.4)
    print()
    (_, header, rows), = markov_design_tables(d)
    print(format_table(rows, header=header))
    if d.threshold is not None:
        t = d.threshold
        print(f"\nhidden-Markov detector threshold h = {t.h:.6g} (false alarms {t.pfa:.4g}, "
              f"upper bound {t.pfa_upper:.4g} at confidence {t.confidence:g})")
    for note in d.notes:
        print(f"note: {note}")
    print("J_e above: the naive eavesdropper of the paper (one that knows the scheme never "
          "does worse than open loop)")


#: The text rendering of a design, per channel model.
_TEXT = {ChannelModel.IID: _text, ChannelModel.GILBERT_ELLIOTT: _text_markov}
