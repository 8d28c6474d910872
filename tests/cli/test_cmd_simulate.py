"""``eavesguard simulate``: JSON and text output, progress bar, one-line errors."""

import json
import re
from pathlib import Path

import pytest

from eavesguard.models.expectations.steady import eaves_error_trace, legit_error_trace, steady_state
from eavesguard.models.system.spec import paper_example_path
from eavesguard.reports.cli import main

from conftest import assert_one_line_error, run_cli

KEY = "0123456789abcdef" * 4
EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
SMALL = ("--paths", "1024", "--steps", "300", "--burn-in", "100")


def test_json_has_mc_and_analytic_values(capsys, paper_spec):
    code, out, err = run_cli(capsys, "simulate", *SMALL, "--seed", "5", "--key", KEY, "--json")
    assert code == 0 and err == ""
    d = json.loads(out)
    for key in ("paths", "steps", "seed", "J_mc", "J_mc_ci", "J_e_mc", "J_e_mc_ci", "J", "J_e",
                "key_fingerprint"):
        assert key in d
    assert (d["paths"], d["steps"], d["seed"], d["burn_in"]) == (1024, 300, 5, 100)
    ss = steady_state(paper_spec.plant, "paper")
    assert d["J"] == pytest.approx(legit_error_trace(ss, 0.5, 0.8), rel=1e-12, abs=0)
    assert d["J_e"] == pytest.approx(eaves_error_trace(ss, 0.3, 0.8), rel=1e-12, abs=0)
    assert d["J_mc_ci"][0] < d["J_mc"] < d["J_mc_ci"][1]
    assert d["J_inside_ci"] is True and d["J_e_inside_ci"] is True
    assert d["J_z"] == pytest.approx((d["J_mc"] - d["J_run_expected"]) / d["J_mc_se"],
                                     rel=1e-12, abs=0)
    assert abs(d["J_z"]) < 4.5 and abs(d["J_e_z"]) < 4.5
    assert KEY not in out and d["key_source"] == "given" and d["detection"] is None


def test_method_says_what_each_form_averages(capsys):
    code, out, _ = run_cli(capsys, "simulate", *SMALL, "--key", KEY, "--json")
    d = json.loads(out)
    assert code == 0 and d["form"] == "innovation"
    assert "E|x - x_hat|^2 = tr P_bar + E|x_s - x_hat|^2" in d["method"]
    assert "real squared errors" not in out
    code, out, _ = run_cli(capsys, "simulate", *SMALL, "--key", KEY, "--form", "direct",
                           "--json")
    d = json.loads(out)
    assert "direct form: mean of |x - x_hat|^2" in d["method"] and "P_bar" not in d["method"]
    code, out, _ = run_cli(capsys, "simulate", *SMALL, "--key", KEY)
    assert "method: Monte Carlo, innovation form: E|x - x_hat|^2 = tr P_bar" in out
    with pytest.raises(SystemExit):
        main(["simulate", "--help"])
    help_text = " ".join(capsys.readouterr().out.split())
    assert "'innovation' averages tr P_bar + |x_s - x_hat|^2" in help_text
    assert "'direct' averages |x - x_hat|^2" in help_text
    assert "real squared errors" not in help_text


def test_overrides_reach_the_simulation(capsys):
    code, out, _ = run_cli(capsys, "simulate", *SMALL, "--mu", "0.5", "--attack-time", "50",
                           "--seed", "3", "--form", "direct", "--json")
    d = json.loads(out)
    assert code == 0
    assert (d["mu"], d["attack_time"], d["seed"], d["form"]) == (0.5, 50, 3, "direct")
    assert d["J_run_expected"] is not None and d["J_run_expected"] != d["J"]
    assert d["J_inside_ci"] is True


def test_shiryaev_detection_statistics(capsys):
    spec = str(paper_example_path("paper_detection.toml"))
    code, out, _ = run_cli(capsys, "simulate", spec, "--paths", "300", "--steps", "1200",
                           "--json")
    assert code == 0
    d = json.loads(out)
    assert d["detector"] == "shiryaev" and d["h"] == 0.003 and d["h_source"] == "detector.h"
    det = d["detection"]
    assert det["paths"] == 300 and det["alarms"] + det["never"] == 300
    assert det["detected"] > 0 and det["delay_mean"] > 0
    assert d["J_inside_ci"] is None  # no closed form for a random alarm time


