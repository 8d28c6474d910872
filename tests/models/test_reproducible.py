"""Reproducible runs: the same seed gives the same bits, wherever the chunks run.

With no key the indicator key is derived from the run's seed, so a run is
fixed by its seed; the numbers do not depend on the number of processes or
on running the chunks on a real Dask ``LocalCluster``; the result says how
the key was made, and a random key (on request) is returned so the run can
be repeated.
"""

import json

import numpy as np
import pytest

from eavesguard.models.base.executors import serial_map
from eavesguard.models.montecarlo.engine import AUTO_PROCESSES_WORK, default_processes, simulate
from eavesguard.models.system.indicator import KEY_BYTES, key_from_seed, resolve_key

from conftest import run_cli

CH = {"gamma": 0.2, "gamma_bar": 0.5, "gamma_e": 0.3}
RUN = dict(**CH, mu=0.8, paths=2100, steps=90, seed=21, burn_in=10, chunk_paths=1024)
SERIES = ("mse_legit", "mse_eaves", "mse_legit_se", "mse_eaves_se")


def assert_same_bits(a, b):
    for name in SERIES:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert (a.J_mc, a.J_mc_ci, a.J_e_mc, a.J_e_mc_ci) == (b.J_mc, b.J_mc_ci, b.J_e_mc,
                                                          b.J_e_mc_ci)
    assert a.key_fingerprint == b.key_fingerprint


@pytest.fixture(scope="module")
def derived(paper_ss):
    return simulate(paper_ss, **RUN)


def test_key_from_seed_is_fixed_by_the_seed_and_apart_from_the_noise_streams():
    k = key_from_seed(21)
    assert len(k) == KEY_BYTES and k == key_from_seed(21) and k != key_from_seed(22)
    # not the words of any generator block (spawn keys (b,)) nor of the root sequence
    blocks = [np.random.SeedSequence(21, spawn_key=(b,)).generate_state(8).astype("<u4")
              .tobytes() for b in range(64)]
    assert k not in blocks
    assert k != np.random.SeedSequence(21).generate_state(8).astype("<u4").tobytes()
    assert resolve_key(None, 21) == (k, "derived from seed")
    rand, source = resolve_key("random", 21)
    assert source == "random" and len(rand) == KEY_BYTES and rand != k
    assert resolve_key("ab" * 16, 21) == (bytes.fromhex("ab" * 16), "given")


def test_same_seed_and_no_key_gives_the_same_numbers_twice(paper_ss, derived):
    again = simulate(paper_ss, **RUN)
    assert derived.key_source == "derived from seed" and derived.key_hex is None
    assert_same_bits(derived, again)
    other = simulate(paper_ss, **{**RUN, "seed": 22})
    assert other.J_mc != derived.J_mc and other.key_fingerprint != derived.key_fingerprint


def test_one_and_two_processes_give_the_same_bits(paper_ss, derived):
    two = simulate(paper_ss, **RUN, processes=2)
    assert_same_bits(derived, two)
    # another chunking, in-process through the mapper interface: still the same bits
    assert_same_bits(derived, simulate(paper_ss, **{**RUN, "chunk_paths": 3072},
                                       mapper=serial_map))


def test_in_process_and_a_dask_local_cluster_give_the_same_bits(paper_ss, derived, cluster):
    from eavesguard.design.distributed import dask_mapper

    seen = []
    with dask_mapper(client=cluster[1]) as mapper:
        assert mapper.workers == 2
        dask = simulate(paper_ss, **RUN, mapper=mapper,
                        progress=lambda d, t: seen.append((d, t)))
    assert_same_bits(derived, dask)
    assert seen[-1] == (2100 * 90, 2100 * 90) and len(seen) == 3  # one tick per chunk


def test_a_random_key_is_returned_and_repeats_the_run(paper_ss, derived):
    rand = simulate(paper_ss, **RUN, key="random")
    assert rand.key_source == "random" and len(bytes.fromhex(rand.key_hex)) == KEY_BYTES
    assert rand.J_mc != derived.J_mc  # another indicator
    repeat = simulate(paper_ss, **RUN, key=rand.key_hex)
    assert repeat.key_source == "given" and repeat.key_hex is None
    assert_same_bits(rand, repeat)


