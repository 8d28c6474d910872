"""Spec files: parsing, defaults, and a clear error for every kind of bad input."""

import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_allclose

from eavesguard.models.base.errors import AssumptionWarning, SpecError
from eavesguard.models.system.channels import Interval
from eavesguard.models.system.plant import PlantSpec
from eavesguard.models.system.spec import load_spec, paper_example_path

BASE = """
[plant]
A = [[0.5, 0.1], [0.4, 0.6]]
C = [[1.0, 0.0], [0.0, 1.0]]
Q = 0.01
R = 0.01

[channel]
gamma = 0.2
gamma_bar = 0.5
gamma_e = 0.3

[encoding]
mu = 0.8
"""


def write(tmp_path, text, name="spec.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_builtin_paper_example(paper_spec):
    assert paper_spec.source == "built-in paper example"
    p = paper_spec.plant
    assert_allclose(p.A, [[0.5, 0.1], [0.4, 0.6]])
    assert_allclose(p.Q, 0.01 * np.eye(2))
    assert (paper_spec.channel.gamma, paper_spec.channel.gamma_bar,
            paper_spec.channel.gamma_e) == (0.2, 0.5, 0.3)
    assert paper_spec.encoding.mu == 0.8 and paper_spec.encoding.noise == "paper"
    assert paper_spec.detector.attack_time == 700 and paper_spec.detector.horizon == 2000
    assert paper_spec.design.legit_budget == 0.9


def test_examples_folder_holds_the_shipped_specs():
    from pathlib import Path
    root = Path(__file__).resolve().parents[2]
    for name in ("paper.toml", "paper_detection.toml"):
        assert (root / "examples" / name).read_text() == paper_example_path(name).read_text()
    det = load_spec(root / "examples" / "paper_detection.toml")
    assert det.channel.gamma_bar == 0.3 and det.detector.h == 3e-3
    assert det.detector.kappa == 5e-6


@pytest.mark.parametrize("name", ["paper.toml", "paper_detection.toml", "robust.toml",
                                  "multiplant.toml"])
def test_every_example_loads(name):
    from pathlib import Path
    spec = load_spec(Path(__file__).resolve().parents[2] / "examples" / name)
    assert spec.plants and spec.channel.gamma_bar is not None


def test_noise_as_a_number_is_a_multiple_of_the_identity(tmp_path):
    from eavesguard.models.expectations.steady import steady_state
    spec = load_spec(write(tmp_path, BASE.replace("mu = 0.8", "mu = 0.8\nnoise = 0.005")))
    ss = steady_state(spec.plant, spec.encoding.noise)
    assert_allclose(ss.Sigma_noise, 0.005 * np.eye(2), rtol=0, atol=0)


def test_minimal_spec_defaults(tmp_path):
    spec = load_spec(write(tmp_path, BASE))
    assert spec.detector is None
    assert spec.design.objective == "difference" and spec.design.aggregate == "min"
    assert spec.simulation.detector == "known"
    assert not spec.multi_plant


def test_arrays_are_read_only(paper_spec):
    with pytest.raises(ValueError):
        paper_spec.plant.A[0, 0] = 2.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        paper_spec.plant.name = "x"


def test_intervals_and_several_plants(tmp_path):
    text = BASE.replace("[plant]", "[[plants]]\nname = \"a\"").replace(
        "gamma_bar = 0.5", "gamma_bar = [0.4, 0.6]")
    text = text.replace("[channel]", "[[plants]]\nname = \"b\"\nA = 0.7\nC = 1.0\nQ = 1.0\n"
                        "R = 2.0\n\n[channel]")
    spec = load_spec(write(tmp_path, text))
    assert [p.name for p in spec.plants] == ["a", "b"] and spec.multi_plant
    assert spec.channel.gamma_bar == Interval(0.4, 0.6)
    assert spec.channel.nominal().gamma_bar == pytest.approx(0.5)
    with pytest.raises(SpecError, match="this spec has 2 plants"):
        _ = spec.plant


def test_from_statespace():
    import control
    sys = control.ss([[0.5, 0.1], [0.4, 0.6]], [[0], [0]], np.eye(2), 0, dt=1)
    p = PlantSpec.from_statespace(sys, Q=0.01, R=0.01)
    assert_allclose(p.A, [[0.5, 0.1], [0.4, 0.6]])
    # a continuous-time system is sampled from its noise intensity Qc (docs/theory.md §11)
    with pytest.raises(SpecError, match="continuous-time StateSpace takes the noise intensity Qc"):
        PlantSpec.from_statespace(control.ss([[-1.0]], [[1.0]], [[1.0]], 0), Q=1.0, R=1.0)


BAD = [
    ("A = [[0.5, 0.1], [0.4, 0.6]]\nC = [[1.0, 0.0], [0.0, 1.0]]",
     "A = [[1.2, 0.0], [0.0, 0.5]]\nC = [[0.0, 1.0]]",
     SpecError, r"\(A, C\) is not detectable: the mode\(s\) at eigenvalue 1\.2"),
    ("mu = 0.8", "mu = 0.8\n[design]\nhorizon = 0", SpecError,
     r"design\.horizon must be an integer >= 1; got 0"),
    ("mu = 0.8", "mu = 0.8\n[design]\nlegit_max = -1.0", SpecError,
     r"design\.legit_max must be > 0"),
    ("mu = 0.8", "mu = 0.8\nnoise = -1.0", SpecError,
     r"encoding\.noise as a number \(a multiple of I\) must be finite and >= 0"),
    ("gamma_e = 0.3", "gamma_e = 1.3", SpecError,
     r"channel\.gamma_e must be in \(0, 1\); got 1\.3"),
    ("gamma = 0.2", "gamma = 0.0", SpecError, r"channel\.gamma must be in \(0, 1\); got 0\.0"),
    ("gamma = 0.2", "gamma = 0.6", SpecError, r"gamma_bar must be greater than channel\.gamma"),
    ("Q = 0.01", "Q = [[0.01, 0.002], [0.0, 0.01]]", SpecError, r"plant\.Q must be symmetric"),
    ("R = 0.01", "R = [[0.01, 0.0], [0.0, -0.01]]", SpecError,
     r"plant\.R must be positive definite; its smallest eigenvalue is -0\.01"),
    ("R = 0.01", "R = 0.01\nSigma0 = [[1.0, 2.0], [2.0, 1.0]]", SpecError,
     r"plant\.Sigma0 must be positive definite"),
    ("C = [[1.0, 0.0], [0.0, 1.0]]", "C = [[1.0, 0.0, 0.0]]", SpecError,
     r"plant\.C must have shape \(\*, 2\); got \(1, 3\)"),
    ("Q = 0.01", "Q = [[0.01, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.01]]", SpecError,
     r"plant\.Q must have shape \(2, 2\); got \(3, 3\)"),
    ("A = [[0.5, 0.1], [0.4, 0.6]]", "A = [[0.5, nan], [0.4, 0.6]]", SpecError,
     r"plant\.A must have finite entries"),
    ("Q = 0.01", "Q = inf", SpecError, r"plant\.Q must be finite"),
    ("gamma_bar = 0.5", "gamma_bar = \"0.5\"", SpecError,
     r"channel\.gamma_bar must be a number in \(0, 1\); got '0\.5'"),
    ("A = [[0.5, 0.1], [0.4, 0.6]]", "A = [[0.5, \"x\"], [0.4, 0.6]]", SpecError,
     r"plant\.A must be a matrix of numbers"),
    ("mu = 0.8", "mu = 1.0", SpecError, r"encoding\.mu must be in \[0, 1\); got 1\.0"),
    ("mu = 0.8", "mu = 0.8\nnoise = \"fancy\"", SpecError,
     r"encoding\.noise must be one of paper, matched, decoy or a matrix; got 'fancy'"),
    ("mu = 0.8", "mu = 0.8\nkey = \"zz\"", SpecError, r"encoding\.key must be a hex string"),
    ("gamma_e = 0.3", "gamma_e = 0.3\ngama = 0.1", SpecError,
     r"unknown key 'gama' in \[channel\]; valid keys: gamma, gamma_bar, gamma_e"),
    ("[encoding]", "[encodng]", SpecError, r"unknown key 'encodng' in \[top level\]"),
    ("gamma_e = 0.3", "gamma_e = [0.5, 0.3]", SpecError, r"interval must have lo <= hi"),
    ("mu = 0.8", "mu = 0.8\n[design]\nlegit_budget = 1.5", SpecError,
     r"design\.legit_budget must be in \(0, 1\]"),
    ("mu = 0.8", "mu = 0.8\n[design]\nobjective = \"ratio\"", SpecError,
     r"design\.objective 'ratio' is not an objective of against = 'naive': expected "
     r"'difference' or 'relative'"),
    ("mu = 0.8", "mu = 0.8\n[design]\nobjective = \"share\"", SpecError,
     r"design\.objective must be one of 'difference', 'relative', 'ratio'; got 'share'"),
    ("mu = 0.8", "mu = 0.8\n[detector]\nkappa = 2.0", SpecError,
     r"detector\.kappa must be in \(0, 1\); got 2\.0"),
    ("mu = 0.8", "mu = 0.8\n[detector]\nattack_time = 3000\nhorizon = 2000", SpecError,
     r"detector\.attack_time must be before detector\.horizon"),
    ("mu = 0.8", "mu = 0.8\n[detector]\npfa = 0.01\nh = 0.003", SpecError,
     r"give pfa .* or h .*, not both"),
    ("mu = 0.8", "mu = 0.8\n[simulation]\nsteps = 10\nburn_in = 10", SpecError,
     r"simulation\.burn_in must be shorter than simulation\.steps"),
    ("mu = 0.8", "mu = 0.8\n[simulation]\npaths = 0", SpecError,
     r"simulation\.paths must be an integer >= 1; got 0"),
]


@pytest.mark.parametrize("old, new, exc, match", BAD, ids=[b[3][:40] for b in BAD])
def test_bad_spec(tmp_path, old, new, exc, match):
    assert old in BASE
    with pytest.raises(exc, match=match):
        load_spec(write(tmp_path, BASE.replace(old, new, 1)))


def test_toml_syntax_error_names_the_line(tmp_path):
    with pytest.raises(SpecError, match=r"is not valid TOML: .*at line 5"):
        load_spec(write(tmp_path, BASE.replace("C = [[1.0, 0.0], [0.0, 1.0]]", "C = [[1.0, 0.0")))


def test_missing_file_and_sections(tmp_path):
    with pytest.raises(SpecError, match=r"spec file '.*nope\.toml' not found"):
        load_spec(tmp_path / "nope.toml")
    with pytest.raises(SpecError, match=r"missing the section \[channel\]"):
        load_spec(write(tmp_path, BASE.split("[channel]")[0]))
    with pytest.raises(SpecError, match=r"missing the section \[plant\]"):
        load_spec(write(tmp_path, "[channel]" + BASE.split("[channel]")[1]))
    with pytest.raises(SpecError, match=r"\[plant\] is missing the key 'R'"):
        load_spec(write(tmp_path, BASE.replace("R = 0.01", "")))


def test_unobservable_pair_warns_with_the_papers_assumption(tmp_path):
    text = BASE.replace("A = [[0.5, 0.1], [0.4, 0.6]]", "A = [[0.5, 0.0], [0.0, 0.6]]").replace(
        "C = [[1.0, 0.0], [0.0, 1.0]]", "C = [[1.0, 0.0]]").replace("R = 0.01", "R = [[0.01]]")
    with pytest.warns(AssumptionWarning, match=r"\(A, C\) is not observable; the paper assumes"):
        spec = load_spec(write(tmp_path, text))
    assert not spec.plant.observable


def test_spec_from_a_named_pipe(tmp_path, monkeypatch):
    """A FIFO (as from '<(cat spec)') is read; one with no writer fails instead of hanging."""
    import os
    import threading

    from eavesguard.models.system import spec as specfile
    fifo = tmp_path / "spec.fifo"
    os.mkfifo(fifo)

    def writer():
        with open(fifo, "w") as f:
            f.write(BASE)

    t = threading.Thread(target=writer)
    t.start()
    spec = load_spec(fifo)
    t.join(timeout=10)
    assert spec.channel.gamma_bar == 0.5
    monkeypatch.setattr(specfile, "FIFO_WAIT_SECONDS", 0.2)
    with pytest.raises(SpecError, match=r"is a named pipe and nothing wrote to it within 0\.2 s"):
        load_spec(fifo)


@pytest.mark.parametrize("name", ["x\ny", "<script>", "a`b", "", "n" * 65])
def test_plant_names_are_safe_in_tables_and_reports(tmp_path, name):
    import json
    text = BASE.replace("[plant]", f"[plant]\nname = {json.dumps(name)}")
    with pytest.raises(SpecError, match=r"name must be"):
        load_spec(write(tmp_path, text))


def test_empty_plants_array(tmp_path):
    text = "plants = []\n" + "[channel]" + BASE.split("[channel]")[1]
    with pytest.raises(SpecError, match=r"\[\[plants\]\] must hold at least one plant"):
        load_spec(write(tmp_path, text))
