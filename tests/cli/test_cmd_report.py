"""``eavesguard report`` and ``eavesguard reproduce`` on the command line: success, JSON,
and every bad-input case as one line ``eavesguard: error: ...`` with exit status 2."""

from __future__ import annotations

import json

import pytest

from eavesguard.reports.cli import main

from conftest import REPORT_FAST_ARGV, one_error_line, reproduction_key

FAST = REPORT_FAST_ARGV  # the sizes of the shared paper_report_cli (tests/conftest.py)


@pytest.mark.slow
def test_report_default_spec(paper_report_cli):
    # `eavesguard report --out DIR --paths 200 --threshold-paths 500`, run once per session
    out = paper_report_cli.out
    text = paper_report_cli.stdout
    assert f"wrote {out}/report.html (open it in a browser)" in text
    assert (out / "figures" / "j_vs_mu.png").is_file()


@pytest.fixture(scope="module")
def seed_12_over_an_earlier_report(tmp_path_factory, paper_report_cli):
    """``eavesguard report --out r ... --seed 12 --json`` over a copy of the session's report
    (seed 2024), run once for the two tests below: ``(folder, its parent, the JSON printed)``."""
    import contextlib
    import io
    import shutil

    parent = tmp_path_factory.mktemp("replaced")
    out = parent / "r"
    shutil.copytree(paper_report_cli.out, out)  # an earlier report of the command (seed 2024)
    assert json.loads((out / "data.json").read_text())["seed"] == 2024
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        assert main(["report", "--out", str(out), *FAST, "--seed", "12", "--json"]) == 0
    return out, parent, json.loads(stdout.getvalue())


@pytest.mark.slow
def test_report_json_and_replacing_an_earlier_report(seed_12_over_an_earlier_report):
    out, parent, first = seed_12_over_an_earlier_report
    assert "report.html" in first["files"] and first["out"] == str(out)
    assert json.loads((out / "data.json").read_text())["seed"] == 12  # the earlier one replaced
    assert sorted(p.name for p in parent.iterdir()) == ["r"]  # no temporary left over


@pytest.mark.slow
def test_same_seed_gives_the_same_report(tmp_path, capsys, paper_report_cli,
                                         seed_12_over_an_earlier_report):
    """Every number of the report, Monte Carlo included, is reproduced by its seed: the
    indicator key of the report's simulations is derived from the seed when the spec has none.

    "a" is the session's run with the default seed, the spec's simulation.seed = 2024, built
    earlier in another state of the process; "b" asks for 2024 explicitly, "c" for 12 (the
    run of the test above, written over a copy of "a")."""
    def sampled(folder):  # the sampled sections (solver round-off elsewhere may differ at 1e-14)
        data = json.loads((folder / "data.json").read_text())
        return data["closed_loop"], data["detection"], data["summary"]

    assert main(["report", "--out", str(tmp_path / "b"), *FAST, "--seed", "2024"]) == 0
    capsys.readouterr()
    a = sampled(paper_report_cli.out)
    assert a == sampled(tmp_path / "b")
    assert a != sampled(seed_12_over_an_earlier_report[0])
    assert "derived from the root seed" in a[0]["indicator_key"]


@pytest.mark.slow
def test_report_spec_file(tmp_path, capsys):
    from eavesguard.models.system.spec import paper_example_path

    out = tmp_path / "r"
    spec = str(paper_example_path("paper_detection.toml"))
    assert main(["report", spec, "--out", str(out), *FAST]) == 0
    data = json.loads((out / "data.json").read_text())
    assert data["spec"]["channel"]["gamma_bar"] == 0.3
    assert data["spec"]["source"] == spec


@pytest.mark.slow
@pytest.mark.parametrize("cmd", ["report", "reproduce"])
def test_unwritable_out(tmp_path, capsys, cmd):
    f = tmp_path / "file"
    f.write_text("x")
    assert main([cmd, "--out", str(f / "sub"), "--paths", "200"]) == 2
    assert "does not exist or is not a folder" in one_error_line(capsys)
    assert main([cmd, "--out", "/proc/eavesguard-report-test", "--paths", "200"]) == 2
    assert "cannot write in /proc" in one_error_line(capsys)
    assert main([cmd, "--out", str(f), "--paths", "200"]) == 2
    assert "exists and is not a folder" in one_error_line(capsys)


