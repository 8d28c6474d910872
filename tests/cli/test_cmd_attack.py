"""``eavesguard attack`` and ``eavesguard.attack`` (docs/theory.md §5)."""

from __future__ import annotations

import json

import pytest

import eavesguard as eg

from conftest import assert_one_line_error, run_cli

KEY = "ab" * 16
SMALL = ("--paths", "64", "--steps", "30", "--burn-in", "10", "--key", KEY, "--window", "8")


def test_json_keys(capsys):
    code, out, err = run_cli(capsys, "attack", *SMALL, "--noise", "paper,decoy:2",
                             "--eavesdroppers", "naive,mmse,full", "--json")
    assert code == 0, err
    d = json.loads(out)
    for key in ("trace_P_open_loop", "J", "cells", "certificate", "oracle"):
        assert key in d
    assert set(d["certificate"]) == {"decoy:2"} and set(d["oracle"]) == {"paper", "decoy:2"}
    cell = d["cells"][0]
    assert {"noise", "eavesdropper", "mse", "mse_ci", "ratio"} <= set(cell)
    assert len(cell["mse_ci"]) == 2 and cell["mse_ci"][0] <= cell["mse"] <= cell["mse_ci"][1]
    rows = {(c["noise"], c["eavesdropper"]) for c in d["cells"]}
    assert ("decoy:2", "full") in rows and ("paper", "full") not in rows  # decoys only
    assert d["cells"][0]["ratio"] == pytest.approx(cell["mse"] / d["trace_P_open_loop"])


def test_same_key_same_table(capsys):
    outs = [run_cli(capsys, "attack", *SMALL, "--noise", "matched", "--eavesdroppers",
                    "naive,gpb1", "--json")[1] for _ in range(2)]
    assert outs[0] == outs[1]


@pytest.mark.slow
def test_cli_workers_equal_in_process(capsys):
    argv = ("attack", *SMALL, "--noise", "paper", "--eavesdroppers", "naive,mmse", "--json")
    local = run_cli(capsys, *argv)[1]
    code, dask, err = run_cli(capsys, *argv, "--workers", "2")
    assert code == 0, err
    assert json.loads(dask) == json.loads(local)


def test_text_table(capsys):
    code, out, err = run_cli(capsys, "attack", *SMALL, "--noise", "paper,decoy:1",
                             "--eavesdroppers", "naive,gated,tracks")
    assert code == 0, err
    assert "decoy:1 (mu = 0.5)" in out and "L_K = " in out and "best threshold" in out
    assert "naive: the paper's eavesdropper" in out


def test_python_api():
    spec = eg.Spec.from_toml()
    r = eg.attack(spec, noises=["decoy:3"], eavesdroppers=["full"], paths=64, steps=20,
                  burn_in=5, key=KEY)
    assert isinstance(r, eg.AttackResult)
    assert "AttackResult(paper" in str(r)
    d = r.to_dict()
    assert d["certificate"]["decoy:3"] == r.table.certificate["decoy:3"]
    assert set(d["certificate"]["decoy:3"]) == {"labelled", "full"}
    assert d["key_source"] == "given" and d["key_hex"] is None
    derived = eg.attack(spec, noises=["paper"], eavesdroppers=["naive"], paths=64, steps=20,
                        burn_in=5)
    assert derived.key_source == "derived from seed"
    with pytest.raises(eg.SpecTypeError, match="spec must be an eavesguard.Spec"):
        eg.attack("paper.toml")


@pytest.mark.parametrize("argv, match", [
    (("--noise", "white"), "unknown noise 'white'; valid: paper, matched, decoy:K"),
    (("--noise", "decoy:0"), "decoys must be an integer number of decoy tracks >= 1"),
    (("--noise", "decoy:x"), "the number of decoys must be an integer >= 1"),
    (("--eavesdroppers", "naive,psychic"), "unknown eavesdropper 'psychic'"),
    (("--eavesdroppers", ","), "--eavesdroppers needs at least one name"),
    (("--mu", "1.0"), "--mu must be in (0, 1)"),
    (("--paths", "1"), "--paths must be an integer >= 2"),
    (("--workers", "2", "--processes", "2"), "--processes runs on this machine"),
    (("--hypotheses", "0"), "--hypotheses must be an integer >= 1"),
    (("--noise", "decoy:2", "--hypotheses", "5000"), "hypotheses must be at most 1024"),
    (("--noise", "decoy:2", "--window", "70"), "window of a decoy encoding must be at most 62"),
])
def test_bad_input(capsys, argv, match):
    code, _, err = run_cli(capsys, "attack", *SMALL, *argv)
    assert_one_line_error(code, err, match)


