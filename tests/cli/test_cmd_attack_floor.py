"""``eavesguard attack``: decoy columns against the labelled floor (docs/theory.md §5.3).

References: the closed forms of :mod:`eavesguard.models.eavesdroppers.labelled`
(checked on their own against an independent simulation), recomputed here.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import eavesguard as eg
from eavesguard.models.eavesdroppers.labelled import (
    full_information_floor,
    labelled_floor,
    labelled_floor_series,
    settling_steps,
)
from eavesguard.models.expectations.steady import steady_state
from eavesguard.models.system.gilbert_elliott import GilbertElliott

from conftest import run_cli

KEY = "cd" * 16
SLOW = ("[plant]\nname = \"slow\"\n"
        "A = [[0.99375651, -0.04972927], [0.04972927, 0.99375651]]\n"  # 0.995 rot(0.05)
        "C = [[1.0, 0.0]]\nQ = 0.01\nR = [[0.01]]\n"
        "[channel]\ngamma = 0.2\ngamma_bar = 0.5\ngamma_e = 0.3\n"
        "[encoding]\nmu = 0.8\n")


def _json(capsys, *argv):
    code, out, err = run_cli(capsys, "attack", *argv, "--key", KEY, "--json")
    assert code == 0, err
    return json.loads(out)


def test_json_certificate_bracket_and_default_burn_in(capsys, paper_ss):
    d = _json(capsys, "--noise", "paper,decoy:2", "--eavesdroppers", "mmse,tracks",
              "--paths", "64", "--steps", "60", "--window", "8", "--hypotheses", "8")
    cert = d["certificate"]["decoy:2"]
    assert cert["labelled"] == pytest.approx(labelled_floor(paper_ss, 2, 0.3), rel=1e-12)
    assert cert["full"] == pytest.approx(full_information_floor(paper_ss, 2), rel=1e-12)
    assert set(d["certificate"]) == {"decoy:2"}
    s_set = settling_steps(paper_ss, 2, 0.3)
    assert d["burn_in"] == d["settling_burn_in"] == s_set == d["settling"]["decoy:2"]
    floor = float(np.mean(labelled_floor_series(paper_ss, 2, 0.3, 61)[1:][s_set:]))
    assert d["floor_window"]["decoy:2"] == pytest.approx(floor, rel=1e-12)
    mmse = next(c for c in d["cells"] if c["noise"] == "decoy:2" and c["eavesdropper"] == "mmse")
    assert d["bracket"] == {"decoy:2": [d["floor_window"]["decoy:2"], mmse["mse"]]}


def test_text_says_the_floor_and_a_short_burn_in(capsys):
    argv = ("attack", "--noise", "decoy:2", "--eavesdroppers", "tracks", "--paths", "64",
            "--steps", "60", "--key", KEY)
    code, out, err = run_cli(capsys, *argv)
    assert code == 0, err
    assert "(the settling time of the labelled floor" in out
    assert "L_lab averaged over the measured steps" in out and "full-information L_K" in out
    code, out, err = run_cli(capsys, *argv, "--burn-in", "2")
    assert code == 0, err
    assert "burn-in 2, SHORTER than the settling time of the labelled floor" in out
    assert "note: burn-in 2 is shorter than the settling time" in out


def test_slow_plant_default_burn_in_is_the_settling_time(capsys, tmp_path):
    f = tmp_path / "slow.toml"
    f.write_text(SLOW)
    spec = eg.Spec.from_toml(str(f))
    ss = steady_state(spec.plant)
    s_set = settling_steps(ss, 4, 0.3)
    assert s_set > 200  # rho(A) = 0.995
    d = _json(capsys, str(f), "--noise", "decoy:4", "--eavesdroppers", "naive,tracks",
              "--paths", "64", "--steps", str(s_set + 40))
    assert d["burn_in"] == s_set
    for c in d["cells"]:  # every cell above the floor averaged over its own window
        assert c["mse_ci"][1] >= d["floor_window"]["decoy:4"], c["eavesdropper"]


def test_gilbert_elliott_eavesdropper_channel(capsys, tmp_path, paper_ss):
    f = tmp_path / "ge.toml"
    f.write_text('[plant]\nA = [[0.5, 0.1], [0.4, 0.6]]\nC = 1.0\nQ = 0.01\nR = 0.01\n'
                 '[channel]\ngamma = 0.2\ngamma_bar = 0.5\n'
                 'gamma_e = {model = "gilbert-elliott", loss = [0.1, 0.8], p_gb = 0.1, '
                 'p_bg = 0.25}\n[encoding]\nmu = 0.8\n')
    d = _json(capsys, str(f), "--noise", "decoy:2", "--eavesdroppers", "tracks", "--paths",
              "64", "--steps", "40")
    chain = GilbertElliott(0.1, 0.8, 0.1, 0.25)
    assert d["gamma_e"] == chain.to_dict()
    assert d["certificate"]["decoy:2"]["labelled"] == pytest.approx(
        labelled_floor(paper_ss, 2, chain), rel=1e-12)
    code, out, err = run_cli(capsys, "attack", str(f), "--noise", "decoy:2",
                             "--eavesdroppers", "tracks", "--paths", "64", "--steps", "40")
    assert code == 0, err
    assert "gamma_e = GE(loss = [0.1, 0.8]" in out
