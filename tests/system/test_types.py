"""The type checker on ``models/`` and ``design/``: mypy finds no error.

The settings are the ``[tool.mypy]`` section of ``pyproject.toml``.  The repository root
is the package ``eavesguard``, so mypy is pointed at a folder that holds a link
``eavesguard -> <repository root>`` and checks ``-p eavesguard.models -p
eavesguard.design`` there; imported modules outside those two (the package's
``__init__``) are checked as they are followed.  By hand, from the repository root::

    mkdir -p /tmp/eg && ln -sfn "$PWD" /tmp/eg/eavesguard
    (cd /tmp/eg && python -m mypy --config-file "$OLDPWD/pyproject.toml" \\
        -p eavesguard.models -p eavesguard.design)
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("eavesguard.models", "eavesguard.design")


def _link_folder(request: pytest.FixtureRequest, tmp_path: Path) -> Path:
    """A folder holding ``eavesguard -> ROOT``: in pytest's cache (mypy's own cache then
    survives between runs: about 5 s warm, a minute cold) or, without it, ``tmp_path``."""
    cache = getattr(request.config, "cache", None)
    folder = cache.mkdir("mypy") if cache is not None else tmp_path
    link = folder / "eavesguard"
    if not (link.is_symlink() and link.resolve() == ROOT):
        if link.is_symlink() or link.exists():
            link.unlink()
        link.symlink_to(ROOT, target_is_directory=True)
    return folder


@pytest.mark.slow
def test_models_and_design_type_check_clean(request, tmp_path):
    pytest.importorskip("mypy")
    folder = _link_folder(request, tmp_path)
    args = [sys.executable, "-m", "mypy", "--config-file", str(ROOT / "pyproject.toml"),
            "--cache-dir", str(folder / "cache"), "--no-error-summary"]
    for package in PACKAGES:
        args += ["-p", package]
    env = {**os.environ, "MYPYPATH": str(folder)}  # the link before any installed copy
    proc = subprocess.run(args, cwd=folder, env=env, capture_output=True, text=True,
                          timeout=600)
    assert "Can't find package" not in proc.stderr + proc.stdout, proc.stderr
    assert proc.returncode == 0, f"mypy found errors:\n{proc.stdout}{proc.stderr}"
    assert proc.stdout.strip() == ""
