"""``eavesguard transient``: exact expected errors through the attack (docs/theory.md §9)."""

from __future__ import annotations

import argparse
from pathlib import Path

HELP = ("exact expected errors through the attack and the alarm: window metrics at the "
        "spec's (or the given) mu and h")

from eavesguard.reports.api.tables import MEANINGS  # noqa: E402,F401 - used by the text


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``transient``."""
    p.add_argument("spec", nargs="?", help="TOML spec file (default: built-in paper example)")
    p.add_argument("--mu", type=float, help="noise probability (default: encoding.mu)")
    p.add_argument("--h", type=float,
                   help="detector threshold (default: detector.h, else designed from "
                        "detector.pfa)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", help="folder for the figure transient.png and data.json (written "
                   "atomically; an earlier transient folder there is replaced)")


def _text(r, source: str, dt: float | None = None) -> None:
    from eavesguard.reports.cli.output import format_table

    print(f"eavesguard transient: {source}")
    secs = "" if dt is None else f" ({r.window * dt:.6g} s at dt = {dt:g} s)"
    print(f"mu = {r.mu:.6g}, h = {r.h:.6g}; attack at k = {r.attack_time}, window of "
          f"{r.window} steps{secs}, horizon {r.steps}; tr P_OP = "
          + ("undefined (unstable plant)" if r.trace_P_open_loop is None
             else f"{r.trace_P_open_loop:.6g}"))
    from eavesguard.reports.api.tables import transient_tables

    (_, header, rows), = transient_tables(r)
    print(format_table(rows, header=header))
    for note in r.notes:
        print(f"note: {note}")
    print(f"exact on a {r.grid}-cell log-odds grid (grid error: largest change with "
          f"{r.grid // 2} and {r.grid // 4} cells); time line of the Monte Carlo engine; "
          "against the naive eavesdropper of the paper")


def run(args: argparse.Namespace) -> int:
    """Run ``transient``."""
    from eavesguard.models.system.spec import load_spec
    from eavesguard.reports.api.transient import transient
    from eavesguard.reports.cli.output import print_json
    from eavesguard.reports.cli.usage import fail

    if args.mu is not None and not 0.0 <= args.mu < 1.0:
        raise fail(f"--mu must be in [0, 1); got {args.mu}")
    if args.h is not None and not 0.0 < args.h < 1.0:
        raise fail(f"--h must be in (0, 1); got {args.h}")
    spec = load_spec(args.spec)
    result = transient(spec, mu=args.mu, h=args.h, out=args.out)  # out: checked first
    r = result.expectation
    if args.json:
        print_json(result.to_dict())
        return 0
    _text(r, spec.source, spec.dt)
    if args.out:
        print(f"figure: {Path(args.out) / 'transient.png'}")
    return 0
