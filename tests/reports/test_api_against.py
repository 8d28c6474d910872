"""API = CLI for the designs against scheme-aware eavesdroppers, Gilbert-Elliott specs with
every ``against``, and decoy specs designed over whole decoy counts (docs/theory.md §5.4)."""

from __future__ import annotations

import json

import pytest

import eavesguard as eg
from eavesguard.models.system.spec import load_spec

from conftest import run_cli

DECOY_SPEC = """
[plant]
name = "paper"
A = [[0.5, 0.1], [0.4, 0.6]]
C = [[1.0, 0.0], [0.0, 1.0]]
Q = 0.01
R = 0.01
[channel]
gamma = 0.2
gamma_bar = {gamma_bar}
gamma_e = 0.3
[encoding]
noise = "decoy"
decoys = 8
[design]
legit_budget = 0.95
{design}
[detector]
{detector}
"""
#: The paper's detector (sec:examples): the designs of ``mu`` do not depend on it.
PAPER_DETECTOR = """kappa = 5e-6
attack_time = 700
horizon = 2000
pfa = 0.01
confidence = 0.95
paths = 4000"""
#: A detector of a short horizon with a window that fits it (those of docs/api.md's
#: ``quick`` spec): the report's threshold and transient sections and ``design --transient``
#: cost a few seconds instead of a minute; the steady design of the decoy count ``K`` does
#: not read the detector or the window.
SHORT_DETECTOR = """kappa = 0.01
attack_time = 60
horizon = 160
pfa = 0.1
confidence = 0.95
paths = 2000"""
GE_USER = ('{ model = "gilbert-elliott", loss = [0.375, 1.0], p_gb = 0.05, p_bg = 0.2 }')


def _write(tmp_path, name="s.toml", gamma_bar="0.5", design="", short=False):
    """The decoy spec; ``short``: with :data:`SHORT_DETECTOR` and ``design.window = 40``."""
    path = tmp_path / name
    detector = SHORT_DETECTOR if short else PAPER_DETECTOR
    design = f"{design}\nwindow = 40" if short else design
    path.write_text(DECOY_SPEC.format(gamma_bar=gamma_bar, design=design, detector=detector))
    return path


def _same(api: dict, cli: dict) -> None:
    """The JSON of the API result and of the command agree (timings aside)."""
    for key in set(api) | set(cli):
        if key in ("timings", "seconds", "larger_run_seconds"):
            continue
        assert api[key] == cli[key], key


@pytest.mark.slow
@pytest.mark.parametrize("path", [None, "examples/robust.toml", "examples/bursty.toml",
                                  "examples/multiplant.toml"])
def test_eg_design_against_certified_equals_the_cli_json(capsys, path):
    spec = load_spec(path)
    api = json.loads(json.dumps(eg.design_scheme(spec, against="certified").to_dict()))
    code, out, err = run_cli(capsys, "design", *([path] if path else []), "--against",
                             "certified", "--json")
    assert code == 0, err
    _same(api, json.loads(out))
    assert api["certificate"] == "labelled" and api["mu"] == api["decoys"] / (api["decoys"] + 1)


