"""``eavesguard reproduce``: the paper's printed numbers and figures, paper vs computed."""

from __future__ import annotations

import argparse

HELP = "reproduce the paper: every printed number (paper vs computed) and its data figures"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``reproduce``."""
    p.add_argument("--out", required=True, metavar="DIR",
                   help="output folder: DIR/report.html, report.md, data.json, figures/")
    p.add_argument("--paths", type=int, default=2000,
                   help="sampled paths of the detection rows (default 2000)")
    p.add_argument("--seed", type=int, default=779, help="root seed (default 779)")
    p.add_argument("--json", action="store_true", help="print the table as JSON")


def run(args: argparse.Namespace) -> int:
    """Run ``reproduce``."""
    from eavesguard.models.validation import as_positive_int

    from .html import fmt
    from .output import format_table, print_json
    from .reproduce import ReproduceOptions, write_reproduction

    options = ReproduceOptions(paths=as_positive_int(args.paths, "--paths", minimum=10),
                               seed=as_positive_int(args.seed, "--seed", minimum=0))
    write_reproduction(args.out, options)
    import json
    from pathlib import Path

    table = json.loads((Path(args.out) / "data.json").read_text())["reproduction"]
    if args.json:
        print_json(table | {"out": args.out})
        return 0
    rows = table["rows"]
    print(format_table([(r["quantity"], fmt(r["paper"]), fmt(r["computed"]),
                         fmt(r["relative_difference"], 3), fmt(r["agrees"])) for r in rows],
                       header=("quantity", "paper", "computed", "rel. diff.", "agrees")))
    print(f"wrote {args.out}/report.html (open it in a browser), report.md, data.json, figures/")
    return 0
