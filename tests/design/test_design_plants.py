"""The plants under the design of mu share one protocol, design.mu.plants.DesignPlant.

The i.i.d. plant (analytic), its LMI twin (outer='lmi') and the Gilbert-Elliott plant
answer the same questions (targets, smallest mu for a level, feasible interval), and
each answer is the one of the design that uses it.  mypy checks the structure
(tests/system/test_types.py); here the objects themselves.
"""

from __future__ import annotations

import pytest

from eavesguard.design.mu.design import _Plant
from eavesguard.design.mu.gilbert_elliott import _MarkovPlant
from eavesguard.design.mu.outer import LmiPlant
from eavesguard.design.mu.plants import AnalyticPlant, DesignPlant
from eavesguard.models.expectations.steady import eaves_error_trace, steady_state
from eavesguard.models.system.channels import ChannelSpec, Interval
from eavesguard.models.system.gilbert_elliott import GilbertElliott
from eavesguard.models.system.spec import DesignSpec

DESIGN = DesignSpec(legit_budget=0.9, eaves_margin=0.1)


def test_the_iid_plant_and_its_lmi_twin_are_design_plants_with_the_same_answers(paper_plant):
    ss = steady_state(paper_plant)
    p = _Plant(ss, ChannelSpec(0.2, 0.5, 0.3), DESIGN, None)
    lp = LmiPlant(p)
    assert isinstance(p, DesignPlant) and isinstance(lp, DesignPlant)
    assert (lp.name, lp.tr, lp.target_e, lp.target_j) == (p.name, p.tr, p.target_e, p.target_j)
    assert p.target_e == pytest.approx(1.1 * ss.trace_P_open_loop, rel=1e-15)
    lo, hi = p.interval()
    # the smallest mu for the target: J_e(lo) = target, from Lemma 3 independently
    assert float(eaves_error_trace(ss, 0.3, lo)) == pytest.approx(p.target_e, rel=1e-9)
    assert lp.min_mu_for(p.target_e) == pytest.approx(lo, abs=1e-6)  # the LMI's answer
    assert 0.0 <= lo < hi < 1.0


def test_a_plant_on_a_gamma_e_interval_is_an_analytic_plant(paper_plant):
    ss = steady_state(paper_plant)
    p = _Plant(ss, ChannelSpec(0.2, 0.5, Interval(0.2, 0.4)), DESIGN, None)
    assert not isinstance(p, AnalyticPlant)  # lo, hi, mu_open_loop: set by interval()
    lo, hi = p.interval()
    assert isinstance(p, AnalyticPlant) and p.robust_e and (p.lo, p.hi) == (lo, hi)
    # the true worst case over the interval: J_e(lo) reaches the target at its worst gamma_e
    worst = min(float(eaves_error_trace(ss, g, lo)) for g in (0.2, 0.3, 0.4))
    assert worst == pytest.approx(p.target_e, rel=1e-6)


def test_the_gilbert_elliott_plant_is_a_design_plant(paper_plant):
    ss = steady_state(paper_plant)
    user = GilbertElliott(0.2, 0.8, 0.1, 0.25)  # point chains: exact values
    ch = ChannelSpec(0.2, user, 0.3)
    mp = _MarkovPlant(ss, ch, DESIGN, None)
    assert isinstance(mp, DesignPlant)
    lo, hi = mp.interval()
    assert mp.J_e(lo) == pytest.approx(mp.target_e, rel=1e-9) and lo < hi


def test_an_object_without_the_answers_is_no_design_plant():
    class Half:
        name, ss, tr, target_e, target_j, opts = "half", None, 1.0, 1.1, 0.9, None

        def interval(self) -> tuple[float, float]:
            return 0.0, 1.0

    assert not isinstance(Half(), DesignPlant)  # no min_mu_for
