"""The design report of ``eavesguard report``: Markdown, HTML, figures and data.

:func:`build_report` calls the model and design layers, reads their result
objects and lays them out (it does no mathematics of its own).  The
sections live in :mod:`reports.document.sections.steady` and
:mod:`reports.document.sections.dynamics`; each returns
blocks for the document and a JSON-ready dict for ``data.json``, whose
numbers are exactly those the document shows.

A report folder is written atomically (:func:`~eavesguard.reports.render.folder.write_folder`):
everything goes to a temporary folder beside ``--out`` that is renamed into
place only when complete, so an interrupted or failing run leaves ``--out``
untouched.

Imports go one way: this module imports the sections, which import
:mod:`._context` (what they share) and :mod:`.folder`; none imports back.
"""

from __future__ import annotations

import datetime as _dt
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

from eavesguard.models.base.records import record_dict
from eavesguard.reports.document.context import Context, ReportOptions
from eavesguard.reports.document.sections import attack
from eavesguard.reports.document.sections import dynamics as dyn
from eavesguard.reports.document.sections import steady as sections
from eavesguard.reports.document.sections.jammer import section_jammer
from eavesguard.reports.document.sections.transient import section_transient
from eavesguard.reports.document.timed import run_sections, section_weight
from eavesguard.reports.render.document import Block, Heading, Paragraph
from eavesguard.reports.render.folder import (
    MARKER_KEY,
    package_versions,
    write_documents,
    write_folder,
)

__all__ = ["ReportOptions", "ReportResult", "write_folder", "build_report",
           "package_versions", "MARKER_KEY"]

#: The sections of the report, in order: (key in data.json, function).
SECTIONS = (("spec", sections.section_spec),
            ("steady_state", sections.section_steady_state),
            ("design", sections.section_design), ("curves", sections.section_curves),
            ("relative", sections.section_relative),
            ("detection", dyn.section_detection),
            ("closed_loop", dyn.section_closed_loop),
            ("transient", section_transient),
            ("jammer", section_jammer),
            ("attack", attack.section_attack),
            ("limits", sections.section_limits),
            ("reproducibility", sections.section_reproducibility))

@dataclass(frozen=True)
class ReportResult:
    """What :func:`build_report` wrote.

    Attributes
    ----------
    out : Path
        The report folder.
    files : tuple of str
        Files written, relative to ``out``.
    notes : tuple of str
        Parts omitted or degraded, and why.
    seconds : float
        Wall time.
    timings : dict of str to float
        Wall seconds of each section, in order (``benchmarks/report.md``).
    """

    out: Path
    files: tuple[str, ...]
    notes: tuple[str, ...]
    seconds: float = field(compare=False)
    timings: dict[str, float] = field(default_factory=dict, compare=False)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of the fields."""
        return record_dict(self)

    def __str__(self) -> str:
        figures = sum(f.startswith("figures/") for f in self.files)
        return (f"wrote {self.out}/report.html, report.md, data.json and {figures} figures "
                f"in {self.seconds:.1f} s")


def build_report(spec: Any, out: Path | str, options: ReportOptions | None = None, *,
                 progress: Callable[..., None] | None = None) -> ReportResult:
    """Build the design report of a spec into the folder ``out``.

    Parameters
    ----------
    spec : models.specfile.Spec
        The specification (``load_spec(None)`` is the paper example).
    out : path
        Report folder (created, or an earlier report replaced, atomically).
    options : ReportOptions, optional
        Monte Carlo and threshold sampling sizes and the seed.
    progress : callable, optional
        ``progress(done, total, name)`` as each section starts and at the end, in weights
        of expected cost (:func:`~eavesguard.reports.document.timed.run_sections`).

    Returns
    -------
    ReportResult
    """
    options = options or ReportOptions()
    start = time.perf_counter()
    holder: dict[str, Any] = {}

    def build(tmp: Path) -> list[str]:
        (tmp / "figures").mkdir()
        ctx = Context(spec=spec, options=options, figdir=tmp / "figures")
        blocks: list[Block] = [Heading("eavesguard design report", 1)]
        data: dict[str, Any] = {"generated": _dt.datetime.now(_dt.UTC).isoformat(
            timespec="seconds"), "versions": package_versions()}

        def step(name: str, fn: Callable[[Context], tuple[list[Block], dict]]) -> None:
            b, data[name] = fn(ctx)
            blocks.extend(b)

        holder["timings"] = run_sections(
            [(name, section_weight(name, spec, options), partial(step, name, fn))
             for name, fn in SECTIONS], progress)
        notes = ctx.notes
        summary_blocks, data["summary"] = sections.summary(data)
        blocks[1:1] = [Paragraph(sections.intro_text(ctx)), *summary_blocks]
        data["notes"] = list(notes)
        data["seed"] = ctx.seed
        holder["notes"] = tuple(notes)
        return write_documents(tmp, blocks, data, title="eavesguard design report",
                               figures=[f"figures/{p}" for p in ctx.figures])

    files = write_folder(out, build)
    return ReportResult(out=Path(out), files=tuple(files), notes=holder["notes"],
                        seconds=time.perf_counter() - start, timings=holder["timings"])
