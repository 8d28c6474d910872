"""``eavesguard study``: the design of mu over a grid of channel qualities (in-process or Dask)."""

from __future__ import annotations

import argparse

from eavesguard.models.base.choices import Binding
from eavesguard.reports.cli.usage import add_dask_arguments
from eavesguard.reports.progress import add_progress_argument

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
    p.add_argument("--burst", metavar="LO:HI:N",
                   help="gilbert-elliott channels: sweep the mean burst length (steps in the "
                        "bad state) of the user's channel at a fixed average loss rate, "
                        "N points from LO to HI")
    p.add_argument("--out", metavar="DIR",
                   help="write heatmaps, report.md, report.html and data.json into DIR")
    add_dask_arguments(p, what="study", same="same results")
    add_progress_argument(p)
    p.add_argument("--json", action="store_true",
                   help="print the axes gamma_bar, gamma_e and the arrays mu_open_loop, mu, J, "
                        "J_e (rows follow gamma_bar; null where infeasible)")


def _burst(spec, args: argparse.Namespace) -> int:
    """The burst-length sweep (``--burst``)."""
    from eavesguard.reports.api.commands import burst_study
    from eavesguard.reports.cli.output import format_table, print_json

    sweep = burst_study(spec, bursts=args.burst, out=args.out)
    if args.json:
        print_json({**sweep.to_dict(), "source": spec.source})
        return 0
    print(f"eavesguard study: {spec.source}, plant {sweep.plant}: burst length of the user's "
          f"channel at average loss {sweep.mean_loss:.4g} (bad share {sweep.bad_share:.4g}; "
          f"independent states at burst {sweep.iid_burst:.4g})")

    def g(x):
        return "-" if x is None else f"{x:.6g}"

    tr = sweep.trace_P_open_loop
    print(format_table([(f"{p.burst:.4g}", g(p.p_gb), g(p.p_bg), g(p.mu), g(p.J), g(p.J_e),
                         "-" if p.J is None else f"{p.J / tr:.4g}",
                         "-" if p.J_e is None else f"{p.J_e / tr:.4g}", p.binding or "infeasible")
                        for p in sweep.points],
                       header=("burst", "p_gb", "p_bg", "mu", "J", "J_e", "J/trP_OP",
                               "J_e/trP_OP", "binding")))
    print(f"{len(sweep.points)} designs in {sweep.seconds:.2f} s (coupled-Lyapunov LMIs)")
    return 0


def run(args: argparse.Namespace) -> int:
    """Run ``study``."""
    from eavesguard.design.studies.channel_grid import max_workers
    from eavesguard.models.system.spec import load_spec
    from eavesguard.reports.api.commands import study
    from eavesguard.reports.cli.output import print_json
    from eavesguard.reports.cli.usage import fail
    from eavesguard.reports.progress import wants_progress

    spec = load_spec(args.spec)
    if args.burst is not None:
        return _burst(spec, args)
    spec.channel.require_iid("eavesguard study without --burst")
    if args.workers is not None and args.workers < 1:
        raise fail(f"--workers must be at least 1; got {args.workers}")
    if args.workers is not None and args.workers > max_workers():
        raise fail(f"--workers must be at most {max_workers()} (4 x the CPUs, at most 64); "
                   f"got {args.workers}: use fewer workers, or --scheduler ADDRESS for a larger "
                   "cluster")
    if not args.timeout > 0:
        raise fail(f"--timeout must be positive; got {args.timeout}")
    gamma_bar = _axis(args.gamma_bar, spec, "gamma_bar", "--gamma-bar")
    gamma_e = _axis(args.gamma_e, spec, "gamma_e", "--gamma-e")
    run = study(spec, gamma_bar=gamma_bar, gamma_e=gamma_e, out=args.out, workers=args.workers,
                scheduler=args.scheduler, timeout=args.timeout, progress=wants_progress(args))
    if args.json:
        print_json(run.to_dict())
        return 0
    result = run.study
    nb, ne = result.mu.shape
    print(f"eavesguard study: {spec.source}, plant {result.plant}")
    print(f"grid {nb} x {ne} (gamma_bar {gamma_bar[0]:g}..{gamma_bar[-1]:g}, gamma_e "
          f"{gamma_e[0]:g}..{gamma_e[-1]:g}) on {result.backend} ({result.workers} worker(s), "
          f"{result.tasks} task(s)) in {result.seconds:.2f} s")
    print(f"feasible cells: {result.feasible_fraction:.1%}")
    for b in Binding:
        print(f"  binding {b}: {int((result.binding == b).sum())}")
    if args.out is not None:
        print(f"wrote {args.out}/report.html, report.md, data.json, figures/")
    return 0


def _axis(text: str | None, spec, field: str, flag: str):
    """A grid axis from ``LO:HI:N`` (errors name the flag), or the spec's interval."""
    from eavesguard.design.studies.channel_grid import parse_grid
    from eavesguard.models.system.channels import Interval
    from eavesguard.reports.cli.usage import fail

    if text is not None:
        return parse_grid(text, flag)
    value = getattr(spec.channel, field)
    if isinstance(value, Interval):
        return value.grid(21)
    raise fail(f"{flag} LO:HI:N is required: the spec's channel.{field} is a single value "
               f"({value:g}), not an interval")
