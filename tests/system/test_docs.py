"""The docs run and hold: the README and docs/api.md examples as doctests, docs/theory.md
as LaTeX maths whose every cited section exists."""

from __future__ import annotations

import doctest
import re
from pathlib import Path

import pytest

from conftest import reproduction_key

ROOT = Path(__file__).resolve().parents[2]
FENCE = re.compile(r"^```python\n(.*?)^```", re.S | re.M)


def python_blocks(path: Path) -> list[str]:
    """The contents of the file's fenced ``python`` blocks, in order."""
    return FENCE.findall(path.read_text(encoding="utf-8"))


@pytest.mark.slow
@pytest.mark.parametrize("name", ["README.md", "docs/api.md"])
def test_python_examples_run(name, monkeypatch, share_calls):
    import eavesguard
    from eavesguard.reports.paper import reproduce

    monkeypatch.chdir(ROOT)  # the examples name files as seen from the repository root
    # README.md and docs/api.md design the same spec alike, and docs/api.md's reproduction is
    # tests/cli/test_cmd_report.py's: each is computed once per session (every example runs)
    share_calls(eavesguard, "design_scheme")
    share_calls(reproduce, "reproduce_values", key=reproduction_key)
    blocks = python_blocks(ROOT / name)
    assert blocks, f"{name} has no python examples"
    # one document: later blocks use the names earlier ones define
    test = doctest.DocTestParser().get_doctest("\n".join(blocks), {}, name, name, 0)
    assert len(test.examples) >= len(blocks)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    runner.run(test)
    assert runner.failures == 0, f"{runner.failures} of {runner.tries} examples in {name} fail"


def test_every_public_name_has_an_example():
    import eavesguard

    text = (ROOT / "docs" / "api.md").read_text(encoding="utf-8")
    code = "\n".join(python_blocks(ROOT / "docs" / "api.md"))
    for name in eavesguard.__all__:
        if name.endswith("Error"):
            continue  # the errors are shown by the examples that raise them
        assert f"eg.{name}" in text and f"eg.{name}" in code, name
    for error in ("SpecError", "SpecTypeError"):
        assert f"errors.{error}: " in code


def test_a_failing_example_is_reported(monkeypatch, tmp_path):
    page = tmp_path / "page.md"
    page.write_text("```python\n>>> 1 + 1\n3\n\n```\n")
    test = doctest.DocTestParser().get_doctest("\n".join(python_blocks(page)), {}, "p", "p", 0)
    runner = doctest.DocTestRunner(verbose=False)
    runner.run(test, out=lambda _: None)
    assert runner.failures == 1


# --- docs/theory.md: LaTeX maths, and every section the code cites exists ----------------

THEORY = ROOT / "docs" / "theory.md"
#: ASCII maths the LaTeX conversion removed from code spans: a trace, the paper's matrices
#: by their code names, sums, spectral radii, square roots, comparisons, inverses and
#: transposes written with a prime.  Code spans keep code names (`gamma_bar`, `--burst`).
ASCII_MATHS = re.compile(r"\btr [A-Za-z(]|P_OP|P_bar|\bsum_|\brho\(|sqrt\(|[<>]=|\^-?\(|\^-1"
                         r"|\b[A-Z]'|\)'|\bkron\b|\bdiag\(|\bE\[|\bN\(0,")
CODE_SPAN = re.compile(r"`([^`\n]+)`")
#: ``docs/theory.md §N`` possibly broken over lines and comment markers, then further
#: sections joined by commas, "and", "or" or semicolons (``§2, fact 6; §10.3``).
CITATION = re.compile(r"theory\.md[\s#]*((?:§\d+(?:\.\d+)?(?:,\s*fact\s+\d+)?"
                      r"(?:\s*(?:,|;|and|or)\s*)?)+)")
SECTION = re.compile(r"§(\d+(?:\.\d+)?)(?:,\s*fact\s+(\d+))?")


def _theory_headings(text: str) -> set[str]:
    """``N`` for every ``## N.`` heading and ``N.M`` for every ``### N.M`` heading."""
    found = set(re.findall(r"^## (\d+)\. ", text, re.M))
    found |= set(re.findall(r"^### (\d+\.\d+) ", text, re.M))
    return found


def _math_spans(text: str) -> tuple[list[str], list[str]]:
    """The ``$$...$$`` (display) and ``$...$`` (inline) spans of a markdown text, code spans
    left out."""
    display: list[str] = []
    inline_spans: list[str] = []
    for block in re.split(r"\n\s*\n", CODE_SPAN.sub("CODE", text)):
        parts = block.split("$$")
        assert len(parts) % 2 == 1, f"unbalanced $$ in: {block[:120]!r}"
        display += parts[1::2]
        for outside in parts[0::2]:
            inline = outside.split("$")
            assert len(inline) % 2 == 1, f"unbalanced $ in: {outside[:120]!r}"
            inline_spans += inline[1::2]
    return display, inline_spans


