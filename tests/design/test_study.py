"""Robustness studies: grid parsing, in-process vs a real Dask LocalCluster, cells vs
design_mu, the command line (JSON, --out, every bad-input case)."""

from __future__ import annotations

import json
import re
import socket

import numpy as np
import pytest
from numpy.testing import assert_allclose

from eavesguard.design.studies.channel_grid import (
    DEFAULT_TASKS,
    StudyClusterError,
    parse_grid,
    run_study,
)
from eavesguard.models.base.errors import InfeasibleDesignError, SpecError
from eavesguard.models.system.channels import ChannelSpec
from eavesguard.models.system.spec import DesignSpec
from eavesguard.reports.cli import main

from conftest import one_error_line

GB = np.linspace(0.25, 0.95, 9)
GE = np.linspace(0.05, 0.95, 7)
GRID = ["--gamma-bar", "0.25:0.95:9", "--gamma-e", "0.05:0.95:7"]
KEYS = ("mu_open_loop", "mu", "J", "J_e")


@pytest.fixture(scope="module")
def inprocess(paper_plant):
    return run_study(paper_plant, gamma_bar=GB, gamma_e=GE, gamma=0.2, design=DesignSpec())


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("text, values", [
    ("0.3:0.7:5", [0.3, 0.4, 0.5, 0.6, 0.7]),
    ("0.25:0.75:2", [0.25, 0.75]),
])
def test_parse_grid(text, values):
    assert_allclose(parse_grid(text, "--gamma-bar"), values, rtol=0, atol=1e-15)


@pytest.mark.parametrize("text, match", [
    ("0.7:0.3:5", r"--g must have LO < HI; got LO = 0.7, HI = 0.3"),
    ("0.3:0.7:1", r"needs N between 2 and 2000 points; got N = 1"),
    ("0.3:0.7:0", r"got N = 0"),
    ("0:0.5:5", r"in \(0, 1\)"),
    ("0.2:1.2:5", r"in \(0, 1\)"),
    ("-0.1:0.5:5", r"in \(0, 1\)"),
    ("a:b:3", r"with numbers LO and HI"),
    ("0.2:0.5:x", r"with an integer N"),
    ("0.2:0.5:2.5", r"with an integer N"),
    ("0.2:0.5", r"must be LO:HI:N"),
    ("nan:0.5:3", r"finite LO and HI"),
    ("0.3:0.3:3", r"LO < HI \(a range, not one value\); got LO = HI = 0.3: widen it, "
                  r"e.g. 0.2:0.4:3"),
    ("0.95:0.95:3", r"got LO = HI = 0.95: widen it, e.g. 0.85:0.975:3"),
])
def test_parse_grid_rejects(text, match):
    with pytest.raises(SpecError, match=match):
        parse_grid(text, "--g")


def test_inprocess_equals_one_vectorised_call(inprocess, paper_plant):
    from eavesguard.design.mu.design import design_mu_grid

    g = design_mu_grid(paper_plant, gamma_bar=GB, gamma_e=GE, design=DesignSpec())
    for key in KEYS:
        assert_allclose(getattr(inprocess, key), getattr(g, key), rtol=0, atol=1e-9,
                        equal_nan=True)
    assert (inprocess.binding == np.asarray(g.binding)).all()
    assert inprocess.tasks == min(len(GB), DEFAULT_TASKS)
    assert inprocess.mu.shape == (len(GB), len(GE))


def test_grid_has_feasible_and_infeasible_cells(inprocess):
    # the budget 0.9 tr P_OP cannot be met for a poor user channel: top rows infeasible
    assert np.isnan(inprocess.mu[-1]).all()
    assert (inprocess.binding[-1] == "infeasible").all()
    assert np.isfinite(inprocess.mu[0]).all()
    assert 0 < inprocess.feasible_fraction < 1


@pytest.mark.parametrize("i, j", [(0, 0), (3, 2), (4, 6), (8, 3)])
def test_cell_equals_design_mu(inprocess, paper_plant, i, j):
    from eavesguard.design.mu.design import design_mu

    channel = ChannelSpec(gamma=0.2, gamma_bar=float(GB[i]), gamma_e=float(GE[j]))
    if inprocess.binding[i, j] == "infeasible":
        with pytest.raises(InfeasibleDesignError):
            design_mu(paper_plant, channel, DesignSpec())
        assert np.isnan(inprocess.mu[i, j])
        return
    d = design_mu(paper_plant, channel, DesignSpec())
    assert_allclose(inprocess.mu[i, j], d.mu, rtol=0, atol=1e-6)
    assert_allclose(inprocess.J[i, j], d.J, rtol=1e-6, atol=0)
    assert_allclose(inprocess.J_e[i, j], d.J_e, rtol=1e-6, atol=0)
    assert_allclose(inprocess.mu_open_loop[i, j], d.mu_open_loop, rtol=1e-9, atol=0)
    assert inprocess.binding[i, j] == d.binding


