"""Monte Carlo of the whole loop with Gilbert-Elliott channels against the coupled Lyapunov
expectations (docs/theory.md §10.2), and the i.i.d. path unchanged to the bit."""

from __future__ import annotations

import numpy as np
import pytest

from eavesguard.models.expectations.coupled import (
    markov_eaves_error_trace,
    markov_legit_error_trace,
)
from eavesguard.models.expectations.coupled_trajectory import markov_covariance_trajectory
from eavesguard.models.expectations.steady import steady_state
from eavesguard.models.montecarlo.engine import simulate
from eavesguard.models.system.gilbert_elliott import GilbertElliott
from eavesguard.models.system.plant import PlantSpec

from conftest import run_cli

#: (user before, user under attack, eavesdropper): short bursts (mean 2 steps) and long
#: bursts (mean 10 steps) at about the paper's average loss rates.
SHORT = (GilbertElliott(0.1, 0.6, 0.2, 0.5), GilbertElliott(0.4, 0.9, 0.2, 0.5),
         GilbertElliott(0.15, 0.8, 0.1, 0.4))
LONG = (GilbertElliott(0.05, 0.8, 0.025, 0.1), GilbertElliott(0.375, 1.0, 0.025, 0.1),
        GilbertElliott(0.1, 0.9, 0.03, 0.1))

PLANT3 = PlantSpec(A=[[0.7, 0.3, 0.0], [-0.3, 0.7, 0.1], [0.0, 0.0, 0.9]],
                   C=[[1.0, 0.0, 1.0]], Q=np.diag([0.02, 0.01, 0.005]), R=0.05, name="three")


def _run(ss, chains, *, form="innovation", seed=5, paths=3072, steps=700, burn_in=200,
         attack_time=0, mu=0.7):
    means = [c.mean_loss for c in chains]
    return simulate(ss, gamma=means[0], gamma_bar=means[1], gamma_e=means[2], mu=mu,
                    paths=paths, steps=steps, seed=seed, attack_time=attack_time,
                    burn_in=burn_in, form=form, processes=1, markov=chains)


@pytest.mark.parametrize("chains", [SHORT, LONG], ids=["short-bursts", "long-bursts"])
@pytest.mark.parametrize("plant", ["paper", "three"])
def test_monte_carlo_confirms_the_coupled_lyapunov_expectations(paper_ss, chains, plant):
    ss = paper_ss if plant == "paper" else steady_state(PLANT3, "matched")
    r = _run(ss, chains, form="innovation" if plant == "paper" else "direct")
    traj = markov_covariance_trajectory(ss, *chains, mu=0.7, steps=700, attack_time=0)
    J_run, Je_run = traj.mean(200)
    J, J_e = (markov_legit_error_trace(ss, chains[1], 0.7),
              markov_eaves_error_trace(ss, chains[2], 0.7))
    # after the burn-in the run's expectation is the steady state (to far below the error)
    assert abs(J_run - J) < 0.05 * r.J_mc_se and abs(Je_run - J_e) < 0.05 * r.J_e_mc_se
    assert r.J_mc_ci[0] <= J <= r.J_mc_ci[1] or abs(r.J_mc - J) < 3.5 * r.J_mc_se
    assert r.J_e_mc_ci[0] <= J_e <= r.J_e_mc_ci[1] or abs(r.J_e_mc - J_e) < 3.5 * r.J_e_mc_se
    # and the bursts matter: the i.i.d. value at the same average loss is far outside
    from eavesguard.models.expectations.steady import legit_error_trace
    iid = legit_error_trace(ss, chains[1].mean_loss, 0.7)
    if chains is LONG and plant == "paper":
        assert abs(r.J_mc - iid) > 3.5 * r.J_mc_se


def test_transient_through_the_attack_matches_the_step_by_step_expectation(paper_ss):
    r = _run(paper_ss, LONG, attack_time=300, steps=600, burn_in=250)
    J_run, Je_run = markov_covariance_trajectory(paper_ss, *LONG, mu=0.7, steps=600,
                                                 attack_time=300).mean(250)
    assert abs(r.J_mc - J_run) < 3.5 * r.J_mc_se
    assert abs(r.J_e_mc - Je_run) < 3.5 * r.J_e_mc_se


def test_equal_losses_in_both_states_are_the_iid_channel(paper_ss):
    from eavesguard.models.expectations.steady import eaves_error_trace, legit_error_trace
    chains = tuple(GilbertElliott.iid(p, p_gb=0.05, p_bg=0.1) for p in (0.2, 0.5, 0.3))
    r = _run(paper_ss, chains)
    assert abs(r.J_mc - legit_error_trace(paper_ss, 0.5, 0.7)) < 3.5 * r.J_mc_se
    assert abs(r.J_e_mc - eaves_error_trace(paper_ss, 0.3, 0.7)) < 3.5 * r.J_e_mc_se


def test_iid_path_is_unchanged_since_before_markov_channels(paper_ss):
    """Pinned with the code of main before the Markov branch of the loop (commit 1af50bd).

    The same draws give the same errors; the last bits of a mean over 1500 x 240 terms
    depend on the CPU's vector width (numpy sums in SIMD blocks: the pins were made on one
    CPU and differ by 2 ulp on another), so the comparison allows 1e-14 relative.
    """
    pins = {"innovation": ("0x1.12bfa47af5d59p-5", "0x1.5402c7899bf73p-5"),
            "direct": ("0x1.0ffdd452ff103p-5", "0x1.514810fa99f28p-5")}
    for form, (j, je) in pins.items():
        r = simulate(paper_ss, gamma=0.2, gamma_bar=0.5, gamma_e=0.3, mu=0.8, paths=1500,
                     steps=300, seed=11, attack_time=50, burn_in=60, form=form, processes=1)
        assert r.J_mc == pytest.approx(float.fromhex(j), rel=1e-14, abs=0.0)
        assert r.J_e_mc == pytest.approx(float.fromhex(je), rel=1e-14, abs=0.0)


def test_simulate_command_on_the_bursty_example(capsys):
    import json
    code, out, _ = run_cli(capsys, "simulate", "examples/bursty.toml", "--paths", "2048",
                           "--steps", "600", "--json")
    assert code == 0
    res = json.loads(out)
    assert abs(res["J_z"]) < 3.5 and abs(res["J_e_z"]) < 3.5
    assert res["J"] == pytest.approx(0.0333451, rel=1e-5)  # coupled Lyapunov, not Lemma 2
