"""docs/notebook.ipynb runs end to end (the built-in example and a continuous-time plant).

Needs nbformat, nbclient and ipykernel; skipped when they are not installed.
"""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_the_notebook_runs_and_shows_tables(tmp_path):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    nb = nbformat.read(ROOT / "docs" / "notebook.ipynb", as_version=4)
    nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                            resources={"metadata": {"path": str(tmp_path)}}).execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    assert not [o for o in outputs if o.get("output_type") == "error"]
    html = [o["data"]["text/html"] for o in outputs if "text/html" in o.get("data", {})]
    assert len(html) >= 5  # analyse, design, simulate, and the oscillator's analyse and design
    assert any("<caption>plant oscillator</caption>" in h for h in html)
    assert any("sampling period dt" in h and "0.1 s" in h for h in html)
    texts = [o["data"].get("text/plain", "") for o in outputs if "data" in o]
    assert "True" in texts  # the Monte Carlo agrees with the analytic J
