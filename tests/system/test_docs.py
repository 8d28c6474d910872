"""Every Python example of the README and of docs/api.md runs, as a doctest."""

from __future__ import annotations

import doctest
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
FENCE = re.compile(r"^```python\n(.*?)^```", re.S | re.M)


def python_blocks(path: Path) -> list[str]:
    """The contents of the file's fenced ``python`` blocks, in order."""
    return FENCE.findall(path.read_text(encoding="utf-8"))


@pytest.mark.parametrize("name", ["README.md", "docs/api.md"])
def test_python_examples_run(name, monkeypatch):
    monkeypatch.chdir(ROOT)  # the examples name files as seen from the repository root
    blocks = python_blocks(ROOT / name)
    assert blocks, f"{name} has no python examples"
    # one document: later blocks use the names earlier ones define
    test = doctest.DocTestParser().get_doctest("\n".join(blocks), {}, name, name, 0)
    assert len(test.examples) >= len(blocks)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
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
