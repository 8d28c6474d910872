"""Robust designs against the TRUE worst case, checked by a dense brute force.

The brute force here is independent of ``design``: dense grids over both channel
intervals (41 values of ``gamma_bar``, 4001 of ``gamma_e``) with the analytic traces
of ``models.expectations`` (themselves held against scipy in test_expectations),
bisection in ``mu`` for the two ends of the feasible interval, and a dense grid in
``mu`` refined by golden section for the objective.  The worst case over the
``gamma_e`` grid is within ``~1e-8`` relative of the continuous minimum (grid step
2e-4, quadratic error), well inside the 1e-6 the design promises.
"""

from __future__ import annotations

import numpy as np
import pytest

from eavesguard.design import certify_mu, design_mu
from eavesguard.design.lmi.problems import RobustConfidentialityLMI
from eavesguard.models.base.errors import InfeasibleDesignError
from eavesguard.models.expectations.steady import eaves_error_trace, legit_error_trace, steady_state
from eavesguard.models.system.channels import ChannelSpec
from eavesguard.models.system.spec import DesignSpec

from conftest import random_stable_plant

MU_MAX = 1.0 - 1e-9


class BruteForce:
    """Dense worst case over the box and the best ``mu`` (module docstring)."""

    def __init__(self, ss, gb, ge, design, *, ge_points=4001, gb_points=41):
        self.ss, self.design, self.tr = ss, design, ss.trace_P_open_loop
        self.G = np.linspace(ge[0], ge[1], ge_points)
        self.c0 = eaves_error_trace(ss, self.G, np.zeros_like(self.G))
        self.s = eaves_error_trace(ss, self.G, np.ones_like(self.G)) - self.c0
        self.GB = np.linspace(gb[0], gb[1], gb_points)

    def J(self, mu):
        return float(np.max(legit_error_trace(self.ss, self.GB, np.full_like(self.GB, mu))))

    def J_e(self, mu):
        return float(np.min(self.c0 + mu * self.s))

    def objective(self, mu):
        J, Je = self.J(mu), self.J_e(mu)
        return Je - J if self.design.objective == "difference" else (Je - J) / J

    def _bisect(self, ok, lo, hi):  # ok(lo) False, ok(hi) True, monotone
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if ok(mid) else (mid, hi)
        return hi

    def optimum(self):
        """``(mu, objective)`` of the best feasible ``mu``, or None when infeasible."""
        target_e = (1 + self.design.eaves_margin) * self.tr
        target_j = self.design.legit_budget * self.tr
        if self.J_e(MU_MAX) < target_e or self.J(0.0) > target_j:
            return None
        lo = 0.0 if self.J_e(0.0) >= target_e else self._bisect(
            lambda m: self.J_e(m) >= target_e, 0.0, MU_MAX)
        hi = MU_MAX if self.J(MU_MAX) <= target_j else 1.0 - self._bisect(
            lambda m: self.J(1.0 - m) <= target_j, 1.0 - MU_MAX, 1.0)
        if lo > hi:
            return None
        grid = np.linspace(lo, hi, 401)
        vals = [self.objective(m) for m in grid]
        k = int(np.argmax(vals))
        a, b = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
        r = (np.sqrt(5) - 1) / 2
        for _ in range(60):  # golden section on the (unimodal) worst-case objective
            c, d = b - r * (b - a), a + r * (b - a)
            a, b = (a, d) if self.objective(c) >= self.objective(d) else (c, b)
        best = max([(self.objective(m), m) for m in (lo, hi, 0.5 * (a + b), grid[k])])
        return best[1], best[0]


def check_against_brute_force(plant, gb, ge, design, noise="paper"):
    """Design, brute force and every claim of the issue; returns the design (or None)."""
    ss = steady_state(plant, noise)
    bf = BruteForce(ss, gb, ge, design)
    ref = bf.optimum()
    ch = ChannelSpec(0.1, list(gb), list(ge))
    if ref is None:  # feasibility agrees: infeasible only when the truth is
        with pytest.raises(InfeasibleDesignError):
            design_mu(plant, ch, design, noise=noise)
        return None
    d = design_mu(plant, ch, design, noise=noise)
    tr = ss.trace_P_open_loop
    obj = bf.objective(d.mu)  # the design's true worst-case objective, by the brute force
    assert obj == pytest.approx(ref[1], rel=1e-6, abs=1e-9)
    assert d.objective == pytest.approx(obj, rel=1e-7, abs=1e-10)
    assert bf.J(d.mu) <= design.legit_budget * tr * (1 + 1e-9)  # constraints on the whole box
    assert bf.J_e(d.mu) >= (1 + design.eaves_margin) * tr * (1 - 1e-9)
    cert = d.certificate
    pieces = cert.pieces
    assert cert.valid and pieces.gap <= pieces.rtol == 1e-6
    assert cert.J_e_lower <= bf.J_e(d.mu) * (1 + 1e-9)  # a valid lower bound ...
    assert cert.J_e_lower >= bf.J_e(d.mu) * (1 - 1e-6 - 1e-8)  # ... within the tolerance
    assert cert.J_upper >= bf.J(d.mu) * (1 - 1e-9)
    assert pieces.pieces[0].lo == ge[0] and pieces.pieces[-1].hi == ge[1]
    assert all(a.hi == b.lo for a, b in zip(pieces.pieces[:-1], pieces.pieces[1:], strict=True))
    return d


