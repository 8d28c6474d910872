"""Plants as engineers write them (docs/theory.md §11): continuous time, noise inputs,
python-control systems, a singular Q, and the refusals that name their cause."""

from __future__ import annotations

import control
import numpy as np
import pytest
import scipy.linalg
from numpy.testing import assert_allclose
from test_discretise import TWO_MASS_AC, TWO_MASS_G, TWO_MASS_QC

import eavesguard as eg
from eavesguard.models.base.errors import SpecError, UnstableSystemError
from eavesguard.models.system.discretise import sample_continuous
from eavesguard.models.system.plant import PlantSpec

#: The two-mass plant measured at both positions (m), sampled at 50 ms.
TWO_MASS_C = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])
TWO_MASS_R = 1e-4 * np.eye(2)


def two_mass(**kw) -> PlantSpec:
    return PlantSpec.from_continuous(TWO_MASS_AC, TWO_MASS_C, TWO_MASS_QC, TWO_MASS_R, 0.05,
                                     G=TWO_MASS_G, name="two-mass", **kw)


def test_continuous_plant_holds_the_sampled_matrices_and_its_period():
    p = two_mass(states=["x1", "x2", "v1", "v2"])
    A, Q = sample_continuous(TWO_MASS_AC, TWO_MASS_G, TWO_MASS_QC, 0.05)
    assert_allclose(p.A, A, rtol=0, atol=0)
    assert_allclose(p.Q, Q, rtol=0, atol=0)
    assert p.dt == 0.05 and p.form == "continuous"
    assert p.state_names == ("x1", "x2", "v1", "v2")
    d = p.to_dict()
    assert d["dt"] == 0.05 and d["given"]["Ac"] == TWO_MASS_AC.tolist()


def test_noise_input_plant_has_Q_equal_G_Qw_G_transpose():
    A = scipy.linalg.expm(TWO_MASS_AC * 0.05)
    Qw = np.diag([1e-3, 2e-3])
    p = PlantSpec.from_noise_input(A, TWO_MASS_C, TWO_MASS_G, Qw, TWO_MASS_R, dt=0.05)
    assert_allclose(p.Q, TWO_MASS_G @ Qw @ TWO_MASS_G.T, rtol=1e-15, atol=0)
    assert np.linalg.matrix_rank(p.Q) == 2  # rank 2 of 4: accepted


def test_continuous_statespace_is_sampled_with_B_as_the_noise_input():
    sys = control.ss(TWO_MASS_AC, TWO_MASS_G, TWO_MASS_C, np.zeros((2, 2)),
                     states=["x1", "x2", "v1", "v2"])
    p = PlantSpec.from_statespace(sys, Qc=TWO_MASS_QC, R=TWO_MASS_R, dt=0.05, noise_input="B")
    q = two_mass()
    assert_allclose(p.A, q.A, rtol=0, atol=0)
    assert_allclose(p.Q, q.Q, rtol=0, atol=0)
    assert p.states == ("x1", "x2", "v1", "v2")


def test_discrete_statespace_carries_its_period_and_takes_Qw_through_B():
    sysd = control.c2d(control.ss(TWO_MASS_AC, TWO_MASS_G, TWO_MASS_C, 0), 0.05)
    p = PlantSpec.from_statespace(sysd, Qw=np.eye(2) * 1e-3, R=TWO_MASS_R, noise_input="B")
    assert p.dt == 0.05
    assert_allclose(p.Q, sysd.B @ sysd.B.T * 1e-3, rtol=1e-14, atol=1e-18)
    assert p.states is None  # python-control's default labels x[i] are not names


@pytest.mark.parametrize("kwargs, match", [
    ({"Qc": 1.0, "R": 0.1}, "dt .the sampling period"),  # continuous without dt
    ({"Q": 1.0, "R": 0.1, "dt": 0.1}, "continuous-time StateSpace takes the noise intensity"),
    ({"Qc": 1.0, "R": 0.1, "dt": -0.1}, r"dt \(the sampling period\) must be a finite number"),
    ({"Qc": 1.0, "R": 0.1, "dt": 0.1, "noise_input": "D"}, "noise_input must be 'B'"),
    ({"Qc": 1.0, "dt": 0.1}, "R .the measurement noise covariance. is needed"),
])
def test_statespace_misuse_is_refused_by_name(kwargs, match):
    sys = control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    with pytest.raises(SpecError, match=match):
        PlantSpec.from_statespace(sys, **kwargs)


