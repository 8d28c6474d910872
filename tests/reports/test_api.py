"""The Python API (``import eavesguard as eg``): the CLI's numbers, validation, result objects."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import eavesguard as eg
from eavesguard.models.system.spec import parse_spec
from eavesguard.reports.api import results as api_results

from conftest import PAPER_A, run_cli

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
#: Fields two runs of the same computation may disagree on: wall clocks, and the counts of
#: LMI compilations (a compiled problem is cached for the rest of the process).
CLOCKS = {"timings", "seconds", "lmi_counts"}


def _without_clocks(d):
    if isinstance(d, dict):
        return {k: _without_clocks(v) for k, v in d.items() if k not in CLOCKS}
    if isinstance(d, list):
        return [_without_clocks(v) for v in d]
    return d


def assert_same(a, b, path=""):
    """Equal keys and values; floats to 1e-9 relative (an LMI solved again, warm or cold,
    agrees to its last digits only), everything else exactly."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and list(a) == list(b), path
        for k in a:
            assert_same(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_same(x, y, f"{path}[{i}]")
    elif isinstance(a, float) and isinstance(b, float):
        assert a == pytest.approx(b, rel=1e-9, abs=1e-12), path
    else:
        assert a == b, path


def _json(result) -> dict:
    """``result.to_dict()`` through the CLI's JSON writer (numpy -> lists, NaN -> null)."""
    from eavesguard.reports.cli.output import to_jsonable

    return json.loads(json.dumps(to_jsonable(result.to_dict())))


def _cli_json(capsys, *argv) -> dict:
    code, out, err = run_cli(capsys, *argv, "--json")
    assert code == 0, err
    return json.loads(out)


@pytest.mark.slow
def test_design_from_toml_equals_design_json(capsys):
    path = EXAMPLES / "paper_detection.toml"
    result = eg.design_scheme(eg.Spec.from_toml(path))
    cli = _cli_json(capsys, "design", str(path))
    assert_same(_without_clocks(_json(result)), _without_clocks(cli))
    for key in ("mu", "feasible", "J", "J_e", "mu_open_loop", "binding"):  # analytic: exact
        assert _json(result)[key] == cli[key]
    assert cli["source"] == str(path) and cli["threshold"]["h"] == result.design.threshold.h
    assert result.mu == cli["mu"] and "mu = " in str(result)


@pytest.mark.slow
def test_design_overrides_are_the_flags(capsys):
    spec = eg.Spec.from_toml(EXAMPLES / "paper.toml")
    result = eg.design_scheme(spec, legit_budget=0.95, objective="relative")
    cli = _cli_json(capsys, "design", str(EXAMPLES / "paper.toml"), "--legit-budget", "0.95",
                    "--objective", "relative")
    assert_same(_without_clocks(_json(result)), _without_clocks(cli))
    assert cli["design"]["legit_budget"] == 0.95
    # the override changed the design (mu is the steady design's: no threshold, no comparison)
    assert result.mu != eg.design_scheme(spec, threshold=False, compare=False).mu


@pytest.mark.parametrize("spec_file", ["paper.toml", "multiplant.toml"])
def test_analyse_equals_analyse_json(capsys, spec_file):
    path = EXAMPLES / spec_file
    result = eg.analyse(eg.Spec.from_toml(path), mu=0.85)
    assert _json(result) == _cli_json(capsys, "analyse", str(path), "--mu", "0.85")
    assert all(a.mu == 0.85 for a in result.plants)
    assert str(result).count("\n") == len(result.plants) - 1


def test_threshold_simulate_study_equal_their_json(capsys):
    path = str(EXAMPLES / "paper_detection.toml")
    spec = eg.Spec.from_toml(path)
    t = eg.threshold(spec, h=0.003, method="exact")
    assert _without_clocks(_json(t)) == _without_clocks(
        _cli_json(capsys, "threshold", path, "--h", "0.003", "--method", "exact"))
    key, paper = "00" * 16, str(EXAMPLES / "paper.toml")  # paper.toml: the alarm is known
    s = eg.simulate(eg.Spec.from_toml(paper), paths=256, steps=150, burn_in=20, seed=3, key=key)
    assert _json(s) == _cli_json(capsys, "simulate", paper, "--paths", "256", "--steps", "150",
                                 "--burn-in", "20", "--seed", "3", "--key", key)
    assert s.J_inside_ci is not None and s.J_run_expected > 0
    grid = dict(gamma_bar="0.3:0.9:3", gamma_e="0.1:0.9:3")
    st = eg.study(spec, **grid)
    assert _without_clocks(_json(st)) == _without_clocks(
        _cli_json(capsys, "study", path, "--gamma-bar", grid["gamma_bar"], "--gamma-e",
                  grid["gamma_e"]))
    assert st.study.mu.shape == (3, 3) and "3 x 3 grid" in str(st)


@pytest.mark.parametrize("cls", [getattr(api_results, n) for n in api_results.__all__])
def test_to_dict_holds_every_field(cls):
    """to_dict is built from the fields: each field (or, flattened, its own fields) is a key."""
    plain_fields = [f.name for f in dataclasses.fields(cls) if not f.metadata.get("flatten")]
    flat = [f for f in dataclasses.fields(cls) if f.metadata.get("flatten")]
    assert len(flat) <= 1
    from eavesguard.models.base.records import record_dict

    @dataclasses.dataclass(frozen=True)
    class Inner:
        a: int = 1

        def to_dict(self, **kw):
            return {"inner_a": self.a}

    values = {f.name: (Inner() if f.metadata.get("flatten") else f"value of {f.name}")
              for f in dataclasses.fields(cls)}
    obj = cls.__new__(cls)
    for k, v in values.items():
        object.__setattr__(obj, k, v)
    d = record_dict(obj)
    assert [k for k in d if k != "inner_a"] == plain_fields
    assert all(d[k] == f"value of {k}" for k in plain_fields)
    assert ("inner_a" in d) == bool(flat)


def test_record_dict_keeps_a_later_field():
    from eavesguard.models.base.records import record_dict

    @dataclasses.dataclass(frozen=True)
    class R:
        x: float
        path: Path
        items: tuple = ()
        big: object = dataclasses.field(default=None, metadata={"json": False})

    assert record_dict(R(1.0, Path("a/b"), (1, 2))) == {"x": 1.0, "path": "a/b", "items": [1, 2]}

    @dataclasses.dataclass(frozen=True)
    class R2(R):
        added_later: str = "here"

    assert record_dict(R2(1.0, Path("a")))["added_later"] == "here"


# -- Spec validated on construction -----------------------------------------------------------

def _plant(**kw):
    args = dict(A=PAPER_A, C=np.eye(2), Q=0.01, R=0.01)
    return eg.Plant(**{**args, **kw})


CHANNEL = dict(gamma=0.2, gamma_bar=0.5, gamma_e=0.3)


def _message(exc_type, fn):
    with pytest.raises(exc_type) as info:
        fn()
    return str(info.value)


def test_spec_without_channel_is_the_parser_message():
    python = _message(eg.SpecError, lambda: eg.Spec(plants=_plant()))
    toml = _message(eg.SpecError, lambda: parse_spec({"plant": {"A": PAPER_A.tolist(),
                                                                "C": 1.0, "Q": 0.01,
                                                                "R": 0.01}}))
    assert python == toml == ("the spec is missing the section [channel] (gamma, gamma_bar, "
                              "gamma_e)")
    assert "missing the section [plant]" in _message(
        eg.SpecError, lambda: eg.Spec(channel=eg.Channel(**CHANNEL)))


@pytest.mark.parametrize("build, field", [
    (lambda: eg.Spec(plants=3, channel=eg.Channel(**CHANNEL)), "Spec.plants"),
    (lambda: eg.Spec(plants=[_plant(), "x"], channel=eg.Channel(**CHANNEL)),
     "Spec.plants entry 2"),
    (lambda: eg.Spec(plants=_plant(), channel=CHANNEL), "Spec.channel must be a ChannelSpec"),
    (lambda: eg.Spec(plants=_plant(), channel=eg.Channel(**CHANNEL), detector={"kappa": 0.1}),
     "Spec.detector"),
    (lambda: _plant(A="0.5"), "plant.A"),
    (lambda: _plant(Q=[["a", "b"], ["c", "d"]]), "plant.Q"),
    (lambda: _plant(name=7), "plant name"),
    (lambda: eg.Channel(gamma="0.2", gamma_bar=0.5, gamma_e=0.3), "channel.gamma"),
    (lambda: eg.Spec.from_dict({"plant": {"A": PAPER_A.tolist(), "C": 1.0, "Q": 0.01,
                                          "R": 0.01},
                                "channel": CHANNEL, "design": {"legit_budget": "0.9"}}),
     "design.legit_budget"),
    (lambda: eg.Spec.from_dict({"plant": {"A": PAPER_A.tolist(), "C": 1.0, "Q": 0.01,
                                          "R": 0.01},
                                "channel": CHANNEL, "simulation": {"paths": 1.5}}),
     "simulation.paths"),
    (lambda: eg.Spec.from_dict({"plant": {"A": PAPER_A.tolist(), "C": 1.0, "Q": 0.01,
                                          "R": 0.01},
                                "channel": CHANNEL, "design": {"objective": 1}}),
     "design.objective"),
])
def test_wrong_types_raise_type_error_naming_the_field(build, field):
    message = _message(TypeError, build)
    assert field in message
    with pytest.raises(eg.SpecError):  # also a SpecError: the CLI prints it in one line
        build()


@pytest.mark.parametrize("build, field", [
    (lambda: _plant(A=np.eye(3) * 0.5), "plant.C must have shape (*, 3)"),
    (lambda: _plant(Q=np.eye(3)), "plant.Q must have shape (2, 2)"),
    (lambda: _plant(A=[[1.2, 0], [0, 0.5]], C=[[0.0, 1.0]]), "(A, C) is not detectable"),
    (lambda: eg.Spec(plants=[_plant(name="a"), _plant(name="a")],
                     channel=eg.Channel(**CHANNEL)), "names must be unique"),
    (lambda: eg.Spec(plants=_plant(), channel=eg.Channel(**CHANNEL),
                     encoding=eg.Spec.from_toml().encoding.__class__(noise=np.eye(3))),
     "encoding.noise must be 2 x 2"),
    (lambda: eg.Channel(gamma=0.6, gamma_bar=0.5, gamma_e=0.3), "channel.gamma_bar"),
    (lambda: eg.Spec(plants=[], channel=eg.Channel(**CHANNEL)), "at least one plant"),
])
def test_wrong_values_and_shapes_raise_spec_error_naming_the_field(build, field):
    with pytest.raises(eg.SpecError) as info:
        build()
    assert not isinstance(info.value, TypeError)
    assert field in str(info.value)


def test_spec_in_python_equals_the_toml_spec():
    toml = eg.Spec.from_toml(EXAMPLES / "paper.toml")
    built = eg.Spec(plants=eg.Plant(A=PAPER_A, C=np.eye(2), Q=0.01, R=0.01, name="paper"),
                    channel=eg.Channel(**CHANNEL), encoding=toml.encoding, design=toml.design,
                    simulation=toml.simulation)
    assert len(built.plants) == 1
    assert eg.analyse(built).to_dict() | {"source": toml.source} == eg.analyse(toml).to_dict()


def test_plant_from_statespace():
    control = pytest.importorskip("control")
    sys_d = control.ss(PAPER_A, np.zeros((2, 1)), np.eye(2), np.zeros((2, 1)), dt=1)
    p = eg.Plant.from_statespace(sys_d, Q=0.01, R=0.01, name="ss")
    assert np.array_equal(p.A, PAPER_A) and p.name == "ss"
    with pytest.raises(eg.SpecError, match="continuous-time StateSpace takes the noise intensity"):
        eg.Plant.from_statespace(control.ss(PAPER_A, np.zeros((2, 1)), np.eye(2),
                                            np.zeros((2, 1))), Q=0.01, R=0.01)


def test_api_rejects_a_non_spec():
    with pytest.raises(TypeError, match="spec must be an eavesguard.Spec"):
        eg.analyse({"plant": {}})


def test_subpackages_stay_reachable_as_attributes_after_import():
    import eavesguard
    import eavesguard.design.lmi.problems
    import eavesguard.design.mu.results

    assert eavesguard.design.lmi.problems.LegitUpperLMI
    assert eavesguard.design.mu.results.MuDesign
    assert callable(eg.design_scheme)
    assert eg.design_scheme.__module__ == "eavesguard.reports.api.commands"


def test_dir_of_the_package_lists_only_the_public_api():
    public = [name for name in dir(eg) if not name.startswith("_")]
    assert set(public) <= set(eg.__all__) | {"models", "design", "reports"}, public


def test_every_name_dir_lists_can_be_read_in_a_fresh_process():
    """``getattr(eg, name)`` for each name of ``dir(eg)``, the layers included, before any of
    them was imported (here the test session has imported them all already)."""
    code = ("import eavesguard as eg, inspect; bad = []\n"
            "for n in dir(eg):\n"
            "    try: getattr(eg, n)\n"
            "    except AttributeError: bad.append(n)\n"
            "print(bad, inspect.ismodule(eg.design), eg.design.__name__)")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 0, res.stderr
    assert res.stdout.split() == ["[]", "True", "eavesguard.design"]


def test_import_eavesguard_and_analyse_stay_light():
    code = ("import sys, eavesguard as eg; r = eg.analyse(eg.Spec.from_toml()); "
            "bad = [m for m in ('cvxpy', 'matplotlib', 'dask', 'tqdm') if m in sys.modules]; "
            "print(repr(r.plants[0].J), bad)")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 0, res.stderr
    assert res.stdout.split() == [repr(eg.analyse(eg.Spec.from_toml()).plants[0].J), "[]"]


@pytest.mark.slow
def test_the_wrapped_results_json_holds_every_field():
    """MuDesign, ThresholdDesign, SimulationResult, StudyResult: to_dict from the fields."""
    spec = eg.Spec.from_toml(EXAMPLES / "paper_detection.toml")
    results = [eg.design_scheme(spec).design, eg.threshold(spec, h=0.003, method="exact").threshold,
               eg.simulate(eg.Spec.from_toml(EXAMPLES / "paper.toml"), paths=64, steps=40,
                           burn_in=5).simulation,
               eg.study(spec, gamma_bar="0.3:0.9:2", gamma_e="0.1:0.9:2").study]
    for r in results:
        d = r.to_dict()
        kept = [f.name for f in dataclasses.fields(r) if f.metadata.get("json", True)]
        assert [k for k in kept if k not in d] == [], type(r).__name__
        left_out = [f.name for f in dataclasses.fields(r) if not f.metadata.get("json", True)]
        assert all(k not in d for k in left_out if k not in ("mse_legit", "mse_eaves",
                                                             "mse_legit_se", "mse_eaves_se"))


@pytest.mark.slow
@pytest.mark.parametrize("argv, heavy", [
    (["analyse"], ("cvxpy", "matplotlib", "dask")),
    (["threshold", "--h", "0.5", "--method", "exact"], ("cvxpy", "matplotlib", "dask")),
])
def test_light_commands_load_no_solver_and_no_plotting(argv, heavy):
    """The lazy-import claims of the layers' __init__ files: analyse and the exact
    threshold evaluation run without cvxpy, matplotlib or dask ever being imported."""
    code = ("import sys; from eavesguard.reports.cli import main; "
            f"rc = main({argv!r}); "
            f"print(rc, [m for m in {heavy!r} if m in sys.modules])")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300)
    assert res.returncode == 0, res.stderr
    assert res.stdout.splitlines()[-1] == "0 []"
