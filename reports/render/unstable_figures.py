"""The figure of the unstable-plant report (docs/theory.md §13): errors against ``s``, log scale.

Like :mod:`eavesguard.reports.render.figures` it takes arrays read from result
objects and writes one PNG (Agg backend, no ``pyplot`` state).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from eavesguard.reports.render.figures import DPI  # noqa: E402

__all__ = ["errors_after_switch_log"]


def errors_after_switch_log(path: Path, *, s: np.ndarray,
                            curves: Sequence[tuple[str, np.ndarray, dict]],
                            bands: Sequence[tuple[str, np.ndarray, np.ndarray, np.ndarray, dict]],
                            floor: np.ndarray | None, user: float | None,
                            title: str) -> Path:
    """Each eavesdropper's error against the steps since the switch ``s``, log scale.

    Parameters
    ----------
    path : Path
        PNG to write.
    s : (T,) ndarray
        ``1 .. T``.
    curves : sequence of (label, values, style)
        Closed forms (lines).
    bands : sequence of (label, mean, lo, hi, style)
        Measured errors with their 95 % intervals (markers and a band).
    floor : (T,) ndarray or None
        The certified decoy floor ``L_lab(s)``.
    user : float or None
        The user's steady ``J`` (a horizontal line), ``None`` when it diverges.
    title : str
    """
    fig = Figure(figsize=(7.0, 5.2), layout="constrained")
    ax = fig.add_subplot()
    for label, values, style in curves:
        ax.semilogy(s, values, label=label, **{"lw": 1.6, **style})
    for label, mean, lo, hi, style in bands:
        color = style.get("color")
        ax.semilogy(s, mean, ls="none", marker=style.get("marker", "o"), ms=3.5, color=color,
                    label=label)
        ax.fill_between(s, np.maximum(lo, mean * 1e-3), hi, color=color, alpha=0.15, lw=0)
    if floor is not None:
        ax.semilogy(s, floor, color="black", lw=2.2,
                    label=r"certified decoy floor $L_{lab}(s)$ (every eavesdropper without the "
                          "key)")
    if user is not None:
        ax.axhline(user, color="tab:blue", ls=":", lw=1.5, label=f"user J = {user:.4g} (bounded)")
    ax.set_xlabel("steps since the switch s (samples)")
    ax.set_ylabel("expected squared error (state units)$^2$")
    ax.set_title(title)
    ax.set_xlim(float(s[0]), float(s[-1]))
    ax.grid(alpha=0.3, which="both")
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=1, fontsize=8, frameon=False)
    out = Path(path)
    fig.savefig(out, dpi=DPI, format="png")
    return out
