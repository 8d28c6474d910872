"""The joint (mu, h) design (design/transient/design.py) and the transient commands.

Optimality is checked against a brute-force (mu, h) grid evaluated with the same exact
metrics (models.transient_window.WindowMetrics), feasibility against the constraints, and
the sampled false-alarm bound against a fresh simulation with a new seed and the exact
(grid) probability.
"""

import json

import numpy as np
import pytest

from eavesguard.design.threshold.design import false_alarm_curve
from eavesguard.design.transient.design import H_DECADES, design_transient
from eavesguard.models.base.errors import InfeasibleDesignError, SpecError
from eavesguard.models.expectations.steady import steady_state
from eavesguard.models.expectations.transient import alarm_stream
from eavesguard.models.expectations.transient_window import WindowMetrics
from eavesguard.models.system.channels import ChannelSpec
from eavesguard.models.system.plant import PlantSpec
from eavesguard.models.system.spec import DesignSpec, DetectorSpec

from conftest import assert_one_line_error, run_cli

PAPER = PlantSpec(A=[[0.5, 0.1], [0.4, 0.6]], C=np.eye(2), Q=0.01, R=0.01, name="paper")
DETECTOR = DetectorSpec(kappa=1e-3, attack_time=200, horizon=300, pfa=0.05, paths=4000, seed=3)
GRID = 512
#: name: (channel, legit_budget).  "interior": budget 1, so mu is stopped by the concave
#: objective inside the steady interval; "late alarm": gamma_e = 0.7, where the encoding
#: costs the user more than the eavesdropper and the objective prefers no alarm.
CASES = {
    "interior": (ChannelSpec(gamma=0.1, gamma_bar=0.3, gamma_e=0.3), 1.0),
    "late alarm": (ChannelSpec(gamma=0.1, gamma_bar=0.2, gamma_e=0.7), 0.95),
}


@pytest.fixture(scope="module")
def designs():
    out = {}
    for name, (channel, budget) in CASES.items():
        design = DesignSpec(legit_budget=budget, window=100)
        out[name] = (design_transient(PAPER, channel, design, detector=DETECTOR, grid=GRID),
                     channel, design)
    return out


def _brute_force(d, channel, design):
    """Best feasible objective on a 21 x 26 grid of (mu, h), same exact metrics."""
    ss = steady_state(PAPER, "paper")
    mus = np.linspace(*d.feasible_mu, 21)
    hs = np.append(d.h_max * np.logspace(-H_DECADES, 0, 25, endpoint=False), d.h_max)
    best = -np.inf
    for h in hs:
        stream = alarm_stream(ss, gamma=channel.gamma, gamma_bar=channel.gamma_bar,
                              kappa=DETECTOR.kappa, h=h, attack_time=200, steps=300, grid=GRID)
        m = WindowMetrics(stream, ss, gamma_e=channel.gamma_e, window=design.window)(mus)
        ok = m["user_window_mean"] <= d.budget
        if ok.any():
            best = max(best, float(m["objective"][ok].max()))
    return best


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES)
def test_joint_optimum_beats_a_brute_force_grid_and_is_feasible(designs, case):
    d, channel, design = designs[case]
    assert d.transient.objective >= _brute_force(d, channel, design) - 1e-12
    assert d.transient.objective >= d.separate.objective - 1e-12  # gain >= 0
    assert d.feasible_mu[0] <= d.mu <= d.feasible_mu[1]
    assert d.transient.user_window_mean <= d.budget
    assert d.h <= d.h_max and d.pfa_upper <= d.pfa_target


def test_the_two_cases_land_where_the_theory_says(designs):
    interior, late = designs["interior"][0], designs["late alarm"][0]
    assert interior.binding == "none" and interior.h_binding == "false-alarm target"
    assert late.h_binding == "scan floor" and late.gain > 0
    assert "prefers the alarm after the window" in late.notes[0]
    assert late.transient.exposed_steps > 0.9 * 100  # the eavesdropper reads the window


@pytest.mark.parametrize("case", CASES)
def test_false_alarm_bound_holds_when_resimulated_with_a_new_seed(designs, case):
    d, channel, _ = designs[case]
    fresh = false_alarm_curve(np.array([d.h]), gamma=channel.gamma, gamma_bar=channel.gamma_bar,
                              kappa=DETECTOR.kappa, attack_time=200, paths=20_000, seed=987)
    assert fresh.pfa[0] <= d.pfa_target
    assert d.transient.false_alarm_probability <= d.pfa_target  # the exact value too


def test_result_dict_has_the_designed_pair_and_both_metric_sets(designs):
    d = designs["interior"][0]
    out = json.loads(json.dumps(d.to_dict()))
    for key in ("mu", "h", "transient", "separate"):
        assert key in out
    assert out["separate"]["mu"] == d.separate.mu and out["separate"]["h"] == d.h_max
    assert out["transient"]["exposed_steps"] == d.transient.exposed_steps
    assert "\n" not in str(d)


