"""``eavesguard threshold`` (reports/cli/commands/threshold.py): outputs and one-line errors."""

from __future__ import annotations

import json
import re

import pytest

from eavesguard.models.system.spec import paper_example_path
from eavesguard.reports.cli import main

BASE = paper_example_path("paper_detection.toml").read_text(encoding="utf-8")


def _spec(tmp_path, old: str | None = None, new: str = "", *, drop_detector: bool = False):
    text = BASE
    if drop_detector:
        text = re.sub(r"\[detector\].*?(?=\[simulation\])", "", text, flags=re.S)
    elif old is not None:
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / "spec.toml"
    path.write_text(text, encoding="utf-8")
    return str(path)


def _run_json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_default_spec_designs_h_from_its_pfa(capsys):
    out = _run_json(capsys, ["threshold", "--paths", "3000", "--seed", "2", "--json"])
    # Built-in paper.toml: [detector] pfa = 0.01, confidence 0.95; channel gamma_bar = 0.5.
    assert out["method"] == "sampled" and out["paths"] == 3000 and out["seed"] == 2
    assert out["target_pfa"] == 0.01 and out["pfa_upper"] <= 0.01
    assert 0 < out["h"] < 1 and out["gamma_bar"] == 0.5
    assert set(out["delay"]) >= {"mean", "median", "p10", "p90", "never"}
    assert out["delay"]["p10"] <= out["delay"]["median"] <= out["delay"]["p90"]


def test_detection_example_exact_and_text(capsys):
    path = str(paper_example_path("paper_detection.toml"))
    out = _run_json(capsys, ["threshold", path, "--method", "exact", "--json"])
    assert out["h"] == 3e-3 and out["pfa_upper"] is None and out["paths"] is None
    assert out["method"] == "exact" and out["pfa"] < 1e-5 and out["delay"]["median"] == 430
    assert main(["threshold", path, "--paths", "500"]) == 0
    text = capsys.readouterr().out
    assert "pfa upper bound" in text and "delay median" in text and "0.003" in text


def test_h_overrides_spec_pfa_and_pfa_overrides_spec_h(capsys, tmp_path):
    out = _run_json(capsys, ["threshold", "--h", "0.2", "--paths", "1000", "--json"])
    assert out["h"] == 0.2 and out["target_pfa"] is None
    path = str(paper_example_path("paper_detection.toml"))          # has h = 3e-3
    out = _run_json(capsys, ["threshold", path, "--pfa", "0.05", "--confidence", "0.9",
                             "--paths", "2000", "--json"])
    assert out["target_pfa"] == 0.05 and out["confidence"] == 0.9 and out["h"] != 3e-3


@pytest.mark.parametrize("method", ["sampled", "exact"])
def test_delay_reported_undefined_when_all_false_alarm(capsys, method):
    path = str(paper_example_path("paper_detection.toml"))
    argv = ["threshold", path, "--h", "0.999999", "--method", method]
    argv += ["--paths", "1000"] if method == "sampled" else []
    out = _run_json(capsys, [*argv, "--json"])
    assert out["pfa"] == 1.0 and out["delay"]["never"] is None
    assert all(out["delay"][k] is None for k in ("mean", "median", "p10", "p90"))
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert re.search(r"^delay statistics +undefined", text, flags=re.M)
    assert "never detected" not in text and "undefined here" in text


def _error(capsys, argv, match):
    try:
        status = main(argv)
    except SystemExit as exc:            # argparse errors exit from the parser
        status = exc.code
    assert status == 2
    err = capsys.readouterr().err
    lines = err.strip("\n").split("\n")
    assert len(lines) == 1 and lines[0].startswith("eavesguard: error:"), err
    assert re.search(match, lines[0]), lines[0]


@pytest.mark.parametrize("argv, match", [
    (["--pfa", "1.5"], r"--pfa must be in \(0, 1\); got 1.5"),
    (["--pfa", "0"], r"--pfa must be in \(0, 1\); got 0"),
    (["--h", "1"], r"--h must be in \(0, 1\); got 1"),
    (["--pfa", "0.01", "--h", "0.1"], r"give --pfa .* or --h .*, not both"),
    (["--confidence", "1.5"], r"--confidence must be in \(0, 1\); got 1.5"),
    (["--pfa", "1e-4", "--paths", "100"], r"too few for pfa = 0.0001 .* use paths >= 29956"),
    (["--paths", "0"], r"error: --paths must be an integer >= 1; got 0$"),
    (["--paths", "-5", "--method", "exact"], r"error: --paths must be an integer >= 1; got -5"),
    (["--seed", "-1"], r"error: --seed must be an integer >= 0; got -1$"),
    (["--paths", "20000000"], r"--paths = 20000000 is beyond the limit of 1e\+07 sampled paths"),
    (["--paths", "6000000"], r"--paths x detector.horizon = 6000000 x 2000 = 1.2e\+10 path-steps"),
    (["--method", "grid"], r"invalid choice: 'grid'"),
    (["no_such_file.toml"], r"spec file 'no_such_file.toml' not found"),
])
def test_cli_usage_errors(capsys, argv, match):
    _error(capsys, ["threshold", *argv], match)


