"""The paper's printed mu_OP explained by one scale of P_bar (docs/theory.md §4.1, issue 24).

Reference: an independent computation with scipy's ``solve_discrete_lyapunov`` of Lemma 3's
``J_e`` with ``P_bar -> s P_bar`` (also in ``Sigma_n = P_bar``), Theorem 1's root found by
``brentq`` in ``mu`` (not the affine formula), and the scale by a bounded scalar minimisation
of the squared misfit (not the closed-form least squares).
"""

import numpy as np
import pytest
from scipy.linalg import solve_discrete_lyapunov
from scipy.optimize import brentq, minimize_scalar

from eavesguard.models.expectations.steady import mu_open_loop, steady_state
from eavesguard.reports.paper.numbers import fit_pbar_scale

GAMMA_E = (0.7, 0.5, 0.3)
PRINTED = (0.7178, 0.7125, 0.7074)  # sec:relative, fig:relperformance


@pytest.fixture(scope="module")
def ss(paper_spec):
    return steady_state(paper_spec.plant, "paper")


def _mu_op_reference(ss, s, ge):
    A, Q, Pb, Pop = ss.plant.A, ss.plant.Q, ss.P_bar, ss.P_open_loop

    def Je(mu):  # Lemma 3 with Sigma_n = s P_bar, P_n = P_OP + Sigma_n
        U = ge * Q + (1 - ge) * ((1 - mu) * s * Pb + mu * (Pop + s * Pb))
        return np.trace(solve_discrete_lyapunov(np.sqrt(ge) * A, U))  # X = T X T' + U

    return brentq(lambda mu: Je(mu) - np.trace(Pop), 0.0, 1.0, xtol=1e-15)


def test_the_fitted_scale_reproduces_the_three_printed_mu_op(ss):
    fit = fit_pbar_scale(ss, GAMMA_E, PRINTED)
    assert fit.scale == pytest.approx(1.0617, abs=5e-4)  # issue 24: about 1.0616
    assert fit.trace_P_bar == pytest.approx(0.01162, abs=5e-6)
    assert [round(f, 4) for f in fit.fitted] == list(PRINTED)  # to the printed digits
    # at s = 1 the stated plant's thresholds, which do not match (the reproduction's rows)
    assert [round(c, 4) for c in fit.computed] == [0.7342, 0.7292, 0.7244]
    assert fit.computed == pytest.approx([mu_open_loop(ss, g) for g in GAMMA_E], rel=1e-12)


def test_the_fit_agrees_with_an_independent_root_and_minimisation(ss):
    fit = fit_pbar_scale(ss, GAMMA_E, PRINTED)
    def squared_misfit(s):
        return sum((_mu_op_reference(ss, s, g) - p) ** 2
                   for g, p in zip(GAMMA_E, PRINTED, strict=True))

    misfit = minimize_scalar(squared_misfit, bounds=(0.5, 2.0), method="bounded",
                             options={"xatol": 1e-10})
    np.testing.assert_allclose(fit.scale, misfit.x, rtol=1e-7, atol=0)
    for g, f in zip(GAMMA_E, fit.fitted, strict=True):
        np.testing.assert_allclose(f, _mu_op_reference(ss, fit.scale, g), rtol=1e-10, atol=1e-12)


def test_the_printed_trace_is_not_the_fitted_one(ss):
    """The printed tr P_bar = 0.0114 is near but not the fitted 0.01162: what the fit suggests
    (a larger filter covariance) is said, not that the printed trace was used."""
    fit = fit_pbar_scale(ss, GAMMA_E, PRINTED)
    assert fit.trace_P_bar_computed == pytest.approx(0.010946, abs=5e-7)
    assert abs(fit.trace_P_bar - 0.0114) > 1e-4
    assert "s = 1.0617" in str(fit) and "0.7178 (printed 0.7178)" in str(fit)
