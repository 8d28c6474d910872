"""The report for Gilbert-Elliott channels (docs/theory.md §10): it shows the i.i.d.
detector's measured false alarms under bursts, the certificates and the Monte Carlo check."""

from __future__ import annotations

import json

import pytest

from conftest import run_cli


@pytest.mark.slow
def test_bursty_report_shows_the_measured_iid_false_alarms(tmp_path, capsys):
    out = tmp_path / "rep"
    code, _, err = run_cli(capsys, "report", "examples/bursty.toml", "--out", str(out),
                           "--paths", "300", "--threshold-paths", "3000")
    assert code == 0, err
    data = json.loads((out / "data.json").read_text())
    iid = data["detection"]["hidden_markov"]["iid"]
    assert iid["measured_lower"] > 10 * iid["designed_upper"]
    md = (out / "report.md").read_text()
    assert "i.i.d. detector, under the bursts (measured)" in md
    assert f"{iid['measured_pfa']:.6g}" in md  # the document shows the data's number
    assert abs(data["closed_loop"]["J_z"]) < 4 and abs(data["closed_loop"]["J_e_z"]) < 4
    assert data["design"]["plants"][0]["legit"]["min_slack"] > -1e-8
    assert (out / "figures" / "bursts.png").stat().st_size > 1000
    assert "<table>" in (out / "report.html").read_text()