def test_dask_local_cluster_equals_inprocess(cluster, inprocess, paper_plant):
    _, client = cluster
    res = run_study(paper_plant, gamma_bar=GB, gamma_e=GE, gamma=0.2, design=DesignSpec(),
                    client=client)
    assert res.backend == "dask-local" and res.workers == 2
    for key in KEYS:
        np.testing.assert_array_equal(getattr(res, key), getattr(inprocess, key))
    np.testing.assert_array_equal(res.binding, inprocess.binding)


def test_progress_reports_every_batch(paper_plant):
    calls = []
    run_study(paper_plant, gamma_bar=GB, gamma_e=GE, gamma=0.2,
              progress=lambda d, t: calls.append((d, t)))
    n = min(len(GB), DEFAULT_TASKS)
    assert calls == [(k, n) for k in range(1, n + 1)]


def test_gamma_bar_not_above_gamma_is_rejected(paper_plant):
    with pytest.raises(SpecError, match=r"must exceed the spec's channel.gamma = 0.2"):
        run_study(paper_plant, gamma_bar=[0.2, 0.5], gamma_e=GE, gamma=0.2)


@pytest.mark.slow
def test_unreachable_scheduler_raises(paper_plant):
    addr = f"tcp://127.0.0.1:{_free_port()}"
    with pytest.raises(StudyClusterError, match="cannot reach the Dask scheduler"):
        run_study(paper_plant, gamma_bar=GB, gamma_e=GE, gamma=0.2, scheduler=addr,
                  timeout=1.0)


def test_cli_json_inprocess_and_scheduler_agree(cluster, capsys, inprocess):
    assert main(["study", *GRID, "--json"]) == 0
    local = json.loads(capsys.readouterr().out)
    cl, _ = cluster
    assert main(["study", *GRID, "--json", "--scheduler", cl.scheduler_address]) == 0
    remote = json.loads(capsys.readouterr().out)
    assert remote["backend"] == "dask-scheduler" and local["backend"] == "in-process"
    for key in ("gamma_bar", "gamma_e", *KEYS):
        assert remote[key] == local[key]
    assert_allclose(local["gamma_bar"], GB, rtol=0, atol=1e-15)
    mu = np.array([[np.nan if v is None else v for v in row] for row in local["mu"]])
    np.testing.assert_array_equal(mu, inprocess.mu)
    assert local["mu"][-1] == [None] * len(GE)  # infeasible cells are null


@pytest.mark.slow
def test_cli_workers_equals_inprocess(capsys):
    assert main(["study", *GRID, "--json"]) == 0
    local = json.loads(capsys.readouterr().out)
    assert main(["study", *GRID, "--json", "--workers", "2"]) == 0
    dask = json.loads(capsys.readouterr().out)
    assert dask["backend"] == "dask-local" and dask["workers"] == 2
    for key in KEYS:
        assert dask[key] == local[key]


@pytest.mark.slow
def test_cli_out_writes_heatmaps_and_report(tmp_path, capsys):
    from test_report import _flatten, check_html, numbers_shown, strict_json

    out = tmp_path / "study"
    assert main(["study", *GRID, "--out", str(out)]) == 0
    assert "feasible cells" in capsys.readouterr().out
    assert check_html(out / "report.html") == ["figures/study.png"]
    data = strict_json(out / "data.json")
    assert len(data["study"]["mu"]) == len(GB)
    known: set[str] = set()
    _flatten(data, known)
    assert [n for n in numbers_shown((out / "report.md").read_text()) if n not in known] == []