@pytest.mark.slow
def test_text_table_and_progress_bar(capsys):
    code, out, err = run_cli(capsys, "simulate", "--paths", "4096", "--steps", "500",
                             "--key", KEY, "--progress")
    assert code == 0
    assert "Monte Carlo" in out and "95% CI" in out and "J_e (naive eavesdropper)" in out
    assert "yes" in out and "fingerprint" in out
    last = err.split("\r")[-1]  # the tqdm bar on stderr, finished
    assert last.startswith("eavesguard simulate: 100%") and "2048000/2048000" in last
    assert "drawn at random" not in out  # a given key reproduces the run
    code, out, err = run_cli(capsys, "simulate", "--paths", "4096", "--steps", "500", "--key",
                             KEY)
    assert code == 0 and err == ""  # stderr not a terminal: no bar
    code, out, err = run_cli(capsys, "simulate", "--paths", "4096", "--steps", "500", "--json")
    assert code == 0 and err == ""  # --json: no bar
    assert json.loads(out)["key_source"] == "derived from seed"
    code, out, _ = run_cli(capsys, "simulate", "--paths", "1024", "--steps", "100",
                           "--burn-in", "10")
    assert code == 0 and "derived from the seed" in out and "drawn at random" not in out


@pytest.mark.parametrize("argv, match", [
    (("--paths", "0"), "--paths must be an integer >= 1; got 0"),
    (("--paths", "-4"), "--paths must be an integer >= 1; got -4"),
    (("--steps", "0"), "--steps must be an integer >= 1; got 0"),
    (("--mu", "1.0"), "--mu must be in [0, 1); got 1.0"),
    (("--mu", "-0.1"), "--mu must be in [0, 1); got -0.1"),
    (("--steps", "100", "--burn-in", "100"), "error: --burn-in = 100 must be shorter than the "
     "run (--steps = 100); lower --burn-in or raise --steps"),
    (("--burn-in", "5000"), "error: --burn-in = 5000 must be shorter than the run "
     "(simulation.steps (from the spec) = 1000); lower --burn-in"),
    # the paper spec's simulation.burn_in = 100: the user did not pass --burn-in
    (("--steps", "50"), "error: simulation.burn_in (from the spec) = 100 must be shorter than "
     "the run (--steps = 50); pass a smaller --burn-in or raise --steps"),
    (("--seed", "-1"), "--seed must be an integer >= 0"),
    (("--processes", "0"), "--processes must be an integer >= 1; got 0"),
    (("--key", "xyz"), "key must be a hex string"),
    (("--key", "abcd"), "at least 16 bytes"),
    (("/nonexistent/spec.toml",), "not found"),
])
def test_bad_input_is_one_line_exit_2(capsys, argv, match):
    code, _, err = run_cli(capsys, "simulate", *argv)
    assert_one_line_error(code, err, match)


