"""``eavesguard jam``: delay, false alarms and leakage against the jammer's loss rate."""

import json

import pytest

from eavesguard.models.detection.drift import critical_loss

from conftest import assert_one_line_error, run_cli

SMALL = """
[plant]
A = [[0.5, 0.1], [0.4, 0.6]]
C = [[1.0, 0.0], [0.0, 1.0]]
Q = 0.01
R = 0.01

[channel]
gamma = 0.2
gamma_bar = {gamma_bar}
gamma_e = 0.3
gamma_e_passive = 0.6
{extra}

[encoding]
mu = 0.8

[design]
window = 60

[detector]
kappa = 1e-3
attack_time = 150
horizon = 500
pfa = 0.05
paths = 4000
"""


def _write(tmp_path, gamma_bar="0.5", extra=""):
    p = tmp_path / "jam.toml"
    p.write_text(SMALL.format(gamma_bar=gamma_bar, extra=extra))
    return str(p)


def test_jam_json_has_the_contract_fields(capsys, tmp_path):
    code, out, err = run_cli(capsys, "jam", _write(tmp_path), "--attack-loss", "0.25:0.5:4",
                             "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["critical_loss"] == pytest.approx(critical_loss(0.2, 0.5), rel=1e-12)
    losses = [r["loss"] for r in doc["rows"]]
    assert losses == pytest.approx([0.25, 1 / 3, 5 / 12, 0.5])
    assert doc["best_loss"] in losses
    best = max(doc["rows"], key=lambda r: r["leakage"])
    assert doc["best_loss"] == best["loss"]
    for row in doc["rows"]:
        assert {"detector", "loss", "mean_delay", "false_alarm_probability",
                "leakage"} <= set(row)
        assert row["detector"] == "shiryaev"
    assert doc["rows"][0]["gamma_e"] == pytest.approx(0.55)        # 0.6 -> 0.3 linearly
    assert "naive" in doc["eavesdropper"]


@pytest.mark.slow
def test_jam_robust_detectors_on_an_interval(capsys, tmp_path):
    code, out, err = run_cli(capsys, "jam", _write(tmp_path, gamma_bar="[0.3, 0.5]"),
                             "--attack-loss", "0.3:0.5:3", "--detector", "mixture,glr")
    assert code == 0, err
    assert "mixture on [0.3, 0.5]" in out and "glr on [0.3, 0.5]" in out
    assert "jammer's best g" in out


@pytest.mark.parametrize("args, match", [
    (("--attack-loss", "0.5:0.3:4"), "LO < HI"),
    (("--attack-loss", "0.4:0.4:4"), "LO < HI"),
    (("--attack-loss", "0.1:0.4:4"), "must be in (gamma, 1)"),
    (("--attack-loss", "0.3:1.0:4"), "must be in (gamma, 1)"),
    (("--attack-loss", "0.3:0.5:3", "--detector", "cusum"), "detector must be one of"),
])
def test_jam_bad_input_is_one_line(capsys, tmp_path, args, match):
    code, out, err = run_cli(capsys, "jam", _write(tmp_path), *args)
    assert_one_line_error(code, err, match)


def test_jam_gamma_e_table_that_is_not_a_function_is_one_line(capsys, tmp_path):
    spec = _write(tmp_path, extra="gamma_e_table = [[0.3, 0.5], [0.3, 0.4], [0.5, 0.3]]")
    code, out, err = run_cli(capsys, "jam", spec, "--attack-loss", "0.3:0.5:3")
    assert_one_line_error(code, err, "not a function of g")


def test_jam_refuses_bursty_channels_in_one_line(capsys):
    code, out, err = run_cli(capsys, "jam", "examples/bursty.toml", "--attack-loss", "0.3:0.5:3")
    assert_one_line_error(code, err, "does not support gilbert-elliott channels yet")


def test_jam_needs_a_range_for_the_robust_detectors(capsys, tmp_path):
    code, out, err = run_cli(capsys, "jam", _write(tmp_path), "--attack-loss", "0.4",
                             "--detector", "glr")
    assert_one_line_error(code, err, "need a range of attack loss rates")


@pytest.mark.slow
def test_design_against_jammer_json(capsys, tmp_path):
    code, out, err = run_cli(capsys, "design", _write(tmp_path, gamma_bar="[0.3, 0.5]"),
                             "--against-jammer", "--jam-detector", "shiryaev", "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["best"]["kind"] == "shiryaev"
    assert doc["losses"] == pytest.approx([0.3, 0.4, 0.5])
    assert doc["best"]["worst_objective"] == pytest.approx(min(doc["best"]["objective"]))
    assert doc["always_on"]["kind"] == "always-on"
    assert doc["gain_over_always_on"] == pytest.approx(
        doc["best"]["worst_objective"] - doc["always_on"]["worst_objective"])


def test_design_against_jammer_needs_the_rates(capsys, tmp_path):
    code, out, err = run_cli(capsys, "design", _write(tmp_path), "--against-jammer")
    assert_one_line_error(code, err, "needs the jammer's loss rates")
