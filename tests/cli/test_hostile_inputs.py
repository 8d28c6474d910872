"""Hostile numbers and text: overflow, tiny plants, huge integers, long echoes, BOMs,
booleans, and user-facing text that points to nothing a user has.

Every case is a hostile input a new user could type; the contract is a
correct answer or one line ``eavesguard: error: ...`` with exit status 2,
never ``inf``/``nan``, a false verdict or an internal error.
"""

import ast
import json
import re
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import solve_discrete_lyapunov

from eavesguard.models.base.errors import SpecError
from eavesguard.models.linalg.lyapunov import ScaledLyapunovTraces
from eavesguard.models.system.spec import load_spec, paper_example_path, parse_spec

from conftest import assert_one_line_error, run_cli

ROOT = Path(__file__).resolve().parents[2]
PAPER = paper_example_path().read_text(encoding="utf-8")
EXAMPLES = ROOT / "examples"
BIG = "9" * 400


def spec_file(tmp_path, text, name="spec.toml", encoding="utf-8"):
    path = tmp_path / name
    path.write_text(text, encoding=encoding)
    return str(path)


def with_noise(tmp_path, noise, base=PAPER):
    return spec_file(tmp_path, re.sub(r"(?m)^noise = .*$", f"noise = {noise}", base))


# --- encoding.noise = 1e308 -----------------------------------------------------

OVERFLOW = "overflow in tr P_n = tr(P_OP + Sigma_n)"


@pytest.mark.parametrize("argv", [
    ("analyse",), ("analyse", "--json"), ("design",), ("design", "--json"),
    ("study", "--gamma-bar", "0.3:0.6:3", "--gamma-e", "0.2:0.4:3"),
    ("study", "--gamma-bar", "0.3:0.6:3", "--gamma-e", "0.2:0.4:3", "--json"),
    ("simulate", "--paths", "100", "--steps", "150"),
])
def test_huge_noise_is_refused_in_one_line_by_every_command(tmp_path, capsys, argv):
    path = with_noise(tmp_path, "1e308")
    code, out, err = run_cli(capsys, argv[0], path, *argv[1:])
    assert_one_line_error(code, err, OVERFLOW)  # one line: no numpy warning lines either
    assert "use a smaller encoding.noise" in err
    assert out == ""  # no inf, nan, null or verdict printed


def test_large_but_finite_noise_is_computed_correctly(tmp_path, capsys, paper_spec):
    """noise = 1e300: J_e from an independent scipy Lyapunov solve; mu_OP tiny; a true verdict."""
    code, out, _ = run_cli(capsys, "analyse", with_noise(tmp_path, "1e300"), "--json")
    d = json.loads(out)
    assert code == 0 and all(v is not None for v in (d["J_e"], d["mu_open_loop"]))
    ge, mu, A = 0.3, 0.8, paper_spec.plant.A
    # J_e = ge t_Q + (1 - ge)((1 - mu) t_Pbar + mu t_Pn); at this scale the noise term
    # (1 - ge) mu 1e300 tr L(sqrt(ge) A, I) dominates every other by 300 orders
    t_identity = np.trace(solve_discrete_lyapunov(np.sqrt(ge) * A, np.eye(2)))
    assert d["J_e"] == pytest.approx((1 - ge) * mu * 1e300 * t_identity, rel=1e-9)
    assert 0 < d["mu_open_loop"] < 1e-290
    code, out, _ = run_cli(capsys, "analyse", with_noise(tmp_path, "1e300"))
    assert "verdict at mu = 0.8: confidential" in out
    assert not re.search(r"\b(inf|nan)\b", out)


def test_markov_channel_huge_noise_is_computed_or_refused(tmp_path, capsys):
    bursty = (EXAMPLES / "bursty.toml").read_text(encoding="utf-8")
    code, out, _ = run_cli(capsys, "analyse", with_noise(tmp_path, "1e305", bursty), "--json")
    d = json.loads(out)
    ref = json.loads(run_cli(capsys, "analyse", with_noise(tmp_path, "1e5", bursty),
                             "--json")[1])
    assert code == 0
    # J_e is affine in the noise scale: 1e300 times the 1e5 value, up to the tiny offset
    assert d["J_e"] == pytest.approx(ref["J_e"] * 1e300, rel=1e-6)
    code, _, err = run_cli(capsys, "analyse", with_noise(tmp_path, "1e308", bursty))
    assert_one_line_error(code, err, OVERFLOW)


