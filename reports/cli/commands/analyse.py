"""``eavesguard analyse``: steady-state expectations of a spec (Lemmas 2-3, Theorem 1)."""

from __future__ import annotations

import argparse

HELP = "steady-state J, J_e, mu_open_loop and traces for a spec (default: the paper example)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``analyse``."""
    p.add_argument("spec", nargs="?", help="TOML spec file (default: built-in paper example)")
    p.add_argument("--mu", type=float, help="noise probability to analyse (default: encoding.mu)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def run(args: argparse.Namespace) -> int:
    """Run ``analyse``."""
    from eavesguard.models.base.validation import as_probability
    from eavesguard.models.system.spec import load_spec
    from eavesguard.reports.api.commands import analyse
    from eavesguard.reports.api.tables import analysis_tables
    from eavesguard.reports.cli.output import format_table, print_json

    spec = load_spec(args.spec)
    mu = None if args.mu is None else as_probability(args.mu, "--mu", low_open=False)
    result = analyse(spec, mu=mu)
    if args.json:
        print_json(result.to_dict())
        return 0
    print(f"eavesguard analyse: {spec.source}")
    for r in result.plants:
        if r.nominal_note:
            print(f"note: {r.nominal_note}")
        if not getattr(r, "stable", True):  # an UnstableAnalysis (docs/theory.md §13)
            (_, header, rows), = analysis_tables(r)
            print(format_table(rows, header=header))
            print(f"verdict at mu = {r.mu:g}: {r.verdict}\n")
            continue
        main, *more = analysis_tables(r)
        print(format_table(main[2], header=main[1]))
        for _, header, rows in more:
            print("\nerror variance per state (the traces above are their sums):")
            print(format_table(rows, header=header))
        print()
        verdict = ("confidential" if r.J_e > r.trace_P_open_loop else "NOT confidential")
        print(f"verdict at mu = {r.mu:g}: {verdict} against the naive eavesdropper of the paper "
              "(one that knows the scheme can ignore the packets, so it never does worse than "
              "open loop)\n")
    return 0

