"""``eavesguard reproduce``: the paper's printed numbers and figures, paper vs computed."""

from __future__ import annotations

import argparse

from eavesguard.reports.progress import add_progress_argument

HELP = "reproduce the paper: every printed number (paper vs computed) and its data figures"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``reproduce``."""
    p.add_argument("--out", required=True, metavar="DIR",
                   help="output folder: DIR/report.html, report.md, data.json, figures/")
    p.add_argument("--paths", type=int, default=2000,
                   help="sampled paths of the detection rows (default 2000)")
    p.add_argument("--seed", type=int, default=779, help="root seed (default 779)")
    p.add_argument("--json", action="store_true", help="print the table as JSON")
    add_progress_argument(p)


def run(args: argparse.Namespace) -> int:
    """Run ``reproduce``."""
    from eavesguard.design.threshold.design import MAX_PATHS
    from eavesguard.models.base.validation import as_positive_int
    from eavesguard.reports.api.commands import reproduce
    from eavesguard.reports.cli.output import format_table, print_json
    from eavesguard.reports.progress import wants_progress
    from eavesguard.reports.render.document import fmt

    result = reproduce(args.out, paths=as_positive_int(args.paths, "--paths", minimum=10,
                                                       maximum=MAX_PATHS),
                       seed=as_positive_int(args.seed, "--seed", minimum=0),
                       progress=wants_progress(args))
    if args.json:
        print_json(result.to_dict())
        return 0
    print(format_table([(r.quantity, fmt(r.paper), fmt(r.computed),
                         fmt(r.relative_difference, 3), fmt(r.agrees))
                        for r in result.reproduction.rows],
                       header=("quantity", "paper", "computed", "rel. diff.", "agrees")))
    fit = result.reproduction.pbar_scale
    if fit is not None:
        print(f"note: the printed mu_OP: {fit} (a different filter covariance in the paper's "
              "computation; tr P_OP agrees)")
    print(f"wrote {args.out}/report.html (open it in a browser), report.md, data.json, figures/")
    return 0
