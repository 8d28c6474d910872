"""``eavesguard report``: the design report of a spec (Markdown, HTML, figures, data)."""

from __future__ import annotations

import argparse
import sys

from eavesguard.reports.progress import add_progress_argument

HELP = "write the design report of a spec (default: the paper example) into a folder"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``report``."""
    p.add_argument("spec", nargs="?", help="TOML spec file (default: built-in paper example)")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="report folder: DIR/report.html, report.md, data.json, figures/ "
                        "(written atomically; an earlier report there is replaced)")
    p.add_argument("--paths", type=int, default=2000,
                   help="Monte Carlo paths of the closed-loop and detection sections "
                        "(default 2000)")
    p.add_argument("--threshold-paths", type=int, default=None,
                   help="pre-change paths of the sampled threshold design (default: the "
                        "spec's detector.paths, as eavesguard design; seed detector.seed)")
    p.add_argument("--seed", type=int, help="root seed (default: the spec's simulation.seed)")
    p.add_argument("--json", action="store_true", help="print what was written as JSON")
    add_progress_argument(p)


def run(args: argparse.Namespace) -> int:
    """Run ``report``."""
    from eavesguard.design.threshold.design import MAX_PATHS
    from eavesguard.models.base.validation import as_positive_int
    from eavesguard.models.system.spec import load_spec
    from eavesguard.reports.api.report import report
    from eavesguard.reports.cli.output import print_json
    from eavesguard.reports.progress import wants_progress

    spec = load_spec(args.spec)
    result = report(spec, args.out, paths=as_positive_int(args.paths, "--paths", minimum=10,
                                                          maximum=MAX_PATHS),
                    threshold_paths=None if args.threshold_paths is None else
                    as_positive_int(args.threshold_paths, "--threshold-paths", minimum=10,
                                    maximum=MAX_PATHS),
                    seed=None if args.seed is None else
                    as_positive_int(args.seed, "--seed", minimum=0),
                    progress=wants_progress(args))
    if args.json:
        print_json(result.to_dict())
        return 0
    print(f"eavesguard report: {spec.source}")
    print(f"wrote {args.out}/report.html (open it in a browser), report.md, data.json and "
          f"{sum(f.startswith('figures/') for f in result.files)} figures "
          f"in {result.seconds:.1f} s")
    for note in result.notes:
        sys.stderr.write(f"eavesguard: note: {note}\n")
    return 0
