"""The figures of issue 23: the relative-performance figure on the spec's channels, the
study heatmap's constant panels and interval box, integer bins for delays, and the
transient figure zoomed on the attack window.  The matplotlib ``Figure`` objects are
inspected (axes limits, patches, texts), not the PNGs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from matplotlib.patches import Rectangle
from numpy.testing import assert_allclose

import eavesguard as eg
from eavesguard.reports.render import figures
from eavesguard.reports.render.figures_transient import attack_view, transient_figure

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _context(spec, tmp_path):
    from eavesguard.reports.document.build import ReportOptions
    from eavesguard.reports.document.context import Context

    return Context(spec=spec, options=ReportOptions(), figdir=tmp_path)


@pytest.mark.parametrize("example, want", [
    ("paper.toml", [("spec", 0.5, 0.3), ("equal channels", 0.5, 0.5)]),
    ("robust.toml", [("spec", 0.5, 0.4), ("spec, worst corner", 0.6, 0.2),
                     ("spec, best corner", 0.4, 0.6), ("equal channels", 0.5, 0.5)]),
])
def test_the_relative_performance_section_uses_the_spec_channels(tmp_path, example, want):
    """The cases are the spec's channel (and its interval's corners), not the paper's four;
    each curve is (J_e - J)/J of Lemmas 2-3 at that case's channel."""
    from eavesguard.models.expectations.steady import eaves_error_trace, legit_error_trace
    from eavesguard.reports.document.sections.steady import section_relative

    spec = eg.Spec.from_toml(EXAMPLES / example)
    ctx = _context(spec, tmp_path)
    _, data = section_relative(ctx)
    got = [(c["label"], c["gamma_bar"], c["gamma_e"]) for c in data["cases"]]
    assert [g[0] for g in got] == [w[0] for w in want]
    assert_allclose([g[1:] for g in got], [w[1:] for w in want], rtol=1e-12, atol=0)
    ss = ctx.ss(0)
    for c in data["cases"]:
        mu = np.asarray(c["mu"])
        J = legit_error_trace(ss, c["gamma_bar"], mu)
        assert_allclose(c["relative"], (eaves_error_trace(ss, c["gamma_e"], mu) - J) / J,
                        rtol=1e-12, atol=0)
    assert (tmp_path / "relperformance.png").is_file()


def test_a_panel_constant_up_to_rounding_is_one_colour_with_its_value_written():
    gb, ge = np.array([0.4, 0.5, 0.6]), np.array([0.2, 0.3])
    rng = np.random.default_rng(0)
    flat = 0.75 + 1e-16 * rng.standard_normal((3, 2))  # rounding noise
    varied = np.array([[0.1, 0.2], [0.3, 0.4], [0.5, np.nan]])
    fig = figures.study_heatmaps(None, gamma_bar=gb, gamma_e=ge,
                                 panels=[("flat", flat), ("varied", varied)], title="t")
    ax_flat, ax_var = (ax for ax in fig.axes if ax.get_title() in ("flat", "varied"))
    texts = [t.get_text() for t in ax_flat.texts]
    assert any(t.startswith("constant: 0.75") and "rounding" in t for t in texts), texts
    assert not ax_var.texts
    clim = ax_var.images[0].get_clim()
    assert_allclose(clim, (0.1, 0.5), rtol=1e-12)  # the varied panel keeps its colour map
    assert np.ptp(np.ma.compressed(ax_flat.images[0].get_array())) == 0  # one colour
    bars = [ax for ax in fig.axes if ax.get_label() == "<colorbar>"]
    assert len(bars) == 1  # no colour bar stretched over rounding noise
    assert figures.constant_value(flat) == pytest.approx(0.75, rel=1e-12)
    assert figures.constant_value(varied) is None
    assert figures.constant_value(np.full((2, 2), np.nan)) is None


def test_the_study_heatmap_draws_the_spec_interval_box():
    """eg.study(...).plot() on examples/robust.toml: a rectangle with the corners of the
    spec's gamma_e x gamma_bar box on every panel."""
    spec = eg.Spec.from_toml(EXAMPLES / "robust.toml")
    r = eg.study(spec, gamma_bar=[0.35, 0.5, 0.65], gamma_e=[0.15, 0.4, 0.65])
    fig = r.plot()
    panels = [ax for ax in fig.axes if ax.images and ax.get_label() != "<colorbar>"]
    assert len(panels) == 5
    for ax in panels:
        rects = [p for p in ax.patches if isinstance(p, Rectangle)
                 and p.get_label() == "the spec's channel intervals"]
        assert len(rects) == 1
        x, y = rects[0].get_xy()
        assert_allclose([x, y, x + rects[0].get_width(), y + rects[0].get_height()],
                        [0.2, 0.4, 0.6, 0.6], rtol=1e-12)