def test_simulation_overflow_is_refused_and_large_noise_runs_in_float64(tmp_path, capsys):
    common = ("--paths", "1100", "--steps", "150", "--burn-in", "20", "--json")
    code, _, err = run_cli(capsys, "simulate", with_noise(tmp_path, "1e160"), *common)
    assert_one_line_error(code, err, "overflow in the simulated squared errors")
    # 1e40 overflows the float32 innovation form: 'auto' runs the direct form in float64
    code, out, _ = run_cli(capsys, "simulate", with_noise(tmp_path, "1e40"), *common)
    d = json.loads(out)
    assert code == 0 and d["form"] == "direct" and abs(d["J_e_z"]) < 4.5
    code, _, err = run_cli(capsys, "simulate", with_noise(tmp_path, "1e40"), *common,
                           "--form", "innovation")
    assert_one_line_error(code, err, "form 'innovation' runs in float32")


def test_symmetry_check_of_a_huge_covariance_does_not_overflow(tmp_path):
    from eavesguard.models.base.validation import check_covariance

    M = np.array([[1e308, -1e308], [-1e308, 1.5e308]])
    S = check_covariance(M, "encoding.noise", definite=False)
    np.testing.assert_array_equal(S, M)  # 0.5 M + 0.5 M' == M, no inf from M + M'
    with pytest.raises(SpecError, match="encoding.noise must be symmetric"):
        check_covariance(np.array([[1e308, 1e308], [-1e308, 1e308]]), "encoding.noise")


# --- tiny plants, 400-digit integers, --timeout inf, report --paths 1e30 ----------

@pytest.mark.slow
def test_tiny_plant_is_analysed_correctly(tmp_path, capsys):
    """A = 1e-300 I: the plant forgets at once, P_OP = Q, P_bar = (Q^-1 + R^-1)^-1 (closed form)."""
    tiny = PAPER.replace("A = [[0.5, 0.1], [0.4, 0.6]]", "A = [[1e-300, 0.0], [0.0, 1e-300]]")
    path = spec_file(tmp_path, tiny)
    assert ScaledLyapunovTraces(np.eye(2) * 1e-300).a_max == np.inf  # rho^2 underflows to 0
    code, out, _ = run_cli(capsys, "analyse", path, "--json")
    d = json.loads(out)
    q = r = 0.01
    tr_op, tr_bar = 2 * q, 2 / (1 / q + 1 / r)
    tr_n = tr_op + tr_bar  # paper noise: Sigma_n = P_bar
    a = 0.5 + 0.5 * 0.8  # gamma_bar + (1 - gamma_bar) mu
    ge, mu = 0.3, 0.8
    assert d["J"] == pytest.approx(a * tr_op + (1 - a) * tr_bar, rel=1e-12)
    assert d["J_e"] == pytest.approx(ge * tr_op + (1 - ge) * ((1 - mu) * tr_bar + mu * tr_n),
                                     rel=1e-12)
    # J_e(mu_OP) = tr P_OP, J_e affine in mu
    mu_op = (tr_op - ge * tr_op - (1 - ge) * tr_bar) / ((1 - ge) * (tr_n - tr_bar))
    assert d["mu_open_loop"] == pytest.approx(mu_op, rel=1e-12)
    for argv in (("design",), ("simulate", "--paths", "1100", "--steps", "150")):
        code, out, err = run_cli(capsys, argv[0], path, *argv[1:])
        assert code == 0 and "internal error" not in err


@pytest.mark.parametrize("argv, match", [
    (("simulate", "--paths", BIG), "--paths must be an integer from 1 to "
                                   "9,223,372,036,854,775,807; got an integer of 400 digits"),
    (("simulate", "--seed", BIG), "--seed must be an integer from 0 to"),
    (("simulate", "--steps", BIG), "--steps must be an integer from 1 to"),
    (("report", "--out", "{tmp}/r", "--paths", BIG), "--paths must be an integer from 10 to "
                                                    "10,000,000; got an integer of 400 digits"),
    (("report", "--out", "{tmp}/r", "--paths", str(10**30)), "--paths must be an integer from "
                                                            "10 to 10,000,000"),
    (("report", "--out", "{tmp}/r", "--paths", "1e30"), "argument --paths: invalid int value"),
    (("report", "--out", "{tmp}/r", "--threshold-paths", BIG), "--threshold-paths must be"),
    (("reproduce", "--out", "{tmp}/r", "--paths", BIG), "--paths must be an integer from 10"),
    (("study", "--gamma-bar", "0.3:0.6:3", "--gamma-e", "0.2:0.4:3", "--timeout", "inf"),
     "the Dask timeout must be a finite number of seconds above 0; got inf"),
    (("simulate", "--workers", "1", "--timeout", "inf"), "got inf"),
])
def test_huge_numbers_give_one_line_errors(tmp_path, capsys, argv, match):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    code, out, err = run_cli(capsys, *argv)
    assert_one_line_error(code, err, match)
    assert len(err) < 400 and not (tmp_path / "r").exists()


@pytest.mark.parametrize("field", ["paths", "seed", "steps"])
def test_huge_integers_in_a_spec_give_one_line_errors(tmp_path, capsys, field):
    text = re.sub(rf"(?m)^{field} = .*$", f"{field} = {BIG}", PAPER)
    code, _, err = run_cli(capsys, "simulate", spec_file(tmp_path, text))
    assert_one_line_error(code, err, f"simulation.{field} must be an integer from")
    assert "400 digits" in err


