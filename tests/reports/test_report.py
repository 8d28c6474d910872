"""The design report: files, well-formed HTML, resolving links, data.json holds the numbers
shown, values equal the layers' results, atomic writing and graceful degradation."""

from __future__ import annotations

import dataclasses
import json
import math
import re
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from eavesguard.models.base.errors import SpecError
from eavesguard.models.expectations.steady import (
    eaves_error_trace,
    legit_error_trace,
    mu_open_loop,
    steady_state,
)
from eavesguard.models.system.spec import load_spec
from eavesguard.reports.document.build import MARKER_KEY, ReportOptions, build_report
from eavesguard.reports.render.document import fmt

from conftest import REPORT_SMALL

SMALL = ReportOptions(**REPORT_SMALL)  # the sizes of the shared paper_report (tests/conftest.py)
_VOID = {"meta", "link", "img", "br", "hr", "input"}
_NUMBER = re.compile(r"(?<![\w.^$])[-+]?(?:\d+\.\d+|\.\d+|\d+)(?:e[-+]?\d+)?(?![\w])")
_REFERENCE = re.compile(r"(Lemmas?|Theorem|section|fact|figure|Figure)\s+\d+(-\d+)?")


class _Checker(HTMLParser):
    """Collects <img> sources and checks that non-void tags nest and close."""

    def __init__(self) -> None:
        super().__init__()
        self.stack: list[str] = []
        self.images: list[str] = []
        self.errors: list[str] = []

    def handle_starttag(self, tag, attrs):
        if tag == "img":
            self.images.append(dict(attrs).get("src", ""))
        if tag not in _VOID:
            self.stack.append(tag)

    def handle_endtag(self, tag):
        if not self.stack or self.stack[-1] != tag:
            self.errors.append(f"unbalanced </{tag}> (open: {self.stack[-3:]})")
        else:
            self.stack.pop()


def check_html(path: Path) -> list[str]:
    """Parse an HTML file; assert it is balanced and every image resolves; return the sources."""
    p = _Checker()
    p.feed(path.read_text(encoding="utf-8"))
    p.close()
    assert p.errors == []
    assert p.stack == []
    assert p.images, "the page shows no figure"
    for src in p.images:
        assert not src.startswith(("/", "http")), src
        target = path.parent / src
        assert target.is_file(), src
        assert target.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    return p.images


def _flatten(obj, out: set[str]) -> None:
    if isinstance(obj, dict):
        for k, v in obj.items():
            _flatten(k, out)
            _flatten(v, out)
    elif isinstance(obj, list):
        for v in obj:
            _flatten(v, out)
    elif isinstance(obj, bool):
        out.add(fmt(obj))
    elif isinstance(obj, (int, float)):
        out.add(fmt(obj))
        if isinstance(obj, float) and obj.is_integer():
            out.add(str(int(obj)))
    elif isinstance(obj, str):
        out.update(_NUMBER.findall(obj))


def numbers_shown(md: str) -> list[str]:
    """Numeric tokens of a Markdown report, outside image links and paper references."""
    text = re.sub(r"!\[[^\]]*\]\([^)]*\)", " ", md)
    text = _REFERENCE.sub(" ", text)
    return _NUMBER.findall(text)


def strict_json(path: Path) -> dict:
    def bad(name):
        raise ValueError(f"non-finite {name} in {path}")
    return json.loads(path.read_text(encoding="utf-8"), parse_constant=bad)


@pytest.fixture(scope="module")
def report(paper_report):
    """The session's paper report (built once with SMALL, shared with test_browser.py)."""
    return paper_report.out, paper_report.result


@pytest.mark.slow
def test_files_exist_and_are_listed(report):
    out, result = report
    for name in ("report.md", "report.html", "data.json"):
        assert (out / name).is_file()
    pngs = sorted(p.name for p in (out / "figures").glob("*.png"))
    assert len(pngs) >= 6
    assert sorted(f.split("/")[1] for f in result.files if f.startswith("figures/")) == pngs
    assert not list(out.parent.glob(".report.tmp-*"))


def test_html_parses_and_images_resolve(report):
    out, _ = report
    images = check_html(out / "report.html")
    assert sorted(images) == sorted(f"figures/{p.name}" for p in (out / "figures").glob("*.png"))