def test_default_processes_use_every_cpu_for_long_runs_only():
    from eavesguard.models.base.executors import available_cpus

    assert default_processes(10_000, 1_000) == 1  # the default spec: in-process
    assert default_processes(AUTO_PROCESSES_WORK, 1) == available_cpus()


SMALL = ("--paths", "1100", "--steps", "80", "--burn-in", "10", "--seed", "5", "--json")


@pytest.mark.slow
def test_cli_json_says_how_the_key_was_made_and_repeats(capsys):
    runs = [json.loads(run_cli(capsys, "simulate", *SMALL)[1]) for _ in range(2)]
    assert runs[0]["key_source"] == "derived from seed" and runs[0]["key_hex"] is None
    assert {k: v for k, v in runs[0].items() if k != "source"} == \
        {k: v for k, v in runs[1].items() if k != "source"}
    code, out, _ = run_cli(capsys, "simulate", *SMALL, "--processes", "2")
    two = json.loads(out)
    assert code == 0 and (two["J_mc"], two["J_e_mc_ci"]) == (runs[0]["J_mc"],
                                                            runs[0]["J_e_mc_ci"])
    code, out, _ = run_cli(capsys, "simulate", *SMALL, "--key", "random")
    rand = json.loads(out)
    assert rand["key_source"] == "random" and rand["J_mc"] != runs[0]["J_mc"]
    code, out, _ = run_cli(capsys, "simulate", *SMALL, "--key", rand["key_hex"])
    assert json.loads(out)["J_mc"] == rand["J_mc"]
    assert json.loads(out)["key_source"] == "given"


def test_cli_text_prints_the_random_key_and_how_to_repeat(capsys):
    code, out, _ = run_cli(capsys, "simulate", *SMALL[:-1], "--key", "random")
    assert code == 0 and "drawn at random" in out
    hexkey = out.split("drawn at random: ")[1].split(";")[0]
    assert f"--seed 5 --key {hexkey}" in out and len(bytes.fromhex(hexkey)) == KEY_BYTES


@pytest.mark.slow
def test_cli_workers_runs_on_dask_with_the_same_numbers(capsys):
    pytest.importorskip("distributed")
    base = json.loads(run_cli(capsys, "simulate", *SMALL)[1])
    code, out, err = run_cli(capsys, "simulate", *SMALL, "--workers", "2")
    assert code == 0 and err == "", err  # no warning line (e.g. a dashboard port in use)
    dask = json.loads(out)
    assert (dask["J_mc"], dask["J_mc_ci"], dask["J_e_mc"]) == (base["J_mc"], base["J_mc_ci"],
                                                               base["J_e_mc"])


def test_cli_scheduler_runs_on_a_running_cluster_with_the_same_numbers(capsys, cluster):
    base = json.loads(run_cli(capsys, "simulate", *SMALL)[1])
    code, out, err = run_cli(capsys, "simulate", *SMALL, "--scheduler",
                             cluster[0].scheduler_address)
    assert code == 0 and err == "", err
    remote = json.loads(out)
    assert (remote["J_mc"], remote["J_e_mc_ci"]) == (base["J_mc"], base["J_e_mc_ci"])


@pytest.mark.slow
@pytest.mark.parametrize("argv, match", [
    (("--workers", "2", "--processes", "2"), "--processes runs on this machine"),
    (("--workers", "0"), "--workers must be an integer >= 1; got 0"),
    (("--scheduler", "tcp://127.0.0.1:1", "--timeout", "inf"),
     "the Dask timeout must be a finite number of seconds above 0; got inf"),
    (("--scheduler", "tcp://127.0.0.1:1", "--timeout", "0.5"),
     "cannot reach the Dask scheduler at 'tcp://127.0.0.1:1' within 0.5 s"),
])
def test_cli_dask_flags_refuse_bad_values_in_one_line(capsys, argv, match):
    from conftest import assert_one_line_error

    code, _, err = run_cli(capsys, "simulate", *SMALL, *argv)
    assert_one_line_error(code, err, match)
