"""The baseline of benchmarks/bench_simulate_default.py simulates the model of ``simulate``.

Its plain numpy loop (indicator from ``rng.random``, direct form, float64) and the
engine (keyed indicator, innovation form) draw different numbers, so they agree
statistically: their steady-state averages ``J`` and ``J_e`` within four combined
standard errors, and both near the analytic Lemma 2-3 values.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from eavesguard.models.expectations.steady import eaves_error_trace, legit_error_trace
from eavesguard.models.montecarlo.engine import simulate

BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_simulate_default.py"


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("bench_simulate_default", BENCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_numpy_baseline_agrees_with_simulate(bench, paper_ss):
    kw = dict(gamma_bar=0.5, gamma_e=0.3, mu=0.8, paths=3000, steps=160, burn_in=40)
    base = bench.plain_numpy_loop(paper_ss, **kw, seed=5)
    run = simulate(paper_ss, gamma=0.2, **kw, seed=5, attack_time=0, processes=1)
    for name, mc, se in (("J", run.J_mc, run.J_mc_se), ("J_e", run.J_e_mc, run.J_e_mc_se)):
        z = (base[name] - mc) / np.hypot(base[name + "_se"], se)
        assert abs(z) < 4.0, (name, base[name], mc)
    J = legit_error_trace(paper_ss, 0.5, 0.8)  # Lemma 2 at gamma_bar = 0.5
    Je = eaves_error_trace(paper_ss, 0.3, 0.8)  # Lemma 3 at gamma_e = 0.3
    assert abs(base["J"] - J) < 4 * base["J_se"] + 0.01 * J  # burn-in 40: 1 % transient slack
    assert abs(base["J_e"] - Je) < 4 * base["J_e_se"] + 0.01 * Je
    assert base["J_e"] > 1.1 * base["J"]  # the encoding hurts the eavesdropper more
