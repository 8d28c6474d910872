"""The design report of ``eavesguard report``: Markdown, HTML, figures and data.

:func:`build_report` calls the model and design layers, reads their result
objects and lays them out (it does no mathematics of its own).  The
sections live in :mod:`reports.report_sections` and
:mod:`reports.report_dynamics`; each returns
blocks for the document and a JSON-ready dict for ``data.json``, whose
numbers are exactly those the document shows.

A report folder is written atomically (:func:`write_folder`): everything
goes to a temporary folder beside ``--out`` that is renamed into place only
when complete, so an interrupted or failing run leaves ``--out`` untouched.

Pieces that other parts of the toolkit provide (the Monte Carlo engine, the
detector and its threshold design, the design of ``mu``) are optional: when
one is not installed the report omits what needs it and says so.
"""

from __future__ import annotations

import datetime as _dt
import importlib
import json
import os
import platform
import shutil
import signal
import tempfile
import threading
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from eavesguard.models.errors import SpecError

from .html import Block, Heading, Paragraph, render_html, render_markdown
from .output import to_jsonable

__all__ = ["ReportOptions", "ReportResult", "write_folder", "build_report", "write_study",
           "optional", "package_versions", "MARKER_KEY"]

#: Key of ``data.json`` that marks a folder written by eavesguard (safe to replace).
MARKER_KEY = "eavesguard_report"


def optional(module: str, attr: str) -> Any:
    """``module.attr`` if that module exists and defines it, else ``None``.

    Only a missing module or attribute counts as "not available"; an error
    inside an existing module propagates.
    """
    try:
        mod = importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if exc.name is not None and module.startswith(exc.name):
            return None
        raise
    return getattr(mod, attr, None)


def package_versions() -> dict[str, str]:
    """Versions of Python and of the packages behind the numbers."""
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": platform.python_version()}
    for name in ("eavesguard", "numpy", "scipy", "cvxpy", "clarabel", "control", "matplotlib",
                 "dask", "distributed"):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "not installed"
    return out


