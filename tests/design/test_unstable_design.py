"""Design for an unstable plant (docs/theory.md §13): mu or K under legit_max, judged at T.

References: brute force over a grid of ``mu`` and over every feasible ``K``
(the closed forms of models/expectations/unstable.py and the labelled floor,
both checked against Monte Carlo elsewhere), a Kronecker solve of the user's
fixed point for the binding budget, and the analytic ``J`` for the LMI.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import eavesguard as eg
from eavesguard.design.mu.unstable import design_unstable, user_certificate
from eavesguard.models.base.errors import InfeasibleDesignError, SpecError
from eavesguard.models.eavesdroppers.labelled import labelled_floor_series
from eavesguard.models.expectations.steady import legit_error_trace, steady_state
from eavesguard.models.expectations.unstable import naive_error_series
from eavesguard.models.system.channels import ChannelSpec
from eavesguard.models.system.plant import PlantSpec
from eavesguard.models.system.spec import DesignSpec

from conftest import assert_one_line_error, run_cli

Q = [[0.6, 0.2], [0.2, 0.5]]
CH = ChannelSpec(gamma=0.1, gamma_bar=0.3, gamma_e=0.2)


def _plant(a11=1.2):
    return PlantSpec(A=[[a11, 0.1], [0.0, 0.5]], C=np.eye(2), Q=Q, R=0.2 * np.eye(2),
                     name="lucke")


def _kron_J(p, ss, a):
    A = np.asarray(p.A)
    U = a * np.asarray(Q) + (1 - a) * ss.P_bar
    return np.trace(np.linalg.solve(np.eye(4) - a * np.kron(A, A), U.ravel()).reshape(2, 2))


def test_naive_design_is_the_best_mu_on_a_grid_and_meets_the_budget():
    p = _plant()
    d = design_unstable(p, CH, DesignSpec(legit_max=10.0, horizon=30))
    ss = steady_state(p)
    assert d.against == "naive" and d.decoys is None
    assert d.J <= 10.0 * (1 + 1e-9) and d.mu < d.mu_max
    grid = np.linspace(0.0, d.mu_budget, 401)
    vals = [naive_error_series(ss, 0.2, m, 31)[30] - legit_error_trace(ss, 0.3, m) for m in grid]
    assert d.value >= max(vals) - 1e-9 * abs(max(vals))
    # here the budget binds: J(mu) = legit_max, by an independent solve
    assert _kron_J(p, ss, 0.3 + 0.7 * d.mu) == pytest.approx(10.0, rel=1e-7)
    assert d.certificate.trace_X == pytest.approx(d.J, rel=1e-6)
    assert d.certificate.min_eig > -1e-7


@pytest.mark.parametrize("legit_max", [5.0, 20.0, 1e6])
def test_certified_design_is_the_best_feasible_K(legit_max):
    p = _plant(1.05)  # mu_max = (1/1.1025 - 0.3)/0.7 = 0.867: K up to 6
    ss = steady_state(p, "decoy")
    d = design_unstable(p, CH, DesignSpec(legit_max=legit_max, horizon=25, against="certified"))
    rho2 = 1.05 ** 2
    feasible = [k for k in range(1, 200) if (0.3 + 0.7 * k / (k + 1)) * rho2 < 1
                and legit_error_trace(ss, 0.3, k / (k + 1)) <= legit_max]
    score = {k: labelled_floor_series(ss, k, 0.2, 26)[25] - legit_error_trace(ss, 0.3, k / (k + 1))
             for k in feasible}
    assert d.decoys == max(score, key=score.get)
    assert d.mu == pytest.approx(d.decoys / (d.decoys + 1))
    assert d.eaves_error == pytest.approx(labelled_floor_series(ss, d.decoys, 0.2, 26)[25])


def test_user_lmi_infeasible_exactly_past_mu_max():
    ss = steady_state(_plant())
    a_top = 1 / 1.44
    ok = user_certificate(ss, a_top - 1e-3)
    assert ok.trace_X == pytest.approx(ok.J, rel=1e-5)
    with pytest.raises(InfeasibleDesignError, match="a rho\\(A\\)\\^2 = 1.0"):
        user_certificate(ss, a_top + 1e-3)


@pytest.mark.parametrize("design, exc, match", [
    (DesignSpec(legit_max=10.0, horizon=30, against="mmse"), SpecError,
     "approaches the oracle"),
    (DesignSpec(horizon=30), SpecError, "needs design.legit_max"),
    (DesignSpec(legit_max=10.0), SpecError, "design.horizon is needed"),
    (DesignSpec(legit_max=0.5, horizon=30), InfeasibleDesignError, r"is below J\(0\)"),
    (DesignSpec(legit_max=0.1, horizon=30), SpecError, "not above tr P_bar"),
    (DesignSpec(legit_max=10.0, horizon=30, against="certified"), InfeasibleDesignError,
     "no decoy count K"),
])
def test_design_refusals(design, exc, match):
    p = _plant() if "decoy" not in match else _plant(1.3)  # 1.3: mu_max < 1/2
    with pytest.raises(exc, match=match):
        design_unstable(p, CH, design)


def test_relative_budget_refused_by_the_api(tmp_path):
    from pathlib import Path
    spec = eg.Spec.from_toml(Path(__file__).resolve().parents[2] / "examples" / "unstable.toml")
    with pytest.raises(SpecError, match="legit_budget is relative to tr P_OP"):
        eg.design_scheme(spec, legit_budget=0.8)
    r = eg.design_scheme(spec)
    assert r.design.against == "naive" and "unstable" in str(r)


def test_cli_design_json(capsys):
    from pathlib import Path
    path = str(Path(__file__).resolve().parents[2] / "examples" / "unstable.toml")
    code, out, err = run_cli(capsys, "design", path, "--against", "certified", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["stable"] is False and d["decoys"] == 1 and d["horizon"] == 30
    assert d["J"] <= d["legit_max"] and d["certificate"]["status"] == "optimal"
    code, out, err = run_cli(capsys, "design", path, "--eaves-margin", "0.1")
    assert_one_line_error(code, err, "eaves_margin is relative to tr P_OP")
    assert dataclasses.is_dataclass(DesignSpec())


def test_legit_max_on_a_stable_plant_is_the_same_budget_as_legit_budget():
    from eavesguard.design.mu.design import design_mu
    spec = eg.Spec.from_toml()
    tr = steady_state(spec.plant).trace_P_open_loop
    by_max = design_mu(spec.plants, spec.channel, DesignSpec(legit_max=0.85 * tr))
    by_fraction = design_mu(spec.plants, spec.channel, DesignSpec(legit_budget=0.85))
    assert by_max.mu == pytest.approx(by_fraction.mu, rel=1e-12)
    assert by_max.mu != pytest.approx(
        design_mu(spec.plants, spec.channel, DesignSpec(legit_budget=0.9)).mu, rel=1e-6)


def test_gamma_e_interval_takes_the_eavesdroppers_best_point():
    p = _plant(1.05)
    ss = steady_state(p, "decoy")
    box = ChannelSpec(gamma=0.1, gamma_bar=0.3, gamma_e=[0.1, 0.5])
    d = design_unstable(p, box, DesignSpec(legit_max=20.0, horizon=25, against="certified"))
    floors = [labelled_floor_series(ss, d.decoys, g, 26)[25] for g in np.linspace(0.1, 0.5, 33)]
    assert d.eaves_error == pytest.approx(min(floors))
    assert d.eaves_error < labelled_floor_series(ss, d.decoys, 0.3, 26)[25]  # below the midpoint
