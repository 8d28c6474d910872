"""A certificate is a bound or it is not valid (issue 24; design/mu/certify.py, design/lmi).

The LMI upper bound on ``J`` (Lemma 2) and lower bound on ``J_e`` (Lemma 3)
are checked with numpy on the exact balanced data in double-double
(design/lmi/rigorous.py: data errors, rounding and eigvalsh's backward error
added to the deficit), and ``valid`` tolerates no deficit against the
reference (it allowed ``CERT_RTOL = 1e-7`` short of it).  Reference: the
LMIs' own data (the double matrices) solved to 60 digits (tests/hp_reference.py).
"""

import numpy as np
import pytest
from hp_reference import lyapunov_trace

from eavesguard.design.lmi.problems import EavesLowerLMI, LegitUpperLMI
from eavesguard.models.expectations.steady import steady_state
from eavesguard.models.system.plant import PlantSpec


def _ill_conditioned_plant(seed):
    rng = np.random.default_rng(seed)
    n, lam = 4, rng.uniform(0.8, 0.95)
    c, sep = 10 ** rng.uniform(-0.5, 0.5), 10 ** rng.uniform(-3, -2)
    T = np.diag(lam - sep * np.arange(n)) + np.triu(c * rng.standard_normal((n, n)), 1)
    Z, _ = np.linalg.qr(rng.standard_normal((n, n)))
    return PlantSpec(A=Z @ T @ Z.T, C=np.eye(n), Q=0.01 * np.eye(n), R=0.01 * np.eye(n),
                     name=f"ill{seed}")


PLANTS = [("paper", None), ("ill 1", 1), ("ill 2", 2), ("ill 3", 3)]


@pytest.mark.parametrize("label, seed", PLANTS, ids=[p[0] for p in PLANTS])
@pytest.mark.parametrize("gamma_bar, mu", [(0.5, 0.8), (0.3, 0.2)])
def test_the_upper_bound_on_j_is_above_the_60_digit_truth(paper_plant, label, seed,
                                                         gamma_bar, mu):
    plant = paper_plant if seed is None else _ill_conditioned_plant(seed)
    ss = steady_state(plant, "paper")
    a = gamma_bar + (1 - gamma_bar) * mu  # probability of no estimate this step
    bound = LegitUpperLMI(ss).solve((a,))
    truth = lyapunov_trace(np.sqrt(a) * ss.plant.A, a * ss.plant.Q + (1 - a) * ss.P_bar)
    assert bound.J_upper >= truth, (bound.J_upper, truth)
    assert bound.J_upper - truth <= 1e-5 * truth  # and still tight


@pytest.mark.parametrize("label, seed", PLANTS, ids=[p[0] for p in PLANTS])
@pytest.mark.parametrize("gamma_e, mu", [(0.3, 0.8), (0.6, 0.5)])
def test_the_lower_bound_on_j_e_is_below_the_60_digit_truth(paper_plant, label, seed,
                                                           gamma_e, mu):
    plant = paper_plant if seed is None else _ill_conditioned_plant(seed)
    ss = steady_state(plant, "paper")
    bound = EavesLowerLMI(ss).solve((gamma_e,), mu)
    accepted = (1 - mu) * ss.P_bar + mu * ss.P_noise  # Lemma 3: estimate or noise packet
    truth = lyapunov_trace(np.sqrt(gamma_e) * ss.plant.A,
                           gamma_e * ss.plant.Q + (1 - gamma_e) * accepted)
    assert bound.J_e_lower <= truth, (bound.J_e_lower, truth)
    assert truth - bound.J_e_lower <= 1e-5 * truth


def test_a_slack_a_few_ulps_above_zero_still_costs_its_rounding(paper_plant):
    """The exact fixed point (slack eigenvalue ~ 0 up to rounding) gets a positive deficit."""
    from eavesguard.design.lmi.problems import check_legit

    ss = steady_state(paper_plant, "paper")
    a = 0.6
    from scipy.linalg import solve_discrete_lyapunov

    X = solve_discrete_lyapunov(np.sqrt(a) * ss.plant.A, a * ss.plant.Q + (1 - a) * ss.P_bar)
    b = check_legit(X, ss, (a,), solve=None)
    assert b.J_upper > b.trace_X  # the rounding allowance is added
    assert b.J_upper - b.trace_X < 1e-12 * b.trace_X  # and it is only rounding
