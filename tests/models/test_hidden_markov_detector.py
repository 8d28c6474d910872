"""The hidden-Markov Shiryaev detector (docs/theory.md §10.3): the filter, its sampled and
exact false alarms against an independent simulation, and the i.i.d. detector under bursts."""

from __future__ import annotations

import numpy as np
import pytest

from eavesguard.design.threshold.hidden_markov import (
    hmm_threshold_design,
    iid_false_alarm_under_bursts,
    simulate_hmm_pre_change,
)
from eavesguard.design.threshold.hidden_markov_exact import hmm_false_alarm_exact
from eavesguard.design.threshold.sampled import clopper_pearson_lower, clopper_pearson_upper
from eavesguard.models.base.errors import SpecError
from eavesguard.models.detection.hidden_markov import (
    bursty_arrivals,
    hmm_detector_model,
    hmm_log_odds,
)
from eavesguard.models.detection.shiryaev import shiryaev_log_odds
from eavesguard.models.system.channels import ChannelSpec
from eavesguard.models.system.gilbert_elliott import GilbertElliott
from eavesguard.models.system.spec import DetectorSpec

from conftest import run_cli

BEFORE = GilbertElliott(0.05, 0.8, 0.05, 0.2)  # bad share 0.2, bursts of 5, mean loss 0.2
AFTER = GilbertElliott(0.375, 1.0, 0.05, 0.2)  # the jammer blocks the bad state: mean 0.5
KAPPA, STEPS = 1e-3, 150


def reference_log_odds(lam: np.ndarray, before, after, kappa) -> np.ndarray:
    """Forward algorithm on the explicit 4-state chain (c, s), in probability space."""
    P0, P1 = before.transition_matrix, after.transition_matrix
    T = np.zeros((4, 4))
    T[:2, :2], T[:2, 2:], T[2:, 2:] = (1 - kappa) * P0, kappa * P1, P1
    loss = np.concatenate([before.losses, after.losses])
    alpha = np.tile(np.concatenate([before.stationary, [0, 0]]), (lam.shape[0], 1))
    out = np.empty(lam.shape)
    for k in range(lam.shape[1]):
        e = np.where(lam[:, k:k + 1], 1 - loss, loss)
        alpha = (alpha @ T) * e
        alpha /= alpha.sum(axis=1, keepdims=True)
        out[:, k] = np.log(alpha[:, :2].sum(1)) - np.log(alpha[:, 2:].sum(1))
    return out


def sojourn_arrivals(rng, chain, paths, steps) -> np.ndarray:
    """Arrivals from state sequences built of geometric sojourns (not step by step)."""
    lam = np.empty((paths, steps), dtype=bool)
    for i in range(paths):
        bad = rng.random() < chain.stationary[1]
        states = []
        while len(states) < steps + 1:
            leave = chain.p_bg if bad else chain.p_gb
            stay = rng.geometric(leave) if leave > 0 else steps + 1  # steps in this state
            states += [bad] * stay
            bad = not bad
        s = np.array(states[1:steps + 1])
        lam[i] = rng.random(steps) >= np.where(s, chain.loss_bad, chain.loss_good)
    return lam


def test_iid_chains_reduce_to_the_iid_recursion():
    b, a = GilbertElliott.iid(0.2, p_gb=0.1, p_bg=0.3), GilbertElliott.iid(0.5, p_gb=0.1,
                                                                            p_bg=0.3)
    lam = bursty_arrivals(np.random.default_rng(1), b, a, paths=4, steps=400, attack_time=200)
    L = hmm_log_odds(lam.astype(int), hmm_detector_model(b, a, kappa=1e-6))
    ref = shiryaev_log_odds(lam.astype(int), gamma=0.2, gamma_bar=0.5, kappa=1e-6)
    assert np.max(np.abs(L - ref)) < 1e-10 * np.max(np.abs(ref))


def test_log_space_filter_equals_the_explicit_forward_algorithm():
    lam = bursty_arrivals(np.random.default_rng(2), BEFORE, AFTER, paths=50, steps=300,
                          attack_time=150)
    L = hmm_log_odds(lam.astype(int), hmm_detector_model(BEFORE, AFTER, kappa=KAPPA))
    assert np.allclose(L, reference_log_odds(lam, BEFORE, AFTER, KAPPA), rtol=1e-9, atol=1e-9)
    # tiny kappa: the log-space filter stays finite where 1 - M underflows in probability space
    L_tiny = hmm_log_odds(lam[:3].astype(int), hmm_detector_model(BEFORE, AFTER, kappa=1e-300))
    assert np.all(np.isfinite(L_tiny)) and L_tiny.max() > 600