@pytest.mark.slow
def test_eg_design_honours_design_against_in_the_spec(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text(open("examples/paper.toml").read().replace(
        'objective = "difference"', 'objective = "difference"\nagainst = "certified"'))
    d = eg.design_scheme(eg.Spec.from_toml(path)).design
    assert d.against == "certified" and d.decoys == 2


@pytest.mark.slow
def test_eg_design_against_mmse_equals_the_cli_json(capsys):
    spec = load_spec(None)
    result = eg.design_scheme(spec, against="mmse", paths=400, steps=150)
    api = json.loads(json.dumps(result.to_dict()))
    code, out, err = run_cli(capsys, "design", "--against", "mmse", "--paths", "400",
                             "--steps", "150", "--json")
    assert code == 0, err
    _same(api, json.loads(out))
    assert api["against"] == "mmse" and api["eaves_error_ci"][0] <= api["eaves_error"]


@pytest.mark.slow
@pytest.mark.parametrize("against", ["naive", "certified", "mmse"])
def test_a_gilbert_elliott_spec_with_every_against(capsys, against):
    """No TypeError: each against designs on the bursty example (mmse: a small run)."""
    extra = ("--paths", "200", "--steps", "40") if against == "mmse" else ()
    code, out, err = run_cli(capsys, "design", "examples/bursty.toml", "--against", against,
                             "--no-threshold", "--json", *extra)
    if against == "mmse" and code != 0:  # a tiny run may miss the target; it must say so
        assert code == 2 and "no encoding meets J_e" in err, err
        return
    assert code == 0, err
    d = json.loads(out)
    assert 0.0 < d["mu"] < 1.0
    if against == "mmse":
        assert any("gilbert-elliott eavesdropper channel" in n for n in d["notes"])
    if against == "certified":
        assert d["certificate"] == "labelled"


@pytest.mark.slow
def test_a_decoy_spec_is_designed_over_whole_K(tmp_path, capsys):
    path = _write(tmp_path)
    code, out, err = run_cli(capsys, "design", str(path), "--no-threshold", "--json")
    assert code == 0, err
    d = json.loads(out)
    K = d["decoys"]
    assert isinstance(K, int) and d["mu"] == pytest.approx(K / (K + 1), abs=1e-15)
    api = eg.design_scheme(eg.Spec.from_toml(path), threshold=False, compare=False).design
    assert api.decoys == K and api.mu == d["mu"]


@pytest.mark.slow
def test_a_decoy_spec_with_gilbert_elliott_channels_is_designed_over_whole_K(tmp_path):
    spec = eg.Spec.from_toml(_write(tmp_path, gamma_bar=GE_USER))
    d = eg.design_scheme(spec, threshold=False, compare=False).design
    assert d.decoys is not None and d.mu == pytest.approx(d.decoys / (d.decoys + 1), abs=1e-15)


@pytest.mark.slow
def test_the_whole_K_is_the_best_admissible_decoy_count(tmp_path):
    """Against every K whose share lies in the feasible interval, by the naive objective."""
    from eavesguard.models.expectations.steady import (
        eaves_error_trace,
        legit_error_trace,
        steady_state,
    )

    spec = eg.Spec.from_toml(_write(tmp_path))
    d = eg.design_scheme(spec, threshold=False, compare=False).design
    ss = steady_state(spec.plant, "decoy")
    lo, hi = d.feasible
    best = max((K for K in range(1, 400) if lo <= K / (K + 1) <= hi),
               key=lambda K: eaves_error_trace(ss, 0.3, K / (K + 1))
               - legit_error_trace(ss, 0.5, K / (K + 1)))
    assert d.decoys == best


@pytest.mark.slow
def test_a_decoy_spec_design_transient_gives_a_whole_K(tmp_path, capsys):
    path = _write(tmp_path, short=True)
    code, out, err = run_cli(capsys, "design", "--transient", str(path), "--json")
    assert code == 0, err
    d = json.loads(out)
    K = d["decoys"]
    assert d["mu"] == pytest.approx(K / (K + 1), abs=1e-15)


@pytest.mark.slow
def test_the_report_designs_a_decoy_spec_over_whole_K_and_honours_against(tmp_path, capsys):
    """eg.report: a decoy spec's mu is K/(K+1); with against = certified it is the CLI's K."""
    out = tmp_path / "decoy"
    eg.report(eg.Spec.from_toml(_write(tmp_path, short=True)), out, paths=40)
    des = json.loads((out / "data.json").read_text())["design"]
    K = des["result"]["decoys"]
    assert des["mu"] == pytest.approx(K / (K + 1), abs=1e-15)
    path = _write(tmp_path, "c.toml", design='against = "certified"', short=True)
    eg.report(eg.Spec.from_toml(path), tmp_path / "cert", paths=40)
    des = json.loads((tmp_path / "cert" / "data.json").read_text())["design"]
    code, cli, err = run_cli(capsys, "design", str(path), "--json", "--no-compare")
    assert code == 0, err
    cli = json.loads(cli)
    assert des["against"] == "certified" and des["result"]["decoys"] == cli["decoys"]
    assert des["mu"] == cli["mu"] and des["J"] == cli["J"]


@pytest.mark.slow
def test_the_bursty_report_honours_against_certified(tmp_path):
    text = open("examples/bursty.toml").read().replace(
        'objective = "difference"', 'objective = "difference"\nagainst = "certified"')
    path = tmp_path / "b.toml"
    path.write_text(text)
    eg.report(eg.Spec.from_toml(path), tmp_path / "rep", paths=40)
    des = json.loads((tmp_path / "rep" / "data.json").read_text())["design"]
    assert des["against"] == "certified" and des["certificate"] == "labelled"
    assert des["mu"] == des["decoys"] / (des["decoys"] + 1)
    assert des["guarantees"]["certified"]["decoys"] == des["decoys"]
