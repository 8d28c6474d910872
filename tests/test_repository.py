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


# -- no import circles inside the package ------------------------------------------------------

def _module_names() -> dict[str, Path]:
    """Every module of the installed package: ``eavesguard.reports.cli`` -> its file."""
    out = {"eavesguard": ROOT / "__init__.py"}
    for path in sorted(ROOT.glob("*.py")):  # modules at the root, such as _console
        if path.name != "__init__.py":
            out[f"eavesguard.{path.stem}"] = path
    for layer in ("models", "design", "reports"):
        for path in sorted((ROOT / layer).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(("eavesguard",) + parts)] = path
    return out


def import_graph() -> dict[str, set[str]]:
    """Module -> the package modules it imports, at the top or inside functions.

    ``from .x import y`` imports ``x.y`` when that is a module, else ``x``; a relative
    import is resolved against the importing module's package.
    """
    modules = _module_names()
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
        edges = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    anchor = package.split(".")
                    anchor = anchor[:len(anchor) - (node.level - 1)]
                    base = ".".join(anchor + ([base] if base else []))
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base
                           for a in node.names]
            else:
                continue
            edges.update(t for t in targets if t in modules and t != name)
        graph[name] = edges
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import circle ``[a, b, ..., a]``, or ``None`` (depth-first search)."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state and (cycle := visit(nxt)):
                return cycle
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (cycle := visit(node)):
            return cycle
    return None


def test_no_module_imports_another_in_a_circle():
    graph = import_graph()
    assert "eavesguard.reports._context" in graph["eavesguard.reports.report_dynamics"]
    assert "eavesguard.reports.usage" in graph["eavesguard.reports.cmd_threshold"]  # in run()
    cycle = find_cycle(graph)
    assert cycle is None, "import circle: " + " -> ".join(cycle)


def test_the_cycle_finder_finds_circles():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None
    assert find_cycle({"a": {"a"}}) == ["a", "a"]