def test_markdown_image_links_resolve(report):
    out, _ = report
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", (out / "report.md").read_text())
    assert len(links) >= 6
    for link in links:
        assert (out / link).is_file(), link


def test_data_json_holds_every_number_of_the_markdown(report):
    out, _ = report
    data = strict_json(out / "data.json")
    known: set[str] = set()
    _flatten(data, known)
    shown = numbers_shown((out / "report.md").read_text())
    assert len(shown) > 100
    missing = sorted({n for n in shown if n.lstrip("+") not in known})
    assert missing == []


def test_data_json_has_spec_seeds_and_versions(report):
    out, result = report
    data = strict_json(out / "data.json")
    assert data[MARKER_KEY] is True
    assert data["seed"] == 2024  # the paper example's simulation.seed
    assert data["spec"]["source"] == "built-in paper example"
    assert data["spec"]["plants"][0]["A"] == [[0.5, 0.1], [0.4, 0.6]]
    for pkg in ("numpy", "scipy", "cvxpy", "matplotlib", "python"):
        assert data["versions"][pkg]
    assert data["detection"]["statistics"]["paths"] == SMALL.paths
    assert data["closed_loop"]["steady"]["paths"] == SMALL.paths
    assert data["notes"] == list(result.notes)
    # every seed behind a number is listed, the threshold design's (detector.seed) included
    seeds = data["reproducibility"]["seeds"]
    assert seeds == {"root": 2024, "threshold_design": 0,
                     "detection_paths": {"seed": 2024, "spawn_key": [1]},
                     "closed_loop_mean": 2025, "steady_state": 2024, "closed_loop_path": 2026}
    assert data["detection"]["threshold"]["seed"] == seeds["threshold_design"]
    assert data["closed_loop"]["mc_seed"] == seeds["closed_loop_mean"]
    assert data["closed_loop"]["path_seed"] == seeds["closed_loop_path"]
    assert data["reproducibility"]["threshold_paths"] == SMALL.threshold_paths
    md = (out / "report.md").read_text()
    assert "| threshold design seed | 0 | detector.seed" in md
    assert "| simulation seed, closed loop path | 2026 |" in md


@pytest.mark.slow
def test_report_threshold_is_the_design_threshold_by_default(tmp_path):
    """With no --threshold-paths the report designs h as `eavesguard design` does."""
    from eavesguard.design.mu.design import design_mu
    from eavesguard.reports.document.sections.dynamics import section_detection
    from eavesguard.reports.document.sections.steady import Context

    spec = load_spec(None)
    ctx = Context(spec=spec, options=ReportOptions(paths=20), figdir=tmp_path)
    _, data = section_detection(ctx)
    d = design_mu(list(spec.plants), spec.channel, spec.design, noise=spec.encoding.noise,
                  detector=spec.detector)
    assert data["h"] == d.threshold.h
    assert data["threshold"]["paths"] == spec.detector.paths == d.threshold.paths
    assert data["threshold"]["seed"] == spec.detector.seed == d.threshold.seed


@pytest.mark.slow
def test_multi_plant_report_names_the_binding_plant(tmp_path):
    from eavesguard.design.mu.design import design_mu

    spec = load_spec(Path(__file__).parents[2] / "examples" / "multiplant.toml")
    out = tmp_path / "r"
    build_report(spec, out, ReportOptions(paths=50, mu_points=51))
    d = design_mu(list(spec.plants), spec.channel, spec.design, noise=spec.encoding.noise)
    assert d.binding_plant is not None and d.binding_plant != d.critical_plant
    data = strict_json(out / "data.json")
    assert data["design"]["binding_plant"] == d.binding_plant
    md = (out / "report.md").read_text()
    assert (f"| binding constraint | {d.binding} | which constraint holds with equality, of "
            f"plant {d.binding_plant} |") in md
    assert f"{d.binding} constraint binds (plant {d.binding_plant})" in md


