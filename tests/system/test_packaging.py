"""The installed package: one ``eavesguard`` namespace, nothing else at the top level.

Built and installed for real: ``pip wheel`` of this repository, then a fresh virtual
environment with only that wheel in it.  ``import eavesguard`` is light (its public names
are imported on first use), so the check needs none of the numerical dependencies.
"""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(out),
                    str(ROOT)], check=True, capture_output=True, timeout=600)
    (path,) = out.glob("eavesguard-*.whl")
    return path


@pytest.mark.slow
def test_wheel_top_level_is_eavesguard_only(wheel):
    with zipfile.ZipFile(wheel) as zf:
        names = zf.namelist()
        (top_level,) = [n for n in names if n.endswith(".dist-info/top_level.txt")]
        assert zf.read(top_level).decode().split() == ["eavesguard"]
    tops = {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")}
    assert tops == {"eavesguard"}
    for sub in ("models", "design", "reports"):
        assert f"eavesguard/{sub}/__init__.py" in names
    assert "eavesguard/models/system/examples/paper.toml" in names
    assert "eavesguard/reports/render/templates/report.html" in names
    assert not any(n.startswith(("eavesguard/tests/", "eavesguard/benchmarks/")) for n in names)


@pytest.mark.slow
def test_fresh_venv_imports_eavesguard_but_not_models(wheel, tmp_path):
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True,
                   timeout=120)
    py = venv / "bin" / "python"
    subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install", "--no-deps",
                    "-q", str(wheel)], check=True, capture_output=True, timeout=600)
    ok = subprocess.run([str(py), "-c", "import eavesguard; print(eavesguard.__file__)"],
                        cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert ok.returncode == 0, ok.stderr
    assert "site-packages" in ok.stdout
    for name in ("models", "design", "reports"):
        bad = subprocess.run([str(py), "-c", f"import eavesguard; import {name}"],
                             cwd=tmp_path, capture_output=True, text=True, timeout=60)
        assert bad.returncode == 1
        assert f"No module named '{name}'" in bad.stderr


def tracked_modules() -> list[str]:
    """Every Python module of the package that git tracks, as its path inside the wheel."""
    out = subprocess.run(["git", "ls-files", "*.py"], cwd=ROOT, capture_output=True, text=True,
                         check=True).stdout.split()
    keep = [p for p in out if p.split("/")[0] in ("models", "design", "reports")
            or "/" not in p and p != "setup.py"]
    return sorted(f"eavesguard/{p}" for p in keep)


@pytest.mark.slow
def test_wheel_holds_every_tracked_module(wheel):
    if not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    with zipfile.ZipFile(wheel) as zf:
        names = set(zf.namelist())
    modules = tracked_modules()
    assert len(modules) > 100
    missing = [m for m in modules if m not in names]
    assert not missing, f"modules left out of the wheel: {missing}"


@pytest.mark.slow
def test_every_document_a_docstring_cites_is_in_the_wheel(wheel):
    """Docstrings cite ``docs/theory.md`` and friends: an installed package ships them."""
    import re

    cited = set()
    for path in ROOT.rglob("*.py"):
        if path.relative_to(ROOT).parts[0] in ("models", "design", "reports") or \
                path.parent == ROOT:
            cited |= set(re.findall(r"\bdocs/\w+\.md\b", path.read_text()))
    assert "docs/theory.md" in cited
    with zipfile.ZipFile(wheel) as zf:
        names = set(zf.namelist())
    missing = sorted(c for c in cited if f"eavesguard/{c}" not in names)
    assert not missing, missing
    for cite in cited:
        assert (ROOT / cite).exists(), cite
