"""Repository rules: the README's commands, CI, and the one-way import layering."""

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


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
    """``eavesguard.design.lmi.problems`` -> ``design``; ``cvxpy.atoms`` -> ``cvxpy``."""
    parts = module.split(".")
    return parts[1] if parts[0] == "eavesguard" and len(parts) > 1 else parts[0]


_DOTTED = re.compile(r"^eavesguard(\.\w+)+\.?$")


def string_imports(tree: ast.AST) -> set[str]:
    """Dotted ``eavesguard.…`` names written as strings (``import_module``, lazy export
    tables), and the constant prefix of an f-string such as
    ``f"eavesguard.reports.cli.commands.{name}"`` (ending in a dot)."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str):
            if _DOTTED.match(node.value):
                out.add(node.value)
        elif isinstance(node, ast.JoinedStr) and node.values:
            head = node.values[0]
            if isinstance(head, ast.Constant) and _DOTTED.match(str(head.value)):
                out.add(str(head.value))
    return out


def imports_of(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    names = {_layer(s.rstrip(".")) for s in string_imports(tree)}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(_layer(a.name) for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(_layer(node.module))
    return names


def test_no_module_hands_itself_to_another():
    """Module injection (``sys.modules[__name__]`` passed as an argument) hides an import
    edge from every graph; none is allowed."""
    for path in sorted(ROOT.rglob("*.py")):
        if {".venv", "tests", ".git"} & set(path.relative_to(ROOT).parts):
            continue
        assert "sys.modules[__name__]" not in path.read_text(), path.relative_to(ROOT)


def test_the_layering_check_sees_string_imports(tmp_path):
    probe = tmp_path / "probe.py"
    probe.write_text('import importlib\nimportlib.import_module("eavesguard.reports.api")\n'
                     'X = f"eavesguard.design.mu.{1}"\n')
    assert {"reports", "design"} <= imports_of(probe)


@pytest.mark.slow
@pytest.mark.parametrize("package, forbidden", [
    ("models", {"design", "reports", "matplotlib", "cvxpy", "dask", "distributed"}),
    ("design", {"reports", "matplotlib"}),
])
def test_imports_go_one_way(package, forbidden):
    for path in sorted((ROOT / package).rglob("*.py")):
        bad = imports_of(path) & forbidden
        assert not bad, f"{path.relative_to(ROOT)} imports {sorted(bad)}"


def test_packages_are_derived_from_the_tree():
    """Every folder with an ``__init__.py`` under a layer is a package of setup.py."""
    import runpy
    import sys
    from unittest import mock

    with mock.patch("setuptools.setup"), mock.patch.object(sys, "argv", ["setup.py"]):
        found = runpy.run_path(str(ROOT / "setup.py"))["PACKAGES"]
    expected = {"eavesguard"} | {
        "eavesguard." + ".".join(p.parent.relative_to(ROOT).parts)
        for layer in ("models", "design", "reports") for p in (ROOT / layer).rglob("__init__.py")}
    assert set(found) == expected
    assert "eavesguard.models.montecarlo" in found and "eavesguard.reports.cli.commands" in found


def test_cli_docs_worked_example_is_what_analyse_prints(capsys):
    from eavesguard.reports.cli import main
    assert main(["analyse"]) == 0
    printed = capsys.readouterr().out.strip().splitlines()
    readme = (ROOT / "docs" / "cli.md").read_text().splitlines()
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
        tree = ast.parse(path.read_text())
        for text in string_imports(tree):  # import_module("..."), lazy export tables
            if text.endswith("."):
                edges.update(m for m in modules if m.startswith(text))
            elif text in modules:
                edges.add(text)
            elif text.rsplit(".", 1)[0] in modules:  # "module.attribute"
                edges.add(text.rsplit(".", 1)[0])
        for node in ast.walk(tree):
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


@pytest.mark.slow
def test_no_module_imports_another_in_a_circle():
    graph = import_graph()
    dynamics = graph["eavesguard.reports.document.sections.dynamics"]
    assert "eavesguard.reports.document.context" in dynamics
    threshold_cmd = graph["eavesguard.reports.cli.commands.threshold"]
    assert "eavesguard.reports.api.commands" in threshold_cmd  # imported in run()
    # string imports are edges: the CLI loads its commands by name
    assert "eavesguard.reports.cli.commands.attack" in graph["eavesguard.reports.cli"]
    cycle = find_cycle(graph)
    assert cycle is None, "import circle: " + " -> ".join(cycle)


def test_the_cycle_finder_finds_circles():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None
    assert find_cycle({"a": {"a"}}) == ["a", "a"]


def test_no_facade_branches_on_the_channel_model():
    """The channel model answers (``ChannelSpec.model`` looked up in a table of models);
    no module outside the channel models tests which model it has."""
    allowed = {ROOT / "models" / "system" / "channels.py",
               ROOT / "models" / "system" / "gilbert_elliott.py"}
    for layer in ("models", "design", "reports"):
        for path in sorted((ROOT / layer).rglob("*.py")):
            if path in allowed:
                continue
            text = path.read_text()
            for needle in ("is_markov", "is_iid", "== ChannelModel.", "is ChannelModel."):
                assert needle not in text, f"{path.relative_to(ROOT)} branches: {needle}"