@pytest.mark.parametrize("argv, match", [
    (["--gamma-bar", "0.7:0.3:5", "--gamma-e", "0.1:0.5:3"], "must have LO < HI"),
    (["--gamma-bar", "0.3:0.7:1", "--gamma-e", "0.1:0.5:3"], "got N = 1"),
    (["--gamma-bar", "0.3:1.5:4", "--gamma-e", "0.1:0.5:3"], r"in \(0, 1\)"),
    (["--gamma-bar", "0.3:0.7:4", "--gamma-e", "x:0.5:3"], "numbers LO and HI"),
    (["--gamma-bar", "0.1:0.7:4", "--gamma-e", "0.1:0.5:3"], "must exceed the spec's"),
    (["--gamma-e", "0.1:0.5:3"], "--gamma-bar LO:HI:N is required"),
    (["--gamma-bar", "0.3:0.7:4", "--gamma-e", "0.1:0.5:3", "--workers", "0"],
     "--workers must be at least 1"),
    (["--gamma-bar", "0.3:0.7:4", "--gamma-e", "0.1:0.5:3", "--workers", "100000"],
     r"--workers must be at most \d+ \(4 x the CPUs, at most 64\); got 100000"),
    (["--gamma-bar", "0.3:0.3:4", "--gamma-e", "0.1:0.5:3"], r"LO < HI \(a range"),
    (["--gamma-bar", "0.3:0.7:4", "--gamma-e", "0.1:0.5:3", "--timeout", "0"],
     "--timeout must be positive"),
])
def test_cli_bad_input(argv, match, capsys):
    assert main(["study", *argv]) == 2
    assert re.search(match, one_error_line(capsys))


def test_run_study_refuses_too_many_workers(paper_plant):
    from eavesguard.design.studies.channel_grid import max_workers

    assert 1 <= max_workers() <= 64
    with pytest.raises(SpecError, match=rf"workers must be at most {max_workers()} .*got "
                                        rf"{max_workers() + 1}"):
        run_study(paper_plant, gamma_bar=[0.4, 0.5], gamma_e=[0.2, 0.3], gamma=0.2,
                  workers=max_workers() + 1)


def test_study_help_says_when_the_grid_is_required(capsys):
    with pytest.raises(SystemExit):
        main(["study", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert text.count("required when the spec gives a single value") == 2
    assert "(default: the spec's interval, 21 points)" not in text


def test_cli_progress_bar_on_stderr(capsys):
    assert main(["study", *GRID, "--progress"]) == 0
    err = capsys.readouterr().err
    last = err.split("\r")[-1]  # the tqdm bar, finished
    assert last.startswith("eavesguard study: 100%") and " 9/9 " in last and err.endswith("\n")


def test_cli_workers_and_scheduler_are_exclusive(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["study", *GRID, "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"])
    assert exc.value.code == 2
    assert "not allowed with argument" in one_error_line(capsys)


def test_cli_multi_plant_spec_is_refused(tmp_path, capsys):
    spec = tmp_path / "two.toml"
    spec.write_text("""
[[plants]]
name = "a"
A = 0.5
C = 1.0
Q = 0.01
R = 0.01
[[plants]]
name = "b"
A = 0.7
C = 1.0
Q = 0.01
R = 0.01
[channel]
gamma = 0.2
gamma_bar = 0.5
gamma_e = 0.3
""")
    assert main(["study", str(spec), *GRID]) == 2
    assert "this spec has 2 plants" in one_error_line(capsys)


@pytest.mark.slow
def test_cli_unreachable_scheduler(capsys):
    addr = f"tcp://127.0.0.1:{_free_port()}"
    assert main(["study", *GRID, "--scheduler", addr, "--timeout", "1"]) == 2
    line = one_error_line(capsys)
    assert "cannot reach the Dask scheduler" in line and addr in line


def test_cli_unwritable_out(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["study", *GRID, "--out", str(f / "study")]) == 2
    assert "does not exist or is not a folder" in one_error_line(capsys)
    assert main(["study", *GRID, "--out", "/proc/eavesguard-study"]) == 2
    assert "cannot write in /proc" in one_error_line(capsys)


def test_cli_interval_spec_gives_the_default_grid(tmp_path, capsys):
    spec = tmp_path / "iv.toml"
    spec.write_text("""
[plant]
A = [[0.5, 0.1], [0.4, 0.6]]
C = 1.0
Q = 0.01
R = 0.01
[channel]
gamma = 0.2
gamma_bar = [0.4, 0.6]
gamma_e = [0.2, 0.4]
""")
    assert main(["study", str(spec), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert_allclose(out["gamma_bar"], np.linspace(0.4, 0.6, 21), rtol=0, atol=1e-15)
    assert_allclose(out["gamma_e"], np.linspace(0.2, 0.4, 21), rtol=0, atol=1e-15)