@pytest.mark.slow
def test_robust_report_plots_the_worst_case_curves(tmp_path, paper_plant):
    """Interval channels: j_vs_mu shows J at the worst gamma_bar and the dense worst J_e."""
    from eavesguard.design.mu.design import design_mu

    spec = load_spec(Path(__file__).parents[2] / "examples" / "robust.toml")
    out = tmp_path / "r"
    build_report(spec, out, ReportOptions(paths=50, mu_points=101))
    data = strict_json(out / "data.json")
    w = data["curves"]["plants"][0]["worst_case"]
    mu = np.asarray(w["mu"])
    ss = steady_state(paper_plant, "paper")
    assert_allclose(w["J"], legit_error_trace(ss, 0.6, mu), rtol=1e-12, atol=0)
    ge = np.linspace(0.2, 0.6, 201)
    dense = np.array([np.min(eaves_error_trace(ss, ge, np.full_like(ge, m))) for m in mu])
    assert_allclose(w["J_e"], dense, rtol=1e-12, atol=0)
    d = design_mu(spec.plant, spec.channel, spec.design, noise="paper")
    assert d.binding == "budget"
    # the binding budget is visible: the plotted worst-case J meets it at the designed mu
    assert_allclose(np.interp(d.mu, mu, w["J"]), 0.9 * ss.trace_P_open_loop, rtol=2e-3, atol=0)
    assert_allclose(w["mu_open_loop"], d.worst_case.mu_open_loop, rtol=1e-9, atol=0)
    md = (out / "report.md").read_text()
    assert "Worst-case J (user, at gamma_bar = 0.6, the top of its interval)" in md
    assert "Dotted: the curves at the nominal midpoints gamma_bar = 0.5, gamma_e = 0.4" in md


def test_moving_average_warm_up_is_marked(report):
    out, _ = report
    md = (out / "report.md").read_text()
    assert "the shaded warm-up k < 100 averages partial windows (the test ignores it)" in md
    data = strict_json(out / "data.json")
    assert data["detection"]["moving_average"]["warm_up"] == 99


def test_values_are_the_layers_values(report, paper_plant):
    out, _ = report
    data = strict_json(out / "data.json")
    ss = steady_state(paper_plant, "paper")
    st = data["steady_state"]["plants"][0]
    assert_allclose(st["trace_P_bar"], ss.trace_P_bar, rtol=1e-12, atol=0)
    assert_allclose(st["trace_P_open_loop"], ss.trace_P_open_loop, rtol=1e-12, atol=0)
    assert_allclose(st["mu_open_loop"], mu_open_loop(ss, 0.3), rtol=1e-12, atol=0)
    curve = data["curves"]["plants"][0]
    mu = np.asarray(curve["mu"])
    assert_allclose(curve["J"], legit_error_trace(ss, 0.5, mu), rtol=1e-12, atol=0)
    assert_allclose(curve["J_e"], eaves_error_trace(ss, 0.3, mu), rtol=1e-12, atol=0)
    from eavesguard.design.mu.design import design_mu

    spec = load_spec(None)
    d = design_mu(list(spec.plants), spec.channel, spec.design, noise="paper")
    assert_allclose(data["design"]["mu"], d.mu, rtol=0, atol=1e-9)
    assert data["design"]["binding"] == d.binding
    assert_allclose(data["closed_loop"]["mu"], d.mu, rtol=0, atol=1e-9)
    rel = data["relative"]["cases"][0]  # the spec: gamma_bar = 0.5, gamma_e = 0.3
    J = legit_error_trace(ss, 0.5, mu)
    assert_allclose(rel["relative"], (eaves_error_trace(ss, 0.3, mu) - J) / J, rtol=1e-12, atol=0)
    assert len(rel["crossings"]) == 1
    c = rel["crossings"][0]
    # a root of J_e - J (brentq), with J_e < J below it and J_e > J above
    assert_allclose(eaves_error_trace(ss, 0.3, c), legit_error_trace(ss, 0.5, c), rtol=1e-10,
                    atol=0)
    assert (eaves_error_trace(ss, 0.3, c - 0.005) - legit_error_trace(ss, 0.5, c - 0.005)) < 0
    assert (eaves_error_trace(ss, 0.3, c + 0.005) - legit_error_trace(ss, 0.5, c + 0.005)) > 0
    # equal channels: J_e = J exactly at mu = 0 (Lemmas 2-3 coincide there), not "none"
    eq = data["relative"]["cases"][1]
    assert (eq["gamma_bar"], eq["gamma_e"], eq["crossings"]) == (0.5, 0.5, [0.0])
    assert re.search(r"\| equal channels \| 0\.5 \| 0\.5 \| [\d.]+ \| 0 \|",
                     (out / "report.md").read_text())


