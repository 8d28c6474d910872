"""The design report for Gilbert-Elliott (bursty) channels (docs/theory.md §10).

Sections: the chains, the steady state (coupled Lyapunov equations and the
boundedness margin), the design with its vertex certificates, detection (the
hidden-Markov detector's threshold, and the i.i.d. detector's false alarms
measured under the bursts), the closed-loop Monte Carlo against the
expectations, and a burst-length sweep at the same average loss, with one
figure.  Like :mod:`reports.document.build` it reads result objects and lays them out;
the folder is written atomically.
"""

from __future__ import annotations

import datetime as _dt
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from eavesguard.reports.document.context import ReportOptions
from eavesguard.reports.document.timed import bursty_weight, run_sections
from eavesguard.reports.render.document import (
    Block,
    BulletList,
    Figure,
    Heading,
    Paragraph,
    Table,
    fmt,
)
from eavesguard.reports.render.folder import package_versions, write_documents, write_folder

__all__ = ["build_bursty_report", "BURST_POINTS"]

#: Burst lengths of the sweep section: from independent states to this many times the spec's.
BURST_POINTS = 6


def _chains(spec: Any, api: Any) -> tuple[list[Block], dict]:
    ch = spec.channel.nominal()
    before, after = ch.user_chains()
    rows, data = [], {}
    for label, c in (("user, before the attack", before), ("user, under attack", after),
                     ("eavesdropper", ch.eaves_chain())):
        rows.append((label, f"{fmt(c.loss_good)}, {fmt(c.loss_bad)}", fmt(c.p_gb), fmt(c.p_bg),
                     fmt(c.stationary[1]), fmt(c.mean_loss), fmt(c.mean_burst)))
        data[label] = c.to_dict()
    blocks = [Heading("Channels (Gilbert-Elliott)"),
              Paragraph("Each channel is a two-state Markov chain; the user's keeps its state "
                        "at the attack and switches to the `gamma_bar` parameters."),
              Table(("channel", "loss good, bad", "p_gb", "p_bg", "bad share", "mean loss",
                     "mean burst"), tuple(rows))]
    if spec.channel.is_interval:
        blocks.append(Paragraph("The spec gives intervals; this table shows the midpoints, the "
                                "design certifies the whole boxes."))
    return blocks, data


def _steady(spec: Any, api: Any) -> tuple[list[Block], dict]:
    a = api.analyse(spec).plants[0]
    tr = a.trace_P_open_loop
    rows = (("J (user)", fmt(a.J), fmt(a.J / tr)), ("J_e (naive eavesdropper)", fmt(a.J_e),
                                                   fmt(a.J_e / tr)),
            ("mu_open_loop", fmt(a.mu_open_loop), ""),
            ("boundedness margin 1 - rho", fmt(a.boundedness_margin), ""))
    return ([Heading("Steady state"),
             Paragraph(f"At `mu = {fmt(a.mu)}`, from the coupled Lyapunov equations; finite "
                       "iff the margin is positive."),
             Table(("quantity", "value", "/ tr P_OP"), rows)], a.to_dict())


def _guarantee_blocks(g: Any) -> list[Block]:
    """The naive, measured MMSE and certified eavesdroppers at the designed mu."""
    tr = g.trace_P_open_loop
    rows = [("naive (trusts every packet)", fmt(g.naive_eaves_error / tr),
             "analytic; above one: confidential against the naive eavesdropper only")]
    if g.mmse_eaves_error is not None:
        lo, hi = g.mmse_eaves_error_ci
        rows.append(("MMSE (knows the scheme)", fmt(g.mmse_eaves_error / tr),
                     f"measured, 95 % CI [{fmt(lo / tr)}, {fmt(hi / tr)}]"))
    c = g.certified
    rows.append(("certified decoys (every eavesdropper without the key)",
                 fmt(c["floor_ratio"]) if "decoys" in c else "-",
                 f"K = {c['decoys']}, J = {fmt(c['J_ratio'])} tr P_OP, share of the user's gain "
                 f"at most {fmt(c['eaves_share_bound'])}" if "decoys" in c
                 else c.get("infeasible", "")))
    return [Paragraph(f"The eavesdroppers at the designed mu = {fmt(g.mu)} (error / tr P_OP; "
                      f"user {fmt(g.J / tr)}):" + "".join(f" {n}." for n in g.notes)),
            Table(("eavesdropper", "error / tr P_OP", "what it means"), tuple(rows))]