@pytest.mark.parametrize("change, error, match", [
    ({"design": DesignSpec(legit_budget=0.3, window=100)}, InfeasibleDesignError,
     "raise the budget to at least"),
    ({"detector": DetectorSpec(kappa=1e-3, attack_time=200, horizon=300, pfa=1e-5, paths=4000)},
     InfeasibleDesignError, r"paths = 4000 is too few for pfa = 1e-05.*use paths >= "),
    ({"design": DesignSpec(window=101)}, SpecError,
     r"design.window = 101 is longer than the horizon after the attack.*<= 100"),
    ({"detector": DetectorSpec(kappa=1e-3, attack_time=200, horizon=300, h=0.01)}, SpecError,
     "needs the false-alarm target detector.pfa"),
    ({"channel": ChannelSpec(gamma=0.2, gamma_bar=[0.4, 0.5], gamma_e=0.3)}, SpecError,
     "needs point channels"),
])
def test_bad_input_says_what_would_make_it_feasible(change, error, match):
    kw = {"channel": CASES["interior"][0], "design": DesignSpec(window=100),
          "detector": DETECTOR, **change}
    with pytest.raises(error, match=match):
        design_transient(PAPER, kw["channel"], kw["design"], detector=kw["detector"], grid=64)


SPEC = """
[plant]
A = [[0.5, 0.1], [0.4, 0.6]]
C = 1.0
Q = 0.01
R = 0.01

[channel]
gamma = 0.2
gamma_bar = 0.5
gamma_e = 0.3

[encoding]
mu = 0.8

[design]
legit_budget = {budget}
window = {window}

[detector]
kappa = 1e-3
attack_time = 200
horizon = 300
pfa = {pfa}
paths = 4000
seed = 3
"""


def _spec(tmp_path, budget=0.9, window=100, pfa=0.05):
    path = tmp_path / "spec.toml"
    path.write_text(SPEC.format(budget=budget, window=window, pfa=pfa))
    return str(path)


@pytest.mark.slow
def test_transient_command_json_keys_and_figure(tmp_path, capsys):
    code, out, _ = run_cli(capsys, "transient", _spec(tmp_path), "--json", "--mu", "0.7",
                           "--h", "0.02")
    assert code == 0
    data = json.loads(out)
    assert set(data) == {"user_window_mean", "eaves_window_mean", "leakage", "exposed_steps",
                         "false_alarm_cost", "false_alarm_probability", "mu", "h", "window",
                         "dt"}  # the sampling period (None: not given), docs/theory.md §11
    assert (data["mu"], data["h"], data["window"]) == (0.7, 0.02, 100)
    code, out, _ = run_cli(capsys, "transient", _spec(tmp_path), "--out", str(tmp_path / "f"))
    assert code == 0 and "h designed from detector.pfa = 0.05" in out
    assert (tmp_path / "f" / "transient.png").stat().st_size > 10_000


def test_design_transient_text(capsys, designs):
    from eavesguard.reports.cli.text.design_transient import _text

    _text(designs["late alarm"][0], "spec.toml")  # the text form (same code as the command)
    out = capsys.readouterr().out
    assert "gain of the joint design" in out and "note: h sits at the bottom" in out


@pytest.mark.slow
def test_python_api_equals_the_commands_json(tmp_path, capsys):
    import eavesguard as eg

    path = _spec(tmp_path)
    spec = eg.Spec.from_toml(path)
    r = eg.transient(spec, mu=0.7, h=0.02)
    code, out, _ = run_cli(capsys, "transient", path, "--mu", "0.7", "--h", "0.02", "--json")
    assert code == 0 and json.loads(out) == r.to_dict()
    assert r.expectation.trace_legit.size == 300 and "window 100" in str(r)
    d = eg.design_transient(spec)
    code, out, _ = run_cli(capsys, "design", path, "--transient", "--json")
    cli, ours = json.loads(out), json.loads(json.dumps(d.to_dict()))
    for key in ("mu", "h", "transient", "separate", "source"):
        assert cli[key] == ours[key], key
    assert set(cli["separate"]) >= {"mu", "h", "leakage", "exposed_steps"}
    assert "gain" in str(d)


@pytest.mark.parametrize("argv, kw, match", [
    (("transient",), {"window": 150}, "design.window = 150 is longer than the horizon after "
                                      "the attack"),
    (("design", "--transient"), {"budget": 0.3}, "raise the budget to at least"),
    (("design", "--transient"), {"pfa": 1e-6}, "use paths >="),
    (("transient", "--mu", "1.5"), {}, "--mu must be in [0, 1)"),
    (("design", "--transient", "--no-threshold"), {}, "cannot be combined with --no-threshold"),
])
def test_commands_fail_in_one_line(tmp_path, capsys, argv, kw, match):
    code, _, err = run_cli(capsys, argv[0], _spec(tmp_path, **kw), *argv[1:])
    assert_one_line_error(code, err, match)
