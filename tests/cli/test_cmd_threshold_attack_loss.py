"""``eavesguard threshold --attack-loss``: delay against the attack's true loss rate."""

import json

import pytest

from eavesguard.models.detection.drift import critical_loss

from conftest import assert_one_line_error, run_cli


@pytest.mark.slow
def test_threshold_prints_delay_against_the_loss_rate_and_the_critical_rate(capsys):
    code, out, err = run_cli(capsys, "threshold", "--method", "exact", "--attack-loss",
                             "0.3:0.5:3")
    assert code == 0, err
    assert "critical rate g* = 0.339" in out
    lines = [ln.split() for ln in out.splitlines() if ln.startswith(("0.3 ", "0.4 ", "0.5 "))]
    assert [ln[1] for ln in lines] == ["away", "toward", "toward"]
    means = [float(ln[2]) for ln in lines]
    assert means[0] > means[1] > means[2]


def test_threshold_json_has_the_sweep(capsys):
    code, out, err = run_cli(capsys, "threshold", "--method", "exact", "--attack-loss", "0.45",
                             "--json")
    assert code == 0, err
    doc = json.loads(out)
    sweep = doc["attack_loss"]
    assert sweep["critical_loss"] == pytest.approx(critical_loss(0.2, 0.5), rel=1e-12)
    assert [r["loss"] for r in sweep["rows"]] == [0.45]
    assert sweep["rows"][0]["mean_delay"] > doc["delay"]["mean"]   # slower than at 0.5


@pytest.mark.parametrize("value, match", [
    ("0.5:0.3:4", "LO < HI"),
    ("0.1:0.4:4", "must be in (gamma, 1)"),
    ("1.5", "must be in (gamma, 1)"),
    ("x:y", "LO:HI:N"),
])
def test_threshold_attack_loss_bad_input_is_one_line(capsys, value, match):
    code, out, err = run_cli(capsys, "threshold", "--method", "exact", "--attack-loss", value)
    assert_one_line_error(code, err, match)


def test_threshold_attack_loss_refuses_bursty_channels(capsys):
    code, out, err = run_cli(capsys, "threshold", "examples/bursty.toml", "--attack-loss",
                             "0.3:0.5:3")
    assert_one_line_error(code, err, "not yet supported for bursty")
