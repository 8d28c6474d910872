"""The design report's section through the attack (docs/theory.md §9).

With one plant, i.i.d. channels and a ``[detector]`` false-alarm target, the section
designs ``(mu, h)`` jointly (:func:`design.transient.design.design_transient`) and shows, for
today's separate design (``mu`` from the steady design, ``h`` from the target) and the
joint one, fig:esterrordirect as the exact expectation over alarm times on the 10-90 %
band of simulated paths, and a table of the transient window metrics of both.
"""

from __future__ import annotations

from typing import Any

from eavesguard.reports.document.context import Context
from eavesguard.reports.render.document import Block, Heading, Paragraph

__all__ = ["section_transient"]


def _skip(ctx: Context, why: str) -> tuple[list[Block], dict]:
    ctx.notes.append(f"transient through the attack omitted: {why}")
    return [Heading("Through the attack"), Paragraph(f"Omitted: {why}.")], {"available": False}


def section_transient(ctx: Context) -> tuple[list[Block], dict]:
    """The joint ``(mu, h)`` design and fig:esterrordirect over alarm times (module docstring)."""
    from eavesguard.design.transient.design import design_transient
    from eavesguard.models.base.errors import EavesguardError
    from eavesguard.reports.paper.reproduce_transient import (
        band_case,
        transient_blocks,
        transient_data,
    )

    spec, det = ctx.spec, ctx.spec.detector
    if spec.multi_plant:
        return _skip(ctx, "the transient design is for one plant")
    if det is None or det.pfa is None:
        return _skip(ctx, "it needs a false-alarm target detector.pfa in [detector]")
    try:
        spec.channel.require_iid("the transient")
        d = design_transient(spec.plant, ctx.channel, spec.design, detector=det,
                             noise=spec.encoding.noise, grid=ctx.options.transient_grid)
    except EavesguardError as exc:
        return _skip(ctx, " ".join(str(exc).split()))
    ss, grid = ctx.ss(0), ctx.options.transient_grid
    cases = [band_case(label, ss, spec, mu, h, seed=ctx.seed + 5 + i, grid=grid,
                       channel=ctx.channel)
             for i, (label, mu, h) in enumerate((("separate design", d.separate.mu, d.h_max),
                                                 ("joint design", d.mu, d.h)))]
    ctx.simulation_seeds.update({"transient_separate": ctx.seed + 5,
                                 "transient_joint": ctx.seed + 6})
    series: dict[str, Any] = {"cases": cases, "design": d}
    names, blocks = transient_blocks(ctx.figure, series, ("transient_separate.png",
                                                          "transient_joint.png"))
    intro = Paragraph(
        "The eavesdropper reads true estimates from the attack until the alarm, and a false "
        "alarm costs the user accuracy before any attack: exact expectations over the "
        "channels, the indicator and the alarm time, for the "
        "separate design and for mu and h designed jointly.")
    return [Heading("Through the attack"), intro, *blocks], {"available": True,
                                                              **transient_data(series)}
