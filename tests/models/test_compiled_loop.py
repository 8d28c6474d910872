"""The compiled step loop (models.montecarlo.compiled) gives the bits of the numpy loop.

Both loops consume the same draws, so every statistic of a run must be equal to
the bit (not merely close): i.i.d. and Gilbert-Elliott channels, both forms of
the plant side, the known alarm and the Shiryaev detector, the keyed indicator
(derived and given keys), kept paths and a padded last block.  Also: the
compiled BLAKE2b is hashlib's, and the choice of loop and of processes.
"""

from __future__ import annotations

import hashlib
import struct

import numpy as np
import pytest

import eavesguard as eg
from eavesguard.models.base.errors import SpecError
from eavesguard.models.base.executors import available_cpus, idle_cpus
from eavesguard.models.base.run import AUTO_THREADS_WORK, auto_threads
from eavesguard.models.expectations.steady import steady_state
from eavesguard.models.montecarlo import engine
from eavesguard.models.montecarlo.engine import auto_processes, default_processes, simulate
from eavesguard.models.system.blake2b import counter_digests, keyed_state
from eavesguard.models.system.gilbert_elliott import GilbertElliott
from eavesguard.models.system.indicator import KeyedIndicator
from eavesguard.models.system.plant import PlantSpec

CH = {"gamma": 0.2, "gamma_bar": 0.5, "gamma_e": 0.3}
#: (user before, user under attack, eavesdropper) Gilbert-Elliott chains
CHAINS = (GilbertElliott(0.1, 0.6, 0.2, 0.5), GilbertElliott(0.4, 0.9, 0.2, 0.5),
          GilbertElliott(0.15, 0.8, 0.1, 0.4))
SHIRYAEV = {"detector": "shiryaev", "h": 0.05, "kappa": 0.02}


def _both(ss, **kw):
    return (simulate(ss, processes=1, loop="numpy", **kw),
            simulate(ss, processes=1, loop="compiled", **kw))


