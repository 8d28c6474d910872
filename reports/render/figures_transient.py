"""Figures of the transient through the attack (docs/theory.md §9).

fig:esterrordirect as an expectation over alarm times instead of one run.

Like :mod:`reports.render.figures`, each function takes arrays read from results
(:class:`models.expectations.transient_window.TransientExpectation`, Monte Carlo samples) and
writes one PNG; nothing of the model is computed here.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from eavesguard.reports.render.figures import _ERR, _legend, _new, _save

__all__ = ["transient_figure", "attack_view"]


def attack_view(k: np.ndarray, attack_time: int, window: int) -> tuple[float, float]:
    """The x range of the transient figure: the attack window with a margin on each side.

    ``max(2, window // 5)`` steps before the attack and after the window's last step
    ``attack_time + window - 1``, within the steps drawn.
    """
    pad = max(2, window // 5)
    lo = max(float(k[0]), attack_time - pad)
    hi = min(float(k[-1]), attack_time + window - 1 + pad)
    return (lo, hi) if hi > lo else (float(k[0]), float(k[-1]))


def _fit_y(ax, k: np.ndarray, curves, level: float | None) -> None:
    """y limits from the curves' values inside the x range (and the open-loop level);
    ``level`` ``None`` (an unstable plant, a log axis): from the smallest to the largest."""
    lo, hi = ax.get_xlim()
    inside = (k >= lo) & (k <= hi)
    vals = [np.asarray(c)[inside] for c in curves]
    extra = [] if level is None else [np.array([level])]
    vals = np.concatenate([v[np.isfinite(v)] for v in vals] + extra)
    if level is None:
        pos = vals[vals > 0]
        ax.set_ylim(float(pos.min()) / 1.5, float(pos.max()) * 1.5)
        return
    top, bottom = float(vals.max()), min(0.0, float(vals.min()))
    ax.set_ylim(bottom, top + 0.05 * (top - bottom))


def transient_figure(path: Path, *, trace_legit: np.ndarray, trace_eaves: np.ndarray,
                     trace_open_loop: float | None, attack_time: int, window: int,
                     alarm_pmf: np.ndarray, title: str,
                     band_legit: tuple[np.ndarray, np.ndarray] | None = None,
                     band_eaves: tuple[np.ndarray, np.ndarray] | None = None,
                     band_paths: int | None = None, start: int = 0) -> Path:
    """Exact ``E tr P_k`` and ``E tr P^e_k`` through the attack, with optional Monte Carlo bands.

    Parameters
    ----------
    path : Path
        PNG to write.
    trace_legit, trace_eaves : (steps,) ndarray
        Exact expectations (user, naive eavesdropper).
    trace_open_loop : float or None
        ``tr P_OP``; ``None`` for an unstable plant (no line, a log axis, §13).
    attack_time, window : int
        The attack and the window of the metrics (shaded).
    alarm_pmf : (steps,) ndarray
        ``P(tau = k)``, drawn as its CDF on a second axis.
    band_legit, band_eaves : ((steps,), (steps,)) ndarray pairs, optional
        10 % and 90 % quantiles over simulated paths of the per-step squared errors.
    band_paths : int, optional
        Number of simulated paths behind the bands (legend).
    start : int, optional
        First step computed (the paper's figure starts 50 steps before the attack).
        The axes zoom on the attack window (:func:`attack_view`), y fitted to it.
    """
    k = np.arange(trace_legit.size)
    sl = slice(start, None)
    k, trace_legit, trace_eaves = k[sl], trace_legit[sl], trace_eaves[sl]
    cdf = np.cumsum(alarm_pmf)[sl]
    band_legit = None if band_legit is None else (band_legit[0][sl], band_legit[1][sl])
    band_eaves = None if band_eaves is None else (band_eaves[0][sl], band_eaves[1][sl])
    fig = _new((8.0, 5.2))
    ax = fig.add_subplot()
    ax.axvspan(attack_time, attack_time + window - 1, color="0.92", lw=0,
               label=f"window: {window} steps from the attack")
    for band, color, who in ((band_legit, "tab:blue", "user"),
                             (band_eaves, "tab:orange", "eavesdropper")):
        if band is not None:
            ax.fill_between(k, band[0], band[1], color=color, alpha=0.22, lw=0,
                            label=f"{who}: 10-90 % of paths (Monte Carlo, {band_paths} paths)")
    ax.plot(k, trace_legit, color="tab:blue", lw=1.8, label=r"user $E\,$tr$P_k$ (exact)")
    ax.plot(k, trace_eaves, color="tab:orange", lw=1.8, ls="-.",
            label=r"naive eavesdropper $E\,$tr$P^e_k$ (exact)")
    if trace_open_loop is not None:
        ax.axhline(trace_open_loop, color="black", ls="--", lw=1,
                   label=r"tr $P_{OP}$ (open loop)")
    else:  # an unstable plant: the eavesdropper's error grows like rho(A)^(2k) (§13)
        ax.set_yscale("log")
    ax.axvline(attack_time, color="tab:red", lw=1.2, label=f"attack time {attack_time}")
    ax.set_xlabel("time step k (samples)")
    ax.set_ylabel(_ERR)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.set_xlim(*attack_view(k, attack_time, window))
    bands = [b for pair in (band_legit, band_eaves) if pair is not None for b in pair]
    _fit_y(ax, k, (trace_legit, trace_eaves, *bands), trace_open_loop)
    top = ax.twinx()
    top.plot(k, cdf, color="tab:green", lw=1.2, ls=":",
             label=r"$P(\tau \leq k)$, alarm by step k (right axis)")
    top.set_ylabel("probability (dimensionless)")
    top.set_ylim(0.0, 1.02)
    for handle, label in zip(*top.get_legend_handles_labels(), strict=True):
        ax.plot([], [], color=handle.get_color(), ls=handle.get_linestyle(), label=label)
    _legend(fig, ax)
    return _save(fig, path)
