"""The guarantee that holds leads: the naive, the measured MMSE and the certified eavesdropper
side by side (docs/theory.md §5.4), and "confidential" never without its eavesdropper."""

from __future__ import annotations

import json
import re

import pytest

import eavesguard as eg
from eavesguard.models.system.spec import load_spec

from conftest import run_cli

#: Words naming the eavesdropper a "confidential" is for.
EAVESDROPPERS = re.compile(r"naive|mmse|every eavesdropper|labelled|certified", re.I)


def _confidential_lines(text: str) -> list[str]:
    return [line for line in text.splitlines()
            if re.search(r"confidential(?!ity)", line, re.I)]


def test_design_text_shows_the_three_eavesdroppers(capsys):
    code, out, err = run_cli(capsys, "design", "--no-threshold")
    assert code == 0, err
    block = out[out.index("eavesdroppers at the design"):]
    assert "naive (the paper's" in block and "1.1150" in block
    assert "MMSE (knows the scheme" in block and "95 % CI" in block
    assert "certified decoys (every eavesdropper without the key)  0.9043" in block
    assert "K = 2" in block and "J = 0.7805 tr P_OP" in block


@pytest.mark.slow
def test_design_json_equals_the_api_guarantees(capsys):
    code, out, err = run_cli(capsys, "design", "--no-threshold", "--json")
    assert code == 0, err
    cli = json.loads(out)["guarantees"]
    api = json.loads(json.dumps(eg.design_scheme(load_spec(None), threshold=False)
                                .guarantees.to_dict()))
    assert cli == api
    tr = api["trace_P_open_loop"]
    lo, hi = api["mmse_eaves_error_ci"]
    assert lo <= api["mmse_eaves_error"] <= hi and hi < tr  # it beats open loop
    assert api["certified"]["decoys"] == 2
    assert api["naive_eaves_error"] > tr > api["mmse_eaves_error"]


@pytest.mark.slow
@pytest.mark.parametrize("argv", [("analyse",), ("design", "--no-threshold"),
                                  ("design", "--against", "certified"),
                                  ("design", "examples/bursty.toml", "--no-threshold"),
                                  ("design", "examples/multiplant.toml")])
def test_confidential_never_appears_without_its_eavesdropper(capsys, argv):
    code, out, err = run_cli(capsys, *argv)
    assert code == 0, err
    for line in _confidential_lines(out):
        assert EAVESDROPPERS.search(line), line


@pytest.mark.slow
def test_the_report_summary_leads_with_the_guarantee_that_holds(paper_report):
    out = paper_report.out  # the session's paper report (read only)
    md = (out / "report.md").read_text()
    for line in _confidential_lines(md):
        assert EAVESDROPPERS.search(line), line
    summary = json.loads((out / "data.json").read_text())["summary"]
    assert round(summary["certified floor L_lab / tr P_OP"], 3) == 0.904
    assert round(summary["certified J / tr P_OP"], 3) == 0.781
    assert summary["certified decoys K"] == 2
    assert "MMSE eavesdropper / tr P_OP, measured" in summary
    assert summary["naive eavesdropper J_e / tr P_OP"] > 1.0
    data = json.loads((out / "data.json").read_text())
    fig = data["attack"]["against_mu"]["decoy"]
    assert len(fig["labelled_floor"]) == len(fig["decoys"])  # L_lab drawn at mu = K/(K+1)