def test_monte_carlo_within_its_interval(report):
    out, _ = report
    cl = strict_json(out / "data.json")["closed_loop"]
    if "steady" not in cl:
        pytest.skip("Monte Carlo engine not installed")
    # per-step MC means vs the analytic trajectory: max over 350 steps of |z| (fixed seed;
    # above 5 has probability about 2e-4 for a correct engine)
    assert max(cl["max_z"].values()) < 5
    assert len(cl["mc_legit"]) == len(cl["analytic_legit"]) == 350
    st = cl["steady"]
    # 95 % intervals at a fixed seed; widen to about 5 sigma so this cannot fail by chance
    for key in ("J", "J_e"):
        lo, hi = st[f"{key}_mc_ci"]
        half = (hi - lo) / 2
        assert abs(st[f"{key}_mc"] - st[key]) < 2.6 * half


def test_markdown_says_which_eavesdropper(report):
    out, _ = report
    md = (out / "report.md").read_text()
    assert "naive eavesdropper of the paper" in md
    assert "never exceeds tr P_OP" in md
    assert "## Limits of the guarantee" in md


@pytest.mark.slow
def test_failure_midway_leaves_out_untouched(tmp_path, monkeypatch):
    from eavesguard.reports.render import figures

    def boom(*args, **kwargs):
        raise RuntimeError("figure step failed")

    out = tmp_path / "rep"
    monkeypatch.setattr(figures, "relative_performance", boom)
    with pytest.raises(RuntimeError, match="figure step failed"):
        build_report(load_spec(None), out, SMALL)
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_failure_keeps_the_previous_report(tmp_path, monkeypatch, report):
    import shutil

    from eavesguard.reports.render import figures

    out = tmp_path / "rep"
    shutil.copytree(report[0], out)
    before = (out / "data.json").read_bytes()
    monkeypatch.setattr(figures, "delay_histogram",
                        lambda *a, **k: (_ for _ in ()).throw(KeyboardInterrupt()))
    with pytest.raises(KeyboardInterrupt):
        build_report(load_spec(None), out, SMALL)
    assert (out / "data.json").read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]


def test_foreign_folder_is_not_replaced(tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("precious")
    with pytest.raises(SpecError, match="not an eavesguard report"):
        build_report(load_spec(None), out, SMALL)
    assert (out / "thesis.tex").read_text() == "precious"


def test_unwritable_parent_is_a_spec_error(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(SpecError, match="parent folder .* does not exist or is not a folder"):
        build_report(load_spec(None), f / "out", SMALL)
    with pytest.raises(SpecError, match="exists and is not a folder"):
        build_report(load_spec(None), f, SMALL)


@pytest.mark.slow
def test_spec_without_detector_degrades_and_says_so(tmp_path):
    spec = dataclasses.replace(load_spec(None), detector=None)
    result = build_report(spec, tmp_path / "r", SMALL)
    assert any("no [detector] section" in n for n in result.notes)
    md = (tmp_path / "r" / "report.md").read_text()
    assert "detection is omitted" in md
    assert "no [detector] section" in md
    check_html(tmp_path / "r" / "report.html")


@pytest.mark.slow
def test_failed_threshold_design_degrades_and_says_so(tmp_path):
    spec = load_spec(None)
    spec = dataclasses.replace(spec, detector=dataclasses.replace(spec.detector, pfa=1e-7))
    result = build_report(spec, tmp_path / "r", SMALL)  # 1000 paths cannot certify 1e-7
    assert any(n.startswith("threshold design failed: paths = 1000 is too few") for n in
               result.notes)
    data = strict_json(tmp_path / "r" / "data.json")
    assert data["detection"]["available"] is False
    assert "too few" in data["detection"]["threshold_error"]
    assert "path_alarm" not in data["closed_loop"]  # no single path with an alarm
    assert "Threshold design failed" in (tmp_path / "r" / "report.md").read_text()


def test_fmt_is_what_the_report_prints():
    assert fmt(0.010945701808646634) == "0.0109457"
    assert fmt(2000) == "2000"
    assert fmt(None) == "n/a"
    assert fmt(math.nan) == "n/a"
    assert fmt(True) == "yes"
