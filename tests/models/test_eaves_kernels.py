"""The compiled eavesdropper kernels against the numpy reference (tests/eaves_reference.py).

Both run on the same observations: a real estimate that follows its
innovation law, i.i.d. noise packets with share ``mu``, packet losses.  The
numpy reference computes in log space over whole arrays, the kernels
normalise linear weights path by path, so agreement to rounding checks both.
"""

from __future__ import annotations

import numpy as np
import pytest

from eavesguard.models.eavesdroppers.estimators import (
    EavesdropperModel,
    Observation,
    make_eavesdropper,
)
from eavesguard.models.expectations.steady import steady_state

import eaves_reference as ref
from conftest import count_calls, random_stable_plant


def _model(ss, mu, noise, window=12):
    kf = ss.filter
    P_cond = ss.P_open_loop - ss.P_bar
    Sig = ss.P_bar if noise == "paper" else P_cond
    return EavesdropperModel(A=ss.plant.A, U=kf.K @ kf.innovation_cov @ kf.K.T,
                             P_cond=0.5 * (P_cond + P_cond.T), Sigma_noise=0.5 * (Sig + Sig.T),
                             mu=mu, window=window)


def _observations(model, paths, steps, seed):
    """Packets of an i.i.d.-noise encoding: real estimates with share 1 - mu, losses 30 %."""
    rng = np.random.default_rng(seed)
    n = model.n
    Lu = np.linalg.cholesky(model.U + 1e-15 * np.eye(n))
    Ls = np.linalg.cholesky(model.Sigma_noise)
    x = rng.standard_normal((paths, n)) @ np.linalg.cholesky(model.P_cond).T
    for _ in range(steps):
        x = x @ model.A.T + rng.standard_normal((paths, n)) @ Lu.T
        noise = rng.random(paths) < model.mu
        z = np.where(noise[:, None], rng.standard_normal((paths, n)) @ Ls.T, x)
        yield Observation(received=rng.random(paths) >= 0.3, z=z, real=~noise)


CASES = [("gated", ref.Gate), ("lr-gated", ref.LRGate), ("gpb1", ref.GPB1),
         ("mmse", ref.MMSE)]


@pytest.mark.parametrize("name, reference", CASES)
@pytest.mark.parametrize("noise, mu", [("paper", 0.8), ("matched", 0.5)])
def test_kernel_equals_numpy_reference_paper_plant(paper_ss, name, reference, noise, mu):
    model = _model(paper_ss, mu, noise)
    a, b = make_eavesdropper(name, model, 300), reference(model, 300)
    worst = 0.0
    for obs in _observations(model, 300, 120, seed=4):
        xa, xb = a.step(obs), b.step(obs)
        worst = max(worst, float(np.max(np.abs(xa - xb))))
    scale = np.sqrt(np.trace(model.P_cond))
    assert worst <= 1e-9 * scale, worst


@pytest.mark.parametrize("name, reference", CASES)
def test_kernel_equals_numpy_reference_random_plant(name, reference):
    ss = steady_state(random_stable_plant(np.random.default_rng(8), 3, 2, rho=0.85))
    model = _model(ss, 0.7, "matched", window=10)
    a, b = make_eavesdropper(name, model, 200), reference(model, 200)
    worst = 0.0
    for obs in _observations(model, 200, 80, seed=5):
        worst = max(worst, float(np.max(np.abs(a.step(obs) - b.step(obs)))))
    assert worst <= 1e-8 * np.sqrt(np.trace(model.P_cond)), worst


def test_kth_largest_selection_equals_a_sort():
    """The decoy filter's selections against a sort: ties, zeros, subnormals, wide ranges."""
    from eavesguard.models.eavesdroppers.decoy_kernel import _kth_largest, _quickselect

    rng = np.random.default_rng(3)
    count, small = np.empty(64, dtype=np.int64), np.empty(130)
    for trial in range(600):
        used = int(rng.integers(1, 120))
        size = used + int(rng.integers(0, 5))
        kind = trial % 4
        if kind == 0:
            v = rng.integers(0, 6, size).astype(float)  # ties and zeros
        elif kind == 1:
            v = rng.random(size)
        elif kind == 2:  # 10^-320 .. 10^2: more than 63 binades, subnormals
            v = 10.0 ** rng.uniform(-320, 2, size)
        else:
            v = np.exp(rng.normal(0.0, 20.0, size))
        k = int(rng.integers(1, used + 1))
        ref = np.sort(v[:used])[::-1][k - 1]
        w = v.copy()
        assert _quickselect.py_func(w.copy(), used, k) == ref  # the Python source
        assert _quickselect(w, used, k) == ref  # the compiled kernel
        assert np.array_equal(np.sort(w[:used]), np.sort(v[:used]))  # a permutation
        for r in (float(np.max(v[:used])) or 1.0, 1.0, 1e-300, 1e300):  # any ref is exact
            u = v.copy()
            assert _kth_largest(u, used, k, count, small, r) == ref, (trial, r)
            assert np.array_equal(u, v)  # not changed
        assert _kth_largest.py_func(v.copy(), used, k, count, small, 1.0) == ref


def test_mmse_log_fallback_equals_reference(paper_ss, monkeypatch):
    """A state whose likeliest branch has a tiny weight: ``H_inf`` at 1e-280 meets a packet
    far from the other slot's prediction and hopeless as noise, so every branch is below
    1e-250 in linear scale and the kernel's log-scale fallback runs (counted).  The numpy
    reference, put in the same state, keeps its weights as logarithms."""
    from eavesguard.models.eavesdroppers import kernels

    calls = count_calls(monkeypatch, kernels, "_mmse_branches_log")
    monkeypatch.setattr(kernels, "mmse_step", kernels.mmse_step.py_func)  # sees the counter
    model = _model(paper_ss, 0.8, "paper", window=6)
    a, b = make_eavesdropper("mmse", model, 2), ref.MMSE(model, 2)
    s = np.sqrt(np.trace(model.P_cond))
    z = 40.0 * s * np.array([[1.0, 0.5], [1.0, 0.5]])
    m0 = -10.0 * z[0]  # the packet of slot 0, a step old: its prediction A m0 is far from z
    a.k = b.k = 1
    w_inf = np.array([1e-280, 0.0])  # path 1: H_inf has no weight left (0 * exp(big) != nan)
    a.w[:, 0], a.w_inf[:], a.mean[:, :, 0] = 1.0 - w_inf, w_inf, m0
    with np.errstate(divide="ignore"):
        b.logw[:, 0], b.logw_inf[:], b.mean[:, 0] = np.log1p(-w_inf), np.log(w_inf), m0
    obs = Observation(received=np.ones(2, dtype=bool), z=z, real=np.zeros(2, dtype=bool))
    xa, xb = a.step(obs), b.step(obs)
    assert calls[0] == 1  # path 0 only
    assert np.all(np.isfinite(xa))
    np.testing.assert_allclose(xa, xb, rtol=1e-12, atol=0)
    np.testing.assert_allclose(a.w[:, 1], np.exp(b.logw[:, 1]), rtol=1e-12)  # the new slot
    assert a.w[0, 1] > 0.99  # path 0: the packet came after "none in the window": real
