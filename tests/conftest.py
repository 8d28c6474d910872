"""Shared fixtures: the paper's plant and spec, and random stable plants."""

from __future__ import annotations

import os
import pickle
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

# Test modules live in sub-folders mirroring the package (models/, design/, reports/, cli/,
# system/); the shared helpers (this file, reference.py, ...) and the test modules other
# tests import from are found from any of them.
# pytest-xdist's workers inherit COLUMNS=80 from execnet; the command line wraps its notes
# when COLUMNS is set (as on a terminal), so a worker would see other text than a plain run.
if "PYTEST_XDIST_WORKER" in os.environ:
    os.environ.pop("COLUMNS", None)

_HERE = Path(__file__).resolve().parent
for _folder in [_HERE] + sorted(p for p in _HERE.iterdir() if p.is_dir() and p.name[0] != "_"):
    if str(_folder) not in sys.path:
        sys.path.insert(0, str(_folder))

from eavesguard.models.expectations.steady import steady_state  # noqa: E402
from eavesguard.models.system.plant import PlantSpec  # noqa: E402
from eavesguard.models.system.spec import load_spec  # noqa: E402

#: The plant of the paper's sec:relative.
PAPER_A = np.array([[0.5, 0.1], [0.4, 0.6]])


@pytest.fixture(scope="session")
def paper_plant() -> PlantSpec:
    """The second-order plant of sec:relative: C = I, Q = R = 1e-2 I."""
    return PlantSpec(A=PAPER_A, C=np.eye(2), Q=0.01, R=0.01, name="paper")


@pytest.fixture(scope="session")
def paper_ss(paper_plant):
    """Steady state of the paper plant with the paper's noise (Sigma_n = P_bar)."""
    return steady_state(paper_plant, "paper")


@pytest.fixture(scope="session")
def paper_spec():
    """The built-in paper example spec (examples/paper.toml)."""
    return load_spec(None)


def random_stable_plant(rng: np.random.Generator, n: int, m: int | None = None,
                        rho: float | None = None) -> PlantSpec:
    """A random plant with spectral radius ``rho`` (default uniform in (0.2, 0.95))."""
    m = n if m is None else m
    rho = rng.uniform(0.2, 0.95) if rho is None else rho
    A = rng.standard_normal((n, n))
    A *= rho / max(np.max(np.abs(np.linalg.eigvals(A))), 1e-12)
    C = rng.standard_normal((m, n))
    G = rng.standard_normal((n, n))
    Q = G @ G.T / n + 0.05 * np.eye(n)
    H = rng.standard_normal((m, m))
    R = H @ H.T / m + 0.05 * np.eye(m)
    return PlantSpec(A=A, C=C, Q=Q, R=R, name=f"random{n}x{m}")


def run_cli(capsys, *argv):
    """Run the command line in-process; return ``(status, stdout, stderr)``."""
    from eavesguard.reports.cli import main
    try:
        code = main(list(argv))
    except SystemExit as exc:  # argparse usage errors exit from inside parse_args
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def assert_one_line_error(code, err, match):
    """The error contract: status 2, one line ``eavesguard: error: ...`` containing ``match``."""
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("eavesguard: error: ")
    assert match in lines[0], lines[0]
    assert "Traceback" not in err


def one_error_line(capsys) -> str:
    """The single stderr line of a failed command (asserting it is one ``eavesguard: error:``)."""
    err = capsys.readouterr().err
    lines = err.strip("\n").split("\n")
    assert len(lines) == 1, err
    assert lines[0].startswith("eavesguard: error: ")
    return lines[0]


@pytest.fixture(scope="session")
def cluster():
    """One real two-worker LocalCluster on loopback (cluster, client), shared by the session."""
    distributed = pytest.importorskip("distributed")
    import logging

    cl = distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                                  host="127.0.0.1", dashboard_address=":0",
                                  silence_logs=logging.ERROR)
    client = distributed.Client(cl)
    yield cl, client
    client.close()
    cl.close()


#: The sizes of the shared paper report (tests/reports/test_report.py and
#: tests/system/test_browser.py): enough paths for finite intervals and a threshold design.
REPORT_SMALL = {"paths": 300, "threshold_paths": 1000, "transient_grid": 512}
#: The sizes of the shared ``eavesguard report`` run (tests/cli/test_cmd_report.py).
REPORT_FAST_ARGV = ["--paths", "200", "--threshold-paths", "500"]


@dataclass(frozen=True)
class BuiltReport:
    """A report folder built once per session: read it, never write into it (copy it first)."""

    out: Path
    result: object = None
    stdout: str = ""
    stderr: str = ""


