"""The design report's section on the jammer's choice of loss rate (docs/theory.md §12).

With one plant, i.i.d. channels, ``encoding.mu`` and a ``[detector]`` false-alarm target,
the section evaluates the Shiryaev detector designed for ``channel.gamma_bar`` and the
robust mixture and GLR detectors against the loss rate ``g`` the jammer picks
(:func:`eavesguard.reports.api.jam.jam`): the exact mean delay against ``g`` for each
detector (with the critical rate), the leakage against ``g`` with the jammer's best rate,
and a table of the rows.  The rates: ``channel.gamma_bar = [lo, hi]`` on six points, else
six points from a quarter of the way from ``gamma`` to ``gamma_bar`` up to ``gamma_bar``.

Wiring (for the lead): add ``("jammer", section_jammer)`` to ``SECTIONS`` in
:mod:`eavesguard.reports.document.build`, after ``("transient", ...)``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from eavesguard.models.system.interval import Interval
from eavesguard.reports.document.context import Context
from eavesguard.reports.render.document import Block, Figure, Heading, Paragraph, Table, fmt

__all__ = ["section_jammer", "report_losses"]

#: Loss rates of the section.
POINTS = 6


def _skip(ctx: Context, why: str) -> tuple[list[Block], dict]:
    ctx.notes.append(f"the jammer's choice of loss rate omitted: {why}")
    return ([Heading("The jammer chooses how hard to jam"), Paragraph(f"Omitted: {why}.")],
            {"available": False})


def report_losses(spec: Any) -> np.ndarray:
    """The section's loss rates (module docstring)."""
    from eavesguard.models.system.channels import Interval

    gb, g = spec.channel.gamma_bar, spec.channel.gamma
    g = g.nominal if isinstance(g, Interval) else g
    if isinstance(gb, Interval):
        return np.linspace(gb.lo, gb.hi, POINTS)
    return np.linspace(g + 0.25 * (gb - g), gb, POINTS)


def _asks_for_it(spec: Any) -> bool:
    """Whether the spec models the jammer's choice of loss rate: an interval of attack loss
    rates, or the eavesdropper's loss as a function of it (the sweep costs about a minute, so
    a spec with one fixed rate does not pay for it)."""
    ch = spec.channel
    return (isinstance(ch.gamma_bar, Interval) or ch.gamma_e_passive is not None
            or ch.gamma_e_table is not None)


def section_jammer(ctx: Context) -> tuple[list[Block], dict]:
    """Delay and leakage against the jammer's loss rate for three detectors (module docstring)."""
    from eavesguard.models.base.errors import EavesguardError
    from eavesguard.reports.api.jam import jam
    from eavesguard.reports.render.figures_jammer import (
        delay_against_loss_figure,
        leakage_against_loss_figure,
    )

    spec, det = ctx.spec, ctx.spec.detector
    if not _asks_for_it(spec):
        return _skip(ctx, "the spec fixes the attack's loss rate (give channel.gamma_bar as an "
                     "interval [lo, hi], or channel.gamma_e_passive / gamma_e_table, to report "
                     "the jammer's choice; 'eavesguard jam --attack-loss LO:HI:N' computes it "
                     "for any spec, about a minute on two cores)")
    if spec.multi_plant:
        return _skip(ctx, "it is for one plant")
    if det is None or det.pfa is None:
        return _skip(ctx, "it needs a false-alarm target detector.pfa in [detector]")
    if spec.encoding.mu is None:
        return _skip(ctx, "it needs encoding.mu")
    try:
        result = jam(spec, attack_loss=report_losses(spec), detector="all")
    except EavesguardError as exc:
        return _skip(ctx, " ".join(str(exc).split()))
    resp = result.responses
    delay_png, leak_png = ctx.figure("jammer_delay.png"), ctx.figure("jammer_leakage.png")
    delay_against_loss_figure(
        delay_png, curves=[(r.detector.label(), r.losses, r.sweep.mean_delay) for r in resp],
        critical_loss=result.critical_loss,
        title=f"exact mean delay against the jammer's loss rate (P(false alarm) "
              f"{det.pfa:g})")
    leakage_against_loss_figure(
        leak_png, curves=[(r.detector.label(), r.losses, r.metrics["leakage"]) for r in resp],
        best=[r.best_loss for r in resp],
        title=f"leakage over the window (mu = {result.mu:.4g}, {result.window} steps)")
    rows = tuple((r["detector"], fmt(r["loss"], 4), fmt(r["gamma_e"], 4),
                  fmt(r["mean_delay"], 4), fmt(r["never_detected"], 3),
                  fmt(r["false_alarm_probability"], 4), fmt(r["leakage"], 5),
                  fmt(r["exposed_steps"], 4)) for r in result.rows)
    intro = Paragraph(
        f"The detector assumes the attack's loss rate; the jammer picks it. Below the "
        f"critical rate g* = {result.critical_loss:.3g} the Shiryaev detector's statistic "
        "drifts away from an alarm and its delay explodes; the mixture and GLR detectors, "
        "designed for a range of rates at the same false-alarm target, alarm sooner there. "
        f"Leakage and errors against the {result.eavesdropper}; gamma_e(g): "
        f"{result.gamma_e_curve['source']}.")
    best = Paragraph("Jammer's best rate (largest leakage): " + "; ".join(
        f"{d['label']}: g = {d['best_loss']:.3g}, worst mean delay "
        f"{fmt(d['worst_mean_delay'], 4)} steps" for d in result.detectors) + ".")
    blocks: list[Block] = [
        Heading("The jammer chooses how hard to jam"), intro,
        Figure("figures/jammer_delay.png", "Exact mean detection delay against the attack's "
               "loss rate g, per detector.", "delay against g"),
        Figure("figures/jammer_leakage.png", "Leakage over the window against g; the star "
               "is the jammer's best rate.", "leakage against g"),
        best,
        Table(("detector", "g", "gamma_e(g)", "mean delay", "never", "P(false alarm)",
               "leakage", "exposed steps"), rows)]
    return blocks, {"available": True, **result.to_dict()}