def _assert_same_bits(a, b):
    for name in ("mse_legit", "mse_eaves", "mse_legit_se", "mse_eaves_se"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert (a.J_mc, a.J_mc_se, a.J_mc_ci) == (b.J_mc, b.J_mc_se, b.J_mc_ci)
    assert (a.J_e_mc, a.J_e_mc_se, a.J_e_mc_ci) == (b.J_e_mc, b.J_e_mc_se, b.J_e_mc_ci)
    if a.detection_times is not None:
        np.testing.assert_array_equal(a.detection_times, b.detection_times)
    if a.samples is not None:
        for name in ("lam", "lam_e", "nu", "sq_err_legit", "sq_err_eaves"):
            np.testing.assert_array_equal(getattr(a.samples, name), getattr(b.samples, name),
                                          err_msg=name)


@pytest.mark.parametrize("channel", ["iid", "gilbert-elliott"])
@pytest.mark.parametrize("form", ["innovation", "direct"])
@pytest.mark.parametrize("detector", ["known", "shiryaev"])
def test_compiled_and_numpy_loops_give_the_same_bits(paper_ss, channel, form, detector):
    kw = dict(mu=0.8, paths=1100, steps=100, seed=7, attack_time=40, burn_in=20,
              form=form, keep_paths=1030)  # a padded block; kept paths over two blocks
    if channel == "gilbert-elliott":
        kw.update(gamma=0.3, gamma_bar=0.6, gamma_e=0.3, markov=CHAINS)
    else:
        kw.update(CH)
    if detector == "shiryaev":
        kw.update(SHIRYAEV)
    a, b = _both(paper_ss, **kw)
    _assert_same_bits(a, b)
    assert a.J_e_mc > a.J_mc  # the run did something: the encoding hurts the eavesdropper
    if detector == "shiryaev":
        assert (a.detection_times >= 0).any()


def test_same_bits_with_a_given_key_a_time_varying_filter_and_a_larger_plant():
    plant = PlantSpec(A=[[0.7, 0.3, 0.0], [-0.3, 0.7, 0.1], [0.0, 0.0, 0.9]],
                      C=[[1.0, 0.0, 1.0]], Q=np.diag([0.02, 0.01, 0.005]), R=0.05, name="3")
    ss = steady_state(plant, "paper")
    a, b = _both(ss, **CH, mu=0.6, paths=1100, steps=80, seed=3, key="ab" * 16,
                 sensor="time-varying", Sigma0=np.eye(3), form="direct", attack_time=0)
    _assert_same_bits(a, b)
    a, b = _both(ss, **CH, mu=0.6, paths=1100, steps=80, seed=3, key="ab" * 16)
    _assert_same_bits(a, b)


def test_compiled_runs_repeat_for_every_chunking(paper_ss):
    kw = dict(**CH, mu=0.8, paths=3000, steps=70, seed=11, loop="compiled", processes=1)
    one = simulate(paper_ss, chunk_paths=1024, **kw)
    many = simulate(paper_ss, chunk_paths=4096, workers=2, **kw)
    _assert_same_bits(one, many)


@pytest.mark.parametrize("channel", ["iid", "gilbert-elliott"])
def test_threads_give_the_bits_of_one_thread_with_every_detector_and_channel(paper_ss, channel):
    """Chunks on two threads (each its own generators, alarm and indicator states): the
    same bits as one thread, for the Shiryaev alarm and kept paths too."""
    kw = dict(mu=0.8, paths=5000, steps=90, seed=5, attack_time=30, burn_in=10,
              keep_paths=1500, chunk_paths=1024, loop="compiled", processes=1, **SHIRYAEV)
    kw.update(CH if channel == "iid" else
              dict(gamma=0.3, gamma_bar=0.6, gamma_e=0.3, markov=CHAINS))
    one, two = simulate(paper_ss, workers=1, **kw), simulate(paper_ss, workers=2, **kw)
    assert two.execution.threads == 2
    _assert_same_bits(one, two)
    assert (one.detection_times >= 0).sum() > 100  # the alarm fired on many paths


def test_loop_choice_and_its_refusals(paper_ss):
    plant = PlantSpec(A=[[0.5, 0.1], [0.4, 0.6]], C=np.eye(2), Q=0.01, R=0.01,
                      W=np.diag([2.0, 1.0]), name="weighted")
    weighted = steady_state(plant, "paper")
    with pytest.raises(SpecError, match="loop must be one of auto, compiled, numpy"):
        simulate(paper_ss, **CH, mu=0.8, paths=10, steps=10, seed=1, loop="fast")
    # weighted errors take the compiled loop when asked (tests/models/test_compiled_weighted.py)
    kw = dict(**CH, mu=0.8, paths=10, steps=10, seed=1)
    compiled = simulate(weighted, **kw, loop="compiled")
    assert compiled.execution.loop == "compiled"
    # auto: small runs stay on numpy, weighted or not
    auto = simulate(weighted, **kw)
    ref = simulate(weighted, **kw, loop="numpy")
    assert auto.execution.loop == ref.execution.loop == "numpy"
    _assert_same_bits(auto, ref)
    _assert_same_bits(compiled, ref)


def test_auto_loop_rule(paper_ss, monkeypatch):
    seen = []
    real = engine._use_compiled

    def spy(loop, cfg):
        seen.append(real(loop, cfg))
        return seen[-1]

    monkeypatch.setattr(engine, "_use_compiled", spy)
    monkeypatch.setattr(engine, "AUTO_COMPILED_WORK", 5000)
    monkeypatch.setattr(engine, "AUTO_COMPILED_WARM_WORK", 5000)
    simulate(paper_ss, **CH, mu=0.8, paths=40, steps=100, seed=1, processes=1)  # 4,000
    simulate(paper_ss, **CH, mu=0.8, paths=50, steps=100, seed=1, processes=1)  # 5,000
    simulate(paper_ss, **CH, mu=0.8, paths=50, steps=100, seed=1, processes=1, loop="numpy")
    assert seen == [False, True, False]


@pytest.mark.parametrize("key", [bytes(range(16)), b"\x5e\xed" * 16, b"\xff" * 64])
@pytest.mark.parametrize("size, person", [(64, b"eavesguard:u:hi"), (8, b"eavesguard:u:lo")])
def test_compiled_blake2b_is_hashlib(key, size, person):
    rng = np.random.default_rng(len(key) + size)
    first = np.array([0, 2**64 - 1, *rng.integers(0, 2**63, 30)], dtype=np.uint64)
    second = np.array([0, 2**64 - 1, *rng.integers(0, 2**63, 30)], dtype=np.uint64)
    got = counter_digests(keyed_state(key, size, person), first, second, size)
    for i, (p, c) in enumerate(zip(first, second, strict=True)):
        ref = hashlib.blake2b(struct.pack("<QQ", int(p), int(c)), key=key, digest_size=size,
                              person=person).digest()
        assert bytes(got[i]) == ref


def test_compiled_indicator_is_the_hashlib_indicator_including_ties():
    ind = KeyedIndicator(b"k" * 32, 0.37)
    paths = np.arange(5000, 7000)
    ref = ind.noise_mask(paths, 61, 70)  # blocks 0 .. 2, and ~550 high-byte ties
    hi = ind._high_bytes(paths, 61, 70)
    assert (hi == ind.threshold >> 56).sum() > 300
    np.testing.assert_array_equal(ind.noise_mask(paths, 61, 70, compiled=True), ref)
    assert abs(ref.mean() - 0.37) < 0.005  # 140,000 Bernoulli(0.37): sd 0.0013


def test_processes_never_exceed_the_idle_cpus():
    idle = idle_cpus(0.02)
    assert 0.0 <= idle <= available_cpus() + 1e-9
    assert auto_processes(10_000, 1_000) == 1  # a short run stays here
    n = auto_processes(engine.AUTO_PROCESSES_WORK, 1)
    assert 1 <= n <= default_processes(engine.AUTO_PROCESSES_WORK, 1) == available_cpus()


@pytest.mark.slow
def test_the_compiled_loop_runs_threads_not_processes(paper_ss):
    """A worker process of the compiled loop would load numba first (about 0.7 CPU-s);
    threads start at once and the kernels release the GIL (benchmarks/montecarlo.md)."""
    assert auto_threads(AUTO_THREADS_WORK - 1, 1) == 1  # a short run keeps one thread
    assert 1 <= auto_threads(AUTO_THREADS_WORK, 1) <= available_cpus()
    spec = eg.Spec.from_toml(None)  # a 2.05e7 path-step run, on the compiled loop
    r = eg.simulate(spec, paths=20_480, steps=1_001, burn_in=10, seed=1, attack_time=0,
                    detector="known").simulation
    assert r.execution.processes == 1  # above AUTO_PROCESSES_WORK: numpy would start workers
    assert 1 <= r.execution.threads <= available_cpus()
    one = eg.simulate(spec, paths=20_480, steps=1_001, burn_in=10, seed=1, attack_time=0,
                      detector="known", execution=eg.Execution(threads=1)).simulation
    assert (one.execution.processes, one.execution.threads) == (1, 1)
    _assert_same_bits(r, one)
    numpy = simulate(paper_ss, **CH, mu=0.8, paths=100, steps=10, seed=1, loop="numpy")
    assert numpy.execution.threads == 1  # the numpy loop holds the GIL: no threads


def test_given_processes_or_threads_are_kept(paper_ss):
    kw = dict(**CH, mu=0.8, paths=2100, steps=30, seed=4, loop="compiled")
    two = simulate(paper_ss, workers=2, **kw)
    assert (two.execution.processes, two.execution.threads) == (1, 2)
    assert simulate(paper_ss, processes=1, **kw).execution.threads == 1
    _assert_same_bits(two, simulate(paper_ss, workers=1, **kw))


@pytest.mark.slow
def test_shared_map_returns_every_result_in_task_order():
    import math

    from eavesguard.models.base.executors import shared_map

    tasks = [float(i) for i in range(40)]
    seen = []
    out = shared_map(math.sqrt, tasks, 2, done=seen.append)
    assert out == [math.sqrt(t) for t in tasks]
    assert sorted(seen) == list(range(40))  # each task reported once, wherever it ran