@pytest.fixture(scope="session")
def paper_report(tmp_path_factory) -> BuiltReport:
    """The paper example's report by ``build_report`` with :data:`REPORT_SMALL`, built once.

    Whole reports cost seconds of CPU each (threshold design, Monte Carlo, figures); the
    tests that only read one share this build instead of each building their own.
    """
    from eavesguard.reports.document.build import ReportOptions, build_report

    out = tmp_path_factory.mktemp("paper-report") / "report"
    result = build_report(load_spec(None), out, ReportOptions(**REPORT_SMALL))
    return BuiltReport(out=out, result=result)


@pytest.fixture(scope="session")
def paper_report_cli(tmp_path_factory) -> BuiltReport:
    """``eavesguard report --out DIR --paths 200 --threshold-paths 500`` (the paper example,
    its default seed), run once in-process; its stdout and stderr are kept."""
    import contextlib
    import io

    from eavesguard.reports.cli import main

    out = tmp_path_factory.mktemp("paper-report-cli") / "r"
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        code = main(["report", "--out", str(out), *REPORT_FAST_ARGV])
    assert code == 0, stderr.getvalue()
    return BuiltReport(out=out, stdout=stdout.getvalue(), stderr=stderr.getvalue())


@pytest.fixture(scope="session")
def unstable_report(tmp_path_factory) -> BuiltReport:
    """The report of examples/unstable.toml (200 paths, seed 4), built once per session
    (tests/reports/test_unstable_report.py, tests/system/test_browser.py)."""
    import eavesguard as eg

    example = _HERE.parent / "examples" / "unstable.toml"
    out = tmp_path_factory.mktemp("unstable-report") / "report"
    result = eg.report(eg.Spec.from_toml(example), out, paths=200, seed=4)
    return BuiltReport(out=out, result=result)


@pytest.fixture(scope="session")
def _shared_results() -> dict:
    """The results :func:`share_calls` keeps for the session, by call."""
    return {}


def _pickled_call(args: tuple, kwargs: dict) -> bytes | None:
    """The key of a call: its pickled arguments (``None``, not shared, if they do not pickle)."""
    try:
        return pickle.dumps((args, sorted(kwargs.items())))
    except (pickle.PicklingError, TypeError, AttributeError):
        return None


@pytest.fixture
def share_calls(monkeypatch, _shared_results):
    """``share(module, name, key=None)``: for this test, ``module.name`` returns the result of
    an earlier call with the same arguments in this session instead of computing it again.

    For the heavy deterministic calls (fixed seeds) that several tests make alike (the design
    of README.md and docs/api.md, the reproduction of docs/api.md and ``eavesguard
    reproduce``): the first call runs the real function, the later ones get its (frozen)
    result, so each test still checks it, once computed.  ``key(args, kwargs)`` names a call
    (default: its pickled arguments); ``None`` means "do not share this one".  The calls
    served from the session are counted in ``share.hits`` (by name)."""
    hits: dict[str, int] = {}

    def share(module, name: str, key=None) -> None:
        inner, key = getattr(module, name), key or _pickled_call

        def shared(*args, **kwargs):
            k = key(args, kwargs)
            if k is None:
                return inner(*args, **kwargs)
            k = (getattr(module, "__name__", module), name, k)
            if k in _shared_results:
                hits[name] = hits.get(name, 0) + 1
            else:
                _shared_results[k] = inner(*args, **kwargs)
            return _shared_results[k]

        monkeypatch.setattr(module, name, shared)

    share.hits = hits
    return share


def reproduction_key(args: tuple, kwargs: dict):
    """:func:`share_calls` key of ``reproduce_values(options, progress=bar)``: the options,
    when no progress bar is shown (a shown bar must see the steps)."""
    if getattr(kwargs.get("progress"), "enabled", False):
        return None
    return args[0] if args else kwargs.get("options")


def count_calls(monkeypatch, module, name: str) -> list[int]:
    """Replace ``module.name`` by a wrapper that counts its calls; returns the counter."""
    calls, inner = [0], getattr(module, name)

    def counted(*args):
        calls[0] += 1
        return inner(*args)

    monkeypatch.setattr(module, name, counted)
    return calls


#: Test files whose every test is slow by construction (real processes, signals, wheels,
#: browsers, whole reports).
SLOW_FILES = {"test_browser.py", "test_packaging.py", "test_signals_pipes_and_folders.py"}
#: Fixtures that make a test slow wherever it is used (a Dask cluster, a built wheel).
SLOW_FIXTURES = {"cluster", "wheel"}


def pytest_collection_modifyitems(config, items):
    """Mark ``slow`` what is slow by construction, so ``-m "not slow"`` is the fast loop."""
    for item in items:
        fixtures = set(getattr(item, "fixturenames", ()))
        if item.path.name in SLOW_FILES or fixtures & SLOW_FIXTURES:
            item.add_marker(pytest.mark.slow)
