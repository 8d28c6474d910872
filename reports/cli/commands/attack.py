"""``eavesguard attack``: every eavesdropper against every encoding (docs/theory.md §5)."""

from __future__ import annotations

import argparse

from eavesguard.reports.cli.usage import add_dask_arguments
from eavesguard.reports.progress import add_progress_argument

HELP = ("Privacy against eavesdroppers who know the scheme: every eavesdropper (rows) against "
        "every encoding (columns) on the same simulated paths")


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``attack``."""
    p.add_argument("spec", nargs="?", help="TOML spec file (default: built-in paper example)")
    p.add_argument("--eavesdroppers", help="comma-separated rows (default: all): naive, "
                   "open-loop, oracle, gated, lr-gated, gpb1, mmse, tracks, full")
    p.add_argument("--noise", help="comma-separated encodings: paper, matched, decoy:K "
                   "(default: paper,matched,decoy:K with K the spec's decoys or mu/(1-mu))")
    p.add_argument("--paths", type=int, help="independent paths (default: simulation.paths)")
    p.add_argument("--steps", type=int, help="steps per path (default: simulation.steps)")
    p.add_argument("--seed", type=int, help="root seed (default: simulation.seed)")
    p.add_argument("--burn-in", type=int, dest="burn_in",
                   help="steps after the switch left out of the averages (default: with decoy "
                   "columns the settling time of the labelled floor L_lab(s), else "
                   "simulation.burn_in, at most half the steps)")
    p.add_argument("--mu", type=float, help="noise share of paper/matched (default: "
                   "encoding.mu)")
    p.add_argument("--key", help="indicator and track-choice key, hex, or 'random' (default: "
                   "encoding.key, else derived from the seed)")
    p.add_argument("--window", type=int,
                   help="mmse window (default: chosen on a pilot; decoys: with the sets)")
    p.add_argument("--hypotheses", type=int,
                   help="sets kept by the decoy mmse filter (default: chosen on a pilot "
                   "with the window)")
    p.add_argument("--processes", type=int,
                   help="worker processes on this machine (default, as simulate: every CPU "
                   "for runs of at least 2e7 path-steps, else 1); the table does not "
                   "depend on it")
    add_dask_arguments(p, what="tasks", same="same table")
    add_progress_argument(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _list(text: str | None) -> list[str] | None:
    if text is None:
        return None
    return [t.strip() for t in text.split(",") if t.strip()]


def _check_flags(args, fail) -> None:
    for flag, val, low in (("--paths", args.paths, 2), ("--steps", args.steps, 2),
                           ("--seed", args.seed, 0), ("--burn-in", args.burn_in, 0),
                           ("--processes", args.processes, 1), ("--window", args.window, 1),
                           ("--hypotheses", args.hypotheses, 1), ("--workers", args.workers, 1)):
        if val is not None and val < low:
            raise fail(f"{flag} must be an integer >= {low}; got {val}")
    if args.mu is not None and not 0.0 < args.mu < 1.0:
        raise fail(f"--mu must be in (0, 1); got {args.mu}")
    if (args.workers is not None or args.scheduler is not None) and args.processes is not None:
        raise fail("--processes runs on this machine, --workers/--scheduler on Dask: give one")
    for flag, val in (("--noise", args.noise), ("--eavesdroppers", args.eavesdroppers)):
        if val is not None and not _list(val):
            raise fail(f"{flag} needs at least one name; got {val!r}")


def _channel_text(channel) -> str:
    return f"{channel:g}" if isinstance(channel, float) else str(channel)


def _burn_in_text(t) -> str:
    settled = t.settling_burn_in
    if settled is None:
        return f"burn-in {t.burn_in}"
    if t.burn_in >= settled:
        return (f"burn-in {t.burn_in} (the settling time of the labelled floor: L_lab(s) "
                f"within 1 % of its limit from s = {settled})")
    return (f"burn-in {t.burn_in}, SHORTER than the settling time of the labelled floor "
            f"({settled}): the averages include the transient")


def _floor_text(t, nz) -> str:
    """The certified floors of a decoy column and the bracket of the exact MMSE error."""
    tr = t.trace_P_open_loop
    cert = t.certificate[nz]
    lines = [f"  certified floor (labelled eavesdropper, every eavesdropper without the key): "
             f"L_lab averaged over the measured steps {t.burn_in}..{t.steps - 1} = "
             f"{t.floor_window[nz]:.5g} ({t.floor_window[nz] / tr:.3f}); steady L_lab = "
             f"{cert['labelled']:.5g} ({cert['labelled'] / tr:.3f}); full-information L_K = "
             f"{cert['full']:.5g} ({cert['full'] / tr:.3f}, weaker)"]
    if nz in t.bracket:
        lo, hi = t.bracket[nz]
        lines.append(f"  exact MMSE eavesdropper in [L_lab, mmse] = [{lo:.5g}, {hi:.5g}] "
                     f"([{lo / tr:.3f}, {hi / tr:.3f}] tr P_OP)")
    return "\n".join(lines)


def _print_table(result) -> None:
    from eavesguard.reports.api.tables import attack_tables
    from eavesguard.reports.cli.output import format_table

    t = result.table
    tr = t.trace_P_open_loop
    print(f"eavesguard attack: {result.source} (plant {result.plant})")
    print(f"{t.paths} paths x {t.steps} steps after the switch, {_burn_in_text(t)}, seed "
          f"{t.seed}, gamma_e = {_channel_text(t.gamma_e)}, gamma_bar = "
          f"{_channel_text(t.gamma_bar)}, key {result.key_source} (fingerprint "
          f"{t.key_fingerprint}); every eavesdropper on the same paths")
    for nz, (_, header, rows) in zip(t.noises, attack_tables(result), strict=True):
        extra = ""
        win = t.windows.get(nz)
        wtext = f", mmse window W = {win['window']}" if win else ""
        if win and win.get("hypotheses"):
            wtext += f", {win['hypotheses']} hypotheses kept"
        print(f"\n{nz} (mu = {t.mu[nz]:.4g}): user J = {t.J[nz]:.5g} ({t.J[nz] / tr:.3f}), "
              f"oracle (analytic) = {t.oracle[nz]:.5g} ({t.oracle[nz] / tr:.3f}){extra}{wtext}")
        if nz in t.certificate:
            print(_floor_text(t, nz))
        print(format_table(rows, header=header))
    print(f"\ntr P_OP = {tr:.6g}; gain vs user = (tr P_OP - error) / (tr P_OP - J): the share "
          "of the user's gain over open loop the eavesdropper gets too")
    for note in result.notes:
        print(f"note: {note}")
    if result.key_source == "random":
        print(f"note: the key was drawn at random; --key {result.key_hex} repeats this table")


def run(args: argparse.Namespace) -> int:
    """Run ``attack``."""
    from eavesguard.models.system.spec import load_spec
    from eavesguard.reports.api.attack import attack
    from eavesguard.reports.cli.output import print_json
    from eavesguard.reports.cli.usage import fail
    from eavesguard.reports.progress import wants_progress

    _check_flags(args, fail)
    result = attack(load_spec(args.spec), noises=_list(args.noise),
                    eavesdroppers=_list(args.eavesdroppers), paths=args.paths, steps=args.steps,
                    seed=args.seed, burn_in=args.burn_in, mu=args.mu, key=args.key,
                    window=args.window, hypotheses=args.hypotheses,
                    processes=args.processes, workers=args.workers,
                    scheduler=args.scheduler, timeout=args.timeout,
                    progress=wants_progress(args))
    if args.json:
        print_json(result.to_dict())
        return 0
    if hasattr(result.table, "horizon"):  # an unstable plant (docs/theory.md §13)
        _print_unstable(result)
        return 0
    _print_table(result)
    return 0


def _print_unstable(result) -> None:
    from eavesguard.reports.cli.output import format_table

    t = result.table
    T = t.horizon
    print(f"eavesguard attack: {result.source} (plant {result.plant}, unstable: rho(A)^2 = "
          f"{t.growth_rate:.6g} per step)")
    print(f"{t.paths} paths x {T} steps after the switch (horizon T), seed {t.seed}, gamma_e = "
          f"{t.gamma_e:g}, key {result.key_source} (fingerprint {t.key_fingerprint}); every "
          "eavesdropper on the same paths; tr P_OP undefined (unstable plant)")
    J = "diverges" if result.J is None else f"{result.J:.6g}"
    print(f"user J at mu = {t.mu:g}: {J}")
    rows = [[r.column, r.eavesdropper, f"{r.at_horizon:.6g}",
             f"+- {r.half_width[-1]:.3g}",
             "-" if r.analytic is None else f"{r.analytic[-1]:.6g}",
             f"{r.growth_rate:.4g}"] for r in t.rows]
    print(format_table(rows, header=("encoding", "eavesdropper", f"error at s = {T}", "95% CI",
                                     "closed form", "growth / step")))
    if t.decoy_floor is not None:
        print(f"decoy:{t.decoys}: certified floor L_lab({T}) = {t.decoy_floor[-1]:.6g}")
    for note in result.notes:
        print(f"note: {note}")
