"""``eavesguard design``: design ``mu`` (and the detector threshold ``h``) for a spec."""

from __future__ import annotations

import argparse

from eavesguard.models.base.choices import (
    Against,
    Aggregate,
    Binding,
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
                        "objective over the jammer's loss rates (docs/theory.md §12.5)")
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


def _threshold_meaning(d) -> str:
    """Meaning of the mu_open_loop row: Theorem 1, or the true robust threshold."""
    many = " (largest over plants)" if len(d.plants) > 1 else ""
    w = d.worst_case
    if w is None:
        return "Theorem 1 threshold" + many
    if len(d.certificate.gamma_e_vertices) < 2:  # gamma_bar interval only: no gap
        return "Theorem 1 threshold (gamma_e is a point)" + many
    return ("true worst-case confidentiality threshold over the gamma_e interval" + many
            + f" (Theorem 1 at the worst gamma_e = {w.gamma_e_threshold:.6g}; the LMI "
            f"certificate proves it from mu = {w.mu_open_loop_certified:.6g})")


def _text(d, source: str, guarantees=None) -> None:
    from eavesguard.reports.cli.output import format_table

    print(f"eavesguard design: {source}")
    kind = "robust (channel intervals)" if d.robust else "nominal"
    if len(d.plants) > 1:
        kind += f", {len(d.plants)} plants, aggregate '{d.aggregate}'"
    print(f"design: {kind}; objective '{d.objective_name}'; noise '{d.noise}'")
    print_guarantees(guarantees)  # the guarantee that holds first (docs/theory.md §5.4)
    print()
    c = d.certificate
    bind = {Binding.BUDGET: "the user budget J <= legit_budget tr P_OP",
            Binding.CONFIDENTIALITY: "confidentiality J_e >= (1 + eaves_margin) tr P_OP",
            Binding.NONE: "none (interior optimum)"}[d.binding]
    if d.binding_plant and len(d.plants) > 1:
        bind += f" of plant '{d.binding_plant}'"
    rows = [
        ("mu", d.mu, "designed probability of sending noise"),
        ("feasible mu", f"[{d.feasible[0]:.6g}, {d.feasible[1]:.6g}]", "meets both constraints"
         + (" at the true worst case over the channel intervals" if d.robust else "")),
        ("binding constraint", d.binding, bind),
        ("mu_open_loop", d.mu_open_loop, _threshold_meaning(d)),
        ("J", d.J, "user: " + ("true worst case" if d.robust else "tr E[P] (Lemma 2)")),
        ("J_e", d.J_e, "eavesdropper: " + ("true worst case" if d.robust
                                            else "tr E[P^e] (Lemma 3)")),
        ("objective", d.objective, d.objective_name),
        ("certificate J_upper", c.J_upper, f"LMI X >= E[P], min eig {min(c.min_eig_X):.2g}"),
        ("certificate J_e_lower", c.J_e_lower, f"LMI Y <= E[P^e], min eig {min(c.min_eig_Y):.2g}"),
        ("certificate valid", c.valid,
         "checked against " + ("the true worst case" if d.robust else "analytic values")
         + (f"; {c.pieces}" if c.pieces is not None else "")),
        ("solver / status", f"{d.solver} / {d.status}", d.method),
    ]
    print(format_table(rows, header=("quantity", "value", "meaning")))
    if d.worst_case is not None:
        w = d.worst_case
        print("\ntrue worst case (J at the top of the gamma_bar interval, checked at "
              f"{w.points} points; J_e minimised over gamma_e by a dense grid and Newton):")
        print(format_table([
            ("J", w.J, f"at gamma_bar = {w.gamma_bar:g}; certified bound - truth = {w.J_gap:.3g}"),
            ("J_e", w.J_e, f"at gamma_e = {w.gamma_e:g}; truth - certified bound = "
                           f"{w.J_e_gap:.3g}"),
            ("mu_open_loop", w.mu_open_loop,
             f"true worst-case threshold (Theorem 1 at gamma_e = {w.gamma_e_threshold:.6g}); "
             f"certified from {w.mu_open_loop_certified:.6g}, certified - truth = "
             f"{w.mu_open_loop_gap:.3g}"),
            ("feasible mu lower end", w.feasible_lo,
             f"true worst case; certified {w.feasible_lo_certified:.6g}, "
             f"certified - truth = {w.feasible_lo_gap:.3g}"),
            ("constraints met", w.budget_met and w.confidentiality_met,
             "budget and confidentiality at the true worst case"),
        ], header=("quantity", "value", "meaning")))
    if len(d.plants) > 1:
        print("\nplants (one shared mu, each its own Kalman filter):")
        print(format_table([(p.name, p.J, p.J_e, p.J / p.trace_P_open_loop,
                             p.J_e / p.trace_P_open_loop, p.mu_open_loop, p.objective)
                            for p in d.plants],
                           header=("plant", "J", "J_e", "J/trP_OP", "J_e/trP_OP",
                                   "mu_open_loop", "objective")))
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


def _text_markov(d, source: str, guarantees=None) -> None:
    """Text output of a Gilbert-Elliott design (docs/theory.md §10.4)."""
    from eavesguard.reports.cli.output import format_table

    print(f"eavesguard design: {source} (gilbert-elliott channels, coupled-Lyapunov LMIs)")
    print(f"mu = {d.mu:.6g}  ({d.objective} = {d.value:.6g}; binding: {d.binding}; feasible "
          f"[{d.feasible[0]:.6g}, {d.feasible[1]:.6g}]; {d.evaluations} evaluations)")
    print_guarantees(guarantees)  # the guarantee that holds first (docs/theory.md §5.4)
    print()
    print(format_table([(p.name, p.J, p.J_upper, p.J_e, p.J_e_lower, p.J / p.trace_P_open_loop,
                         p.J_e / p.trace_P_open_loop, p.mu_open_loop) for p in d.plants],
                       header=("plant", "J", "J certified <=", "J_e", "J_e certified >=",
                               "J/trP_OP", "J_e/trP_OP", "mu_open_loop")))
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