@pytest.mark.slow
@pytest.mark.parametrize("objective, budget", [("difference", 0.9), ("relative", 0.95)])
def test_interior_minimum_of_J_e_designed_to_the_brute_force_optimum(objective, budget):
    plant = issue_like_plant()
    gb, ge = (0.4062, 0.5844), (0.3681, 0.8556)
    bf = BruteForce(steady_state(plant), gb, ge, DesignSpec())
    d = check_against_brute_force(plant, gb, ge, DesignSpec(legit_budget=budget,
                                                            objective=objective))
    # at the designed mu the worst gamma_e is interior: J_e(gamma_e) is curved there
    Je = bf.c0 + d.mu * bf.s
    k = int(np.argmin(Je))
    assert 0.1 * bf.G.size < k < 0.9 * bf.G.size and Je[k] < min(Je[0], Je[-1]) * (1 - 5e-5)
    assert d.worst_case.gamma_e == pytest.approx(bf.G[k], abs=1e-3)
    # one Y shared by both ends is far below; the subdivision brings it within 1e-6
    ss = steady_state(plant)
    from eavesguard.design.lmi.problems import EavesLowerLMI
    shared = EavesLowerLMI(ss, vertices=2).solve(ge, d.mu).J_e_lower
    assert shared < Je[k] * (1 - 1e-3)
    assert len(d.certificate.pieces.pieces) > 2


@pytest.mark.parametrize("seed", range(8))  # 5 feasible (every binding), 3 not
def test_random_interval_plants_match_the_brute_force(seed):
    rng = np.random.default_rng(100 + seed)
    plant = random_stable_plant(rng, int(rng.integers(1, 5)))
    gb = tuple(np.sort(rng.uniform(0.2, 0.7, 2)))
    ge = tuple(np.sort(rng.uniform(0.05, 0.9, 2)))
    design = DesignSpec(legit_budget=float(rng.uniform(0.93, 1.0)),
                        eaves_margin=float(rng.choice([0.0, 0.01])),
                        objective=str(rng.choice(["difference", "relative"])))
    check_against_brute_force(plant, gb, ge, design)


def issue_like_plant():
    """A 4-state random plant (paper noise) on the issue's box where one shared Y refuses 0.9.

    Its worst gamma_e for the threshold is interior (about 0.56), like the issue's.
    """
    rng = np.random.default_rng(14)
    return random_stable_plant(rng, 4)


@pytest.mark.slow
def test_issue_example_is_designed_not_refused():
    # the issue's phenomenon on a plant of our own: gamma_bar in [0.4062, 0.5844],
    # gamma_e in [0.3681, 0.8556], budget 0.9
    plant = issue_like_plant()
    ss = steady_state(plant)
    gb, ge = (0.4062, 0.5844), (0.3681, 0.8556)
    tr = ss.trace_P_open_loop
    # what one Y shared by both interval ends certifies (the old design's threshold) ...
    mu_old, _ = RobustConfidentialityLMI(ss, vertices=2).solve(ge, tr)
    J_old = legit_error_trace(ss, gb[1], mu_old) / tr
    assert J_old > 0.9  # ... would have needed a budget above 0.9: "infeasible"
    d = check_against_brute_force(plant, gb, ge, DesignSpec(legit_budget=0.9))
    assert d is not None and d.mu_open_loop < mu_old - 0.01
    w = d.worst_case
    assert 0.45 < w.gamma_e_threshold < 0.65  # interior: no end of the interval decides it
    assert w.J / tr <= 0.9 * (1 + 1e-9) and w.J_e >= tr * (1 - 1e-9)
    # and the LMI certificate proves the confidentiality threshold just above the truth
    assert 0 <= w.mu_open_loop_gap < 1e-5
    (p,) = certify_mu(plant, ChannelSpec(0.1, list(gb), list(ge)), w.mu_open_loop_certified)
    assert p.certificate.J_e_lower >= tr * (1 - 1e-12)


