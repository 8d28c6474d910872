"""Run settings as objects: eg.Run and eg.Execution, validated once, accepted by every layer.

The keywords of the public functions build the same objects, so a run given either way
gives the same bits; the results hold the run as it ran; one rule picks the worker
processes of simulate and attack (models/base/run.py).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

import eavesguard as eg
from eavesguard.models.base.errors import SpecError, SpecTypeError
from eavesguard.models.base.executors import available_cpus
from eavesguard.models.base.run import AUTO_PROCESSES_WORK, Execution, Run, default_processes
from eavesguard.models.eavesdroppers.table import check_attack_request, simulate_attack
from eavesguard.models.montecarlo.engine import simulate, simulate_spec

KEY = "0f" * 16
EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
CH = dict(gamma=0.1, gamma_bar=0.5, gamma_e=0.3)

RUN_ROWS = [
    ({"paths": 0}, SpecError, "paths must be an integer >= 1; got 0"),
    ({"paths": "10"}, SpecTypeError, "paths must be an integer >= 1; got '10'"),
    ({"steps": 2.5}, SpecTypeError, "steps must be an integer >= 1; got 2.5"),
    ({"seed": -1}, SpecError, "seed must be an integer >= 0; got -1"),
    ({"steps": 50, "burn_in": 50}, SpecError,
     "burn_in must be shorter than the run: got burn_in = 50, steps = 50"),
    ({"attack_time": -3}, SpecError, "attack_time must be an integer >= 0; got -3"),
    ({"detector": "cusum"}, SpecError, "detector must be one of 'known', 'shiryaev'"),
    ({"h": 1.5}, SpecError, "h must be in (0, 1); got 1.5"),
    ({"kappa": 0.0}, SpecError, "kappa must be in (0, 1); got 0.0"),
    ({"sensor": "ideal"}, SpecError, "sensor must be one of 'steady', 'time-varying'"),
    ({"form": "fast"}, SpecError, "form must be one of 'auto', 'direct', 'innovation'"),
    ({"paths": 10, "keep_paths": 11}, SpecError, "keep_paths must be at most paths = 10; got 11"),
    ({"key": 3}, SpecTypeError, "key must be a hex string, bytes or 'random'; got int"),
]


@pytest.mark.parametrize("kwargs, kind, match", RUN_ROWS, ids=[str(r[0]) for r in RUN_ROWS])
def test_a_bad_run_is_refused_in_one_line_naming_the_field(kwargs, kind, match):
    with pytest.raises(kind) as info:
        Run(**kwargs)
    text = str(info.value)
    assert text.startswith(match) and "\n" not in text


EXECUTION_ROWS = [
    ({"processes": 0}, SpecError, "processes must be an integer >= 1; got 0"),
    ({"threads": 0}, SpecError, "threads must be an integer >= 1; got 0"),
    ({"loop": "fast"}, SpecError, "loop must be one of auto, compiled, numpy; got 'fast'"),
    ({"loop": 1}, SpecError, "loop must be one of auto, compiled, numpy; got 1"),
    ({"workers": 0}, SpecError, "workers must be a positive integer; got 0"),
    ({"workers": 2, "scheduler": "tcp://h:1"}, SpecError, "give at most one of workers"),
    ({"scheduler": 7}, SpecTypeError, "scheduler must be an address (a string); got int"),
    ({"timeout": 0}, SpecError, "the Dask timeout must be a finite number of seconds above 0"),
    ({"timeout": math.inf}, SpecError, "the Dask timeout must be a finite number"),
    ({"timeout": 10**6}, SpecError, "the Dask timeout must be at most 86,400 s"),
    ({"chunk_paths": 0}, SpecError, "chunk_paths must be an integer >= 1; got 0"),
    ({"memory_reserve": -1}, SpecError, "memory_reserve must be an integer >= 0; got -1"),
    ({"progress": "yes"}, SpecTypeError, "progress must be True, False or a callable"),
]


@pytest.mark.parametrize("kwargs, kind, match", EXECUTION_ROWS,
                         ids=[str(r[0]) for r in EXECUTION_ROWS])
def test_a_bad_execution_is_refused_in_one_line_naming_the_field(kwargs, kind, match):
    with pytest.raises(kind) as info:
        Execution(**kwargs)
    text = str(info.value)
    assert text.startswith(match) and "\n" not in text


def test_a_run_is_frozen_stores_its_choices_and_never_shows_its_key():
    run = Run(paths=20, steps=30, burn_in=5, detector="shiryaev", form="direct", key=KEY)
    with pytest.raises(dataclasses.FrozenInstanceError):
        run.paths = 5  # type: ignore[misc]
    assert run.detector is eg.models.base.choices.DetectorKind.SHIRYAEV
    assert KEY not in repr(run) and "key" not in run.to_dict()
    assert run.to_dict()["burn_in"] == 5
    assert eg.Run is Run and eg.Execution is Execution


def test_the_public_names_take_the_object_or_the_keywords_not_both(paper_ss):
    with pytest.raises(SpecError, match=r"give run= or the keyword\(s\) paths, steps, not both"):
        simulate(paper_ss, **CH, mu=0.5, paths=10, steps=20, run=Run(paths=10, steps=20))
    with pytest.raises(SpecTypeError, match="run must be an eavesguard.Run; got dict"):
        simulate(paper_ss, **CH, mu=0.5, run={"paths": 10})  # type: ignore[arg-type]
    with pytest.raises(SpecTypeError, match="simulate needs paths, steps and seed"):
        simulate(paper_ss, **CH, mu=0.5, paths=10, steps=20)


def test_the_engine_gives_the_same_bits_from_the_objects_and_from_the_keywords(paper_ss):
    kw = dict(paths=300, steps=40, seed=3, burn_in=10, key=KEY, keep_paths=2)
    by_keywords = simulate(paper_ss, **CH, mu=0.5, **kw, chunk_paths=1024, processes=1)
    execution = Execution(chunk_paths=1024, processes=1)
    by_objects = simulate(paper_ss, **CH, mu=0.5, run=Run(**kw), execution=execution)
    np.testing.assert_array_equal(by_keywords.mse_eaves, by_objects.mse_eaves)
    assert (by_keywords.J_mc, by_keywords.J_e_mc) == (by_objects.J_mc, by_objects.J_e_mc)
    assert by_keywords.to_dict().keys() == by_objects.to_dict().keys()
    # the result holds the run as it ran: form resolved, no key; and the execution
    assert by_objects.run == Run(**{**kw, "key": None}, form="innovation")
    assert by_objects.execution == dataclasses.replace(execution, threads=1, loop="numpy")
    assert (by_objects.paths, by_objects.burn_in, by_objects.form) == (300, 10, "innovation")
    assert by_objects.to_dict()["form"] == "innovation" and "keep_paths" not in \
        by_objects.to_dict() and "key" not in by_objects.to_dict()


def test_simulate_spec_takes_a_run_in_place_of_the_simulation_section(paper_spec):
    kw = dict(paths=256, steps=40, seed=5, burn_in=8)
    a = simulate_spec(paper_spec, mu=0.6, **kw)
    b = simulate_spec(paper_spec, mu=0.6, run=Run(**kw))
    assert (a.J_mc, a.J_e_mc, a.key_fingerprint) == (b.J_mc, b.J_e_mc, b.key_fingerprint)
    assert a.run == b.run and b.run.steps == 40


def test_eg_simulate_by_objects_and_by_keywords_is_the_same_result(paper_spec):
    kw = dict(paths=256, steps=50, seed=2, burn_in=10)
    a = eg.simulate(paper_spec, mu=0.6, **kw, processes=1)
    b = eg.simulate(paper_spec, mu=0.6, run=Run(**kw), execution=Execution(processes=1))
    assert a.to_dict() == b.to_dict()
    assert b.simulation.run.paths == 256 and b.simulation.execution.processes == 1


def _attack_args():
    return dict(gamma_e=0.3, gamma_bar=0.5, mu=0.8, noises=("paper",),
                eavesdroppers=("naive", "oracle"))


def test_the_attack_table_gives_the_same_bits_from_the_objects_and_holds_the_run(paper_ss):
    kw = dict(paths=64, steps=40, burn_in=10, seed=4, key=KEY)
    a = simulate_attack(paper_ss, **_attack_args(), **kw)
    b = simulate_attack(paper_ss, **_attack_args(), run=Run(**kw),
                        execution=Execution(processes=1))
    assert a.to_dict(series=True) == b.to_dict(series=True)
    assert b.run == Run(paths=64, steps=40, burn_in=10, seed=4)  # the key is left out
    assert (b.paths, b.steps, b.burn_in, b.seed) == (64, 40, 10, 4)
    assert {"paths", "steps", "burn_in", "seed"} <= set(b.to_dict()) and \
        "run" not in b.to_dict() and "execution" not in b.to_dict()


def test_eg_attack_by_objects_and_by_keywords_is_the_same_table(paper_spec):
    kw = dict(paths=64, steps=40, burn_in=10, seed=4)
    args = dict(noises=["paper"], eavesdroppers=["naive"])
    a = eg.attack(paper_spec, **args, **kw, key=KEY)
    b = eg.attack(paper_spec, **args, run=Run(**kw, key=KEY), execution=Execution())
    assert a.to_dict() == b.to_dict() and a.table.run == b.table.run


def test_the_processes_default_is_one_rule_for_simulate_and_attack(paper_spec, paper_ss):
    """Before, simulate used every CPU for long runs and attack always 1."""
    sim = eg.simulate(paper_spec, mu=0.6, paths=64, steps=30, burn_in=5)
    att = eg.attack(paper_spec, noises=["paper"], eavesdroppers=["naive"], paths=64, steps=30,
                    burn_in=5)
    assert sim.simulation.execution.processes == att.table.execution.processes == \
        default_processes(64, 30) == 1
    # a long attack request takes the engine's rule (no work is done: only the checks)
    paths, steps = 10_000, AUTO_PROCESSES_WORK // 10_000
    r = check_attack_request(paper_ss, **_attack_args(), paths=paths, steps=steps, burn_in=10,
                             seed=0, key=KEY)
    # every CPU on a free machine, fewer when some are busy (auto_processes reads the idle
    # CPUs, so two calls may differ under a changing load: one call is compared with itself)
    assert r["processes"] == r["execution"].processes
    assert 1 <= r["processes"] <= default_processes(paths, steps) == available_cpus()
    assert 1 <= Execution().processes_for(paths, steps) <= available_cpus()
    assert Execution(processes=1).processes_for(paths, steps) == 1


def _example(name: str, **encoding):
    spec = eg.Spec.from_toml(EXAMPLES / f"{name}.toml")
    if encoding:
        doc = dict(spec.raw)
        doc["encoding"] = {**doc.get("encoding", {}), **encoding}
        spec = eg.Spec.from_dict(doc)
    return spec


SIM_CASES = {  # spec, mu, the run's own keywords
    "iid": ("paper", {}, {}),
    "gilbert-elliott": ("bursty", {}, {}),
    "intervals": ("robust", {"mu": 0.6}, {}),
    "decoys": ("paper", {"noise": "decoy", "decoys": 3, "mu": 0.75}, {}),
    "shiryaev": ("paper_detection", {}, {"detector": "shiryaev", "attack_time": 20}),
    "unstable": ("unstable", {}, {}),
}


@pytest.mark.parametrize("case", SIM_CASES)
def test_eg_simulate_takes_a_run_on_every_channel_model_and_encoding(case):
    name, encoding, own = SIM_CASES[case]
    spec = _example(name, **encoding)
    kw = dict(paths=128, steps=60, seed=1, burn_in=10, **own)
    a = eg.simulate(spec, **kw)
    b = eg.simulate(spec, run=Run(**kw))
    assert a.to_dict() == b.to_dict()


def test_a_multi_plant_spec_is_refused_alike_by_keywords_and_by_a_run():
    spec = _example("multiplant")
    errors = []
    for call in (lambda: eg.simulate(spec, mu=0.5, paths=64, steps=30),
                 lambda: eg.simulate(spec, mu=0.5, run=Run(paths=64, steps=30))):
        with pytest.raises(SpecError) as info:
            call()
        errors.append(str(info.value))
    assert errors[0] == errors[1] and "\n" not in errors[0]


@pytest.mark.parametrize("name, noises", [("bursty", ["paper"]), ("paper", ["decoy:2"]),
                                          ("robust", ["paper"])])
def test_eg_attack_takes_a_run_on_chains_decoys_and_intervals(name, noises):
    spec = _example(name, **({"mu": 0.6} if name == "robust" else {}))
    kw = dict(paths=64, steps=40, burn_in=10, seed=2)
    args = dict(noises=noises, eavesdroppers=["naive"])
    assert eg.attack(spec, **args, **kw).to_dict() == \
        eg.attack(spec, **args, run=Run(**kw)).to_dict()


def test_the_examples_of_the_run_module_hold():
    import doctest

    import eavesguard.models.base.run as module

    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
    assert result.attempted >= 5 and result.failed == 0
