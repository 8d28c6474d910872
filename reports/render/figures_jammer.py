"""Figures of the jammer's choice of loss rate (docs/theory.md §12).

As :mod:`reports.render.figures`, each function takes arrays read from results
(:class:`~eavesguard.design.transient.jammer.JammerResponse`) and writes one PNG; nothing of
the model is computed here.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from eavesguard.reports.render.figures import _legend, _new, _save

__all__ = ["delay_against_loss_figure", "leakage_against_loss_figure"]


def delay_against_loss_figure(path: Path, *, curves: list[tuple[str, np.ndarray, np.ndarray]],
                              critical_loss: float, title: str) -> Path:
    """Mean detection delay against the attack's loss rate ``g``, one curve per detector.

    Parameters
    ----------
    path : Path
        PNG to write.
    curves : list of (label, losses, mean delay)
        Exact mean delays given no false alarm (``nan`` where nothing is detected).
    critical_loss : float
        ``g*`` of the Shiryaev detector (a vertical line).
    title : str
    """
    fig = _new()
    ax = fig.add_subplot()
    for label, g, d in curves:
        ax.plot(g, d, marker="o", ms=3, label=label)
    ax.axvline(critical_loss, color="0.4", ls="--", lw=1, label=f"critical rate g* = "
               f"{critical_loss:.3g}")
    ax.set_yscale("log")
    ax.set_xlabel("attack loss rate g (chosen by the jammer)")
    ax.set_ylabel("mean delay (steps, given no false alarm)")
    ax.set_title(title, fontsize=9)
    _legend(fig, ax)
    return _save(fig, path)


def leakage_against_loss_figure(path: Path, *, curves: list[tuple[str, np.ndarray, np.ndarray]],
                                best: list[float], title: str) -> Path:
    """Leakage over the window against ``g``, one curve per detector, the best ``g`` marked."""
    fig = _new()
    ax = fig.add_subplot()
    for (label, g, leak), b in zip(curves, best, strict=True):
        line, = ax.plot(g, leak, marker="o", ms=3, label=label)
        ax.plot([b], [leak[int(np.argmin(np.abs(g - b)))]], marker="*", ms=10,
                color=line.get_color())
    ax.set_xlabel("attack loss rate g (chosen by the jammer; star: its best)")
    ax.set_ylabel("leakage, sum of max(0, tr P_OP - E tr P^e_k)")
    ax.set_title(title, fontsize=9)
    _legend(fig, ax)
    return _save(fig, path)