@pytest.mark.parametrize("text, match", [
    ('[encoding]\nnoise = "decoy"\ndecoys = 1\nmu = 0.8\n', "does not match decoys = 1"),
    ('[encoding]\nnoise = "decoy"\ndecoys = 0\n', "encoding.decoys must be an integer"),
    ('[encoding]\nnoise = "decoy"\ndecoys = 2.5\n', "encoding.decoys must be an integer"),
    ('[encoding]\nmu = 0.8\n[design]\neaves_epsilon = 1.5\n', "design.eaves_epsilon must be"),
])
def test_bad_spec(capsys, tmp_path, text, match):
    base = ('[plant]\nA = [[0.5, 0.1], [0.4, 0.6]]\nC = 1.0\nQ = 0.01\nR = 0.01\n'
            '[channel]\ngamma = 0.2\ngamma_bar = 0.5\ngamma_e = 0.3\n')
    f = tmp_path / "s.toml"
    f.write_text(base + text)
    code, _, err = run_cli(capsys, "attack", str(f), *SMALL)
    assert_one_line_error(code, err, match)


def test_progress_counts_paths_to_the_end(paper_ss):
    from eavesguard.models.eavesdroppers.table import simulate_attack

    calls = []
    simulate_attack(paper_ss, gamma_e=0.3, gamma_bar=0.5, mu=0.8, noises=("paper",),
                    eavesdroppers=("naive",), paths=3 * 2048 + 5, steps=6, burn_in=2,
                    key=KEY, progress=lambda *a: calls.append(a))
    # no mmse and no gate: no pilot; one block per task by default with a bar
    assert calls == [(0, 6149, "paths"), (2048, 6149, "paths"), (4096, 6149, "paths"),
                     (6144, 6149, "paths"), (6149, 6149, "paths")]


def test_progress_counts_the_pilots_in_a_total_known_at_the_start(paper_ss):
    from eavesguard.models.eavesdroppers.table import pilot_weight, simulate_attack

    calls = []
    eaves = ("naive", "mmse", "gated")
    noises = ("paper", "decoy:2")
    tab = simulate_attack(paper_ss, gamma_e=0.3, gamma_bar=0.5, mu=0.8, noises=noises,
                          eavesdroppers=eaves, paths=40, steps=30, burn_in=10, key=KEY,
                          progress=lambda *a: calls.append(a))
    pilots = [pilot_weight(nm, eaves, paths=40, steps=30, burn_in=tab.burn_in)
              for nm in noises]
    fixed = pilot_weight("decoy:2", eaves, paths=40, steps=30, burn_in=10, window=8,
                         hypotheses=8)
    assert 0 < fixed < pilots[1]  # sizes given: only the gates' pilot is left
    total = 40 + sum(pilots)
    assert pilots[1] > pilots[0] > 0  # decoy pilots grow the sets too: dearer
    assert [c[2] for c in calls] == ["pilot paper", "pilot decoy:2", "paths", "paths"]
    assert {c[1] for c in calls} == {total}  # the same total from the first call
    assert [c[0] for c in calls] == [0, pilots[0], sum(pilots), total]


def test_cli_progress_bar_on_request_only(capsys):
    argv = ("attack", *SMALL, "--noise", "paper", "--eavesdroppers", "naive")
    code, out, err = run_cli(capsys, *argv, "--progress")
    assert code == 0 and "eavesguard attack: paths: 100%" in err
    code, out, err = run_cli(capsys, *argv)  # stderr is not a terminal here: no bar
    assert code == 0 and err == ""
