"""The one progress bar of the long commands (report, reproduce, study, threshold, simulate,
attack).

The layers report progress through a plain callback ``progress(done, total)``
(``progress(done, total, label)`` where the work has named parts, such as the
report's sections: the bar then shows the part at work);
:func:`progress_bar` turns it into a `tqdm <https://tqdm.github.io>`_ bar on
standard error.  The command line shows it only when standard error is a
terminal, never with ``--json`` or ``--no-progress``, and always with
``--progress`` (:func:`wants_progress`), so piped and tested output never
changes.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

__all__ = ["ProgressBar", "progress_bar", "add_progress_argument", "wants_progress",
           "close_open_bars"]

#: tqdm's layout without ``n/total`` and rate (weighted bars: the units are no count).
WEIGHTED_FORMAT = "{desc}: {percentage:3.0f}%|{bar}| [{elapsed}<{remaining}]"
#: Bars drawn and not yet closed (closed by :func:`close_open_bars` before an interrupt's line).
_OPEN: list[ProgressBar] = []


class ProgressBar:
    """A ``progress(done, total)`` callback drawing one tqdm bar (created on first call).

    Parameters
    ----------
    desc : str
        Label in front of the bar.
    enabled : bool
        ``False``: every call does nothing.
    counts : bool
        Show ``done/total`` (items such as paths); ``False`` for weights that only
        make the percentage and the estimate honest (the report's sections).
    """

    def __init__(self, desc: str, *, enabled: bool, counts: bool = True) -> None:
        self.desc, self.enabled, self.counts = desc, enabled, counts
        self._bar: Any = None
        self._label: str | None = None

    def __call__(self, done: int, total: int, label: str | None = None) -> None:
        """Move the bar to ``done`` of ``total``; ``label`` names the part now at work."""
        if not self.enabled:
            return
        if self._bar is None:
            from tqdm import tqdm

            _OPEN.append(self)  # before: an interrupt can land inside tqdm's first draw
            fmt = None if self.counts else WEIGHTED_FORMAT
            self._bar = tqdm(total=total, desc=self._desc(label), file=sys.stderr,
                             leave=True, dynamic_ncols=True, mininterval=0.2, bar_format=fmt)
        elif label != self._label:
            self._bar.set_description_str(self._desc(label))  # drawn: the part is named
        self._label = label
        self._bar.update(done - self._bar.n)

    def _desc(self, label: str | None) -> str:
        return self.desc if label is None else f"{self.desc}: {label}"

    def close(self) -> None:
        """Finish the bar (its last state stays on screen, and the line ends)."""
        bar, self._bar = self._bar, None
        drawn = self in _OPEN
        if drawn:
            _OPEN.remove(self)
        if bar is not None:
            bar.close()
        elif drawn:  # interrupted inside tqdm's first draw: end the line it drew
            sys.stderr.write("\n")


def close_open_bars() -> None:
    """Close every bar still drawn, so that a following line starts on a line of its own.

    The command line calls it before ``eavesguard: interrupted``: an interrupt
    can reach the line before a bar's own clean-up has ended its line.
    """
    for bar in list(_OPEN):
        try:
            bar.close()
        except Exception:  # noqa: BLE001 - a broken bar must not hide the interrupt's line
            pass


@contextmanager
def progress_bar(desc: str, *, enabled: bool, counts: bool = True) -> Iterator[ProgressBar]:
    """A :class:`ProgressBar` that is closed on leaving the block, also on errors."""
    bar = ProgressBar(desc, enabled=enabled, counts=counts)
    try:
        yield bar
    finally:
        bar.close()


def add_progress_argument(p: argparse.ArgumentParser) -> None:
    """``--progress`` / ``--no-progress`` (default: a bar when standard error is a terminal)."""
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress bar on stderr (default: when stderr is a terminal and "
                        "--json is not given)")


def wants_progress(args: argparse.Namespace) -> bool:
    """Whether a command shows its bar: ``--progress`` forces it, ``--json`` turns it off."""
    if getattr(args, "progress", None) is not None:
        return bool(args.progress)
    return not getattr(args, "json", False) and sys.stderr.isatty()
