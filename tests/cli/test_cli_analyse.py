"""``eavesguard analyse`` and the CLI's error contract (one line, exit status 2)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
from numpy.testing import assert_allclose

from eavesguard.models.expectations.steady import (
    eaves_error_trace,
    legit_error_trace,
    mu_open_loop,
    steady_state,
)
from eavesguard.reports.cli import main
from eavesguard.reports.cli.commands import analyse as cmd_analyse

from conftest import assert_one_line_error, run_cli
from test_specfile import BASE


def test_json_has_the_documented_keys_and_computed_values(capsys, paper_spec):
    code, out, err = run_cli(capsys, "analyse", "--json")
    assert code == 0 and err == ""
    data = json.loads(out)
    for key in ("trace_P_bar", "trace_P_open_loop", "trace_P_noise", "mu_open_loop", "mu", "J",
                "J_e"):
        assert key in data
    ss = steady_state(paper_spec.plant, "paper")
    assert data["mu"] == 0.8
    assert_allclose(data["J"], legit_error_trace(ss, 0.5, 0.8), rtol=1e-12)
    assert_allclose(data["J_e"], eaves_error_trace(ss, 0.3, 0.8), rtol=1e-12)
    assert_allclose(data["mu_open_loop"], mu_open_loop(ss, 0.3), rtol=1e-12)


def test_mu_override_and_text_table(capsys):
    code, out, _ = run_cli(capsys, "analyse", "--mu", "0.75")
    assert code == 0
    assert "J_e(mu)" in out and "mu_open_loop" in out and "0.75" in out
    assert "confidential" in out


def test_interval_channel_is_analysed_at_the_midpoint(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text(BASE.replace("gamma_e = 0.3", "gamma_e = [0.2, 0.4]"))
    code, out, _ = run_cli(capsys, "analyse", str(path), "--json")
    data = json.loads(out)
    assert code == 0 and data["gamma_e"] == pytest.approx(0.3)
    assert "nominal midpoint" in data["nominal_note"]
    code, out, _ = run_cli(capsys, "analyse", str(path))
    assert "note: channel has intervals gamma_e = [0.2, 0.4]; analysed at the nominal midpoint" \
        in out


@pytest.mark.parametrize("argv, text, match", [
    (["analyse", "--mu", "1.5"], None, "--mu must be in [0, 1); got 1.5"),
    (["analyse", "--mu", "abc"], None, "argument --mu: invalid float value: 'abc'"),
    (["analyse", "MISSING"], None, "not found"),
    (["analyse", "SPEC"], BASE.replace("A = [[0.5, 0.1], [0.4, 0.6]]", "A = [[1.5, 0], [0, 0.2]]"),
     "design.horizon is needed for the unstable plant 'plant' (rho(A) = 1.5)"),
    (["analyse", "SPEC"], BASE.replace("gamma_bar = 0.5", "gamma_bar = 0.1"),
     "gamma_bar must be greater than channel.gamma"),
    (["analyse", "SPEC"], BASE.replace("[channel]", "[channel"), "is not valid TOML"),
    (["analyse", "SPEC"], BASE.replace("Q = 0.01", "Q = nan"), "plant.Q must be finite"),
    (["analyse", "SPEC"], BASE.replace("R = 0.01", "R = [[1, 2], [2, 1]]"),
     "plant.R must be positive definite"),
    (["analyse", "SPEC"], BASE.replace("mu = 0.8", ""), "no mu to analyse"),
    (["analyze"], None, "invalid choice: 'analyze'"),
])
def test_bad_input_is_one_line_with_status_2(tmp_path, capsys, argv, text, match):
    path = tmp_path / "spec.toml"
    if text is not None:
        path.write_text(text)
    argv = [str(path) if a == "SPEC" else str(tmp_path / "missing.toml") if a == "MISSING"
            else a for a in argv]
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse usage errors exit from inside parse_args
        code = exc.code
    _, err = capsys.readouterr()
    assert_one_line_error(code, err, match)


def test_warning_is_one_line_and_run_continues(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text(BASE.replace("A = [[0.5, 0.1], [0.4, 0.6]]", "A = [[0.5, 0.0], [0.0, 0.6]]")
                    .replace("C = [[1.0, 0.0], [0.0, 1.0]]", "C = [[1.0, 0.0]]")
                    .replace("R = 0.01", "R = [[0.01]]"))
    code, out, err = run_cli(capsys, "analyse", str(path), "--json")
    assert code == 0 and json.loads(out)["J"] > 0
    assert err.startswith("eavesguard: warning: plant: (A, C) is not observable")
    assert len(err.strip().splitlines()) == 1


@pytest.mark.slow
def test_console_script_runs_without_cvxpy_or_matplotlib():
    """analyse must start fast: it imports neither cvxpy nor matplotlib."""
    code = ("import sys; from eavesguard.reports.cli import main; "
            "rc = main(['analyse', '--json']); "
            "bad = [m for m in ('cvxpy', 'matplotlib', 'dask') if m in sys.modules]; "
            "print('HEAVY', bad, file=sys.stderr); sys.exit(rc)")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=Path(__file__).parent, timeout=120)
    assert res.returncode == 0, res.stderr
    assert "HEAVY []" in res.stderr
    assert json.loads(res.stdout)["mu"] == 0.8


@pytest.mark.slow
def test_installed_entry_point():
    exe = Path(sys.executable).with_name("eavesguard")
    if not exe.exists():
        pytest.skip("console script not installed in this interpreter's environment")
    res = subprocess.run([str(exe), "analyse", "--json"], capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 0 and json.loads(res.stdout)["mu"] == 0.8


def _bad_cases():
    from test_specfile import BAD
    return [(old, new, match) for old, new, _exc, match in BAD]


@pytest.mark.parametrize("old, new, match", _bad_cases(), ids=[c[2][:40] for c in _bad_cases()])
def test_every_bad_spec_is_one_line_on_the_command_line(tmp_path, capsys, old, new, match):
    """The end-to-end contract for every bad-spec case of test_specfile: exit 2, one line."""
    import re
    path = tmp_path / "spec.toml"
    path.write_text(BASE.replace(old, new, 1))
    code = main(["analyse", str(path)])
    _, err = capsys.readouterr()
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert err.startswith("eavesguard: error: ") and re.search(match, err), err


def test_unexpected_exception_is_one_line_with_status_1(monkeypatch, capsys):

    def broken(args):
        raise ZeroDivisionError("division by zero")

    monkeypatch.setattr(cmd_analyse, "run", broken)
    code = main(["analyse"])
    _, err = capsys.readouterr()
    assert code == 1
    assert err.strip() == ("eavesguard: internal error: ZeroDivisionError: division by zero "
                           "(a bug; please report it; EAVESGUARD_DEBUG=1 shows the traceback)")


def test_out_of_memory_is_one_line_with_status_2(monkeypatch, capsys):

    def hungry(args):
        raise MemoryError()

    monkeypatch.setattr(cmd_analyse, "run", hungry)
    assert main(["analyse"]) == 2
    assert capsys.readouterr().err.startswith("eavesguard: error: out of memory")


def test_options_are_not_abbreviated_and_extras_name_the_command(capsys):
    """'--out' must not silently mean '--outer'; unknown options point to the command's help."""
    code, _, err = run_cli(capsys, "design", "--out", "x")
    assert_one_line_error(code, err, "unrecognized arguments: --out (see 'eavesguard design "
                                     "--help')")
    code, _, err = run_cli(capsys, "analyse", "--js")
    assert_one_line_error(code, err, "unrecognized arguments: --js (see 'eavesguard analyse")


@pytest.mark.slow
def test_a_closed_pipe_is_not_an_error():
    """'eavesguard study ... --json | head -1' (megabytes of output) ends quietly, status 0."""
    exe = Path(sys.executable).with_name("eavesguard")
    if not exe.exists():
        pytest.skip("console script not installed in this interpreter's environment")
    cmd = (f"'{exe}' study --gamma-bar 0.25:0.95:300 --gamma-e 0.05:0.95:300 --json | head -1; "
           "echo status ${PIPESTATUS[0]} >&2")
    res = subprocess.run(cmd, shell=True, capture_output=True, text=True, timeout=300,
                         executable="/bin/bash")
    assert res.stdout.strip() == "{"
    assert res.stderr.strip() == "status 0"
