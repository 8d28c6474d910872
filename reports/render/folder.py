"""Report folders written atomically, and what every report records.

:func:`write_folder` builds a folder in a temporary sibling and renames it into
place only when complete, so an interrupted or failing run leaves ``--out``
untouched; :func:`write_documents` writes ``report.md``, ``report.html`` and
``data.json`` (marked with :data:`MARKER_KEY`, so a later run may replace the
folder); :func:`package_versions` lists the versions behind the numbers.
Used by the design report, the reproduction and the study.

:func:`check_out` decides, before any work, whether ``--out`` may be written:

* a new or empty folder, or an earlier eavesguard report (``data.json``
  marked with :data:`MARKER_KEY`) that holds only the files eavesguard wrote
  there (listed under :data:`FILES_KEY`): yes;
* an earlier report that also holds a file the user put there: no (exit 2,
  naming the file), since replacing the folder would delete it;
* a symbolic link: followed, so the folder it points to is replaced and the
  link kept (nothing stray is left beside it);
* the current folder or one of its parents (``--out .``): no, a folder
  cannot be replaced while the shell stands in it.
"""

from __future__ import annotations

import json
import os
import platform
import shutil
import signal
import tempfile
import threading
import uuid
from collections.abc import Callable
from pathlib import Path
from typing import Any

from eavesguard.models.base.errors import SpecError
from eavesguard.models.base.validation import as_path, printable, shorten
from eavesguard.reports.cli.output import to_jsonable
from eavesguard.reports.render.document import Block, render_html, render_markdown

__all__ = ["MARKER_KEY", "FILES_KEY", "check_out", "write_folder", "write_documents",
           "package_versions"]

#: Key of ``data.json`` that marks a folder written by eavesguard (safe to replace).
MARKER_KEY = "eavesguard_report"
#: Key of ``data.json`` listing the files eavesguard wrote into the folder.
FILES_KEY = "eavesguard_files"
#: Files of a report written before :data:`FILES_KEY` existed.
_LEGACY_FILES = ("report.md", "report.html", "data.json")
_LEGACY_FIGURES = (".png", ".svg", ".pdf")


def _user_files(out: Path, data: dict) -> list[str]:
    """Files under ``out`` that eavesguard did not write there (relative paths)."""
    listed = data.get(FILES_KEY)
    ours = set(listed) if isinstance(listed, list) else None
    extra = []
    for dirpath, dirnames, filenames in os.walk(out):
        rel = Path(dirpath).relative_to(out)
        for name in filenames + [d for d in dirnames if Path(dirpath, d).is_symlink()]:
            path = (rel / name).as_posix()
            if ours is not None:
                mine = path in ours
            else:
                mine = path in _LEGACY_FILES or (rel.parts[:1] == ("figures",) and len(
                    rel.parts) == 1 and Path(name).suffix in _LEGACY_FIGURES)
            if not mine:
                extra.append(path)
    return sorted(extra)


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


def _probe_writable(parent: Path, given: str) -> None:
    """Refuse before any computation when no folder can be made in ``parent`` (a read-only
    or pseudo file system such as /proc): the report is written there at the end."""
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".eavesguard-probe-", dir=parent))
    except OSError as exc:
        raise SpecError(f"--out {given}: cannot write in {shorten(str(parent))} "
                        f"({exc.strerror or exc}); choose a writable folder") from None


def check_out(out: Path | str) -> Path:
    """The folder a report may be written to (a symbolic link followed), or a one-line refusal.

    Raises
    ------
    SpecError
        The parent is missing or not writable, ``out`` is a file, the current folder or one
        of its parents, a folder with other contents, or an earlier report
        holding files eavesguard did not write.
    """
    out = Path(as_path(out, "out (the output folder)"))
    given = shorten(printable(str(out)))
    if out.is_symlink():
        out = out.resolve()  # replace the folder the link points to, keep the link
    out = Path(os.path.abspath(out))
    cwd = Path.cwd().resolve()
    if out.resolve() == cwd or out.resolve() in cwd.parents:
        raise SpecError(f"--out {given} is the current folder or one of its parents, which a "
                        "report cannot replace while you stand in it; run from its parent "
                        "folder (cd ..) or give another --out")
    parent = out.parent
    if not parent.is_dir():
        raise SpecError(f"--out {given}: the parent folder {shorten(str(parent))} does not "
                        "exist or is not a folder; create it or choose another --out")
    if out.exists() and not out.is_dir():
        raise SpecError(f"--out {given} exists and is not a folder; choose a folder name")
    _probe_writable(parent, given)
    if out.is_dir() and any(out.iterdir()):
        try:
            data = json.loads((out / "data.json").read_text(encoding="utf-8"))
            marked = isinstance(data, dict) and bool(data.get(MARKER_KEY))
        except (OSError, ValueError):
            marked = False
        if not marked:
            raise SpecError(f"--out {given} is a folder with other contents (not an eavesguard "
                            "report); choose a new or empty folder")
        extra = _user_files(out, data)
        if extra:
            named = ", ".join(shorten(e, 60) for e in extra[:3]) + (
                f" and {len(extra) - 3} more" if len(extra) > 3 else "")
            raise SpecError(f"--out {given} is an earlier eavesguard report that also holds "
                            f"files it did not write ({named}); replacing the report would "
                            "delete them: move them out or choose another --out")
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
        denied, the current folder), is a non-empty folder that is not an
        eavesguard report, or is one holding files eavesguard did not write
        (:func:`check_out`).
    """
    out = check_out(out)
    parent = out.parent
    with _TermGuard() as guard:
        try:
            tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=parent))
        except OSError as exc:
            raise SpecError(f"--out {shorten(str(out))}: cannot write in "
                            f"{shorten(str(parent))} ({exc.strerror or exc}); choose a writable "
                            "folder") from None
        try:
            files = build(tmp)
            _share_modes(tmp)
            check_out(out)  # again: a file the user put there during the work is kept too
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
    files = ["report.md", "report.html", "data.json"] + figures
    data[FILES_KEY] = files  # what a later --out over this folder may replace
    (tmp / "report.md").write_text(render_markdown(blocks), encoding="utf-8")
    (tmp / "report.html").write_text(render_html(blocks, title=title), encoding="utf-8")
    text = json.dumps(to_jsonable(data), indent=1, allow_nan=False)
    (tmp / "data.json").write_text(text + "\n", encoding="utf-8")
    return files
