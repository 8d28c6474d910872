"""Repository rules: the README's commands, CI, and the one-way import layering."""

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def fresh_machine_commands():
    text = (ROOT / "README.md").read_text()
    block = text.split("## Fresh machine", 1)[1]
    return [ln.strip() for ln in block.splitlines() if ln.strip().startswith("python3 -m venv")]


def test_readme_gives_exactly_two_commands_and_ci_runs_the_test_one():
    cmds = fresh_machine_commands()
    assert len(cmds) == 2
    run_cmd, test_cmd = cmds
    assert "pip install ." in run_cmd and "eavesguard" in run_cmd
    assert "pytest" in test_cmd
    ci = (ROOT / ".ci" / "run").read_text()
    assert test_cmd in ci.splitlines()


def _layer(module: str) -> str:
    """``eavesguard.design.lmi`` -> ``design``; ``cvxpy.atoms`` -> ``cvxpy``."""
    parts = module.split(".")
    return parts[1] if parts[0] == "eavesguard" and len(parts) > 1 else parts[0]


def imports_of(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(_layer(a.name) for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(_layer(node.module))
    return names


@pytest.mark.parametrize("package, forbidden", [
    ("models", {"design", "reports", "matplotlib", "cvxpy", "dask", "distributed"}),
    ("design", {"reports", "matplotlib"}),
])
def test_imports_go_one_way(package, forbidden):
    for path in sorted((ROOT / package).rglob("*.py")):
        bad = imports_of(path) & forbidden
        assert not bad, f"{path.relative_to(ROOT)} imports {sorted(bad)}"


def test_packages_are_listed_explicitly():
    text = (ROOT / "pyproject.toml").read_text()
    assert re.search(r'packages = \["eavesguard", "eavesguard.models", "eavesguard.design", '
                     r'"eavesguard.reports"\]', text)


def test_readme_worked_example_is_what_analyse_prints(capsys):
    from eavesguard.reports.cli import main
    assert main(["analyse"]) == 0
    printed = capsys.readouterr().out.strip().splitlines()
    readme = (ROOT / "README.md").read_text().splitlines()
    start = readme.index("    $ eavesguard analyse")
    shown = [ln[4:] for ln in readme[start + 1:start + 1 + len(printed)]]
    assert shown == printed