def test_help_names_the_defaults(capsys):
    with pytest.raises(SystemExit):
        main(["simulate", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    for flag, default in (("--seed", "simulation.seed"), ("--burn-in", "simulation.burn_in"),
                          ("--paths", "simulation.paths"), ("--steps", "simulation.steps"),
                          ("--detector", "simulation.detector"), ("--mu", "encoding.mu")):
        start = text.rindex(f"{flag} {flag.lstrip('-').upper().replace('-', '_')}"
                           if flag != "--detector" else "--detector {known,shiryaev} ")
        assert f"(default: {default})" in text[start:start + 200], flag


@pytest.mark.parametrize("argv, match", [
    (("--detector", "cusum"), "invalid choice: 'cusum'"),
    (("--paths", "many"), "invalid int value"),
])
def test_argparse_errors_are_one_line_exit_2(capsys, argv, match):
    with pytest.raises(SystemExit) as exc:
        main(["simulate", *argv])
    _, err = capsys.readouterr()
    assert_one_line_error(exc.value.code, err, match)


@pytest.mark.parametrize("argv, match", [
    (("--steps", "2000000000", "--paths", "1", "--burn-in", "0"),
     "steps = 2,000,000,000 is above the limit of 100,000,000 steps per path"),
    (("--paths", "100000000000", "--steps", "10", "--burn-in", "0"),
     "GiB of memory (most of it per path"),
    (("--paths", "1000000000", "--steps", "10000", "--burn-in", "0"),
     "is above the limit of 1e+12 per run"),
])
def test_huge_runs_are_refused_in_one_line(capsys, argv, match):
    code, _, err = run_cli(capsys, "simulate", *argv)
    assert_one_line_error(code, err, match)
    assert "MemoryError" not in err


def test_interval_channel_is_simulated_at_the_midpoint_and_says_so(capsys, tmp_path):
    text = paper_example_path("paper.toml").read_text()
    assert "gamma_e = 0.3 " in text
    spec = tmp_path / "interval.toml"
    spec.write_text(text.replace("gamma_e = 0.3 ", "gamma_e = [0.2, 0.4] "))
    code, out, _ = run_cli(capsys, "simulate", str(spec), *SMALL, "--key", KEY, "--json")
    assert code == 0
    d = json.loads(out)
    assert d["gamma_e"] == pytest.approx(0.3, rel=1e-15, abs=0)
    assert "gamma_e = [0.2, 0.4]" in d["nominal_note"] and "midpoint" in d["nominal_note"]
    code, out, _ = run_cli(capsys, "simulate", str(spec), *SMALL, "--key", KEY)
    notes = [line for line in out.splitlines() if line.startswith("note: channel has interv")]
    assert len(notes) == 1 and "nominal midpoint" in notes[0]
    # a point channel has no such note
    code, out, _ = run_cli(capsys, "simulate", *SMALL, "--key", KEY, "--json")
    assert json.loads(out)["nominal_note"] is None


def test_shiryaev_without_threshold_is_one_line(capsys, tmp_path):
    text = paper_example_path("paper_detection.toml").read_text()
    spec = tmp_path / "noh.toml"
    spec.write_text(text.replace("h = 3e-3", ""))
    code, _, err = run_cli(capsys, "simulate", str(spec), "--paths", "10", "--steps", "200")
    assert_one_line_error(code, err, "needs a threshold")


def test_one_path_has_no_interval_and_says_so(capsys):
    code, out, _ = run_cli(capsys, "simulate", "--paths", "1", "--steps", "50", "--burn-in",
                           "5", "--key", KEY, "--json")
    assert code == 0
    d = json.loads(out)
    assert d["J_mc_ci"] is None and d["J_mc_se"] is None and d["J_z"] is None
    assert "paths >= 2" in d["ci_note"] and "NaN" not in out
    code, out, _ = run_cli(capsys, "simulate", "--paths", "1", "--steps", "50", "--burn-in",
                           "5", "--key", KEY)
    assert code == 0 and "note: one path: no standard error" in out


def test_same_seed_and_key_same_numbers_other_key_other_indicator(capsys):
    args = ("simulate", "--paths", "1024", "--steps", "200", "--burn-in", "50", "--seed", "4",
            "--json")
    runs = []
    for key in (KEY, KEY, "fe" * 16):
        code, out, _ = run_cli(capsys, *args, "--key", key)
        assert code == 0
        runs.append(json.loads(out))
    assert runs[0]["J_mc"] == runs[1]["J_mc"] and runs[0]["J_e_mc"] == runs[1]["J_e_mc"]
    assert runs[0]["key_fingerprint"] == runs[1]["key_fingerprint"]
    assert runs[2]["key_fingerprint"] != runs[0]["key_fingerprint"]
    assert runs[2]["J_mc"] != runs[0]["J_mc"]  # the indicator changed, the noise did not


def test_the_loop_flag_gives_the_same_numbers_and_is_recorded(capsys, tmp_path):
    """``--loop`` (Execution.loop): the numpy reference and the compiled kernels give the
    same bits, from the command line and from Python, and the result says which ran."""
    import eavesguard as eg

    outs = {}
    for loop in ("numpy", "compiled"):
        code, out, err = run_cli(capsys, "simulate", *SMALL, "--key", KEY, "--loop", loop,
                                 "--json")
        assert code == 0 and err == ""
        outs[loop] = json.loads(out)
    assert outs["numpy"] == outs["compiled"]
    spec = eg.Spec.from_toml(None)
    kw = dict(paths=1024, steps=300, burn_in=100, key=KEY)
    ran = {loop: eg.simulate(spec, loop=loop, **kw).simulation for loop in ("numpy", "compiled")}
    assert ran["numpy"].execution.loop == "numpy" and ran["compiled"].execution.loop == "compiled"
    assert ran["numpy"].J_mc == ran["compiled"].J_mc == outs["numpy"]["J_mc"]
    small = eg.simulate(spec, paths=100, steps=300, burn_in=100, key=KEY).simulation
    assert small.execution.loop == "numpy"  # auto: too short to repay loading numba
    code, _, err = run_cli(capsys, "simulate", *SMALL, "--loop", "fast")
    assert code == 2 and "--loop: invalid choice: 'fast'" in err and "Traceback" not in err
    with pytest.raises(eg.SpecError, match="loop must be one of auto, compiled, numpy; got 'x'"):
        eg.simulate(spec, paths=100, steps=300, burn_in=100, loop="x")


def test_a_weighted_plant_gives_the_same_json_on_both_loops(capsys, tmp_path):
    spec = tmp_path / "w.toml"
    spec.write_text(paper_example_path().read_text().replace(
        "[plant]", "[plant]\nW = [[2.0, 1.0], [1.0, 0.5]]", 1))  # full, rank one
    outs = []
    for loop in ("compiled", "numpy"):
        code, out, err = run_cli(capsys, "simulate", str(spec), *SMALL, "--loop", loop, "--json")
        assert code == 0 and err == ""
        outs.append(json.loads(out))
    assert outs[0] == outs[1]
    d = outs[0]
    assert d["J_mc_ci"][0] < d["J_mc"] < d["J_mc_ci"][1] and abs(d["J_z"]) < 4.5
    # the weight is used: tr(W P) differs from the unweighted trace of the same run
    code, out, _ = run_cli(capsys, "simulate", *SMALL, "--loop", "compiled", "--json")
    assert code == 0 and json.loads(out)["J"] != pytest.approx(d["J"], rel=1e-3)


def _example(name, tmp_path):
    """An example spec (``decoys``: the paper's with four decoy tracks)."""
    if name != "decoys":
        return str(EXAMPLES / f"{name}.toml")
    text = paper_example_path().read_text()
    path = tmp_path / "decoys.toml"
    encoding = re.search(r"(?ms)^\[encoding\]\n.*?(?=^\[)", text).group(0)
    path.write_text(text.replace(encoding, '[encoding]\nnoise = "decoy"\ndecoys = 4\n\n'),
                    encoding="utf-8")
    return str(path)


@pytest.mark.parametrize("name", ["paper", "bursty", "robust", "oscillator", "two_mass",
                                  "decoys"])
def test_both_loops_give_the_same_json_for_every_example(capsys, tmp_path, name):
    """i.i.d. and Gilbert-Elliott channels, intervals, 2- and 4-state plants, paper noise
    and decoys: ``--loop numpy`` and ``--loop compiled`` print the same JSON, and
    ``eg.simulate`` gives the same numbers."""
    import eavesguard as eg

    spec = _example(name, tmp_path)
    mu = () if name == "decoys" else ("--mu", "0.6")  # decoys fix mu = K / (K + 1)
    outs = []
    for loop in ("numpy", "compiled"):
        code, out, err = run_cli(capsys, "simulate", spec, *SMALL, *mu, "--key", KEY,
                                 "--loop", loop, "--json")
        assert code == 0, err
        outs.append(json.loads(out))
    assert outs[0] == outs[1] and outs[0]["J_mc"] > 0
    api = eg.simulate(eg.Spec.from_toml(spec), mu=None if name == "decoys" else 0.6,
                      paths=1024, steps=300, burn_in=100, key=KEY, loop="compiled").simulation
    assert api.J_mc == outs[0]["J_mc"] and api.J_e_mc == outs[0]["J_e_mc"]


@pytest.mark.parametrize("name, match", [
    ("multiplant", "this spec has 3 plants"),
    ("unstable", "loop 'compiled' (--loop) chooses the step loop")])
def test_the_loop_flag_where_no_step_loop_runs_is_one_line(capsys, name, match):
    code, _, err = run_cli(capsys, "simulate", str(EXAMPLES / f"{name}.toml"), *SMALL,
                           "--loop", "compiled")
    assert_one_line_error(code, err, match)