# --- long echoes, byte-order marks, booleans -------------------------------------

LONG = "a" * 100_000


@pytest.mark.parametrize("argv", [
    ("analyse", LONG), ("analyse", f"--{LONG}"), ("simulate", "--paths", LONG),
    ("report", "--out", f"/tmp/{LONG}"),
    ("study", "--out", f"{LONG}/x", "--gamma-bar", "0.3:0.6:3", "--gamma-e", "0.2:0.4:3"),
])
def test_long_names_and_paths_are_capped_in_error_lines(capsys, argv):
    code, _, err = run_cli(capsys, *argv)
    assert code == 2 and len(err.splitlines()) == 1 and len(err) < 500, len(err)
    assert "a" * 180 in err and "a" * 250 not in err and "..." in err


@pytest.mark.parametrize("old, new, match", [
    ('name = "paper"', 'name = "' + "p q " * 30_000 + '"', "plant name must be"),
    ("[channel]", "[channel]\n" + "k" * 100_000 + " = 1", "unknown key 'kkk"),
])
def test_long_names_inside_a_spec_are_capped(tmp_path, capsys, old, new, match):
    code, _, err = run_cli(capsys, "analyse", spec_file(tmp_path, PAPER.replace(old, new)))
    assert_one_line_error(code, err, match)
    assert len(err) < 500


def test_a_utf8_byte_order_mark_is_accepted(tmp_path):
    plain = load_spec(spec_file(tmp_path, PAPER, "plain.toml"))
    bom = load_spec(spec_file(tmp_path, PAPER, "bom.toml", encoding="utf-8-sig"))
    assert (tmp_path / "bom.toml").read_bytes()[:3] == b"\xef\xbb\xbf"
    assert bom.raw == plain.raw


@pytest.mark.parametrize("section, key, value", [
    ("plant", "C", [[True, 0.0], [0.0, 1.0]]),
    ("plant", "A", [[0.5, False], [0.4, 0.6]]),
    ("plant", "Q", [[True, 0.0], [0.0, True]]),
    ("encoding", "noise", [[True, 0.0], [0.0, 1.0]]),
])
def test_booleans_are_not_matrix_entries(paper_spec, section, key, value):
    doc = {k: dict(v) if isinstance(v, dict) else v for k, v in paper_spec.raw.items()}
    doc[section][key] = value
    from eavesguard.models.expectations.steady import steady_state

    with pytest.raises(SpecError, match=f"{key} must be a matrix of numbers; true/false are "
                                        "not numbers"):
        spec = parse_spec(doc)
        steady_state(spec.plant, spec.encoding.noise)  # the noise is checked here


@pytest.mark.parametrize("section, key", [("encoding", "mu"), ("simulation", "paths"),
                                          ("design", "legit_budget"), ("detector", "kappa")])
def test_booleans_are_not_numbers(paper_spec, section, key):
    doc = {k: dict(v) if isinstance(v, dict) else v for k, v in paper_spec.raw.items()}
    doc[section][key] = True
    with pytest.raises(SpecError, match=key):
        parse_spec(doc)


# --- user-facing text cites nothing the user lacks ------------------------------

_UNSHIPPED = re.compile(r"SPEC section|SPEC §|\.\./shared|docs/theory\.md")


@pytest.mark.slow
def test_no_user_facing_string_cites_the_spec_or_unshipped_docs():
    """String literals that are not docstrings (messages, help, report text) in the package."""
    found = []
    for layer in ("models", "design", "reports"):
        for path in sorted((ROOT / layer).rglob("*.py")):
            tree = ast.parse(path.read_text(encoding="utf-8"))
            docs = {id(n.body[0].value) for n in ast.walk(tree)
                    if isinstance(n, (ast.Module, ast.ClassDef, ast.FunctionDef))
                    and n.body and isinstance(n.body[0], ast.Expr)
                    and isinstance(n.body[0].value, ast.Constant)}
            found += [f"{path.name}:{n.lineno}" for n in ast.walk(tree)
                      if isinstance(n, ast.Constant) and isinstance(n.value, str)
                      and id(n) not in docs and _UNSHIPPED.search(n.value)]
    assert not found


@pytest.mark.slow
@pytest.mark.parametrize("argv", [("analyse",), ("analyse", "--json"), ("design",),
                                  ("simulate", "--help"), ("simulate", "--paths", "1024",
                                                            "--steps", "120", "--json")])
def test_command_output_cites_nothing_the_user_lacks(capsys, argv):
    code, out, err = run_cli(capsys, *argv)
    assert code == 0 and not _UNSHIPPED.search(out + err)
    assert "SPEC" not in out.replace("[SPEC]", "").replace("SPEC ", "")
