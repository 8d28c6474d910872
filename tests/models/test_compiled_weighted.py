"""Weighted errors (``plant.W``, docs/theory.md §11.3) on the compiled step loop.

Both loops compute ``|F e|^2`` with ``F' F = W`` element-wise, in the same order
and dtype, so a weighted run gives the numpy loop's bits on the kernels: i.i.d.
and Gilbert-Elliott channels, both forms, the known alarm and the Shiryaev
detector, kept paths over two blocks and a padded last block; a diagonal and a
full rank-deficient weight.  The compiled weighted ``J_mc`` and ``J_e_mc`` hold
the closed-form ``tr(W E[P])`` (Lemma 2) and ``tr(W E[P^e])`` (Lemma 3) in their
intervals, and an identity factor gives the bits of the unweighted run.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg
from test_compiled_loop import CH, CHAINS, SHIRYAEV, _assert_same_bits, _both

import eavesguard as eg
from eavesguard.models.expectations.steady import steady_state
from eavesguard.models.montecarlo import engine
from eavesguard.models.montecarlo.engine import simulate
from eavesguard.models.system.plant import PlantSpec

A2 = np.array([[0.5, 0.1], [0.4, 0.6]])  # the paper's plant
W_DIAG = np.diag([2.0, 0.5])
W_FULL = np.outer([1.0, 2.0], [1.0, 2.0])  # rank one, not diagonal: the error of x1 + 2 x2


def _weighted_ss(W):
    return steady_state(PlantSpec(A=A2, C=np.eye(2), Q=0.01, R=0.01, W=W, name="w"), "paper")


def _run_kw(channel, form, detector):
    kw = dict(mu=0.8, paths=1100, steps=100, seed=7, attack_time=40, burn_in=20,
              form=form, keep_paths=1030)  # a padded block; kept paths over two blocks
    if channel == "gilbert-elliott":
        kw.update(gamma=0.3, gamma_bar=0.6, gamma_e=0.3, markov=CHAINS)
    else:
        kw.update(CH)
    if detector == "shiryaev":
        kw.update(SHIRYAEV)
    return kw


@pytest.mark.parametrize("channel", ["iid", "gilbert-elliott"])
@pytest.mark.parametrize("form", ["innovation", "direct"])
@pytest.mark.parametrize("detector", ["known", "shiryaev"])
def test_weighted_runs_give_the_same_bits_on_both_loops(channel, form, detector):
    kw = _run_kw(channel, form, detector)
    a, b = _both(_weighted_ss(W_FULL), **kw)
    assert (a.execution.loop, b.execution.loop) == ("numpy", "compiled")
    _assert_same_bits(a, b)
    assert a.J_e_mc > a.J_mc  # the run did something: the encoding hurts the eavesdropper
    unweighted = simulate(steady_state(PlantSpec(A=A2, C=np.eye(2), Q=0.01, R=0.01,
                                                 name="u"), "paper"),
                          processes=1, loop="compiled", **kw)
    # the weight is applied: |x1 + 2 x2|^2 is not |x|^2 on the same paths
    assert not np.allclose(a.samples.sq_err_legit, unweighted.samples.sq_err_legit)
    if detector == "shiryaev":
        assert (a.detection_times >= 0).any()


@pytest.mark.parametrize("form", ["innovation", "direct"])
def test_a_diagonal_weight_gives_the_same_bits_and_scales_each_state(form):
    kw = _run_kw("iid", form, "known")
    a, b = _both(_weighted_ss(W_DIAG), **kw)
    _assert_same_bits(a, b)
    lo, hi = (simulate(_weighted_ss(np.diag(d)), processes=1, loop="compiled", **kw)
              for d in ([1.0, 0.0], [0.0, 1.0]))
    # |F e|^2 = 2 e1^2 + 0.5 e2^2 (plus tr(W P_bar) in the innovation form, linear in W
    # too): the two one-state weights on the same paths; float32 state in the innovation
    # form, so agreement to its rounding, not to the bit
    np.testing.assert_allclose(a.samples.sq_err_legit,
                               2.0 * lo.samples.sq_err_legit + 0.5 * hi.samples.sq_err_legit,
                               rtol=1e-5 if form == "innovation" else 1e-12, atol=0)


def _closed_form(W, gamma_bar, gamma_e, mu):
    """``tr(W E[P])`` (Lemma 2) and ``tr(W E[P^e])`` (Lemma 3) by scipy and Kronecker solves."""
    Q = R = 0.01 * np.eye(2)
    M = scipy.linalg.solve_discrete_are(A2.T, np.eye(2), Q, R)
    P_bar = M - M @ np.linalg.solve(M + R, M)

    def lyap(a, U):
        return np.linalg.solve(np.eye(4) - a * np.kron(A2, A2), U.reshape(-1)).reshape(2, 2)

    P_op = lyap(1.0, Q)
    a = gamma_bar + (1 - gamma_bar) * mu
    X = lyap(a, a * Q + (1 - a) * P_bar)
    Y = lyap(gamma_e, gamma_e * Q + (1 - gamma_e) * ((1 - mu) * P_bar + mu * (P_op + P_bar)))
    return float(np.trace(W @ X)), float(np.trace(W @ Y))


@pytest.mark.parametrize("form", ["innovation", "direct"])
def test_the_compiled_weighted_monte_carlo_holds_the_closed_form(form):
    """2,048 paths x 300 steps (seed 4), attack from the stationary start: the weighted
    ``J`` and ``J_e`` inside the 95 % intervals of the compiled run (a fixed seed: over
    seeds 10-21 at 4,096 paths the mean z of either form was within 0.3 of 0)."""
    ss = _weighted_ss(W_FULL)
    r = simulate(ss, **CH, mu=0.8, paths=2048, steps=300, seed=4, attack_time=0, burn_in=100,
                 form=form, loop="compiled", processes=1)
    J, J_e = _closed_form(W_FULL, CH["gamma_bar"], CH["gamma_e"], 0.8)
    assert r.J_mc_ci[0] < J < r.J_mc_ci[1]
    assert r.J_e_mc_ci[0] < J_e < r.J_e_mc_ci[1]
    unweighted, _ = _closed_form(np.eye(2), CH["gamma_bar"], CH["gamma_e"], 0.8)
    assert not r.J_mc_ci[0] < unweighted < r.J_mc_ci[1]  # the interval tells W from I


@pytest.mark.parametrize("form", ["innovation", "direct"])
@pytest.mark.parametrize("loop", ["numpy", "compiled"])
def test_an_identity_factor_gives_the_bits_of_no_weight(paper_ss, monkeypatch, form, loop):
    """``W = I`` is stored as no weight (docs/theory.md §11.3); an identity factor in the
    loop changes no bit either: ``1 e_i + 0 e_j`` is ``e_i`` exactly for finite errors."""
    assert PlantSpec(A=A2, C=np.eye(2), Q=0.01, R=0.01, W=np.eye(2), name="i").W is None
    kw = dict(**CH, mu=0.8, paths=1100, steps=60, seed=5, attack_time=20, form=form,
              keep_paths=1030, processes=1, loop=loop)
    plain = simulate(paper_ss, **kw)
    real, seen = engine._loop_config, []

    def identity_factor(*a, **k):
        seen.append(replace(real(*a, **k), W_factor=np.eye(2)))
        return seen[-1]

    monkeypatch.setattr(engine, "_loop_config", identity_factor)
    factored = simulate(paper_ss, **kw)
    assert len(seen) == 1 and seen[0].W_factor is not None  # the weighted path ran
    _assert_same_bits(plain, factored)


@pytest.mark.parametrize("encoding", [{"noise": "paper"}, {"noise": [[0.05, 0.01], [0.01, 0.02]]}])
def test_eg_simulate_of_a_weighted_interval_spec_runs_compiled_on_request(encoding):
    """The API on a spec with channel intervals (the simulation takes their nominal
    channel), a weight by state name and either noise: the same bits on both loops."""
    spec = eg.Spec.from_dict({
        "plant": {"A": A2.tolist(), "C": [[1.0, 0.0], [0.0, 1.0]], "Q": 0.01, "R": 0.01,
                  "states": ["pos", "vel"], "W": ["pos"]},
        "channel": {"gamma": 0.2, "gamma_bar": [0.4, 0.6], "gamma_e": [0.2, 0.6]},
        "encoding": {"mu": 0.8, **encoding},
        "simulation": {"paths": 1100, "steps": 100, "burn_in": 20, "seed": 9}})
    a = eg.simulate(spec, loop="numpy").simulation
    b = eg.simulate(spec, loop="compiled").simulation
    assert (a.execution.loop, b.execution.loop) == ("numpy", "compiled")
    _assert_same_bits(a, b)
