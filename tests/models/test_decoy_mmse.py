"""The decoy mmse filter against brute-force Bayes over every labelled track assignment.

Independent computation: ``K + 1`` independent stationary Gauss-Markov tracks
(``x+ = A x + w``, ``Cov w = K_f S K_f'``, stationary covariance
``P_OP - P_bar``), each packet from a uniformly chosen track, some packets
lost.  The brute force enumerates all ``(K + 1)^R`` labelled assignments of
the ``R`` received packets, conditions the joint Gaussian of the packets and
of the real track (track 0) now on the packets (dense covariance, no Markov
recursion, no exchangeability argument), and mixes by the likelihoods.  The
filter, with a window longer than the horizon and more sets than exist, must
give the same estimate of the real track to rounding.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from eavesguard.models.base.errors import SpecError
from eavesguard.models.eavesdroppers.estimators import (
    EavesdropperModel,
    Observation,
    make_eavesdropper,
)
from eavesguard.models.eavesdroppers.table import choose_hypotheses, simulate_attack
from eavesguard.models.expectations.steady import steady_state

from conftest import count_calls, random_stable_plant


def _model(ss, K, window, hypotheses):
    kf = ss.filter
    P_cond = ss.P_open_loop - ss.P_bar
    P_cond = 0.5 * (P_cond + P_cond.T)
    return EavesdropperModel(A=ss.plant.A, U=kf.K @ kf.innovation_cov @ kf.K.T, P_cond=P_cond,
                             Sigma_noise=P_cond, mu=K / (K + 1), decoys=K, window=window,
                             hypotheses=hypotheses)


def _cross(A, P, t, s):
    """``Cov(x(t), x(s))`` of one stationary track: ``A^(t-s) P`` for ``t >= s``."""
    if t >= s:
        return np.linalg.matrix_power(A, t - s) @ P
    return (np.linalg.matrix_power(A, s - t) @ P).T


def _brute_force(model, times, packets, now):
    """``E[track_0(now) | packets]`` by enumerating every labelled assignment (log scale)."""
    A, P, n, tracks = model.A, model.P_cond, model.n, model.decoys + 1
    R = len(times)
    z = np.concatenate(packets)
    logs, means = [], []
    for labels in itertools.product(range(tracks), repeat=R):
        C = np.zeros((R * n, R * n))
        c0 = np.zeros((n, R * n))  # Cov(track_0(now), packets)
        for a, (ta, la) in enumerate(zip(times, labels, strict=True)):
            for b, (tb, lb) in enumerate(zip(times, labels, strict=True)):
                if la == lb:
                    C[a * n:(a + 1) * n, b * n:(b + 1) * n] = _cross(A, P, ta, tb)
            if la == 0:
                c0[:, a * n:(a + 1) * n] = _cross(A, P, now, ta)
        logs.append(multivariate_normal(np.zeros(R * n), C).logpdf(z))
        means.append(c0 @ np.linalg.solve(C, z))
    w = np.exp(np.array(logs) - max(logs))  # in log scale: extreme packets do not underflow
    return w @ np.array(means) / w.sum()


def _run_filter(model, times, packets, steps):
    est = make_eavesdropper("mmse", model, 1)
    sent = dict(zip(times, packets, strict=True))
    out = None
    for k in range(steps):
        z = sent.get(k, np.zeros(model.n))
        out = est.step(Observation(received=np.array([k in sent]), z=z[None, :],
                                   real=np.array([False])))
    return out[0, 0]


@pytest.mark.slow
@pytest.mark.parametrize("plant, K, seed", [("paper", 2, 0), ("paper", 1, 1), ("paper", 3, 2),
                                            ("random", 2, 3)])
def test_filter_equals_brute_force_bayes(paper_ss, plant, K, seed):
    ss = paper_ss if plant == "paper" else steady_state(
        random_stable_plant(np.random.default_rng(12), 3, rho=0.8))  # m = n: U is regular
    steps = 8
    model = _model(ss, K, window=steps + 1, hypotheses=4096)
    rng = np.random.default_rng(seed)
    L = np.linalg.cholesky(model.P_cond)
    Lu = np.linalg.cholesky(model.U + 1e-12 * np.trace(model.U) * np.eye(model.n))
    x = rng.standard_normal((K + 1, model.n)) @ L.T  # independent stationary tracks
    times, packets = [], []
    R_max = 7 if K <= 2 else 6
    for k in range(steps):
        if k:
            x = x @ model.A.T + rng.standard_normal((K + 1, model.n)) @ Lu.T
        if rng.random() < 0.8 and len(times) < R_max:
            times.append(k)
            packets.append(x[rng.integers(K + 1)].copy())
    ref = _brute_force(model, times, packets, steps - 1)
    got = _run_filter(model, times, packets, steps)
    scale = np.sqrt(np.trace(model.P_cond))
    # the filter's covariances carry a 1e-9 relative eigenvalue floor (SINGULAR_FLOOR),
    # amplified by their condition number: 1e-7 of the scale, far below any error that matters
    np.testing.assert_allclose(got, ref, atol=1e-7 * scale, rtol=0)
    # pruning to one set is not exact: the comparison can fail
    pruned = _run_filter(_model(ss, K, window=steps + 1, hypotheses=1), times, packets, steps)
    assert np.max(np.abs(pruned - ref)) > 1e-6 * scale


def test_hypotheses_grow_until_stable(paper_ss):
    M, change = choose_hypotheses(paper_ss, "decoy:2", window=16, mu=0.8, gamma_e=0.3,
                                  key=bytes(16), seed=1, steps=140, burn_in=40, paths=512)
    assert M in (8, 16, 32, 64)
    assert change <= 1e-4 or M == 64


@pytest.mark.slow
def test_decoy_mmse_beats_gpb1_and_stays_above_tracks(paper_ss):
    """Paired on the same paths: the exact filter beats the marginal-law GPB1 on decoy:4,
    and stays above the labelled 'tracks' eavesdropper (which is told more)."""
    tab = simulate_attack(paper_ss, gamma_e=0.3, gamma_bar=0.5, mu=0.8, noises=("decoy:4",),
                          eavesdroppers=("gpb1", "mmse", "tracks"), paths=2048, steps=200,
                          burn_in=50, seed=21, key="0f" * 16, window=16, hypotheses=8)
    assert tab.cell("decoy:4", "gpb1").diff_mmse[1] > 0.0  # gpb1 - mmse > 0, whole interval
    assert tab.cell("decoy:4", "tracks").diff_mmse[2] < 0.0  # tracks - mmse < 0
    assert tab.windows["decoy:4"] == {"window": 16, "change": None, "hypotheses": 8,
                                      "hypotheses_change": None}


def test_decoy_window_limit(paper_ss):
    with pytest.raises(SpecError, match="window of a decoy encoding must be at most 62"):
        simulate_attack(paper_ss, gamma_e=0.3, gamma_bar=0.5, mu=0.8, noises=("decoy:2",),
                        eavesdroppers=("mmse",), paths=4, steps=4, burn_in=1, key="0f" * 16,
                        window=63)


@pytest.mark.slow
def test_decoy_sizes_are_the_lowest_pilot_error_found(paper_ss):
    """The joint choice against pilot errors computed here, one size at a time.

    The pilot error is an upper bound on the exact MMSE error, so the rule is:
    ``M`` stable at ``W = 8`` within 1e-4, and doubling ``W`` would not lower the
    error by more than 1e-4 (while every doubling taken lowered it by more).
    """
    from eavesguard.models.eavesdroppers.table import _pilot, choose_decoy_sizes

    pilot = dict(mu=0.8, gamma_e=0.3, key=bytes(16), seed=1, steps=140, burn_in=40, paths=512)
    got = choose_decoy_sizes(paper_ss, "decoy:2", **pilot)
    W, M = got["window"], got["hypotheses"]

    def err(w, m):
        return _pilot(paper_ss, "decoy:2", window=w, hypotheses=m, **pilot)

    if M < 64:
        assert abs(err(8, M) - err(8, 2 * M)) <= 1e-4
        assert got["hypotheses_change"] == pytest.approx(abs(err(8, M) - err(8, 2 * M)))
    assert M == 8 or abs(err(8, M // 2) - err(8, M)) > 1e-4
    if 2 * W <= 62:
        assert err(W, M) - err(2 * W, M) <= 1e-4
        assert got["change"] == pytest.approx(err(W, M) - err(2 * W, M))
    w = 8
    while w < W:  # every doubling taken lowered the error by more than the tolerance
        assert err(w, M) - err(2 * w, M) > 1e-4
        w *= 2
    # a size given is kept, the other chosen at it
    fixed = choose_decoy_sizes(paper_ss, "decoy:2", window=16, hypotheses=8, **pilot)
    assert fixed == {"window": 16, "change": None, "hypotheses": 8, "hypotheses_change": None}


def test_log_scale_fallback_equals_brute_force(paper_ss, monkeypatch):
    """Both tracks seen, then a packet far from both predictions and likely as a new track,
    which no set can start: every child underflows in linear scale, the log-scale pass runs
    (counted), and the estimate is still the brute-force Bayes one."""
    from eavesguard.models.eavesdroppers import decoy_kernel
    from eavesguard.models.eavesdroppers import estimators as eavesdroppers

    calls = count_calls(monkeypatch, decoy_kernel, "_children_log")
    monkeypatch.setattr(eavesdroppers, "decoy_mmse_step", decoy_kernel.decoy_mmse_step.py_func)
    model = _model(paper_ss, 1, window=6, hypotheses=64)
    s = np.sqrt(np.trace(model.P_cond))
    times = [0, 1, 2]
    packets = [np.array([40.0, 40.0]) * s, np.array([-40.0, -40.0]) * s, np.zeros(2)]
    got = _run_filter(model, times, packets, 3)
    assert calls[0] > 0
    assert np.all(np.isfinite(got))
    np.testing.assert_allclose(got, _brute_force(model, times, packets, 2), atol=1e-7 * s)
