"""``eavesguard study``: the design of mu over a grid of channel qualities (in-process or Dask)."""

from __future__ import annotations

import argparse
import sys

HELP = ("robustness study: mu_OP, the designed mu, J and J_e over a (gamma_bar, gamma_e) grid, "
        "in-process or on Dask")


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``study``."""
    p.add_argument("spec", nargs="?", help="TOML spec file (default: built-in paper example)")
    p.add_argument("--gamma-bar", metavar="LO:HI:N",
                   help="grid of the user's dropout probability under attack, 0 < LO < HI < 1, "
                        "every value above the spec's gamma (default: 21 points over the "
                        "spec's channel.gamma_bar interval; required when the spec gives a "
                        "single value)")
    p.add_argument("--gamma-e", metavar="LO:HI:N",
                   help="grid of the eavesdropper's dropout probability, 0 < LO < HI < 1 "
                        "(default: 21 points over the spec's channel.gamma_e interval; "
                        "required when the spec gives a single value)")
    p.add_argument("--out", metavar="DIR",
                   help="write heatmaps, report.md, report.html and data.json into DIR")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="N",
                       help="run on a local Dask cluster of N worker processes "
                            "(at most 4 x the CPUs, at most 64)")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="run on the Dask scheduler at ADDRESS (tcp://host:port)")
    p.add_argument("--timeout", type=float, default=10.0,
                   help="seconds to wait for the Dask scheduler (default 10)")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress bar on stderr (default: when stderr is a terminal)")
    p.add_argument("--json", action="store_true",
                   help="print the axes gamma_bar, gamma_e and the arrays mu_open_loop, mu, J, "
                        "J_e (rows follow gamma_bar; null where infeasible)")


class _Bar:
    """A one-line progress bar on standard error."""

    def __init__(self, label: str) -> None:
        self.label = label

    def __call__(self, done: int, total: int) -> None:
        width = 30
        fill = int(width * done / max(total, 1))
        sys.stderr.write(f"\r{self.label} [{'#' * fill}{'.' * (width - fill)}] {done}/{total}")
        if done >= total:
            sys.stderr.write("\n")
        sys.stderr.flush()


def _axis(text: str | None, spec, field: str, flag: str):
    from eavesguard.design.study import parse_grid
    from eavesguard.models.channels import Interval

    from .cli import fail

    if text is not None:
        return parse_grid(text, flag)
    value = getattr(spec.channel, field)
    if isinstance(value, Interval):
        return value.grid(21)
    raise fail(f"{flag} LO:HI:N is required: the spec's channel.{field} is a single value "
               f"({value:g}), not an interval")


def run(args: argparse.Namespace) -> int:
    """Run ``study``."""
    from eavesguard.design.study import max_workers, run_study
    from eavesguard.models.specfile import load_spec

    from .cli import fail
    from .output import print_json

    spec = load_spec(args.spec)
    spec.channel.require_iid("eavesguard study")
    gamma_bar = _axis(args.gamma_bar, spec, "gamma_bar", "--gamma-bar")
    gamma_e = _axis(args.gamma_e, spec, "gamma_e", "--gamma-e")
    if args.workers is not None and args.workers < 1:
        raise fail(f"--workers must be at least 1; got {args.workers}")
    if args.workers is not None and args.workers > max_workers():
        raise fail(f"--workers must be at most {max_workers()} (4 x the CPUs, at most 64); "
                   f"got {args.workers}: use fewer workers, or --scheduler ADDRESS for a larger "
                   "cluster")
    if not args.timeout > 0:
        raise fail(f"--timeout must be positive; got {args.timeout}")
    if args.out is not None:
        from .report import _check_out

        _check_out(args.out)  # fail before the computation, not after
    show = sys.stderr.isatty() if args.progress is None else args.progress
    result = run_study(spec.plant, gamma_bar=gamma_bar, gamma_e=gamma_e,
                       gamma=spec.channel.interval("gamma").hi, design=spec.design,
                       noise=spec.encoding.noise, workers=args.workers,
                       scheduler=args.scheduler, timeout=args.timeout,
                       progress=_Bar("eavesguard study") if show else None)
    if args.out is not None:
        from .report import write_study

        write_study(args.out, result, spec)
    if args.json:
        d = result.to_dict()
        print_json({k: d[k] for k in ("gamma_bar", "gamma_e", "mu_open_loop", "mu", "J", "J_e",
                                      "binding", "backend", "workers", "tasks",
                                      "feasible_fraction")})
        return 0
    nb, ne = result.mu.shape
    print(f"eavesguard study: {spec.source}, plant {result.plant}")
    print(f"grid {nb} x {ne} (gamma_bar {gamma_bar[0]:g}..{gamma_bar[-1]:g}, gamma_e "
          f"{gamma_e[0]:g}..{gamma_e[-1]:g}) on {result.backend} ({result.workers} worker(s), "
          f"{result.tasks} task(s)) in {result.seconds:.2f} s")
    print(f"feasible cells: {result.feasible_fraction:.1%}")
    for b in ("budget", "confidentiality", "none", "infeasible"):
        print(f"  binding {b}: {int((result.binding == b).sum())}")
    if args.out is not None:
        print(f"wrote {args.out}/report.html, report.md, data.json, figures/")
    return 0