def test_eg_plant_is_the_same_class_with_numpy_input():
    p = eg.Plant.from_continuous(np.array([[-1.0]]), np.array([[1.0]]), np.array([[1.0]]),
                                 np.array([[0.1]]), 0.5)
    assert isinstance(p, PlantSpec)
    assert_allclose(p.Q[0, 0], -np.expm1(-1.0) / 2, rtol=1e-13, atol=0)


def test_detectable_stabilisable_unstable_plant_is_accepted():
    # docs/theory.md §13: the filter exists, P_OP does not
    p = PlantSpec(A=[[1.2, 0.0], [0.0, 0.5]], C=[[1.0, 1.0]], Q=1.0, R=1.0)
    assert not p.stable and p.spectral_radius == pytest.approx(1.2)


# --- refusals that name the cause -------------------------------------------------------

@pytest.mark.parametrize("A, C, Q, match", [
    # an unstable mode the sensor cannot see: no filter
    ([[1.2, 0.0], [0.0, 0.5]], [[0.0, 1.0]], 1.0,
     r"\(A, C\) is not detectable: the mode\(s\) at eigenvalue 1.2 "),
    # an unstable mode no noise reaches: the Riccati equation has no stabilising solution
    ([[1.2, 0.0], [0.0, 0.5]], [[1.0, 1.0]], [[0.0, 0.0], [0.0, 1.0]],
     r"\(A, Q\^\(1/2\)\) is not stabilisable: the mode\(s\) at eigenvalue 1.2 "),
    # a stable mode with no noise: P_OP singular
    ([[0.5, 0.0], [0.0, 0.6]], [[1.0, 0.0]], [[1.0, 0.0], [0.0, 0.0]],
     r"reaches no part of the mode\(s\) at eigenvalue 0.6 "),
    # the sensor measures nothing (issue 24: today this blamed the noise)
    ([[0.5, 0.1], [0.4, 0.6]], [[0.0, 0.0]], 0.01, r"C is zero: the sensor measures nothing, "
     r"so \(A, C\) is unobservable"),
    # no process noise at all
    ([[0.5, 0.1], [0.4, 0.6]], [[1.0, 0.0]], 0.0, "Q is zero: the plant has no process noise"),
])
def test_plants_without_a_filter_or_an_analysis_are_refused_naming_the_cause(A, C, Q, match):
    with pytest.raises(SpecError, match=match) as info:
        PlantSpec(A=A, C=C, Q=Q, R=1.0)
    if "Schur" in match:
        assert isinstance(info.value, UnstableSystemError)


def test_a_partly_unobservable_stable_plant_still_warns_and_works():
    with pytest.warns(eg.AssumptionWarning if hasattr(eg, "AssumptionWarning") else Warning,
                      match="not observable"):
        PlantSpec(A=[[0.5, 0.0], [0.0, 0.6]], C=[[1.0, 0.0]], Q=0.01, R=0.01)


def test_C_zero_on_the_command_line_is_one_line_naming_unobservability(tmp_path, capsys):
    from conftest import assert_one_line_error, run_cli
    from test_specfile import BASE
    f = tmp_path / "c0.toml"
    f.write_text(BASE.replace("C = [[1.0, 0.0], [0.0, 1.0]]", "C = [[0.0, 0.0]]"))
    code, _, err = run_cli(capsys, "analyse", str(f))
    assert_one_line_error(code, err, "the sensor measures nothing, so (A, C) is unobservable")


def test_an_ill_conditioned_definite_Q_is_accepted_as_before():
    """A definite Q needs no PBH test: Q = diag(1, 1e-11) reaches every mode."""
    p = PlantSpec(A=[[0.5, 0.0], [0.0, 0.6]], C=np.eye(2), Q=np.diag([1.0, 1e-11]), R=1.0)
    assert p.Q[1, 1] == 1e-11