@dataclass(frozen=True)
class ReportOptions:
    """Sizes and seeds of the sampled parts of a report.

    Parameters
    ----------
    paths : int
        Monte Carlo paths of the closed-loop simulations.
    threshold_paths : int, optional
        Pre-change paths of the sampled threshold design (default: the spec's
        ``detector.paths``, so that the report's ``h`` is the one
        ``eavesguard design`` gives; its seed is always ``detector.seed``).
    seed : int, optional
        Root seed (default: the spec's ``simulation.seed``).
    mu_points : int
        Points of the ``mu`` axis of the curves.
    after_attack : int
        Steps simulated after the attack time.
    """

    paths: int = 2000
    threshold_paths: int | None = None
    seed: int | None = None
    mu_points: int = 201
    after_attack: int = 300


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
    """

    out: Path
    files: tuple[str, ...]
    notes: tuple[str, ...]
    seconds: float = field(compare=False)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {"out": str(self.out), "files": list(self.files), "notes": list(self.notes),
                "seconds": self.seconds}


def _check_out(out: Path) -> Path:
    out = Path(out)
    parent = out.absolute().parent
    if not parent.is_dir():
        raise SpecError(f"--out {out}: the parent folder {parent} does not exist or is not a "
                        "folder; create it or choose another --out")
    if out.exists() and not out.is_dir():
        raise SpecError(f"--out {out} exists and is not a folder; choose a folder name")
    if out.is_dir() and any(out.iterdir()):
        try:
            marked = bool(json.loads((out / "data.json").read_text(encoding="utf-8"))
                          .get(MARKER_KEY))
        except (OSError, ValueError, AttributeError):
            marked = False
        if not marked:
            raise SpecError(f"--out {out} is a folder with other contents (not an eavesguard "
                            "report); choose a new or empty folder")
    return out


class _TermGuard:
    """Turn SIGTERM into ``SystemExit(143)`` in the main thread while a report is written.

    Python's default SIGTERM action kills the process at once, leaving the
    temporary folder behind; raised as an exception instead, it runs the
    clean-up of :func:`write_folder`.  While the finished folder is being
    renamed into place (:meth:`committing`) the signal is held and raised
    right after, so a report is never half replaced.  The previous handler
    is restored on exit; a SIGTERM that was ignored stays ignored, and off the
    main thread nothing is installed (signals are only delivered there).
    """

    def __init__(self) -> None:
        self.installed = False
        self.holding = False
        self.pending = False
        self.previous: Any = None

    def _handler(self, signum: int, frame: Any) -> None:
        if self.holding:
            self.pending = True
            return
        raise SystemExit(128 + signum)

    def __enter__(self) -> _TermGuard:
        if threading.current_thread() is threading.main_thread():
            current = signal.getsignal(signal.SIGTERM)
            if current is signal.SIG_DFL:
                self.previous = current
                signal.signal(signal.SIGTERM, self._handler)
                self.installed = True
        return self

    def __exit__(self, *exc: Any) -> None:
        if self.installed:
            signal.signal(signal.SIGTERM, self.previous)

    def hold(self) -> None:
        """Hold SIGTERM (during the renames)."""
        self.holding = True

    def release(self) -> None:
        """Stop holding; a SIGTERM that arrived meanwhile is raised now."""
        self.holding = False
        if self.pending:
            self.pending = False
            raise SystemExit(128 + signal.SIGTERM)


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _share_modes(root: Path) -> None:
    """Give ``root`` and everything in it the modes of a folder made by ``mkdir``/``open``.

    ``tempfile.mkdtemp`` creates the folder with mode 0700, which the rename
    would keep; a report is meant to be handed on, so folders get
    ``0o777 & ~umask`` and files ``0o666 & ~umask``.
    """
    mask = _umask()
    dmode, fmode = 0o777 & ~mask, 0o666 & ~mask
    for dirpath, _dirnames, filenames in os.walk(root):
        os.chmod(dirpath, dmode)
        for f in filenames:
            os.chmod(os.path.join(dirpath, f), fmode)


def write_folder(out: Path | str, build: Callable[[Path], list[str]]) -> list[str]:
    """Write a report folder atomically.

    ``build(tmp)`` writes every file into the temporary folder ``tmp`` (beside
    ``out``, on the same file system) and returns their relative paths; only
    then is ``tmp`` renamed to ``out`` (replacing an earlier eavesguard report
    there).  On any error, an interrupt or a SIGTERM (raised as
    ``SystemExit(143)``, see :class:`_TermGuard`), ``tmp`` is removed and
    ``out`` is left as it was.  The folder gets the usual modes
    (``0o777 & ~umask``, files ``0o666 & ~umask``), not ``mkdtemp``'s 0700.

    Raises
    ------
    SpecError
        ``out`` cannot be written (parent missing, not a folder, permission
        denied) or is a non-empty folder that is not an eavesguard report.
    """
    out = _check_out(Path(out))
    parent = out.absolute().parent
    with _TermGuard() as guard:
        try:
            tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=parent))
        except OSError as exc:
            raise SpecError(f"--out {out}: cannot write in {parent} ({exc.strerror or exc}); "
                            "choose a writable folder") from None
        try:
            files = build(tmp)
            _share_modes(tmp)
            guard.hold()
            if out.exists():
                old = parent / f".{out.name}.old-{uuid.uuid4().hex[:8]}"
                os.replace(out, old)
                os.replace(tmp, out)
                shutil.rmtree(old, ignore_errors=True)
            else:
                os.replace(tmp, out)
        except BaseException:
            guard.hold()  # a SIGTERM during the clean-up waits for it
            shutil.rmtree(tmp, ignore_errors=True)
            guard.release()
            raise
        guard.release()
    return files


def write_documents(tmp: Path, blocks: list[Block], data: dict[str, Any], *, title: str,
                    figures: list[str]) -> list[str]:
    """Write ``report.md``, ``report.html`` and ``data.json`` into ``tmp``."""
    data = dict(data)
    data[MARKER_KEY] = True
    (tmp / "report.md").write_text(render_markdown(blocks), encoding="utf-8")
    (tmp / "report.html").write_text(render_html(blocks, title=title), encoding="utf-8")
    text = json.dumps(to_jsonable(data), indent=1, allow_nan=False)
    (tmp / "data.json").write_text(text + "\n", encoding="utf-8")
    return ["report.md", "report.html", "data.json"] + figures


def build_report(spec: Any, out: Path | str, options: ReportOptions | None = None, *,
                 progress: Callable[[str], None] | None = None) -> ReportResult:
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
        Called with the name of each section as it starts.

    Returns
    -------
    ReportResult
    """
    from . import report_dynamics as dyn
    from . import report_sections as sections

    section_list = [("spec", sections.section_spec),
                    ("steady_state", sections.section_steady_state),
                    ("design", sections.section_design), ("curves", sections.section_curves),
                    ("relative", sections.section_relative),
                    ("detection", dyn.section_detection),
                    ("closed_loop", dyn.section_closed_loop),
                    ("limits", sections.section_limits),
                    ("reproducibility", sections.section_reproducibility)]

    options = options or ReportOptions()
    start = time.perf_counter()
    holder: dict[str, Any] = {}

    def build(tmp: Path) -> list[str]:
        (tmp / "figures").mkdir()
        ctx = sections.Context(spec=spec, options=options, figdir=tmp / "figures")
        blocks: list[Block] = [Heading("eavesguard design report", 1)]
        data: dict[str, Any] = {"generated": _dt.datetime.now(_dt.UTC).isoformat(
            timespec="seconds"), "versions": package_versions()}
        for name, fn in section_list:
            if progress is not None:
                progress(name)
            b, d = fn(ctx)
            blocks.extend(b)
            data[name] = d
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
                        seconds=time.perf_counter() - start)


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

    from . import figures
    from .html import BulletList, Figure, Table, fmt

    tr = result.trace_P_open_loop
    nb, ne = result.mu.shape
    counts = {b: int((result.binding == b).sum()) for b in
              ("budget", "confidentiality", "none", "infeasible")}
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
                               binding=result.binding)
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
                   "over the grid; grey cells have no feasible mu.", "study heatmaps"),
            BulletList(("J_e is for the naive eavesdropper of the paper; a scheme-aware "
                        "eavesdropper never does worse than open loop.",
                        "The full arrays are in data.json (rows follow gamma_bar)."))]
        data = {"study": result.to_dict(), "summary": summary, "source": spec.source,
                "versions": package_versions()}
        return write_documents(tmp, blocks, data, title="eavesguard robustness study",
                               figures=[f"figures/{name}"])

    return write_folder(out, build)