def test_foreign_folder(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("keep")
    assert main(["report", "--out", str(tmp_path), *FAST]) == 2
    assert "not an eavesguard report" in one_error_line(capsys)
    assert (tmp_path / "notes.txt").read_text() == "keep"


@pytest.mark.parametrize("argv, match", [
    (["--paths", "0"], "--paths must be an integer >= 10; got 0"),
    (["--threshold-paths", "3"], "--threshold-paths must be an integer >= 10; got 3"),
    (["--seed", "-1"], "--seed must be an integer >= 0; got -1"),
    (["no-such-spec.toml"], "spec file 'no-such-spec.toml' not found"),
])
def test_report_bad_flags(tmp_path, capsys, argv, match):
    assert main(["report", *argv, "--out", str(tmp_path / "r")]) == 2
    assert match in one_error_line(capsys)
    assert not (tmp_path / "r").exists()


def test_report_requires_out(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["report"])
    assert exc.value.code == 2
    assert "--out" in one_error_line(capsys)


@pytest.mark.slow
def test_reproduce(tmp_path, capsys, share_calls):
    """The table, then the JSON, of one reproduction: the numbers of `--paths 100` (seed 779,
    as docs/api.md's eg.reproduce example) are computed once per session; each command still
    writes its folder and prints its own output."""
    from eavesguard.reports.paper import reproduce

    share_calls(reproduce, "reproduce_values", key=reproduction_key)
    out = tmp_path / "p"
    assert main(["reproduce", "--out", str(out), "--paths", "100"]) == 0
    text = capsys.readouterr().out
    assert "tr P_bar" in text and "0.0114" in text
    assert (out / "figures" / "relperformance.png").is_file()
    assert main(["reproduce", "--out", str(out), "--paths", "100", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["rows"]
    assert {r["key"] for r in rows} >= {"trace_P_bar", "mu_op_0.3", "detection_delay"}
    assert share_calls.hits["reproduce_values"] >= 1  # the JSON's numbers are the table's


@pytest.mark.slow
def test_sigterm_during_the_write_leaves_no_temporary_folder(tmp_path):
    """A real SIGTERM to a real `eavesguard report` process while it writes."""
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "r"
    proc = subprocess.Popen([sys.executable, "-m", "eavesguard.reports.cli", "report",
                             "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120
        while not list(tmp_path.glob(".r.tmp-*")):
            assert proc.poll() is None, "the report finished before a temporary folder was seen"
            assert time.monotonic() < deadline, "no temporary folder appeared"
            time.sleep(0.005)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert list(tmp_path.iterdir()) == []  # neither the temporary folder nor --out
    assert not out.exists()


def test_report_folder_modes_follow_the_umask(tmp_path):
    import os
    import stat

    from eavesguard.reports.render.folder import write_folder

    def build(tmp):
        (tmp / "figures").mkdir()
        (tmp / "figures" / "a.png").write_bytes(b"x")
        (tmp / "report.md").write_text("x")
        return ["report.md", "figures/a.png"]

    import signal

    before = signal.getsignal(signal.SIGTERM)
    old = os.umask(0o027)
    try:
        write_folder(tmp_path / "r", build)
    finally:
        os.umask(old)
    assert signal.getsignal(signal.SIGTERM) is before  # the SIGTERM handler is restored
    mode = {p.relative_to(tmp_path).as_posix(): stat.S_IMODE(p.stat().st_mode)
            for p in [tmp_path / "r", *(tmp_path / "r").rglob("*")]}
    assert mode == {"r": 0o750, "r/figures": 0o750, "r/figures/a.png": 0o640,
                    "r/report.md": 0o640}


@pytest.mark.slow
def test_detector_without_pfa_or_h_is_a_note_not_an_abort(tmp_path, capsys):
    from eavesguard.models.system.spec import paper_example_path
    text = paper_example_path().read_text().replace("pfa = 0.01", "")
    spec = tmp_path / "s.toml"
    spec.write_text(text)
    assert main(["report", str(spec), "--out", str(tmp_path / "r"), *FAST]) == 0
    err = capsys.readouterr().err
    assert "neither pfa" in err
    data = json.loads((tmp_path / "r" / "data.json").read_text())
    assert data["detection"]["available"] is False


@pytest.mark.parametrize("cmd", ["report", "reproduce", "study"])
def test_an_unwritable_out_is_refused_before_the_computation(cmd, capsys, monkeypatch):
    """/proc accepts no folder: the refusal comes from the check of --out, before any
    section or number is computed (reproduce ran for minutes, then refused)."""
    import eavesguard.reports.document.build as build
    import eavesguard.reports.paper.reproduce as reproduce

    def computed(*args, **kwargs):
        raise AssertionError("the computation started before --out was checked")

    monkeypatch.setattr(reproduce, "reproduce_values", computed)
    monkeypatch.setattr(build, "build_report", computed)
    extra = ["--gamma-bar", "0.3:0.9:3", "--gamma-e", "0.1:0.9:3"] if cmd == "study" else []
    assert main([cmd, "--out", "/proc/eavesguard-probe", *extra]) == 2
    assert "cannot write in /proc" in one_error_line(capsys)
