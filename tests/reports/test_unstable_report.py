"""The report of an unstable plant (examples/unstable.toml, docs/theory.md §13).

References: the numbers of data.json against the API results they are read
from (analyse, the designs, the attack table), which are checked against
closed forms and Monte Carlo in tests/models and tests/design.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import eavesguard as eg

pytestmark = pytest.mark.slow  # about 10 s of CPU (cvxpy, the attack paths)

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "unstable.toml"


@pytest.fixture(scope="module")
def report_dir(unstable_report):
    """The report of EXAMPLE (200 paths, seed 4), built once per session (tests/conftest.py)
    and shared with tests/system/test_browser.py."""
    return unstable_report.out


def test_unstable_report_says_what_is_bounded_and_what_diverges(report_dir):
    md = (report_dir / "report.md").read_text()
    assert "What is bounded and what diverges" in md
    assert "undefined (unstable plant)" in md
    assert "Bounded: the user" in md and "Diverges: every eavesdropper without the key" in md
    for bad in ("nan", "inf "):
        assert bad not in md.lower().replace("infeasible", "")
    assert (report_dir / "figures" / "unstable_errors.png").stat().st_size > 10_000
    assert "figures/unstable_errors.png" in (report_dir / "report.html").read_text()


def test_unstable_report_numbers_are_the_api_numbers(report_dir):
    data = json.loads((report_dir / "data.json").read_text())
    spec = eg.Spec.from_toml(EXAMPLE)
    a = eg.analyse(spec).plants[0]
    assert data["analysis"]["stable"] is False
    assert data["analysis"]["J"] == pytest.approx(a.J, rel=1e-12)
    assert data["analysis"]["decoy_floor"] == pytest.approx(a.decoy_floor, rel=1e-12)
    assert data["design"]["certified"]["decoys"] == 1
    assert data["design"]["naive"]["J"] <= spec.design.legit_max * (1 + 1e-9)
    rows = {(r["column"], r["eavesdropper"]): r for r in data["attack"]["rows"]}
    floor = data["attack"]["decoy_floor"]
    assert floor[-1] == pytest.approx(a.decoy_floor, rel=1e-12)
    lab = rows[("decoy:1", "labelled")]
    assert abs(lab["at_horizon"] - floor[-1]) <= 2.5 * lab["half_width"][-1]