@pytest.mark.parametrize("old, new, match", [
    ("kappa = 5e-6", "kappa = 1.5", r"detector.kappa must be in \(0, 1\); got 1.5"),
    ("kappa = 5e-6", "kappa = 0", r"detector.kappa must be in \(0, 1\); got 0"),
    ("attack_time = 700\nhorizon", "attack_time = 2500\nhorizon",
     r"detector.attack_time must be before detector.horizon; got attack_time = 2500"),
    ("gamma_bar = 0.3", "gamma_bar = 0.2", r"gamma_bar must be greater than channel.gamma"),
    ("gamma_bar = 0.3", "gamma_bar = 0.1", r"gamma_bar must be greater than channel.gamma"),
    ("\nh = 3e-3", "\nh = 3e-3\npfa = 0.01", r"give pfa .* or h .*, not both"),
    ("\nh = 3e-3", "\npfa = 2.0", r"detector.pfa must be in \(0, 1\); got 2.0"),
    ("\nh = 3e-3", "", r"no threshold: give --pfa or --h, or pfa or h in the \[detector\]"),
    ("horizon = 2000\n", "horizon = 2000000000\n",
     r"detector.horizon = 2000000000 is beyond the limit of 1e\+07 steps per path"),
])
def test_spec_errors(capsys, tmp_path, old, new, match):
    _error(capsys, ["threshold", _spec(tmp_path, old, new)], match)


def test_spec_without_detector_section(capsys, tmp_path):
    _error(capsys, ["threshold", _spec(tmp_path, drop_detector=True), "--h", "0.1"],
           r"has no \[detector\] section; add one with kappa, attack_time, horizon")


@pytest.mark.parametrize("method", ["exact", "sampled"])
def test_huge_horizon_is_one_line_error_in_both_methods(capsys, tmp_path, method):
    path = _spec(tmp_path, "horizon = 2000\n", "horizon = 2000000000\n")
    _error(capsys, ["threshold", path, "--method", method],
           r"detector.horizon = 2000000000 is beyond the limit .* use detector.horizon <= ")


def test_flags_without_effect_warn_one_line_each(capsys, tmp_path):
    path = str(paper_example_path("paper_detection.toml"))
    out = _run_json(capsys, ["threshold", path, "--method", "exact", "--json"])
    assert main(["threshold", path, "--method", "exact", "--paths", "100", "--seed", "3",
                 "--confidence", "0.9", "--json"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["pfa"] == out["pfa"]           # really no effect
    lines = captured.err.strip("\n").split("\n")
    assert len(lines) == 3 and all(x.startswith("eavesguard: warning: ") for x in lines)
    for line, flag in zip(lines, ("--paths 100", "--seed 3", "--confidence 0.9"), strict=True):
        assert re.match(rf"eavesguard: warning: {flag} has no effect with the exact method",
                        line), line
    # The spec's method counts too, and no warning when every flag is used.
    exact_spec = _spec(tmp_path, "window = 100", "window = 100\nmethod = \"exact\"")
    assert main(["threshold", "--paths", "50", exact_spec]) == 0
    assert "warning: --paths 50 has no effect" in capsys.readouterr().err
    assert main(["threshold", path, "--paths", "500", "--seed", "1", "--confidence", "0.9"]) == 0
    assert capsys.readouterr().err == ""


def test_confidence_with_h_sets_the_reported_bound(capsys):
    # With --h the sampled method still reports a Clopper-Pearson bound at --confidence,
    # so the flag has an effect there (no warning).
    runs = []
    for conf in ("0.5", "0.99"):
        assert main(["threshold", "--h", "0.5", "--paths", "2000", "--confidence", conf,
                     "--json"]) == 0
        captured = capsys.readouterr()
        assert captured.err == ""
        runs.append(json.loads(captured.out))
    a, b = runs
    assert a["pfa"] == b["pfa"] and a["pfa_upper"] < b["pfa_upper"]


@pytest.mark.parametrize("method", ["exact", "sampled"])
def test_tiny_kappa_is_refused_rather_than_rounding_h_to_one(tmp_path, capsys, method):
    """kappa = 1e-20 puts the designed h within 1e-15 of 1, where h no longer carries its
    log-odds threshold (the false-alarm target was silently missed before)."""
    from eavesguard.reports.cli import main
    spec = tmp_path / "k.toml"
    spec.write_text("[plant]\nA = [[0.5, 0.1], [0.4, 0.6]]\nC = 1.0\nQ = 0.01\nR = 0.01\n"
                    "[channel]\ngamma = 0.2\ngamma_bar = 0.3\ngamma_e = 0.3\n"
                    "[detector]\nkappa = 1e-20\npfa = 0.01\n")
    extra = ["--paths", "2000"] if method == "sampled" else []
    code = main(["threshold", str(spec), "--method", method, *extra])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert "detector.kappa = 1e-20 is so small that the designed threshold h is within" in err


# --- one validator: the API checks, the command line names its flags -----------------------

@pytest.mark.parametrize("kwargs", [
    {"pfa": 1.5}, {"h": 0.0}, {"confidence": 2.0}, {"paths": 0}, {"seed": -1},
    {"paths": 20_000_000}, {"pfa": 0.01, "h": 0.1},
], ids=str)
def test_a_bad_value_gives_the_apis_one_line_with_the_flags(capsys, kwargs):
    import eavesguard as eg
    from eavesguard.models.base.errors import SpecError

    from conftest import run_cli

    with pytest.raises(SpecError) as info:
        eg.threshold(eg.Spec.from_toml(None), **kwargs)
    api = str(info.value)
    argv = [a for k, v in kwargs.items() for a in (f"--{k}", str(v))]
    code, _, err = run_cli(capsys, "threshold", *argv)
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("eavesguard: error: ")
    cli = lines[0].removeprefix("eavesguard: error: ")
    assert all(f"--{k}" in cli for k in kwargs)  # the flags named, ...
    assert cli.replace("--", "") == api and "\n" not in api  # ... in the API's message
