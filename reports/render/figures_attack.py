"""Figures of the report section "Against an eavesdropper who knows the scheme".

Like :mod:`reports.render.figures` (whose helpers they use): arrays in, one PNG out,
nothing of the model computed here.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from eavesguard.reports.render.figures import _ERR, _legend, _new, _save

__all__ = ["error_after_switch", "error_against_mu"]


def error_after_switch(path: Path, *, s: np.ndarray, series: Sequence[tuple[str, np.ndarray, dict]],
                       certificate: np.ndarray, trace_open_loop: float, title: str,
                       labelled: np.ndarray | None = None) -> Path:
    """Error against steps after the switch, with ``L_K(s)``, ``L_lab(s)`` and ``tr P_OP``.

    ``certificate`` is the full-information floor ``L_K`` at each step; ``labelled``
    (optional) the labelled floor ``L_lab`` at each step (docs/theory.md §5.3), the
    certified floor of every eavesdropper without the key.
    """
    fig = _new()
    ax = fig.add_subplot()
    for label, values, style in series:
        ax.plot(s, values, label=label, **{"lw": 1.2, **style})
    if labelled is not None:
        ax.plot(s, labelled, color="black", lw=2,
                label=r"certified floor $L_{lab}(s)$ (labelled eavesdropper; every "
                      "eavesdropper without the key)")
    ax.plot(s, certificate, color="black", lw=1.5, ls=":" if labelled is not None else "-",
            label=r"full-information floor $L_K(s)$ (weaker)")
    ax.axhline(trace_open_loop, color="grey", ls="--", lw=1, label=r"tr $P_{OP}$ (open loop)")
    ax.set_xlabel("steps after the switch s (samples)")
    ax.set_ylabel("mean " + _ERR)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    _legend(fig, ax)
    return _save(fig, path)


def error_against_mu(path: Path, *, curves: Sequence[tuple[str, np.ndarray, np.ndarray, dict]],
                     trace_open_loop: float, title: str) -> Path:
    """Errors against the share of non-real packets ``mu``.

    ``curves`` hold ``(label, mu, y, matplotlib style)``.
    """
    fig = _new()
    ax = fig.add_subplot()
    for label, mu, y, style in curves:
        ax.plot(mu, y, label=label, **{"lw": 1.5, "marker": "o", "ms": 3, **style})
    ax.axhline(trace_open_loop, color="grey", ls="--", lw=1, label=r"tr $P_{OP}$ (open loop)")
    ax.set_xlabel(r"share of non-real packets $\mu$ (dimensionless)")
    ax.set_ylabel("steady " + _ERR)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    _legend(fig, ax)
    return _save(fig, path)