@pytest.mark.slow
def test_sampled_exact_and_independent_false_alarms_agree():
    model = hmm_detector_model(BEFORE, AFTER, kappa=KAPPA)
    run = simulate_hmm_pre_change(model, paths=40_000, steps=STEPS,
                                  rng=np.random.default_rng(7))
    lam = sojourn_arrivals(np.random.default_rng(8), BEFORE, 6_000, STEPS)
    ref_min = reference_log_odds(lam, BEFORE, AFTER, KAPPA).min(axis=1)
    for h in (0.2, 0.5):
        c = np.log(h / (1 - h))
        exact = hmm_false_alarm_exact(model, h, steps=STEPS, grid=(9, 9, 200))
        n_s, n_r = int(run.sample.false_alarms(h)), int((ref_min <= c).sum())
        for count, n in ((n_s, 40_000), (n_r, 6_000)):  # 99.8 % two-sided intervals
            lo = clopper_pearson_lower(count, n, 0.999) - 3 * exact.error
            hi = clopper_pearson_upper(count, n, 0.999) + 3 * exact.error
            assert lo <= exact.pfa <= hi, (h, count / n, exact)
        assert 0 < exact.error < 0.05 * exact.pfa


def test_iid_detector_false_alarms_under_bursts_are_measured():
    det = DetectorSpec(kappa=KAPPA, attack_time=STEPS + 1, horizon=STEPS + 50, pfa=0.02,
                       paths=6_000, seed=3)
    bursty = iid_false_alarm_under_bursts(det, ChannelSpec(BEFORE.to_dict(), AFTER.to_dict(),
                                                           0.3))
    assert bursty.designed_upper <= 0.02
    assert bursty.measured_lower > 5 * bursty.designed_upper  # bursts look like attacks
    # the same measurement with i.i.d. losses recovers the design: it is not assumed
    iid = ChannelSpec(GilbertElliott.iid(0.2, p_gb=0.05, p_bg=0.2).to_dict(),
                      GilbertElliott.iid(0.5, p_gb=0.05, p_bg=0.2).to_dict(), 0.3)
    same = iid_false_alarm_under_bursts(det, iid)
    assert same.measured_lower <= same.designed_upper and same.measured_upper >= same.designed_pfa


def test_hmm_design_meets_the_target_and_the_exact_method_agrees():
    det = DetectorSpec(kappa=KAPPA, attack_time=STEPS + 1, horizon=STEPS + 60, pfa=0.05,
                       paths=8_000, seed=4)
    ch = ChannelSpec(BEFORE.to_dict(), AFTER.to_dict(), 0.3)
    sampled = hmm_threshold_design(det, ch, iid_check=False)
    assert sampled.design.pfa_upper <= 0.05 and sampled.design.delay.mean > 0
    exact = hmm_threshold_design(det, ch, method="exact", grid=(7, 7, 100), iid_check=False)
    assert exact.design.pfa == pytest.approx(0.05, abs=3e-3 + 3 * exact.exact.error)
    assert exact.design.h > sampled.design.h  # no sampling margin: a larger threshold


def test_interval_chain_needs_a_point_for_the_filter():
    with pytest.raises(SpecError, match="has interval probabilities; the detector needs"):
        hmm_detector_model(GilbertElliott([0.0, 0.1], 0.8, 0.05, 0.2), AFTER, kappa=KAPPA)


def test_threshold_command_with_bursty_channels(capsys):
    code, out, _ = run_cli(capsys, "threshold", "examples/bursty.toml", "--paths", "3000",
                           "--json")
    assert code == 0
    import json
    res = json.loads(out)
    assert res["hidden_markov"]["detector"] == "hidden-markov" and res["pfa_upper"] <= 0.01
    iid = res["hidden_markov"]["iid"]
    assert iid["measured_lower"] > 10 * iid["designed_upper"]


def test_in_loop_hidden_markov_alarm_matches_the_threshold_design(paper_ss):
    """The loop's alarm with bursty channels is the hidden-Markov detector: its false-alarm
    fraction in a Monte Carlo of the whole loop agrees with the design's exact value."""
    from eavesguard.models.montecarlo.engine import simulate

    model = hmm_detector_model(BEFORE, AFTER, kappa=KAPPA)
    h = 0.3
    exact = hmm_false_alarm_exact(model, h, steps=STEPS, grid=(9, 9, 200))
    eav = GilbertElliott(0.1, 0.9, 0.1, 0.3)
    r = simulate(paper_ss, gamma=BEFORE.mean_loss, gamma_bar=AFTER.mean_loss,
                 gamma_e=eav.mean_loss, mu=0.8, paths=6144, steps=STEPS + 60, seed=9,
                 attack_time=STEPS + 1, detector="shiryaev", h=h, kappa=KAPPA,
                 markov=(BEFORE, AFTER, eav), processes=1)
    n, fa = r.detection.paths, r.detection.false_alarms
    lo = clopper_pearson_lower(fa, n, 0.999) - 3 * exact.error
    hi = clopper_pearson_upper(fa, n, 0.999) + 3 * exact.error
    assert lo <= exact.pfa <= hi, (fa / n, exact)
    assert r.detection.detected > 0.5 * n  # the jammer is found after the attack
