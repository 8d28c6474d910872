"""The admissible interval of mu (Theorem 1 with a user budget) against a dense grid."""

import numpy as np
import pytest

from eavesguard.models.base.errors import SpecError
from eavesguard.models.expectations.analysis import admissible_interval, analyse

from reference import ref_J, ref_Je


@pytest.mark.parametrize("gamma_e, budget, margin", [(0.3, 1.0, 0.0), (0.3, 0.9, 0.0),
                                                     (0.7, 0.9, 0.05), (0.5, 0.8, 0.0)])
def test_interval_against_grid(paper_ss, gamma_e, budget, margin):
    A, Q, Pb, Pn = paper_ss.plant.A, paper_ss.plant.Q, paper_ss.P_bar, paper_ss.P_noise
    tr_op = paper_ss.trace_P_open_loop
    grid = np.linspace(0, 0.9999, 4001)
    ok = np.array([ref_J(A, Q, Pb, 0.5, m) <= budget * tr_op
                   and ref_Je(A, Q, Pb, Pn, gamma_e, m) >= (1 + margin) * tr_op for m in grid])
    iv = admissible_interval(paper_ss, 0.5, gamma_e, legit_budget=budget, eaves_margin=margin)
    if not ok.any():
        assert iv.empty
        return
    step = grid[1] - grid[0]
    assert not iv.empty
    assert abs(grid[ok][0] - iv.lo) <= step
    assert abs(grid[ok][-1] - min(iv.hi, grid[-1])) <= step


def test_tight_budget_gives_an_empty_interval(paper_ss):
    iv = admissible_interval(paper_ss, 0.5, 0.3, legit_budget=0.5)
    assert iv.empty and str(iv) == "empty"


def test_analyse_needs_mu(paper_spec):
    with pytest.raises(SpecError, match="no mu to analyse"):
        analyse(paper_spec.plant, paper_spec.channel, mu=None)


def test_every_feasible_interval_is_admissible_interval(paper_plant, paper_ss):
    """The design of mu, the grid design of the studies and the report use one function."""
    from eavesguard.design.mu.design import design_mu
    from eavesguard.design.mu.grid import design_mu_grid
    from eavesguard.models.system.channels import ChannelSpec
    from eavesguard.models.system.spec import DesignSpec

    design = DesignSpec(legit_budget=0.95, eaves_margin=0.02)
    iv = admissible_interval(paper_ss, 0.5, 0.3, legit_budget=0.95, eaves_margin=0.02)
    d = design_mu(paper_plant, ChannelSpec(0.2, 0.5, 0.3), design)
    assert d.feasible == (iv.lo, iv.hi)
    gb, ge = np.array([0.4, 0.5, 0.97]), np.array([0.1, 0.3, 0.6])  # 0.97: J(0) over budget
    g = design_mu_grid(paper_plant, gamma_bar=gb, gamma_e=ge, design=design)
    ivs = admissible_interval(paper_ss, gb[:, None], ge[None, :], legit_budget=0.95,
                              eaves_margin=0.02)
    assert ivs.lo.shape == (3, 3) and ivs.empty.any() and not ivs.empty.all()
    assert np.array_equal(np.isnan(g.mu), ivs.empty)
    assert np.array_equal(g.feasible_lo[~ivs.empty], ivs.lo[~ivs.empty])
    assert np.array_equal(g.feasible_hi[~ivs.empty], ivs.hi[~ivs.empty])
    for i, j in zip(*np.nonzero(~ivs.empty), strict=True):  # the batch is the scalar call
        one = admissible_interval(paper_ss, gb[i], ge[j], legit_budget=0.95, eaves_margin=0.02)
        assert (one.lo, one.hi) == (ivs.lo[i, j], ivs.hi[i, j])
