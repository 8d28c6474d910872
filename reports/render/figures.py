"""Matplotlib figures of the reports (Agg backend, PNG at a modest dpi).

Each function takes arrays read from result objects (it computes nothing
of the model) and writes one PNG.  The figures use ``matplotlib.figure.Figure``
directly, without ``pyplot``'s global state, and ``constrained_layout`` so
labels never overlap; every axis is labelled with its unit, and every
figure has a legend.  Squared estimation errors are in the state's units
squared, written ``(state units)^2``.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from eavesguard.models.base.choices import Binding  # noqa: E402

__all__ = ["j_vs_mu", "relative_performance", "moving_average_figure", "posterior_figure",
           "delay_histogram", "closed_loop_traces", "study_heatmaps", "DPI", "integer_bins",
           "constant_value", "CONSTANT_RTOL", "MAX_BINS"]

#: Resolution of the saved PNGs.
DPI = 110
_SIZE = (7.0, 5.0)
_ERR = "squared error (state units)$^2$"


def _new(size: tuple[float, float] = _SIZE) -> Figure:
    return Figure(figsize=size, layout="constrained")


def _legend(fig: Figure, ax) -> None:
    """Legend below the axes (outside them, so it never hides a curve)."""
    handles, labels = ax.get_legend_handles_labels()
    ncols = 1 if max((len(label) for label in labels), default=0) > 48 else 2
    fig.legend(handles, labels, loc="outside lower center", ncols=ncols, fontsize=8,
               frameon=False)


def _save(fig: Figure, path: Path | None) -> Path:
    """Write ``fig`` as a PNG to ``path``; ``None``: return the figure (``.plot()`` of a result)."""
    if path is None:
        return fig  # type: ignore[return-value]  # drawn for a notebook, not written
    path = Path(path)
    fig.savefig(path, dpi=DPI, format="png")
    return path


def j_vs_mu(path: Path, *, mu: np.ndarray, J: np.ndarray, J_e: np.ndarray, trace_open_loop: float,
            mu_open_loop: float, budget: float | None, mu_design: float | None,
            title: str, feasible: tuple[float, float] | None = None,
            J_label: str = r"$J(\mu)$ user (Lemma 2)",
            J_e_label: str = r"$J_e(\mu)$ naive eavesdropper (Lemma 3)",
            mu_open_loop_label: str = "Theorem 1",
            extra: Sequence[tuple[str, np.ndarray, dict]] = ()) -> Path:
    """``J(mu)`` and ``J_e(mu)`` with ``tr P_OP``, ``mu_OP``, the budget and the design.

    ``extra`` adds thinner curves ``(label, values, matplotlib style)``, e.g. the
    nominal-midpoint curves next to the worst-case ones of a robust design.
    """
    fig = _new()
    ax = fig.add_subplot()
    ax.plot(mu, J, color="tab:blue", lw=2, label=J_label)
    ax.plot(mu, J_e, color="tab:orange", lw=2, ls="-.", label=J_e_label)
    for label, values, style in extra:
        ax.plot(mu, values, label=label, **{"lw": 1, **style})
    ax.axhline(trace_open_loop, color="black", ls="--", lw=1, label=r"tr $P_{OP}$ (open loop)")
    if budget is not None:
        ax.axhline(budget * trace_open_loop, color="tab:green", ls=":", lw=1.5,
                   label=f"user budget {budget:g} tr $P_{{OP}}$")
    ax.axvline(mu_open_loop, color="tab:red", ls="--", lw=1,
               label=rf"$\mu_{{OP}}$ = {mu_open_loop:.4f} ({mu_open_loop_label})")
    if feasible is not None and feasible[0] < feasible[1]:
        ax.axvspan(feasible[0], feasible[1], color="tab:green", alpha=0.12,
                   label="admissible mu (budget and confidentiality)")
    if mu_design is not None:
        ax.axvline(mu_design, color="tab:purple", lw=1.5,
                   label=rf"designed $\mu$ = {mu_design:.4f}")
    ax.set_xlabel(r"probability of sending noise $\mu$ (dimensionless)")
    ax.set_ylabel("expected " + _ERR)
    ax.set_title(title)
    ax.set_xlim(float(mu[0]), float(mu[-1]))
    ax.grid(alpha=0.3)
    _legend(fig, ax)
    return _save(fig, path)


def relative_performance(path: Path, *, mu: np.ndarray, cases: Sequence[tuple[str, np.ndarray]],
                         title: str) -> Path:
    """``(J_e - J) / J`` against ``mu`` for several channels (fig:relperformance)."""
    styles = [("tab:blue", "--"), ("tab:pink", ":"), ("tab:red", "-"), ("black", "-.")]
    fig = _new()
    ax = fig.add_subplot()
    for i, (label, rel) in enumerate(cases):
        color, ls = styles[i % len(styles)]
        ax.plot(mu, rel, color=color, ls=ls, lw=2, label=label)
    ax.axhline(0.0, color="grey", lw=0.8)
    ax.set_xlabel(r"probability of sending noise $\mu$ (dimensionless)")
    ax.set_ylabel(r"$(J_e - J)/J$ (dimensionless)")
    ax.set_title(title)
    ax.set_xlim(float(mu[0]), float(mu[-1]))
    ax.grid(alpha=0.3)
    _legend(fig, ax)
    return _save(fig, path)


def moving_average_figure(path: Path, *, k: np.ndarray, average: np.ndarray, attack_time: int,
                          mean_before: float, mean_after: float, window: int,
                          title: str) -> Path:
    """Moving average of the user's packet outcomes (fig:movav).

    The first ``window - 1`` averages are over partial windows
    (:func:`models.detection.shiryaev.moving_average`): that warm-up is shaded and drawn
    in grey, not as part of the test's curve.
    """
    fig = _new()
    ax = fig.add_subplot()
    k, average = np.asarray(k), np.asarray(average)
    warm = k < window
    if warm.any():
        ax.axvspan(k[0] - 0.5, window - 0.5, color="0.88", lw=0,
                   label=f"warm-up k < {window}: partial windows (not tested)")
        ax.plot(k[warm], average[warm], color="0.5", lw=1.0)
    ax.plot(k[~warm], average[~warm], color="tab:blue", lw=1.2,
            label=f"moving average, window {window}")
    ax.axvline(attack_time, color="tab:red", lw=1.5, label=f"attack time {attack_time}")
    ax.axhline(mean_before, color="black", ls="--", lw=1,
               label=rf"$1-\gamma$ = {mean_before:g} (no attack)")
    ax.axhline(mean_after, color="black", ls="-.", lw=1,
               label=rf"$1-\bar\gamma$ = {mean_after:g} (attack)")
    ax.set_xlabel("time step k (samples)")
    ax.set_ylabel(r"fraction of packets received (dimensionless)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    _legend(fig, ax)
    return _save(fig, path)


def posterior_figure(path: Path, *, k: np.ndarray, posterior: np.ndarray, attack_time: int,
                     h: float, detection_time: int | None, title: str) -> Path:
    """No-change posterior ``M_k`` with the threshold ``h`` (fig:QCD), log scale."""
    fig = _new()
    ax = fig.add_subplot()
    floor = min(h, 1e-3) * 1e-4  # show the crossing of h, not the far tail
    ax.semilogy(k, np.clip(posterior, floor, 1.0), color="tab:blue", lw=1.2,
                label=rf"no-change posterior $M_k$ (clipped at {floor:.0e})")
    ax.set_ylim(floor / 2, 2.0)
    ax.axvline(attack_time, color="tab:red", lw=1.5, label=f"attack time {attack_time}")
    ax.axhline(h, color="black", ls="--", lw=1, label=f"threshold h = {h:.3g}")
    if detection_time is not None:
        ax.axvline(detection_time, color="black", ls=":", lw=1.5,
                   label=f"alarm at k = {detection_time}")
    ax.set_xlabel("time step k (samples)")
    ax.set_ylabel("posterior probability (dimensionless)")
    ax.set_title(title)
    ax.grid(alpha=0.3, which="both")
    _legend(fig, ax)
    return _save(fig, path)


#: At most this many bars in a histogram of integers (wider bars cover several integers).
MAX_BINS = 60


def integer_bins(values: np.ndarray, max_bins: int = MAX_BINS) -> np.ndarray:
    """Bin edges for integer samples: at integers + 0.5, each bar covering whole integers.

    One integer a bar when the range allows, else ``ceil(range / max_bins)`` integers a
    bar, so no bar straddles an integer and no two integers share a bar unevenly.
    """
    v = np.asarray(values)
    lo, hi = int(np.floor(v.min())), int(np.ceil(v.max()))
    width = max(1, -(-(hi - lo + 1) // max_bins))
    return np.arange(lo - 0.5, hi + width, width, dtype=float)


def delay_histogram(path: Path, *, delays: np.ndarray, h: float, paths: int, missed: int,
                    false_alarms: int, title: str, marker: tuple[float, str] | None = None
                    ) -> Path:
    """Histogram of detection delays ``tau - Lambda`` over Monte Carlo paths.

    ``marker``: an optional ``(delay, label)`` drawn as a vertical line (the paper's run).
    """
    fig = _new()
    ax = fig.add_subplot()
    if delays.size:
        ax.hist(delays, bins=integer_bins(delays), color="tab:blue", alpha=0.8,
                label=f"{delays.size} detections (h = {h:.3g})")
        ax.axvline(float(np.median(delays)), color="black", ls="--", lw=1,
                   label=f"median {np.median(delays):g}")
    if marker is not None:
        ax.axvline(marker[0], color="tab:red", lw=1.5, label=marker[1])
    ax.plot([], [], " ", label=f"{paths} paths: {false_alarms} false alarms, {missed} missed")
    ax.set_xlabel("detection delay (samples after the attack)")
    ax.set_ylabel("number of paths")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    _legend(fig, ax)
    return _save(fig, path)


def closed_loop_traces(path: Path, *, k: np.ndarray, series: Sequence[tuple[str, np.ndarray, dict]],
                       attack_time: int, detection_time: int | None, trace_open_loop: float,
                       title: str, ylabel: str | None = None) -> Path:
    """Error traces over time around attack and detection (fig:esterrordirect).

    ``series`` holds ``(label, values, matplotlib style)`` triples.
    """
    fig = _new()
    ax = fig.add_subplot()
    for label, values, style in series:
        ax.plot(k, values, label=label, **style)
    ax.axhline(trace_open_loop, color="grey", ls="--", lw=1, label=r"tr $P_{OP}$")
    ax.axvline(attack_time, color="tab:red", lw=1.5, label=f"attack time {attack_time}")
    if detection_time is not None:
        ax.axvline(detection_time, color="black", ls=":", lw=1.5,
                   label=f"encoding on at k = {detection_time}")
    ax.set_xlabel("time step k (samples)")
    ax.set_ylabel(ylabel or ("trace of error covariance / " + _ERR))
    ax.set_title(title)
    ax.grid(alpha=0.3)
    _legend(fig, ax)
    return _save(fig, path)


def burst_sweep_figure(path: Path, *, burst: np.ndarray, J_ratio: np.ndarray,
                       J_e_ratio: np.ndarray, mu: np.ndarray, iid_burst: float) -> Path:
    """Designed ``mu``, ``J / tr P_OP`` and ``J_e / tr P_OP`` against the mean burst length
    of the user's channel at a fixed average loss (docs/theory.md §10.6)."""
    fig = _new()
    ax = fig.add_subplot()
    ax.plot(burst, J_ratio, marker="o", label=r"$J$ / tr $P_{OP}$ (user)")
    ax.plot(burst, J_e_ratio, marker="s", label=r"$J_e$ / tr $P_{OP}$ (eavesdropper)")
    ax.plot(burst, mu, ls="--", marker="^", label=r"designed $\mu$")
    ax.axvline(iid_burst, color="grey", ls=":", lw=1, label="independent states (i.i.d.)")
    ax.set_xlabel("mean burst length of the user's channel (steps in the bad state)")
    ax.set_ylabel("ratio to tr P_OP, and mu")
    ax.set_title("Design against burst length, same average loss")
    ax.grid(alpha=0.3)
    _legend(fig, ax)
    return _save(fig, path)


def _edges(x: np.ndarray) -> tuple[float, float]:
    """Outer edges of a grid axis, so that each cell is centred on its value."""
    step = float(x[1] - x[0]) if len(x) > 1 else 0.01
    return float(x[0]) - step / 2, float(x[-1]) + step / 2


#: A panel whose finite values spread by at most this (relative to their size) is constant:
#: its differences are rounding, and it is drawn in one colour with its value in text.
CONSTANT_RTOL = 1e-9


def constant_value(values: np.ndarray, rtol: float = CONSTANT_RTOL) -> float | None:
    """The value of a panel that is constant up to rounding, else ``None`` (also all-NaN)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return None
    spread, size = float(v.max() - v.min()), float(np.max(np.abs(v)))
    return float(np.median(v)) if spread <= rtol * max(size, np.finfo(float).tiny) else None


def _box(ax, box: tuple[tuple[float, float], tuple[float, float]] | None) -> None:
    """The spec's channel: a rectangle over its intervals (a cross for a point)."""
    if box is None:
        return
    from matplotlib.patches import Rectangle

    (e_lo, e_hi), (b_lo, b_hi) = box
    if e_lo == e_hi and b_lo == b_hi:
        ax.plot([e_lo], [b_lo], marker="x", color="red", ms=8, mew=2, ls="none",
                label="the spec's channel")
        return
    ax.add_patch(Rectangle((e_lo, b_lo), e_hi - e_lo, b_hi - b_lo, fill=False,
                           edgecolor="red", lw=1.8, label="the spec's channel intervals"))


def study_heatmaps(path: Path, *, gamma_bar: np.ndarray, gamma_e: np.ndarray,
                   panels: Sequence[tuple[str, np.ndarray]], title: str,
                   binding: np.ndarray | None = None,
                   box: tuple[tuple[float, float], tuple[float, float]] | None = None) -> Path:
    """Heatmaps over the channel grid; rows follow ``gamma_bar``, NaN cells grey.

    ``binding`` (str array: 'budget', 'confidentiality', 'none', 'infeasible')
    adds a categorical panel of the binding constraint.  A panel constant up to
    rounding (:func:`constant_value`) is one colour, with its value written on it,
    rather than rounding noise stretched over the colour map.  ``box``:
    ``((gamma_e lo, hi), (gamma_bar lo, hi))``, the spec's channel, drawn on every panel.
    """
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.patches import Patch

    count = len(panels) + (binding is not None)
    cols = min(2, count)
    rows = -(-count // cols)
    fig = _new((5.2 * cols, 4.2 * rows))
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    extent = (*_edges(gamma_e), *_edges(gamma_bar))
    for ax in axes[count:]:
        ax.set_visible(False)
    items: list[tuple[str, np.ndarray, bool]] = [(label, v, False) for label, v in panels]
    if binding is not None:
        names = (Binding.BUDGET, Binding.CONFIDENTIALITY, Binding.NONE)
        codes = np.full(binding.shape, np.nan)
        for i, name in enumerate(names):
            codes[binding == name] = i
        items.append(("binding constraint", codes, True))
    for ax, (label, values, categorical) in zip(axes, items, strict=False):
        data = np.ma.masked_invalid(np.asarray(values, dtype=float))
        const = None if categorical else constant_value(values)
        _box(ax, box)
        if const is not None:
            _constant_panel(fig, ax, data, const, label, extent)
            continue
        if categorical:
            cmap = ListedColormap(["tab:orange", "tab:blue", "tab:green"])
            norm = BoundaryNorm([-0.5, 0.5, 1.5, 2.5], cmap.N)
        else:
            cmap, norm = matplotlib.colormaps["viridis"], None
        cmap = cmap.with_extremes(bad="lightgrey")  # a copy (set_bad is deprecated)
        im = ax.imshow(data, origin="lower", aspect="auto", extent=extent, cmap=cmap,
                       norm=norm, interpolation="nearest")
        if categorical:
            bar = fig.colorbar(im, ax=ax, ticks=[0, 1, 2])
            bar.ax.set_yticklabels([str(b) for b in names], fontsize=8)
        else:
            fig.colorbar(im, ax=ax, label=label)
        ax.set_xlabel(r"eavesdropper dropout $\gamma_e$ (probability)")
        ax.set_ylabel(r"user dropout $\bar\gamma$ (probability)")
        ax.set_title(label, fontsize=9)
    handles, labels = [Patch(color="lightgrey")], ["no feasible mu (cell left grey)"]
    for h, lab in zip(*axes[0].get_legend_handles_labels(), strict=True):
        handles.append(h)
        labels.append(lab)
    fig.legend(handles, labels, loc="outside lower center", fontsize=8, frameon=False,
               ncols=len(handles))
    fig.suptitle(title)
    return _save(fig, path)


def _constant_panel(fig: Figure, ax, data, value: float, label: str, extent) -> None:
    """One colour for a panel constant up to rounding, and its value in text."""
    from matplotlib.colors import ListedColormap

    cmap = ListedColormap(["#cfe3d4"]).with_extremes(bad="lightgrey")
    ax.imshow(np.ma.masked_where(np.ma.getmaskarray(data), np.zeros(data.shape)),
              origin="lower", aspect="auto", extent=extent, cmap=cmap, vmin=-1, vmax=1,
              interpolation="nearest")
    ax.text(0.5, 0.5, f"constant: {value:.6g}\n(differences are rounding,\nbelow "
            f"{CONSTANT_RTOL:g} relative)", transform=ax.transAxes, ha="center", va="center",
            fontsize=9)
    ax.set_xlabel(r"eavesdropper dropout $\gamma_e$ (probability)")
    ax.set_ylabel(r"user dropout $\bar\gamma$ (probability)")
    ax.set_title(label, fontsize=9)