def test_infeasible_message_gives_the_true_threshold_and_the_certified_one():
    plant = issue_like_plant()
    ss = steady_state(plant)
    gb, ge = (0.4062, 0.5844), (0.3681, 0.8556)
    bf = BruteForce(ss, gb, ge, DesignSpec())
    tr = ss.trace_P_open_loop
    mu_true = bf._bisect(lambda m: bf.J_e(m) >= tr, 0.0, MU_MAX)
    budget = 0.98 * bf.J(mu_true) / tr  # just below what the true threshold needs
    with pytest.raises(InfeasibleDesignError, match=(
            r"J\(mu_lo\)/tr P_OP = .* where mu_lo = (0\.\d+) is the smallest mu meeting the "
            r"confidentiality constraint .* at the true worst gamma_e = .* of "
            r"\[0.3681, 0.8556\] \(the LMI certificate reaches it from mu = 0\.\d+\)")) as exc:
        design_mu(plant, ChannelSpec(0.1, list(gb), list(ge)), DesignSpec(legit_budget=budget))
    import re
    mu_lo = float(re.search(r"where mu_lo = (\S+) is", str(exc.value)).group(1))
    assert mu_lo == pytest.approx(mu_true, abs=1e-6)


def test_J_is_increasing_in_gamma_bar_so_its_worst_case_is_the_top():
    # docs/theory.md §2 fact 4: a = gamma_bar + (1 - gamma_bar) mu grows with gamma_bar
    rng = np.random.default_rng(7)
    for _ in range(5):
        ss = steady_state(random_stable_plant(rng, int(rng.integers(1, 5))))
        gbs = np.linspace(0.0, 0.95, 96)
        for mu in (0.0, 0.4, 0.9):
            J = legit_error_trace(ss, gbs, np.full_like(gbs, mu))
            assert np.all(np.diff(J) >= -1e-13 * J[1:])


def test_certificate_errors_are_errors_not_results():
    from eavesguard.design.lmi.pieces import check_positive, subdivided_eaves_bound
    from eavesguard.design.mu.worst_case import EavesWorstCase
    from eavesguard.models.base.errors import SolverFailure

    ss = steady_state(issue_like_plant())
    ge = (0.3681, 0.8556)
    wc = EavesWorstCase(ss, *ge)
    # the subdivision limit: a gap still above the tolerance is refused, with the numbers
    with pytest.raises(SolverFailure, match=r"the certificate of J_e over gamma_e in \[0.3681, "
                       r"0.8556\] at mu = 0.884 is \S+, below the true worst case \S+ by \S+ "
                       r"relative after \d+ pieces \(tolerance 1e-06, at most 3 pieces\): it "
                       r"could not be made tight"):
        subdivided_eaves_bound(ss, *ge, 0.884, wc, max_pieces=3)
    with pytest.raises(SolverFailure, match=r"came out -2739 \(not positive; true worst case 1\)"):
        check_positive(-2739.0, 1.0, *ge, 1.0)  # the issue's negative bound (times tr P_OP)
    check_positive(1e-300, 1.0, *ge, 1.0)  # positive passes


def test_an_interior_minimum_in_a_near_tie_with_an_end_is_not_missed():
    # issue 24: the grid's argmin was an end, the refinement stayed there, and the true
    # interior minimum lay lower (objective overstated by 3.2e-7 relative).  At the mu of
    # a tie between the interior minimum and the upper end, on a coarse grid, the end wins
    # the grid; the worst case must still be the interior minimum (dense brute force)
    from eavesguard.design.mu.worst_case import EavesWorstCase

    ss = steady_state(issue_like_plant())
    ge = (0.3681, 0.8556)
    G = np.linspace(*ge, 200001)
    c0 = eaves_error_trace(ss, G, np.zeros_like(G))
    s = eaves_error_trace(ss, G, np.ones_like(G)) - c0
    lo, hi = 0.0, 1.0  # bisection on mu for the tie: interior minimum = J_e(hi end)
    for _ in range(60):
        mu = 0.5 * (lo + hi)
        Je = c0 + mu * s
        interior = np.min(Je[1:-1])
        lo, hi = (mu, hi) if interior < Je[-1] else (lo, mu)
    k = int(np.argmin(c0 + lo * s))
    mu = lo - 1e-10 * (c0[k] + lo * s[k]) / abs(s[-1] - s[k])  # interior below by ~1e-10
    Je = c0 + mu * s
    k = int(np.argmin(Je))
    gap = (Je[-1] - Je[k]) / Je[k]
    assert 0 < k < G.size - 1 and 2e-11 < gap < 1e-9  # a near-tie, the interior wins
    wc = EavesWorstCase(ss, *ge, points=9)  # coarse: the end wins the grid
    grid = wc.grid
    on_grid = np.asarray(eaves_error_trace(ss, grid, np.full_like(grid, mu)))
    assert int(np.argmin(on_grid)) == grid.size - 1
    w, _, g = wc.minimum(mu)
    assert float(w) <= Je[k] * (1 + 1e-13)
    assert abs(float(g) - G[k]) < 1e-3
