"""The folders of the robustness studies: a channel grid and a burst-length sweep.

Apart from the design report (:mod:`eavesguard.reports.document.build`): a study's folder
holds its figures, ``report.md``/``report.html`` and ``data.json``, written atomically.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from eavesguard.models.base.choices import Binding
from eavesguard.reports.render.document import Block, Heading, Paragraph
from eavesguard.reports.render.folder import package_versions, write_documents, write_folder

__all__ = ["write_study", "write_burst_study", "channel_box"]


def channel_box(channel: Any) -> tuple[tuple[float, float], tuple[float, float]]:
    """The spec's ``((gamma_e lo, hi), (gamma_bar lo, hi))``, a point as a zero-size box."""
    ge, gb = channel.interval("gamma_e"), channel.interval("gamma_bar")
    return (ge.lo, ge.hi), (gb.lo, gb.hi)


def write_study(out: Path | str, result: Any, spec: Any) -> list[str]:
    """Write the folder of a robustness study: heatmaps, ``report.md``/``.html``, ``data.json``.

    Parameters
    ----------
    out : path
        Folder (written atomically, as :func:`write_folder`).
    result : design.study.StudyResult
        The study.
    spec : models.specfile.Spec
        Its spec.
    """
    import numpy as np

    from eavesguard.reports.render import figures
    from eavesguard.reports.render.document import BulletList, Figure, Table, fmt

    tr = result.trace_P_open_loop
    nb, ne = result.mu.shape
    counts = {b.value: int((result.binding == b).sum()) for b in Binding}
    finite = np.isfinite(result.mu)
    summary = {"cells": nb * ne, "feasible_fraction": result.feasible_fraction,
               "binding_counts": counts,
               "mu_min": float(np.min(result.mu[finite])) if finite.any() else None,
               "mu_max": float(np.max(result.mu[finite])) if finite.any() else None,
               "J_ratio_max": float(np.max(result.J[finite]) / tr) if finite.any() else None,
               "J_e_ratio_min": float(np.min(result.J_e[finite]) / tr) if finite.any() else None}

    def build(tmp: Path) -> list[str]:
        (tmp / "figures").mkdir()
        name = "study.png"
        figures.study_heatmaps(tmp / "figures" / name, gamma_bar=result.gamma_bar,
                               gamma_e=result.gamma_e,
                               panels=[("mu_OP (Theorem 1)", result.mu_open_loop),
                                       ("designed mu", result.mu),
                                       ("J / tr P_OP at the design", result.J / tr),
                                       ("J_e / tr P_OP at the design", result.J_e / tr)],
                               title=f"robustness study, plant {result.plant}",
                               binding=result.binding, box=channel_box(spec.channel))
        blocks: list[Block] = [
            Heading("eavesguard robustness study", 1),
            Paragraph(f"Spec {spec.source}, plant {result.plant}: the design of mu on a grid "
                      f"of {nb} values of gamma_bar (rows, from {fmt(result.gamma_bar[0])} to "
                      f"{fmt(result.gamma_bar[-1])}) by {ne} values of gamma_e (from "
                      f"{fmt(result.gamma_e[0])} to {fmt(result.gamma_e[-1])}), computed "
                      f"{result.backend} on {result.workers} worker(s) in {result.tasks} "
                      "task(s). Every gamma_bar exceeds the spec's gamma "
                      f"({fmt(result.gamma)}); grids that do not are rejected."),
            Table(header=("quantity", "value"), rows=(
                ("cells", fmt(summary["cells"])),
                ("feasible fraction", fmt(summary["feasible_fraction"])),
                *((f"binding: {k}", fmt(v)) for k, v in counts.items()),
                ("smallest designed mu", fmt(summary["mu_min"])),
                ("largest designed mu", fmt(summary["mu_max"])),
                ("largest J / tr P_OP", fmt(summary["J_ratio_max"])),
                ("smallest J_e / tr P_OP", fmt(summary["J_e_ratio_min"])))),
            Figure(f"figures/{name}", "mu_OP, the designed mu, the user's and naive "
                   "eavesdropper's traces relative to open loop, and the binding constraint "
                   "over the grid; grey cells have no feasible mu; the red box (a cross for a "
                   "point) is the spec's channel; a panel constant up to rounding is one "
                   "colour with its value written on it.", "study heatmaps"),
            BulletList(("J_e is for the naive eavesdropper of the paper; a scheme-aware "
                        "eavesdropper never does worse than open loop.",
                        "The full arrays are in data.json (rows follow gamma_bar)."))]
        data = {"study": result.to_dict(), "summary": summary, "source": spec.source,
                "versions": package_versions()}
        return write_documents(tmp, blocks, data, title="eavesguard robustness study",
                               figures=[f"figures/{name}"])

    return write_folder(out, build)


def write_burst_study(out: Path | str, sweep: Any, spec: Any) -> list[str]:
    """Write the folder of a burst-length sweep: its figure, ``report.md``/``.html``, ``data.json``.

    Parameters
    ----------
    out : path
        Folder (written atomically, as :func:`write_folder`).
    sweep : design.studies.burst_sweep.BurstSweep
        The sweep (docs/theory.md §10.6).
    spec : Spec
        Its spec.
    """
    import numpy as np

    from eavesguard.reports.render.document import Figure, Table, fmt
    from eavesguard.reports.render.figures import burst_sweep_figure

    tr = sweep.trace_P_open_loop
    ok = [p for p in sweep.points if p.mu is not None]

    def build(tmp: Path) -> list[str]:
        (tmp / "figures").mkdir()
        name = "bursts.png"
        figures = []
        if ok:
            burst_sweep_figure(tmp / "figures" / name, burst=np.array([p.burst for p in ok]),
                               J_ratio=np.array([p.J / tr for p in ok]),
                               J_e_ratio=np.array([p.J_e / tr for p in ok]),
                               mu=np.array([p.mu for p in ok]), iid_burst=sweep.iid_burst)
            figures = [f"figures/{name}"]
        rows = tuple((fmt(p.burst), fmt(p.p_gb), fmt(p.p_bg), fmt(p.mu), fmt(p.J), fmt(p.J_e),
                      p.binding or "infeasible") for p in sweep.points)
        blocks: list[Block] = [
            Heading("eavesguard burst-length study", 1),
            Paragraph(f"Spec {spec.source}, plant {sweep.plant}: the design of mu against the "
                      f"mean burst length of the user's channel at the same average loss "
                      f"{fmt(sweep.mean_loss)} (bad share {fmt(sweep.bad_share)}; burst "
                      f"{fmt(sweep.iid_burst)} is the i.i.d. channel). J_e is the naive "
                      "eavesdropper's."),
            Table(("mean burst", "p_gb", "p_bg", "mu", "J", "J_e", "binding"), rows)]
        if figures:
            blocks.append(Figure(figures[0], "J, J_e and mu against the mean burst length",
                                 "burst sweep"))
        data = {"burst_study": sweep.to_dict(), "source": spec.source,
                "versions": package_versions()}
        return write_documents(tmp, blocks, data, title="eavesguard burst-length study",
                               figures=figures)

    return write_folder(out, build)