def test_theory_maths_is_latex_not_ascii_in_backticks():
    text = THEORY.read_text(encoding="utf-8")
    leftovers = [s for s in CODE_SPAN.findall(text) if ASCII_MATHS.search(s)]
    assert not leftovers, f"ASCII maths in code spans of docs/theory.md: {leftovers[:10]}"
    display, inline = _math_spans(text)
    assert len(display) >= 20 and len(inline) >= 800, (len(display), len(inline))
    # inline maths opens and closes on a non-space, or GitHub shows the dollars
    loose = [s for s in inline if not s or s != s.strip()]
    assert not loose, loose[:5]
    # no indented code block (four spaces after a blank line) holding ASCII formulas
    lines, fenced = text.split("\n"), False
    for i, line in enumerate(lines[1:], 1):
        fenced ^= line.startswith("```")
        if not fenced and not lines[i - 1].strip() and re.match(r" {4}(?![-*] |\d+\. )\S", line):
            raise AssertionError(f"docs/theory.md:{i + 1}: indented code block: {line!r}")


def test_ascii_maths_patterns_are_caught():
    for ascii_formula in ("tr P_OP", "J <= legit_budget", "L(sqrt(a) A, Q)", "A X A' + Q",
                          "(C M C' + R)^-1", "sum_j T^j", "rho(A)^2 < 1", "E[P^e]"):
        assert ASCII_MATHS.search(ascii_formula), ascii_formula
    for code in ("gamma_bar", "eavesguard study SPEC --burst LO:HI:N", "decoy:4",
                 '{model = "gilbert-elliott", loss = [l_g, l_b], p_gb, p_bg}', "[lo, hi]"):
        assert not ASCII_MATHS.search(code), code


def test_every_cited_theory_section_exists():
    """Each ``docs/theory.md §N(.M)`` of the repository's .py files and docs names a heading
    ``## N.`` or ``### N.M`` of docs/theory.md, and each ``§2, fact M`` one of §2's facts.
    In the package's own modules every ``§N`` is a section of docs/theory.md (the only
    document they cite by section), so there the bare ones are checked too."""
    text = THEORY.read_text(encoding="utf-8")
    headings = _theory_headings(text)
    assert {"2", "3", "5", "5.1", "9.4", "10", "10.3"} <= headings
    facts_part = text.split("### Structural facts", 1)[1].split("\n#", 1)[0]
    facts = set(re.findall(r"^(\d+)\. ", facts_part, re.M))
    assert {"1", "2", "6"} <= facts
    skip = {".git", ".venv", "build", "dist", "__pycache__"}  # CI's venv lives in the checkout
    sources = [p for p in ROOT.rglob("*.py")
               if not skip & set(p.relative_to(ROOT).parts) and ".egg-info" not in str(p)]
    sources += [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    cited, missing = 0, []
    for path in sources:
        source = path.read_text(encoding="utf-8")
        package = path.suffix == ".py" and (path.parent == ROOT or path.relative_to(ROOT).parts[0]
                                            in ("models", "design", "reports"))
        for run in [source] if package else CITATION.findall(source):
            for section, fact in SECTION.findall(run):
                cited += 1
                if section not in headings or (fact and section == "2" and fact not in facts):
                    missing.append(f"{path.relative_to(ROOT)}: §{section}"
                                   + (f", fact {fact}" if fact else ""))
    assert cited >= 100, cited  # the code cites the theory by section: the pattern sees it
    assert not missing, missing


def test_a_citation_of_a_missing_section_is_found():
    headings = _theory_headings("## 2. Model\n\n### 2.1 Sub\n\n## 10. Bursty\n")
    assert headings == {"2", "2.1", "10"}
    runs = CITATION.findall("see docs/theory.md\n    # §2, fact 6; §10.3 and §7")
    assert [s for r in runs for s, _ in SECTION.findall(r)] == ["2", "10.3", "7"]
    assert "7" not in headings


def _public_names():
    import eavesguard as eg
    return [n for n in dir(eg) if n not in ("models", "design", "reports")]


#: Public names whose docstring examples take more than about a second (a design, a
#: transient or an attack on real paths): part of the full run, not of the developer loop.
_SLOW_DOCSTRINGS = {"design_scheme", "design_transient", "design_against_jammer", "attack",
                    "AttackResult", "transient", "jam", "JamResult", "threshold",
                    "InfeasibleDesignError", "simulate", "burst_study"}


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow)
                                  if n in _SLOW_DOCSTRINGS else n for n in _public_names()])
def test_every_public_docstring_has_references_and_examples_that_run(name, monkeypatch):
    """numpydoc ``References`` (the paper) and ``Examples`` in each public name's docstring,
    and the examples pass as doctests (run from the repository root: they read
    ``examples/``)."""
    import inspect

    import eavesguard as eg
    obj = getattr(eg, name)
    doc = inspect.getdoc(obj) or ""
    assert "References\n----------\n.. [1] M. J. Crimson" in doc, name
    assert "Examples\n--------\n>>> " in doc, name
    assert doc.index("References\n---") < doc.index("Examples\n---"), name  # numpydoc order
    monkeypatch.chdir(ROOT)
    finder = doctest.DocTestFinder(recurse=False)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    tests = finder.find(obj, name, module=inspect.getmodule(obj))  # its module's globals
    assert tests and tests[0].examples, name
    for t in tests:
        runner.run(t)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{name}: {result.failed} of {result.attempted} examples failed"