def _design(spec: Any, api: Any) -> tuple[list[Block], dict]:
    result = api.design(spec, threshold=False)
    d, g = result.design, result.guarantees
    if not hasattr(d, "feasible"):  # design.against = "certified" | "mmse"
        tr = d.trace_P_open_loop
        floor = ("" if d.certified_eaves_error is None else
                 f", every eavesdropper without the key above "
                 f"{fmt(d.certified_eaves_error / tr)} tr P_OP")
        blocks = [Heading("Design"),
                  Paragraph(f"Designed against the {d.against} eavesdropper: {d.encoding}, "
                            f"`mu = {fmt(d.mu)}`, `J = {fmt(d.J / tr)} tr P_OP`{floor}."),
                  *_guarantee_blocks(g)]
        return blocks, {**d.to_dict(), "guarantees": g.to_dict()}
    rows = tuple((p.name, fmt(p.J), fmt(p.J_upper), fmt(p.J_e), fmt(p.J_e_lower),
                  fmt(p.legit.min_slack), fmt(p.eaves.min_slack)) for p in d.plants)
    blocks = [Heading("Design"),
              Paragraph(f"Designed `mu = {fmt(d.mu)}` ({d.objective} {fmt(d.value)}, binding: "
                        f"{d.binding}; feasible [{fmt(d.feasible[0])}, {fmt(d.feasible[1])}]). "
                        "Certificates `Z_s >= E[P | s]` and `Y_s <= E[P^e | s]` hold at every "
                        "vertex of the channel boxes."),
              Table(("plant", "J", "J certified <=", "J_e", "J_e certified >=",
                     "min slack (user)", "min slack (eaves)"), rows), *_guarantee_blocks(g)]
    return blocks, {**d.to_dict(), "guarantees": g.to_dict()}


def _detection(spec: Any, options: ReportOptions, api: Any) -> tuple[list[Block], dict]:
    if spec.detector is None or (spec.detector.pfa is None and spec.detector.h is None):
        return ([Heading("Detection"), Paragraph("No `[detector]` target in the spec: detection "
                                                 "omitted.")], {"omitted": True})
    r = api.threshold(spec, paths=options.threshold_paths)
    t, iid = r.threshold, r.hidden_markov.iid
    rows = (("hidden-Markov detector", fmt(t.h), fmt(t.pfa), fmt(t.pfa_upper)),
            ("i.i.d. detector, its design", fmt(iid.h), fmt(iid.designed_pfa),
             fmt(iid.designed_upper)),
            ("i.i.d. detector, under the bursts (measured)", fmt(iid.h), fmt(iid.measured_pfa),
             fmt(iid.measured_upper)))
    blocks = [Heading("Detection under bursts"),
              Paragraph("The Shiryaev detector over (change, channel state) and the i.i.d. "
                        "detector, designed for the same false-alarm target "
                        f"({fmt(t.target_pfa)}) as if losses were i.i.d.; the latter's false-"
                        f"alarm rate is measured on {iid.paths} bursty pre-change paths "
                        f"(Clopper-Pearson at {fmt(iid.confidence)})."),
              Table(("detector", "h", "false alarms", "upper bound"), rows),
              BulletList((f"hidden-Markov detection delay: mean {fmt(t.delay.mean)}, median "
                          f"{fmt(t.delay.median)} steps (given no false alarm)",
                          f"i.i.d. detector under bursts: {fmt(iid.measured_pfa)} false alarms "
                          f"against {fmt(iid.designed_pfa)} designed"))]
    return blocks, r.to_dict()


def _closed_loop(spec: Any, options: ReportOptions, api: Any) -> tuple[list[Block], dict]:
    r = api.simulate(spec, paths=options.paths, seed=options.seed, detector="known")
    s = r.simulation
    rows = (("J", fmt(s.J_mc), f"[{fmt(s.J_mc_ci[0])}, {fmt(s.J_mc_ci[1])}]", fmt(r.J_run_expected),
             fmt(r.J_z)),
            ("J_e", fmt(s.J_e_mc), f"[{fmt(s.J_e_mc_ci[0])}, {fmt(s.J_e_mc_ci[1])}]",
             fmt(r.J_e_run_expected), fmt(r.J_e_z)))
    return ([Heading("Closed loop (Monte Carlo)"),
             Paragraph(f"{s.paths} paths x {s.steps} steps, seed {s.seed}, against this run's "
                       "exact expectation."),
             Table(("quantity", "Monte Carlo", "95% CI", "expected", "z"), rows)], r.to_dict())