def test_a_point_channel_is_a_cross_on_the_heatmap():
    gb, ge = np.array([0.4, 0.5]), np.array([0.2, 0.3])
    fig = figures.study_heatmaps(None, gamma_bar=gb, gamma_e=ge,
                                 panels=[("a", np.array([[1.0, 2.0], [3.0, 4.0]]))], title="t",
                                 box=((0.3, 0.3), (0.5, 0.5)))
    ax = fig.axes[0]
    marks = [ln for ln in ax.lines if ln.get_label() == "the spec's channel"]
    assert len(marks) == 1
    assert (list(marks[0].get_xdata()), list(marks[0].get_ydata())) == ([0.3], [0.5])


@pytest.mark.parametrize("delays", [np.array([0, 1, 1, 2, 5, 5, 5, 9]),
                                    np.arange(0, 400, 3), np.array([7, 7, 7])])
def test_delay_histogram_bars_cover_whole_integers(delays):
    fig = figures.delay_histogram(None, delays=delays, h=1e-3, paths=10, missed=0,
                                  false_alarms=0, title="t")
    bars = [p for p in fig.axes[0].patches if isinstance(p, Rectangle)]
    assert bars
    lefts = np.array([b.get_x() for b in bars])
    widths = np.array([b.get_width() for b in bars])
    assert_allclose(lefts + 0.5, np.round(lefts + 0.5), atol=1e-9)  # edges at integers + 0.5
    assert_allclose(widths, np.round(widths), atol=1e-9)
    assert np.all(widths >= 1) and len(bars) <= figures.MAX_BINS
    assert sum(b.get_height() for b in bars) == delays.size  # every delay counted once


def test_integer_bins_are_unit_width_when_the_range_allows():
    assert_allclose(figures.integer_bins(np.array([3, 4, 8])), np.arange(2.5, 9.0))
    edges = figures.integer_bins(np.arange(0, 600))
    assert np.all(np.diff(edges) == 10) and edges[0] == -0.5 and edges[-1] >= 599.5


def test_the_threshold_plot_has_integer_bins():
    spec = eg.Spec.from_toml(eg.example_path("paper_detection.toml"))
    fig = eg.threshold(spec, paths=500).plot()
    lefts = [p.get_x() for p in fig.axes[0].patches if isinstance(p, Rectangle)]
    assert lefts and all(abs((x + 0.5) - round(x + 0.5)) < 1e-9 for x in lefts)


def test_the_transient_figure_zooms_on_the_attack_window():
    steps, attack, window = 1000, 700, 60
    k = np.arange(steps)
    legit = 1.0 + 0.5 * (k >= attack) * (1 - np.exp(-(k - attack).clip(0) / 10))
    eaves = 2.0 + 5.0 * (k < 300)  # large far before the attack: must not set the y range
    pmf = np.zeros(steps)
    pmf[attack + 5] = 1.0
    fig = transient_figure(None, trace_legit=legit, trace_eaves=eaves, trace_open_loop=3.0,
                           attack_time=attack, window=window, alarm_pmf=pmf, title="t")
    ax = fig.axes[0]
    pad = max(2, window // 5)
    assert ax.get_xlim() == (attack - pad, attack + window - 1 + pad)
    lo, hi = ax.get_ylim()
    assert lo == 0.0 and 3.0 <= hi < 3.2  # the open-loop line and the curves, not the 7.0
    assert attack_view(k, 5, window) == (0.0, 5 + window - 1 + pad)  # clipped at the start


@pytest.mark.slow
def test_the_transient_plot_zooms_on_its_window():
    r = eg.transient(eg.Spec.from_toml(eg.example_path("paper_detection.toml")))
    e = r.expectation
    fig = r.plot()
    pad = max(2, e.window // 5)
    assert fig.axes[0].get_xlim() == (e.attack_time - pad, e.attack_time + e.window - 1 + pad)
