"""The reproduction of the paper: computed values equal independent computations, the
paper's constants are the printed ones, agreements and disagreements are flagged."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.linalg import solve_discrete_are, solve_discrete_lyapunov
from scipy.optimize import brentq

from eavesguard.models.base.errors import SpecError
from eavesguard.models.detection.shiryaev import (
    channel_outcomes,
    shiryaev_posterior,
    stopping_times,
)
from eavesguard.reports.paper.reproduce import (
    PAPER_VALUES,
    ReproduceOptions,
    reproduce_values,
    share_text,
    write_reproduction,
)

A = np.array([[0.5, 0.1], [0.4, 0.6]])
Q = R = 0.01 * np.eye(2)
OPT = ReproduceOptions(paths=400, threshold_paths=1000, seed=779, transient_grid=512)


def _independent():
    """P_bar, P_OP, P_n and J, J_e by scipy, without eavesguard (docs/theory.md §2)."""
    M = solve_discrete_are(A.T, np.eye(2), Q, R)  # a-priori DARE (C = I)
    P_bar = M - M @ np.linalg.inv(M + R) @ M
    P_op = solve_discrete_lyapunov(A, Q)
    P_n = P_op + P_bar  # paper noise Sigma_n = P_bar

    def J(gb, mu):
        a = gb + (1 - gb) * mu
        return np.trace(solve_discrete_lyapunov(np.sqrt(a) * A, a * Q + (1 - a) * P_bar))

    def J_e(ge, mu):
        U = ge * Q + (1 - ge) * ((1 - mu) * P_bar + mu * P_n)
        return np.trace(solve_discrete_lyapunov(np.sqrt(ge) * A, U))

    return P_bar, P_op, P_n, J, J_e


@pytest.fixture(scope="module")
def rep():
    return reproduce_values(OPT)


# Printed values of the paper (sec:relative, sec:examples), re-typed here from the LaTeX source.
@pytest.mark.slow
@pytest.mark.parametrize("key, printed", [
    ("spectral_radius", 0.7562), ("trace_P_bar", 0.0114), ("trace_P_noise", 0.0502),
    ("trace_P_open_loop", 0.0388), ("mu_op_0.7", 0.7178), ("mu_op_0.5", 0.7125),
    ("mu_op_0.3", 0.7074), ("crossing_0.3", 0.14), ("mu_cut_off", 0.705),
    ("h_zero_alarm", 3e-3), ("detection_time", 779), ("detection_delay", 79),
    ("movav_false_alarm", 668),
])
def test_paper_constants_are_the_printed_values(rep, key, printed):
    assert rep.row(key).paper == printed
    assert rep.row(key).source.startswith("sec:")


def test_every_paper_value_has_a_row_with_a_source(rep):
    assert [r.key for r in rep.rows] == [p.key for p in PAPER_VALUES]
    assert all(r.source for r in rep.rows)


def test_steady_state_rows_equal_independent_values(rep):
    P_bar, P_op, P_n, J, J_e = _independent()
    assert_allclose(rep.row("spectral_radius").computed, max(abs(np.linalg.eigvals(A))),
                    rtol=1e-12, atol=0)
    assert_allclose(rep.row("trace_P_bar").computed, np.trace(P_bar), rtol=1e-9, atol=0)
    assert_allclose(rep.row("trace_P_open_loop").computed, np.trace(P_op), rtol=1e-9, atol=0)
    assert_allclose(rep.row("trace_P_noise").computed, np.trace(P_n), rtol=1e-9, atol=0)
    for ge in (0.7, 0.5, 0.3):
        j0, j1 = J_e(ge, 0.0), J_e(ge, 1.0)  # J_e is affine in mu
        assert_allclose(rep.row(f"mu_op_{ge}").computed, (np.trace(P_op) - j0) / (j1 - j0),
                        rtol=1e-9, atol=0)
    cross = brentq(lambda m: J_e(0.3, m) - J(0.5, m), 0.01, 0.6, xtol=1e-14)
    assert_allclose(rep.row("crossing_0.3").computed, cross, rtol=1e-8, atol=0)
    # gamma_bar = 1: J = tr P_OP for every mu, so the case is J_e = tr P_OP at gamma_e = 0
    cut = brentq(lambda m: J_e(0.0, m) - np.trace(P_op), 0.0, 1.0, xtol=1e-14)
    assert_allclose(rep.row("mu_cut_off").computed, cut, rtol=1e-8, atol=0)
    assert_allclose(rep.row("rel_at_0_0.5").computed, 0.0, rtol=0, atol=1e-12)
    assert rep.row("min_rel_0.7").computed > 0


@pytest.mark.parametrize("key, agrees", [
    ("spectral_radius", True), ("trace_P_open_loop", True),  # follow from the parameters
    ("trace_P_bar", False), ("mu_op_0.7", False), ("crossing_0.3", False),  # docs/theory.md §4
    ("min_rel_0.7", True), ("rel_at_0_0.5", True), ("mu_0.8_admissible", True),
])
def test_agreement_flags(rep, key, agrees):
    row = rep.row(key)
    assert row.agrees is agrees
    if row.agrees is False:
        assert row.note
    if row.paper != 0 and row.computed is not None:
        assert_allclose(row.relative_difference, (row.computed - row.paper) / abs(row.paper),
                        rtol=1e-12, atol=0)


def test_detection_rows_equal_the_detector_on_the_same_paths(rep):
    rng = np.random.default_rng(np.random.SeedSequence(OPT.seed, spawn_key=(1,)))
    lam = channel_outcomes(rng, gamma=0.2, gamma_bar=0.3, paths=OPT.paths, steps=2000,
                           change_time=700)
    M = shiryaev_posterior(lam, gamma=0.2, gamma_bar=0.3, kappa=5e-6)
    tau = stopping_times(M, 3e-3)
    delays = tau[tau >= 700] - 700
    assert_allclose(rep.row("detection_delay").computed, np.median(delays), rtol=0, atol=0)
    assert_allclose(rep.row("detection_time").computed, 700 + np.median(delays), rtol=0, atol=0)
    assert_allclose(rep.row("h_zero_alarm").computed, M[:, :699].min(), rtol=0, atol=0)
    assert_allclose(rep.row("mean_before").computed, lam[:, :699].mean(), rtol=1e-12, atol=0)
    # each row has its own range: the delays' deciles, and the alarm times' (700 + delays)
    d10, d90 = np.quantile(delays, [0.1, 0.9])
    assert f"10-90 % range {d10:g}-{d90:g})" in rep.row("detection_delay").note
    assert f"alarm time 10-90 % range {700 + d10:g}-{700 + d90:g})" in \
        rep.row("detection_time").note
    assert f"{d10:g}-{d90:g})" not in rep.row("detection_time").note
    within = int(np.sum(delays <= 79))
    assert f"({within} of {delays.size} paths) detect within 79 steps" in \
        rep.row("detection_delay").note
    assert "far in the lower tail, atypical of the stated parameters" in \
        rep.row("detection_delay").note


@pytest.mark.parametrize("count, total, text", [
    (1, 1997, "0.05 % (1 of 1997 paths)"), (0, 400, "0 % (0 of 400 paths)"),
    (3, 100, "3.0 % (3 of 100 paths)"), (1, 400, "0.2 % (1 of 400 paths)"),
    (50, 100, "50 % (50 of 100 paths)"), (0, 0, "no paths"),
])
def test_share_text_never_rounds_a_nonzero_share_to_zero(count, total, text):
    assert share_text(count, total) == text


def test_crossing_mu_equals_an_independent_root():
    from eavesguard.models.expectations.steady import steady_state
    from eavesguard.models.system.spec import load_spec
    from eavesguard.reports.paper.numbers import crossing_mu

    _, _, _, J, J_e = _independent()
    ss = steady_state(load_spec(None).plant, "paper")
    c = crossing_mu(ss, 0.5, 0.3)
    ref = brentq(lambda m: J_e(0.3, m) - J(0.5, m), 0.01, 0.6, xtol=1e-14)
    assert_allclose(c.mu, ref, rtol=1e-9, atol=0)
    assert c.sign_before == -1 and c.to_dict()["mu"] == c.mu
    # eavesdropper worse (gamma_e = 0.7): J_e > J everywhere, no crossing
    none = crossing_mu(ss, 0.5, 0.7)
    assert none.mu is None and none.sign_before == 0
    with pytest.raises(SpecError, match="points must be at least 3; got 2"):
        crossing_mu(ss, 0.5, 0.3, points=2)


def test_equal_traces_finds_touching_and_crossing_points():
    from eavesguard.models.expectations.steady import steady_state
    from eavesguard.models.system.spec import load_spec
    from eavesguard.reports.paper.numbers import equal_traces

    _, _, _, J, J_e = _independent()
    ss = steady_state(load_spec(None).plant, "paper")
    assert equal_traces(ss, 0.5, 0.5).mu == (0.0,)  # equal channels: J_e(0) = J(0), no sign change
    assert_allclose(J_e(0.5, 0.0), J(0.5, 0.0), rtol=1e-12, atol=0)
    assert equal_traces(ss, 0.5, 0.7).mu == ()
    (c,) = equal_traces(ss, 0.5, 0.3).mu
    assert_allclose(c, brentq(lambda m: J_e(0.3, m) - J(0.5, m), 0.01, 0.6, xtol=1e-14),
                    rtol=1e-9, atol=0)


def test_zero_alarm_edge_and_summaries_on_hand_made_paths():
    from eavesguard.design.threshold.detection_stats import (
        detection_summary,
        moving_average_statistics,
    )
    from eavesguard.reports.paper.numbers import zero_alarm_edge

    M = np.array([[1.0, 0.5, 0.2, 0.01], [0.9, 0.3, 0.1, 0.05]])
    e = zero_alarm_edge(M, 3)  # pre-attack columns k = 1, 2
    assert (e.h, e.path, e.time, e.paths) == (0.3, 1, 2, 2)
    with pytest.raises(SpecError, match=r"attack_time must be in \[2, 5\]"):
        zero_alarm_edge(M, 1)
    s = detection_summary([5, 10, 14, -1, 2, 30], 10)  # delays 0, 4, 20
    assert (s.false_alarms, s.missed, s.detections) == (2, 1, 3)
    assert_allclose([s.delay_mean, s.delay_median, s.delay_p10, s.delay_p90],
                    [8.0, 4.0, 0.8, 16.8], rtol=1e-12, atol=0)
    assert s.alarm_p10 == 10.8 and s.within(4) == (2, 3)
    assert "delays" not in s.to_dict() and len(s.to_dict(with_delays=True)["delays"]) == 3
    with pytest.raises(SpecError, match="at least one stopping time"):
        detection_summary([], 10)
    # window 2, level 1 - (0.2 + 0.4) / 2 = 0.7: path 0 averages 1, 0.5 at k = 3 (false alarm);
    # path 1 first falls to 0.5 at k = 5 (attack at k = 5: delay 0)
    lam = np.array([[1, 1, 0, 1, 1, 1], [1, 1, 1, 1, 0, 0]])
    ma = moving_average_statistics(lam, window=2, gamma=0.2, gamma_bar=0.4, attack_time=5)
    assert_allclose(ma.level, 0.7, rtol=1e-12, atol=0)
    assert (ma.summary.false_alarms, ma.summary.detections, ma.warm_up) == (1, 1, 1)
    assert ma.first_false_alarm_median == 3.0 and ma.summary.delay_median == 0.0
    assert_allclose([ma.mean_before, ma.mean_after], [7 / 8, 2 / 4], rtol=1e-12, atol=0)


def test_monte_carlo_rows(rep):
    row = rep.row("legit_below_open_loop")
    if row.computed is None:
        pytest.skip("Monte Carlo engine not installed")
    assert row.agrees is True
    _, P_op, P_n, _, _ = _independent()
    # tr P^e after an accepted noise packet is tr(Pi_k + Sigma_n) = tr P_n (stationary state)
    assert_allclose(rep.row("eaves_after_noise").computed, np.trace(P_n), rtol=1e-9, atol=0)


@pytest.mark.slow
def test_write_reproduction(tmp_path, rep):
    from test_report import _flatten, check_html, numbers_shown, strict_json

    files = write_reproduction(tmp_path / "rep", rep)
    out = tmp_path / "rep"
    assert {"report.md", "report.html", "data.json", "figures/relperformance.png",
            "figures/movav.png", "figures/qcd.png"} <= set(files)
    images = check_html(out / "report.html")
    md = (out / "report.md").read_text()
    assert "far in the lower tail of this distribution and atypical" in md
    assert "one draw from this distribution" not in md
    assert "figures/relperformance.png" in images
    data = strict_json(out / "data.json")
    assert len(data["reproduction"]["rows"]) == len(PAPER_VALUES)
    # fig:esterrordirect over alarm times (docs/theory.md §9): both designs, figure and table
    assert {"figures/esterrordirect.png", "figures/esterrordirect_joint.png"} <= set(files)
    cases = data["transient"]["cases"]
    assert [c["label"] for c in cases] == ["paper's example", "joint design"]
    assert (cases[0]["mu"], cases[0]["h"]) == (0.8, 3e-3)
    joint = data["transient"]["joint_design"]
    assert (cases[1]["mu"], cases[1]["h"]) == (joint["mu"], joint["h"])
    assert cases[1]["objective"] >= cases[0]["objective"] and joint["gain"] >= 0
    assert joint["pfa_upper"] <= joint["pfa_target"]
    assert "| transient metric |" in md and "exposed_steps" in md
    known: set[str] = set()
    _flatten(data, known)
    assert [n for n in numbers_shown((out / "report.md").read_text()) if n not in known] == []
