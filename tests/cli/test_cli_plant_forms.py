"""``[plant]`` as engineers write it, on the command line: continuous time, noise inputs,
``dt`` in the output, and one-line refusals (docs/theory.md §11)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from eavesguard.models.system.discretise import sample_continuous

from conftest import assert_one_line_error, run_cli

CHANNEL = """
[channel]
gamma = 0.2
gamma_bar = 0.5
gamma_e = 0.3

[encoding]
mu = 0.8
"""

#: A damped oscillator (position, velocity) sampled at 0.1 s, noise force on the velocity.
CONTINUOUS = """
[plant]
name = "oscillator"
Ac = [[0.0, 1.0], [-2.0, -0.8]]
G = [[0.0], [1.0]]
Qc = 0.05
C = [[1.0, 0.0]]
R = 1e-3
dt = 0.1
states = ["position", "velocity"]
""" + CHANNEL

DISCRETE_NOISE_INPUT = """
[plant]
A = [[0.5, 0.2], [0.0, 0.6]]
G = [[0.0], [1.0]]
Qw = 0.01
C = [[1.0, 0.0]]
R = 0.01
""" + CHANNEL


def _write(tmp_path, text, name="spec.toml"):
    f = tmp_path / name
    f.write_text(text)
    return str(f)


def test_continuous_plant_is_sampled_and_dt_is_in_the_json(tmp_path, capsys):
    code, out, err = run_cli(capsys, "analyse", "--json", _write(tmp_path, CONTINUOUS))
    assert code == 0, err
    data = json.loads(out)
    assert data["dt"] == 0.1
    A, Q = sample_continuous(np.array([[0.0, 1.0], [-2.0, -0.8]]), np.array([[0.0], [1.0]]),
                             np.array([[0.05]]), 0.1)
    from eavesguard.models.expectations.steady import steady_state
    from eavesguard.models.system.plant import PlantSpec
    ss = steady_state(PlantSpec(A=A, C=[[1.0, 0.0]], Q=Q, R=1e-3), "paper")
    assert_allclose(data["trace_P_open_loop"], ss.trace_P_open_loop, rtol=1e-12, atol=0)


def test_continuous_plant_text_gives_dt_in_seconds(tmp_path, capsys):
    code, out, err = run_cli(capsys, "analyse", _write(tmp_path, CONTINUOUS))
    assert code == 0, err
    assert "sampling period dt" in out and "0.1 s" in out


def test_discrete_noise_input_plant_runs(tmp_path, capsys):
    code, out, err = run_cli(capsys, "analyse", "--json", _write(tmp_path, DISCRETE_NOISE_INPUT))
    assert code == 0, err
    assert json.loads(out)["dt"] is None


@pytest.mark.parametrize("old, new, match", [
    ("dt = 0.1", "dt = 0", "plant 'oscillator'.dt (the sampling period) must be a finite number "
     "of seconds > 0; got 0"),
    ("dt = 0.1", "dt = -0.5", "must be a finite number of seconds > 0; got -0.5"),
    ("dt = 0.1", 'dt = "fast"', "dt must be a number of seconds > 0"),
    ("dt = 0.1\n", "", "is missing the key 'dt' (a continuous-time plant needs Ac, C, Qc, R"),
    ('name = "oscillator"', 'name = "oscillator"\nA = [[0.5, 0.0], [0.0, 0.5]]',
     "[plant] gives both A (discrete time) and Ac (continuous time); give one"),
    ("Qc = 0.05", "Qc = 0.05\nQ = 0.01", "[plant].Q is a discrete covariance"),
    ("Qc = 0.05", "Qc = -0.05", "Qc must be positive semidefinite"),
    ("G = [[0.0], [1.0]]", "G = [[0.0, 1.0]]", "G must have shape (2, *)"),
    ('states = ["position", "velocity"]', 'states = ["position"]',
     "states must name the 2 states of A; got 1 name(s)"),
    ('states = ["position", "velocity"]', 'states = ["p", "p"]', "states must be distinct"),
])
def test_bad_continuous_plant_is_one_line(tmp_path, capsys, old, new, match):
    assert old in CONTINUOUS
    code, _, err = run_cli(capsys, "analyse", _write(tmp_path, CONTINUOUS.replace(old, new)))
    assert_one_line_error(code, err, match)


@pytest.mark.parametrize("old, new, match", [
    ("Qw = 0.01", "Qw = 0.01\nQ = 0.01", "[plant] gives both Q and Qw"),
    ("Qw = 0.01", "Q = 0.01", "[plant].G is the noise input of Qw"),
    ("Qw = 0.01", "Qc = 0.01", "[plant].Qc is a continuous-time noise intensity"),
    ("A = [[0.5, 0.2], [0.0, 0.6]]", "", "is missing the key 'A'"),
    ("R = 0.01", "R = 0.01\ndt = -1", "must be a finite number of seconds > 0; got -1"),
])
def test_bad_discrete_plant_is_one_line(tmp_path, capsys, old, new, match):
    code, _, err = run_cli(capsys, "analyse",
                           _write(tmp_path, DISCRETE_NOISE_INPUT.replace(old, new)))
    assert_one_line_error(code, err, match)


DETECTOR = """
[detector]
kappa = 5e-6
attack_time = 700
horizon = 2000
h = 3e-3
method = "exact"
"""


def test_threshold_gives_the_times_in_seconds_beside_steps(tmp_path, capsys):
    code, out, err = run_cli(capsys, "threshold", "--wide", _write(tmp_path, CONTINUOUS + DETECTOR))
    assert code == 0, err
    assert "steps of 0.1 s: 70 s, 200 s" in out  # attack_time 700 and horizon 2000 steps
    mean = float(next(line for line in out.splitlines() if line.startswith("delay mean"))
                 .split()[2])
    assert f"; {mean * 0.1:.4g} s" in out


def test_report_spec_section_has_dt_and_the_form(tmp_path):
    import eavesguard as eg
    from eavesguard.reports.document.context import Context  # noqa: F401 - the section's input
    from eavesguard.reports.document.sections.steady import section_spec

    spec = eg.Spec.from_toml(_write(tmp_path, CONTINUOUS + DETECTOR))

    class _Ctx:  # the section reads only the spec
        pass

    ctx = _Ctx()
    ctx.spec = spec
    _, data = section_spec(ctx)
    assert data["dt"] == 0.1 and data["plants"][0]["form"] == "continuous"
    assert data["plants"][0]["states"] == ["position", "velocity"]


def test_simulate_gives_the_run_length_in_seconds(tmp_path, capsys):
    code, out, err = run_cli(capsys, "simulate", "--paths", "200", "--steps", "300",
                             _write(tmp_path, CONTINUOUS))
    assert code == 0, err
    assert "one step is dt = 0.1 s; 300 steps are 30 s" in out
