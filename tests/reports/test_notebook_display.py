"""Results in a notebook: a compact ``repr``, an HTML table with the command line's rows,
``to_frame()`` with pandas (optional), and ``dir(eg)`` showing only the public API."""

from __future__ import annotations

import re
from html.parser import HTMLParser

import pytest

import eavesguard as eg

from conftest import run_cli


class _Cells(HTMLParser):
    """The text of every ``<td>`` / ``<th>``, row by row, of every table."""

    def __init__(self):
        super().__init__()
        self.rows: list[list[str]] = []
        self._cell: list[str] | None = None
        self.tables = 0

    def handle_starttag(self, tag, attrs):
        if tag == "table":
            self.tables += 1
        elif tag == "tr":
            self.rows.append([])
        elif tag in ("td", "th"):
            self._cell = []

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self.rows[-1].append("".join(self._cell))
            self._cell = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)


def _html_rows(result) -> list[list[str]]:
    p = _Cells()
    p.feed(result._repr_html_())
    p.close()
    assert p.tables == len(result.tables())
    return [r for r in p.rows if r]


def _cli_rows(out: str) -> list[list[str]]:
    """The rows of the command's ``--wide`` text tables: a header above its rule, then the
    lines of two or more cells (split at two spaces) up to the next line that is not one."""
    rule = re.compile(r"-+( +-+)*")
    lines = out.splitlines()
    rows: list[list[str]] = []
    i = 0
    while i < len(lines):
        if i + 1 < len(lines) and rule.fullmatch(lines[i + 1]):
            rows.append(re.split(r"  +", lines[i].strip()))
            i += 2
            while i < len(lines) and len(cells := re.split(r"  +", lines[i].strip())) >= 2:
                rows.append(cells)
                i += 1
        else:
            i += 1
    return rows


@pytest.mark.slow
@pytest.mark.parametrize("command, call", [
    (["analyse"], lambda s: eg.analyse(s)),
    (["design", "--no-threshold"], lambda s: eg.design_scheme(s, threshold=False)),
    (["threshold", "--method", "exact"], lambda s: eg.threshold(s, method="exact")),
])
def test_html_table_holds_the_command_lines_rows(capsys, command, call):
    spec = eg.Spec.from_toml(eg.example_path("paper_detection.toml"))
    result = call(spec)
    code, out, _ = run_cli(capsys, *command, "--wide",
                           str(eg.example_path("paper_detection.toml")))
    assert code == 0
    html_rows = _html_rows(result)
    cli_rows = _cli_rows(out)
    # every table row printed by the command is a row of the HTML, cell by cell
    html_set = {tuple(c for c in r if c) for r in html_rows}
    for row in cli_rows:
        assert tuple(row) in html_set, (row, sorted(html_set)[:5])
    assert len(cli_rows) == len(html_rows)


def test_repr_is_one_short_line():
    r = eg.analyse(eg.Spec.from_toml(None))
    text = repr(r)
    assert text.startswith("<AnalyseResult: paper: J = ") and "\n" not in text
    assert len(text) < 200


def test_html_escapes_its_cells():
    r = eg.analyse(eg.Spec.from_toml(None))
    html = r._repr_html_()
    assert "stable if &lt; 1" in html and "stable if < 1" not in html


def test_to_frame_with_pandas_has_the_same_rows():
    pd = pytest.importorskip("pandas")
    r = eg.analyse(eg.Spec.from_toml(None))
    frames = r.to_frame()
    main = frames["plant paper"]
    assert isinstance(main, pd.DataFrame)
    assert list(main.columns) == ["quantity", "value", "meaning"]
    assert main["quantity"].tolist() == [row[0] for row in r.tables()[0][2]]


def test_to_frame_without_pandas_says_how_to_get_it(monkeypatch):
    import builtins

    real = builtins.__import__

    def no_pandas(name, *args, **kwargs):
        if name == "pandas":
            raise ImportError("no pandas here")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_pandas)
    r = eg.analyse(eg.Spec.from_toml(None))
    with pytest.raises(ImportError, match=r"pip install 'eavesguard\[frames\]'"):
        r.to_frame()


def test_dir_shows_only_the_public_api():
    import eavesguard.design  # noqa: F401 - a subpackage bound as an attribute
    assert set(dir(eg)) == set(eg.__all__) | {"models", "design", "reports"}  # and the layers
    for private in ("Any", "annotations", "importlib", "sys", "types"):
        assert private not in dir(eg)


def test_study_plot_is_the_reports_heatmap_figure():
    from matplotlib.figure import Figure

    spec = eg.Spec.from_toml(eg.example_path("paper.toml"))
    r = eg.study(spec, gamma_bar=[0.4, 0.5, 0.6], gamma_e=[0.2, 0.3])
    fig = r.plot()
    assert isinstance(fig, Figure)
    titles = {ax.get_title() for ax in fig.axes}
    assert {"designed mu", "mu_OP (Theorem 1)"} <= titles


@pytest.mark.slow
def test_transient_plot_is_the_reports_transient_figure():
    from matplotlib.figure import Figure

    r = eg.transient(eg.Spec.from_toml(eg.example_path("paper_detection.toml")))
    fig = r.plot()
    assert isinstance(fig, Figure)
    ax = fig.axes[0]
    ys = [line.get_ydata() for line in ax.lines]
    assert any(len(y) and abs(float(y[-1]) - r.expectation.trace_legit[-1]) < 1e-12
               for y in ys if len(y) > 1)


def test_threshold_plot_is_the_reports_delay_histogram():
    from matplotlib.figure import Figure

    spec = eg.Spec.from_toml(eg.example_path("paper_detection.toml"))
    t = eg.threshold(spec, paths=2000)
    fig = t.plot()
    assert isinstance(fig, Figure)
    assert fig.axes[0].get_title() == "detection delay at h = 0.003, attack at k = 700"
    heights = sum(p.get_height() for p in fig.axes[0].patches)
    assert heights > 0
    with pytest.raises(eg.SpecError, match="exact method: use method='sampled'"):
        eg.threshold(spec, method="exact").plot()