def _bursts(spec: Any, figdir: Path, api: Any) -> tuple[list[Block], dict, list[str]]:
    from eavesguard.models.system.gilbert_elliott import GilbertElliott

    after = spec.channel.user_chains()[1]
    if not isinstance(spec.channel.gamma_bar, GilbertElliott) or after.is_interval:
        return [], {"omitted": "gamma_bar is not a point gilbert-elliott chain"}, []
    share = float(after.stationary[1])
    lo = max(1.0, share / (1.0 - share), 1.0 / (1.0 - share))
    hi = max(4.0 * after.mean_burst, lo + 1.0)
    sweep = api.burst_study(spec, bursts=np.linspace(lo, hi, BURST_POINTS))
    tr = sweep.trace_P_open_loop
    ok = [p for p in sweep.points if p.mu is not None]
    from eavesguard.reports.render.figures import burst_sweep_figure

    burst_sweep_figure(figdir / "bursts.png", burst=np.array([p.burst for p in ok]),
                       J_ratio=np.array([p.J / tr for p in ok]),
                       J_e_ratio=np.array([p.J_e / tr for p in ok]),
                       mu=np.array([p.mu for p in ok]), iid_burst=sweep.iid_burst)
    rows = tuple((fmt(p.burst), fmt(p.mu), fmt(p.J), fmt(p.J_e), p.binding or "infeasible")
                 for p in sweep.points)
    return ([Heading("Burst length at the same average loss"),
             Paragraph(f"The user's chain keeps its losses and its bad share {fmt(share)} "
                       f"(average loss {fmt(sweep.mean_loss)}); burst {fmt(sweep.iid_burst)} "
                       "is the i.i.d. channel."),
             Table(("mean burst", "mu", "J", "J_e", "binding"), rows),
             Figure("figures/bursts.png", "Design against the mean burst length",
                    "J, J_e and mu against the burst length")],
            sweep.to_dict(), ["bursts.png"])


def build_bursty_report(spec: Any, out: Path | str, options: ReportOptions | None = None, *,
                        progress: Callable[..., None] | None = None) -> Any:
    """Write the report of a spec with Gilbert-Elliott channels into ``out`` (atomically).

    Parameters
    ----------
    spec : Spec
        A single-plant spec with at least one Gilbert-Elliott channel.
    out : path
    options : ReportOptions, optional
    progress : callable, optional
        ``progress(done, total, name)`` as each section starts and at the end
        (:func:`~eavesguard.reports.document.timed.run_sections`).

    Returns
    -------
    reports.report.ReportResult
    """
    from eavesguard.reports.api import commands as api  # each section is one API command
    from eavesguard.reports.document.build import ReportResult

    options = options or ReportOptions()
    start = time.perf_counter()
    holder: dict[str, Any] = {}

    def build(tmp: Path) -> list[str]:
        (tmp / "figures").mkdir()
        blocks: list[Block] = [Heading("eavesguard design report (bursty channels)", 1)]
        data: dict[str, Any] = {"generated": _dt.datetime.now(_dt.UTC).isoformat(
            timespec="seconds"), "versions": package_versions(), "source": spec.source}
        figs: list[str] = []

        def part(name: str, fn: Callable[..., tuple], *args: Any) -> Callable[[], None]:
            def run() -> None:
                b, data[name], *more = fn(spec, *args)
                blocks.extend(b)
                for names in more:  # the sections that draw return their figures
                    figs.extend(names)
            return run

        holder["timings"] = run_sections(
            [(name, bursty_weight(name, spec, options), part(name, fn, *args))
             for name, fn, args in (("channels", _chains, (api,)),
                                    ("steady_state", _steady, (api,)),
                                    ("design", _design, (api,)),
                                    ("detection", _detection, (options, api)),
                                    ("closed_loop", _closed_loop, (options, api)),
                                    ("bursts", _bursts, (tmp / "figures", api)))], progress)
        return write_documents(tmp, blocks, data, title="eavesguard design report",
                               figures=[f"figures/{f}" for f in figs])

    files = write_folder(out, build)
    return ReportResult(out=Path(out), files=tuple(files), notes=(),
                        seconds=time.perf_counter() - start, timings=holder["timings"])
