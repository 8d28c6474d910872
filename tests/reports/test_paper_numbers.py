"""The numbers printed in the paper's sec:relative, beside the computed ones.

Each row names the printed value, the quantity, and whether the paper's value
is reproduced by its own stated parameters (A = [[0.5, 0.1], [0.4, 0.6]],
C = I, Q = R = 1e-2 I, gamma_bar = 0.5, Sigma_n = P_bar).  The computed
values are asserted against an independent computation (Kronecker Lyapunov
solves, Riccati iteration, root finding in this file), never against the
printed number; "reproduced" means the computed value rounds to the printed
one (within half a unit of its last printed digit), and that claim is
asserted too, so the comments below cannot go stale.
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.optimize import brentq

from eavesguard.models.base.validation import spectral_radius
from eavesguard.models.expectations.steady import eaves_error_trace, legit_error_trace, mu_open_loop

from reference import kron_lyapunov, ref_J, ref_Je, riccati_iteration

A = np.array([[0.5, 0.1], [0.4, 0.6]])
C = np.eye(2)
Q = R = 1e-2 * np.eye(2)
_, P_BAR = riccati_iteration(A, C, Q, R)
P_OP = kron_lyapunov(A, Q)
P_N = P_OP + P_BAR


def ref_mu_open_loop(gamma_bar_unused, gamma_e):
    """Root of J_e(mu) = tr P_OP, by brentq on the Kronecker reference."""
    f = lambda m: ref_Je(A, Q, P_BAR, P_N, gamma_e, m) - np.trace(P_OP)  # noqa: E731
    return brentq(f, 0.0, 1.0, xtol=1e-14)


# (printed, printed decimals, reproduced?, what, computed by the models, independent reference)
ROWS = [
    # rho(A) = 0.7562: reproduced (0.756155...).
    (0.7562, 4, True, "rho(A)",
     lambda ss: spectral_radius(ss.plant.A), lambda: np.max(np.abs(np.linalg.eigvals(A)))),
    # tr P_bar = 0.0114: NOT reproduced; the stated parameters give 0.010946.
    (0.0114, 4, False, "tr P_bar", lambda ss: ss.trace_P_bar, lambda: np.trace(P_BAR)),
    # tr P_n = 0.0502: NOT reproduced; 0.049697 (= tr P_OP + tr P_bar, consistent with the
    # computed P_bar, so the printed P_bar error propagates).
    (0.0502, 4, False, "tr P_n", lambda ss: ss.trace_P_noise, lambda: np.trace(P_N)),
    # tr P_OP = 0.0388: reproduced (0.038751).
    (0.0388, 4, True, "tr P_OP", lambda ss: ss.trace_P_open_loop, lambda: np.trace(P_OP)),
    # mu_OP = 0.7178 for gamma_e = 0.7: NOT reproduced; computed 0.73417.
    (0.7178, 4, False, "mu_OP, gamma_e = 0.7",
     lambda ss: mu_open_loop(ss, 0.7), lambda: ref_mu_open_loop(0.5, 0.7)),
    # mu_OP = 0.7125 for gamma_e = gamma_bar = 0.5: NOT reproduced; computed 0.72922.
    (0.7125, 4, False, "mu_OP, gamma_e = 0.5",
     lambda ss: mu_open_loop(ss, 0.5), lambda: ref_mu_open_loop(0.5, 0.5)),
    # mu_OP = 0.7074 for gamma_e = 0.3: NOT reproduced; computed 0.72441.
    (0.7074, 4, False, "mu_OP, gamma_e = 0.3",
     lambda ss: mu_open_loop(ss, 0.3), lambda: ref_mu_open_loop(0.5, 0.3)),
    # "mu > 0.705" for gamma_bar = 1, gamma_e = 0: NOT reproduced; computed 0.71754
    # (closed form 1 - tr P_bar / tr P_OP, since E[P^e] = P_bar + mu P_OP).
    (0.705, 3, False, "mu_OP, gamma_bar = 1, gamma_e = 0",
     lambda ss: mu_open_loop(ss, 0.0), lambda: 1.0 - np.trace(P_BAR) / np.trace(P_OP)),
    # Crossing of J_e - J near mu = 0.14 for gamma_bar = 0.5, gamma_e = 0.3: NOT reproduced to
    # the printed two decimals; computed 0.2175 (with matched noise it would be 0.1225).
    (0.14, 2, False, "J_e = J crossing, gamma_bar = 0.5, gamma_e = 0.3",
     lambda ss: brentq(lambda m: eaves_error_trace(ss, 0.3, m) - legit_error_trace(ss, 0.5, m),
                       0.0, 0.7, xtol=1e-14),
     lambda: brentq(lambda m: ref_Je(A, Q, P_BAR, P_N, 0.3, m) - ref_J(A, Q, P_BAR, 0.5, m),
                    0.0, 0.7, xtol=1e-14)),
]


@pytest.mark.parametrize("printed, decimals, reproduced, what, computed, reference", ROWS,
                         ids=[r[3] for r in ROWS])
def test_printed_number(paper_ss, printed, decimals, reproduced, what, computed, reference):
    value = float(computed(paper_ss))
    assert_allclose(value, float(reference()), rtol=1e-9, atol=1e-13, err_msg=what)
    rounds_to_printed = abs(value - printed) <= 0.5 * 10.0**-decimals + 1e-15
    assert rounds_to_printed == reproduced, (
        f"{what}: computed {value:.6g}, printed {printed}; the comment says "
        f"{'reproduced' if reproduced else 'not reproduced'}")


def test_eavesdropper_worse_than_user_for_all_mu_when_its_channel_is_worse(paper_ss):
    """sec:relative: with gamma_e = 0.7 > gamma_bar = 0.5, J_e > J for mu >= 0 (reproduced)."""
    mu = np.linspace(0, 0.999, 200)
    assert np.all(eaves_error_trace(paper_ss, 0.7, mu) > legit_error_trace(paper_ss, 0.5, mu))


def test_equal_channels_give_equal_costs_only_at_mu_zero(paper_ss):
    """sec:relative: gamma_e = gamma_bar: J_e = J at mu = 0 and J_e > J for mu > 0 (reproduced)."""
    assert_allclose(eaves_error_trace(paper_ss, 0.5, 0.0), legit_error_trace(paper_ss, 0.5, 0.0),
                    rtol=1e-12)
    mu = np.linspace(0.01, 0.999, 200)
    assert np.all(eaves_error_trace(paper_ss, 0.5, mu) > legit_error_trace(paper_ss, 0.5, mu))
