"""``eavesguard analyse`` on an unstable plant, and its bad inputs (docs/theory.md §13).

References: the closed forms of models/expectations/unstable.py are checked
against Monte Carlo in tests/models/test_unstable_expectations.py; here the
command's JSON against those functions and the Kronecker solve, and each
bad input against the error contract (one line, exit status 2).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from eavesguard.models.eavesdroppers.labelled import labelled_floor_series
from eavesguard.models.expectations.steady import steady_state
from eavesguard.models.expectations.unstable import horizon_limit, oracle_error_series
from eavesguard.models.system.spec import load_spec

from conftest import assert_one_line_error, run_cli

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "unstable.toml"

IID = """
[plant]
A = [[1.2, 0.1], [0.0, 0.5]]
C = [[1.0, 0.0]]
Q = [[0.6, 0.2], [0.2, 0.5]]
R = [[0.2]]

[channel]
gamma = 0.1
gamma_bar = 0.3
gamma_e = 0.2

[encoding]
mu = 0.3

[design]
horizon = 20
"""


def _write(tmp_path, text):
    path = tmp_path / "spec.toml"
    path.write_text(text)
    return str(path)


def test_json_of_an_unstable_plant(capsys, tmp_path):
    code, out, err = run_cli(capsys, "analyse", "--json", _write(tmp_path, IID))
    assert code == 0 and err == ""
    d = json.loads(out)
    assert d["stable"] is False and d["horizon"] == 20
    assert d["growth_rate"] == pytest.approx(1.44)
    a = 0.3 + 0.7 * 0.3  # gamma_bar + (1 - gamma_bar) mu
    A, Q = np.array([[1.2, 0.1], [0.0, 0.5]]), np.array([[0.6, 0.2], [0.2, 0.5]])
    ss = steady_state(load_spec(_write(tmp_path, IID)).plant)
    U = a * Q + (1 - a) * ss.P_bar
    X = np.linalg.solve(np.eye(4) - a * np.kron(A, A), U.ravel()).reshape(2, 2)
    assert d["J"] == pytest.approx(np.trace(X), rel=1e-10)
    assert d["mu_max"] == pytest.approx((1 / 1.44 - 0.3) / 0.7, rel=1e-12)
    assert d["oracle_error"] == pytest.approx(oracle_error_series(ss, 0.2, 0.3, 21)[20],
                                              rel=1e-12)
    assert "decoy_floor" in d and d["decoy_floor"] is None
    assert "NaN" not in out and "Infinity" not in out


def test_example_decoy_floor_and_text(capsys):
    code, out, err = run_cli(capsys, "analyse", "--json", str(EXAMPLE))
    assert code == 0
    d = json.loads(out)
    ss = steady_state(load_spec(EXAMPLE).plant, "decoy")
    assert d["decoy_floor"] == pytest.approx(labelled_floor_series(ss, 1, 0.2, 31)[30],
                                             rel=1e-12)
    assert d["J"] <= d["legit_max"] and d["mu"] == 0.5 < d["mu_max"]
    code, out, err = run_cli(capsys, "analyse", str(EXAMPLE))
    assert code == 0
    assert "undefined (unstable plant)" in out and "nan" not in out and "inf" not in out
    assert "every eavesdropper without the key: diverges, certified" in out


def test_diverging_user_is_said_in_words(capsys, tmp_path):
    code, out, err = run_cli(capsys, "analyse", "--json", "--mu", "0.7",
                             _write(tmp_path, IID))
    assert code == 0
    d = json.loads(out)
    assert d["J"] is None and d["user_bounded"] is False
    code, out, err = run_cli(capsys, "analyse", "--mu", "0.7", _write(tmp_path, IID))
    assert "undefined (diverges" in out and "user: DIVERGES" in out


def _horizon_max():
    return horizon_limit(steady_state(load_spec(EXAMPLE).plant))


@pytest.mark.parametrize("old, new, match", [
    ("horizon = 20", "horizon = 20\nlegit_budget = 0.9", "design.legit_budget is relative to "
     "tr P_OP, which is undefined for the unstable plant"),
    ("horizon = 20", "horizon = 20\neaves_margin = 0.1", "give design.legit_max"),
    ("horizon = 20", "horizon = 20\nlegit_max = 0.5", "not above tr P_bar"),
    ("horizon = 20", "horizon = 0", "design.horizon must be an integer >= 1; got 0"),
    ("horizon = 20", "horizon = 100000", "the largest horizon that works is "),
    ("horizon = 20", "window = 300", "design.horizon is needed"),
    ("C = [[1.0, 0.0]]", "C = [[0.0, 1.0]]", "(A, C) is not detectable"),
    ("mu = 0.3", "mu = 0.3\nnoise = \"matched\"", "'matched' (P_OP - P_bar) is undefined"),
])
def test_bad_unstable_input_is_one_line(capsys, tmp_path, old, new, match):
    assert old in IID
    code, out, err = run_cli(capsys, "analyse", _write(tmp_path, IID.replace(old, new, 1)))
    assert_one_line_error(code, err, match)


def test_horizon_just_inside_the_float_range_is_analysed(capsys, tmp_path):
    top = _horizon_max()
    code, out, err = run_cli(capsys, "analyse", "--json",
                             _write(tmp_path, IID.replace("horizon = 20", f"horizon = {top}")))
    assert code == 0, err
    d = json.loads(out)
    assert d["horizon"] == top and d["naive_error"] is not None and np.isfinite(d["naive_error"])
    code, out, err = run_cli(capsys, "analyse",
                             _write(tmp_path, IID.replace("horizon = 20",
                                                          f"horizon = {top + 1}")))
    assert_one_line_error(code, err, f"the largest horizon that works is {top}")


def test_attack_of_the_example(capsys):
    code, out, err = run_cli(capsys, "attack", str(EXAMPLE), "--paths", "300", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["stable"] is False and d["horizon"] == 30 and d["decoys"] == 1
    rows = {(r["column"], r["eavesdropper"]): r for r in d["rows"]}
    assert set(rows) >= {("iid", "naive"), ("iid", "mmse"), ("iid", "oracle"),
                         ("decoy:1", "labelled"), ("decoy:1", "naive")}
    floor = d["decoy_floor"][-1]
    for (col, _), r in rows.items():
        if col == "decoy:1":  # every eavesdropper without the key above the floor
            assert r["at_horizon"] + 2 * r["half_width"][-1] >= floor
    assert any("heavy tails" in n for n in d["notes"])
    code, out, err = run_cli(capsys, "attack", str(EXAMPLE), "--paths", "100")
    assert code == 0 and "certified floor L_lab(30)" in out and "undefined (unstable" in out


def test_simulate_of_an_unstable_plant_runs_on_error_recursions(capsys, tmp_path):
    # 5000 steps per path: the state would overflow near k ~ 700 / ln 1.2 ~ 3900 steps;
    # the error recursion does not
    code, out, err = run_cli(capsys, "simulate", _write(tmp_path, IID), "--paths", "100",
                             "--steps", "5000", "--burn-in", "100", "--mu", "0.1", "--json")
    assert code == 0, err
    d = json.loads(out)
    u = d["user"]
    assert d["stable"] is False and np.isfinite(u["mean"]) and not u["heavy_tail"]
    width = u["ci"][1] - u["ci"][0]
    assert u["ci"][0] - width <= u["analytic"] <= u["ci"][1] + width
    rows = {r["eavesdropper"]: r for r in d["eaves"]["rows"]}
    assert set(rows) == {"naive", "oracle", "prior"}  # no mmse: one output, K_f S K_f' singular
    code, out, err = run_cli(capsys, "simulate", _write(tmp_path, IID), "--paths", "50",
                             "--steps", "300", "--burn-in", "10")
    assert code == 0 and "user J" in out and "heavy tail" in out  # a rho^4 = 1.06 at mu = 0.3


def test_python_results_of_an_unstable_plant_display():
    import eavesguard as eg
    spec = eg.Spec.from_toml(EXAMPLE)
    r = eg.analyse(spec)
    assert "unstable" in str(r) and "tr P_OP undefined (unstable plant)" in str(r)
    html = r._repr_html_()
    assert "undefined (unstable plant)" in html and "nan" not in html.lower()
    d = eg.design_scheme(spec)
    assert "unstable" in repr(d) and "certified" not in repr(d)
