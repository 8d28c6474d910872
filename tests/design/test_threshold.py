"""Tests of design/threshold*.py: exact grid vs enumeration, sampled vs exact within
Clopper-Pearson bounds, the designed h in an independent re-simulation, delays, the
Bayes criterion under the prior, and the numbers quoted in examples/README.md."""

from __future__ import annotations

import itertools
import json
import math
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.special import logit

from eavesguard.design.threshold.bayes import (
    bayes_false_alarm,
    bayes_risk_curve,
    minimise_bayes_risk,
)
from eavesguard.design.threshold.design import (
    clopper_pearson_lower,
    clopper_pearson_upper,
    false_alarm_curve,
    simulate_pre_change,
    threshold_design,
)
from eavesguard.design.threshold.exact import bayes_passage, first_passage, log_odds_distribution
from eavesguard.models.base.errors import InfeasibleDesignError, SpecError
from eavesguard.models.detection.shiryaev import DetectorParameters, shiryaev_log_odds
from eavesguard.models.system.spec import DetectorSpec, load_spec, paper_example_path

PAPER = dict(gamma=0.2, gamma_bar=0.3)
#: Two-sided intervals from one-sided bounds at this confidence: ~5 sigma, cannot fail
#: "occasionally".
CONF = 1 - 3e-7


@pytest.fixture(scope="module")
def paper_detector() -> DetectorSpec:
    return load_spec(paper_example_path("paper_detection.toml")).detector


def _enumerate_alarm_pmf(params, c, change_time, steps):
    """P(tau = k) by summing over all 2^steps observation sequences (independent of the grid)."""
    seqs = np.array(list(itertools.product([0, 1], repeat=steps)))
    L = shiryaev_log_odds(seqs, gamma=params.gamma, gamma_bar=params.gamma_bar,
                          kappa=params.kappa)
    k = np.arange(1, steps + 1)
    q = np.where(k < change_time, 1 - params.gamma, 1 - params.gamma_bar)
    prob = np.prod(np.where(seqs == 1, q, 1 - q), axis=1)
    hit = L <= c
    first = np.where(hit.any(axis=1), np.argmax(hit, axis=1), -1)
    return np.array([prob[first == j].sum() for j in range(steps)])


@pytest.mark.parametrize("gamma, gamma_bar, kappa, h, change_time", [
    (0.2, 0.3, 0.05, 0.5, 13),     # pre-change only (false alarms)
    (0.2, 0.5, 0.02, 0.3, 5),      # change at k = 5 (delays)
    (0.1, 0.6, 0.1, 0.05, 3),
])
def test_exact_grid_matches_enumeration_of_all_sequences(gamma, gamma_bar, kappa, h,
                                                         change_time):
    params = DetectorParameters(gamma, gamma_bar, kappa)
    c, steps = float(logit(h)), 12
    ref = _enumerate_alarm_pmf(params, c, change_time, steps)
    got = first_passage(params, c, change_time=change_time, steps=steps, grid=8192)
    # Observed largest errors on 8192 cells: 1.4e-5, 1.8e-5 and 1e-16 for the three cases
    # (4096 cells: 1.2e-4, 2.8e-5, 1.2e-5), so 5e-5 is honest and still tells grids apart.
    assert_allclose(got.alarm_pmf, ref, rtol=0, atol=5e-5)
    assert_allclose(got.alarm_pmf.sum() + got.survival, 1.0, rtol=0, atol=1e-12)
    assert ref.sum() > 0.05          # the case exercises alarms


@pytest.mark.slow
def test_stated_grid_errors_are_honest_against_enumeration():
    """pfa_error and delay_mean_error are estimates (N vs N/2, N/4 cells), not bounds; the
    true error against all 2^13 sequences must stay within 10x of them (seen: within 1.4x)."""
    worst_pfa = worst_mean = 0.0
    for gamma, gamma_bar, kappa in ((0.2, 0.3, 0.05), (0.2, 0.5, 0.02), (0.1, 0.6, 0.1)):
        params = DetectorParameters(gamma, gamma_bar, kappa)
        for h in (0.03, 0.1, 0.2, 0.3, 0.5):
            for attack_time in (13, 5):
                ref = _enumerate_alarm_pmf(params, float(logit(h)), attack_time, 13)
                d = threshold_design(DetectorSpec(kappa=kappa, attack_time=attack_time,
                                                  horizon=14, h=h),
                                     gamma=gamma, gamma_bar=gamma_bar, method="exact")
                fa = ref[:attack_time - 1].sum()
                err = abs(d.pfa - fa)
                assert err <= 10 * d.pfa_error + 1e-12, (gamma, h, attack_time, err)
                worst_pfa = max(worst_pfa, err)
                pmf = ref[attack_time - 1:] / (1 - fa)
                if attack_time == 5 and pmf.sum() > 0:
                    mean = np.arange(pmf.size) @ pmf / pmf.sum()
                    err = abs(d.delay.mean - mean)
                    assert err <= 10 * d.delay_mean_error + 1e-12, (gamma, h, err)
                    worst_mean = max(worst_mean, err)
    assert worst_pfa > 1e-5 and worst_mean > 5e-4       # the check is not vacuous


@pytest.mark.slow
def test_sampled_and_exact_false_alarm_curves_agree(paper_detector):
    h = np.array([0.3, 0.6, 0.9, 0.99])
    sampled = false_alarm_curve(h, **PAPER, kappa=5e-6, attack_time=700, paths=20_000, seed=3,
                                confidence=CONF)
    exact = false_alarm_curve(h, **PAPER, kappa=5e-6, attack_time=700, method="exact")
    assert np.all(exact.pfa_error < 0.01 * exact.pfa + 1e-5)
    assert np.all(sampled.pfa_lower <= exact.pfa + exact.pfa_error)
    assert np.all(exact.pfa - exact.pfa_error <= sampled.pfa_upper)
    assert np.all(np.diff(exact.pfa) > 0) and exact.pfa[-1] > 0.1    # a real curve
    # The same seed reproduces the threshold design's sample (one simulation, all h).
    design = threshold_design(paper_detector, **PAPER, h=0.9, paths=20_000, seed=3)
    assert design.false_alarms == round(sampled.pfa[2] * 20_000)


def test_other_channel_sampled_vs_exact():
    sampled = false_alarm_curve(np.array([0.05, 0.2]), gamma=0.1, gamma_bar=0.4, kappa=0.01,
                                attack_time=150, paths=10_000, seed=8, confidence=CONF)
    exact = false_alarm_curve(np.array([0.05, 0.2]), gamma=0.1, gamma_bar=0.4, kappa=0.01,
                              attack_time=150, method="exact")
    assert np.all(sampled.pfa_lower <= exact.pfa + exact.pfa_error)
    assert np.all(exact.pfa - exact.pfa_error <= sampled.pfa_upper)
    assert exact.pfa[0] > 0.005


@pytest.mark.slow
def test_designed_h_meets_target_in_independent_resimulation(paper_detector):
    target = 0.05
    d = threshold_design(paper_detector, **PAPER, pfa=target, paths=4000, seed=1)
    assert d.target_pfa == target and d.pfa_upper <= target
    # Largest h: one more false alarm would break the bound.
    assert clopper_pearson_upper(d.false_alarms + 1, 4000, d.confidence) > target
    params = DetectorParameters(0.2, 0.3, 5e-6)
    rng = np.random.default_rng(np.random.SeedSequence(987654))
    fresh = simulate_pre_change(params, paths=20_000, steps=699, rng=rng)
    count = int(fresh.false_alarms(d.h))
    assert clopper_pearson_lower(count, 20_000, CONF) <= target
    assert count / 20_000 > target / 3               # and the design is not vacuous
    # The exact method agrees: the true PFA at the sampled design is within the target.
    ex = threshold_design(paper_detector, **PAPER, h=d.h, method="exact")
    assert ex.pfa <= target


def test_exact_design_solves_for_the_target(paper_detector):
    d = threshold_design(paper_detector, **PAPER, pfa=0.01, method="exact")
    assert_allclose(d.pfa, 0.01, rtol=1e-6)
    assert d.pfa_upper is None and d.paths is None and d.confidence is None
    assert d.pfa_error < 1e-4
    check = first_passage(DetectorParameters(0.2, 0.3, 5e-6), float(logit(d.h)),
                          change_time=700, steps=699, grid=2 * d.grid)
    assert_allclose(check.alarm_pmf.sum(), 0.01, rtol=0, atol=3 * d.pfa_error + 1e-6)


def test_sampled_delay_matches_exact_delay(paper_detector):
    det = replace(paper_detector, paths=4000, seed=5)
    s = threshold_design(det, **PAPER)               # h = 3e-3 from the spec
    e = threshold_design(det, **PAPER, method="exact")
    assert s.h == e.h == 3e-3
    assert abs(s.delay.mean - e.delay.mean) < 5 * s.delay.mean_stderr + e.delay_mean_error
    for q in ("median", "p10", "p90"):
        assert abs(getattr(s.delay, q) - getattr(e.delay, q)) < 30
    assert s.delay_samples.size + round(s.delay.never * 4000) == 4000 - s.false_alarms
    assert_allclose(s.delay_pmf.sum() + s.delay.never, 1.0, rtol=1e-12)
    assert_allclose(e.delay_pmf.sum() + e.delay.never, 1.0, rtol=1e-9)
    sd = math.sqrt(e.delay.never * (1 - e.delay.never) / 4000)
    assert abs(s.delay.never - e.delay.never) < 5 * sd + 1e-3
    out = json.loads(json.dumps(s.to_dict(), allow_nan=False))
    assert "delay_samples" not in out and out["delay"]["median"] == s.delay.median


@pytest.mark.parametrize("method", ["sampled", "exact"])
def test_delay_is_undefined_when_every_path_false_alarms(paper_detector, method):
    # h = 0.999999 is above the largest reachable posterior: alarm at k = 1 on every path
    # (sampled) and with all the mass (exact), so nothing is left to condition on.
    d = threshold_design(paper_detector, **PAPER, h=0.999999, method=method, paths=1000)
    assert d.pfa == 1.0
    assert d.delay.never is None and d.delay.undefined
    assert (d.delay.mean, d.delay.median, d.delay.p10, d.delay.p90) == (None,) * 4
    assert d.delay.false_alarm == 1.0 and d.delay_pmf.size == 0
    out = json.loads(json.dumps(d.to_dict(), allow_nan=False))
    assert out["delay"]["never"] is None and "undefined" in out["delay"]["conditioning"]


def test_delay_statistics_from_empty_and_undetected_sets():
    from eavesguard.design.threshold.sampled import delay_from_pmf, delay_from_samples

    none = np.zeros(0, dtype=np.int64)
    assert delay_from_samples(none, 0, 5, 5).never is None           # all false alarms
    undetected = delay_from_samples(none, 3, 2, 5)                   # 3 clean, none detected
    assert undetected.never == 1.0 and undetected.mean is None
    assert_allclose(undetected.false_alarm, 0.4, rtol=1e-15)
    assert delay_from_pmf(None, None, 1.0).never is None
    assert delay_from_pmf(np.zeros(4), 1.0, 0.5).never == 1.0


def test_bayes_bound_holds_under_the_prior():
    curve = bayes_false_alarm(0.1, **PAPER, kappa=0.01, paths=3000, horizon=2500, seed=4,
                              confidence=CONF)
    assert curve.unknown[0] == 0 and curve.undetected[0] == 0    # no truncation left
    assert curve.pfa_lower[0] <= 0.1                             # P(tau < Lambda) <= h
    assert curve.pfa[0] > 0.05                                   # and the bound is tight-ish
    # Truncation reporting: a short horizon leaves unknown paths, counted in the upper bound.
    short = bayes_false_alarm(0.1, **PAPER, kappa=0.01, paths=500, horizon=50, seed=4)
    assert short.unknown[0] > 0.4 and short.pfa_upper[0] > short.pfa[0] + 0.3


@pytest.mark.slow
def test_bayes_simulation_matches_exact_prior_propagation():
    h = np.array([0.02, 0.1, 0.4])
    sim = bayes_risk_curve(h, **PAPER, kappa=0.01, paths=3000, horizon=2500, seed=12)
    params = DetectorParameters(0.2, 0.3, 0.01)
    for i, v in enumerate(h):
        ex = bayes_passage(params, float(logit(v)), horizon=2500, grid=4096)
        assert ex.pfa <= v                                       # Shiryaev bound, no sampling
        assert ex.unknown < 1e-9 and ex.undetected < 1e-9
        sd = math.sqrt(ex.pfa * (1 - ex.pfa) / 3000)
        assert abs(sim.pfa[i] - ex.pfa) < 5 * sd + 1e-3
        assert abs(sim.mean_delay[i] - ex.mean_delay) < 5 * sim.delay_stderr[i] + 0.1


def test_bayes_risk_curve_structure_and_minimum():
    h = np.geomspace(1e-4, 0.9, 25)
    curve = bayes_risk_curve(h, **PAPER, kappa=0.01, paths=1500, horizon=2500, seed=6,
                             cost=1e-3)
    # Common random numbers: per path tau(h) is non-increasing in h.
    assert np.all(np.diff(curve.pfa) >= 0) and np.all(np.diff(curve.mean_delay) <= 0)
    assert_allclose(curve.risk, 1e-3 * curve.mean_delay + curve.pfa, rtol=1e-14)
    best = minimise_bayes_risk(1e-3, **PAPER, kappa=0.01, paths=1500, horizon=2500, seed=6,
                               h_grid=h)
    assert best.risk == curve.risk.min()
    assert 1e-4 < best.h < 0.9                                   # an interior minimum
    assert best.risk < curve.risk[0] - 0.02 and best.risk < curve.risk[-1] - 0.1
    with pytest.raises(SpecError, match="cost c must be a finite number > 0; got -1"):
        minimise_bayes_risk(-1, **PAPER, kappa=0.01, paths=10, horizon=10, seed=0)


@pytest.mark.parametrize("kw, err, match", [
    (dict(pfa=1.5), SpecError, r"pfa must be in \(0, 1\); got 1.5"),
    (dict(pfa=0.0), SpecError, r"pfa must be in \(0, 1\); got 0"),
    (dict(pfa=0.1, h=0.1), SpecError, "give pfa .* or h .*, not both"),
    (dict(pfa=0.01, method="grid"), SpecError, "method must be one of 'sampled', 'exact'"),
    (dict(pfa=1e-4, paths=1000), InfeasibleDesignError,
     r"paths = 1000 is too few for pfa = 0.0001 .* use paths >= 29956"),
    (dict(h=0.1, gamma_bar=0.2), SpecError, "gamma_bar must be greater than"),
])
def test_bad_design_input(kw, err, match):
    det = DetectorSpec(kappa=5e-6, attack_time=50, horizon=100)
    args = dict(gamma=0.2, gamma_bar=0.3) | kw
    with pytest.raises(err, match=match):
        threshold_design(det, **args)


@pytest.mark.parametrize("det, kw, match", [
    (dict(horizon=2_000_000_000), dict(method="exact"),
     r"detector.horizon = 2000000000 is beyond the limit of 1e\+07 steps per path "
     r".*use detector.horizon <= 10000000"),
    (dict(horizon=2_000_000_000), dict(method="sampled"), r"detector.horizon = 2000000000 is"),
    (dict(horizon=3_000_000), dict(method="exact"),
     r"exact method on 8192 cells over detector.horizon = 3000000 needs about 4.3e\+10 grid "
     r"cell-steps, beyond the limit of 1e\+10 .*reduce detector.horizon"),
    (dict(horizon=600_000, attack_time=500_000), dict(method="exact", pfa=0.01),
     r"needs about 4.1e\+10 grid cell-steps"),           # the root search counts
    (dict(horizon=2000), dict(paths=6_000_000),
     r"paths x detector.horizon = 6000000 x 2000 = 1.2e\+10 path-steps is beyond the limit "
     r"of 1e\+10 .*reduce paths or detector.horizon, or use method = 'exact'"),
    (dict(horizon=2000, paths=6_000_000), {}, r"detector.paths x detector.horizon = 6000000"),
    (dict(horizon=200), dict(paths=20_000_000),
     r"paths = 20000000 is beyond the limit of 1e\+07 sampled paths .*use paths <= 10000000"),
])
def test_size_limits_refused_before_any_work(det, kw, match):
    spec = DetectorSpec(kappa=5e-6, attack_time=det.pop("attack_time", 100), h=0.1, **det)
    with pytest.raises(SpecError, match=match):
        threshold_design(spec, **PAPER, **kw)


def test_size_limits_of_curves_and_bayes():
    with pytest.raises(SpecError, match=r"attack_time = 20000000 is beyond the limit"):
        false_alarm_curve(np.array([0.1]), **PAPER, kappa=5e-6, attack_time=20_000_000)
    with pytest.raises(SpecError, match=r"over attack_time = 800000 needs about 2.3e\+10"):
        false_alarm_curve(np.array([0.1, 0.2]), **PAPER, kappa=5e-6, attack_time=800_000,
                          method="exact")
    with pytest.raises(SpecError, match=r"paths x horizon = 100000 x 1000000 = 1e\+11"):
        bayes_false_alarm(0.1, **PAPER, kappa=5e-6, paths=100_000, horizon=1_000_000, seed=0)
    # Within the limits the same kind of call runs (a cheap coarse grid here).
    ok = threshold_design(DetectorSpec(kappa=5e-6, attack_time=50, horizon=10_000, h=0.1),
                          **PAPER, method="exact", grid=64)
    assert ok.horizon == 10_000 and ok.delay.never is not None


def test_neither_pfa_nor_h_and_short_attack_time():
    with pytest.raises(SpecError, match=r"no threshold: give pfa .* in \[detector\], or --pfa"):
        threshold_design(DetectorSpec(), **PAPER)
    with pytest.raises(SpecError, match="attack_time must be >= 2"):
        threshold_design(DetectorSpec(attack_time=1, h=0.1), **PAPER)


# --- the numbers quoted in examples/README.md ----------------------------------------------

README = Path(__file__).resolve().parents[2] / "examples" / "README.md"


def _quoted() -> dict[str, float]:
    """Rows '| key | value |' of the machine-checked table in examples/README.md."""
    text = README.read_text(encoding="utf-8")
    block = text.split("<!-- checked-numbers -->")[1]
    rows = re.findall(r"^\| `([a-z_0-9]+)` \| ([-0-9.e]+) \|", block, flags=re.M)
    return {k: float(v) for k, v in rows}


def _prose() -> str:
    """The README's detection section with line breaks folded into spaces."""
    text = README.read_text(encoding="utf-8")
    return " ".join(text.split("## The detection example (paper_detection.toml)")[1].split())


def _sci(x: float, digits: int) -> str:
    """``x`` as the README prints it: ``1.8e-4``, ``3e-6`` (``digits`` significant)."""
    mant, exp = f"{x:.{digits - 1}e}".split("e")
    return f"{mant}e{int(exp)}"


@pytest.mark.slow
def test_readme_numbers_are_current(paper_detector):
    q = _quoted()
    text = _prose()
    assert {"exact_pfa", "exact_delay_mean", "exact_delay_median", "exact_delay_p10",
            "exact_delay_p90", "exact_never", "exact_p_delay_le_79", "sampled_paths",
            "sampled_delay_median", "sampled_delay_p10", "sampled_delay_p90", "sampled_never",
            "log_odds_699_median", "log_odds_699_p10", "log_odds_699_p90", "exact_pfa_h_082",
            "exact_h_pfa_001"} <= set(q)
    e = threshold_design(paper_detector, **PAPER, method="exact")
    assert_allclose(e.pfa, q["exact_pfa"], rtol=0.01)
    assert_allclose(e.delay.mean, q["exact_delay_mean"], rtol=0, atol=0.005)
    for key in ("median", "p10", "p90"):
        assert getattr(e.delay, key) == q[f"exact_delay_{key}"]
    assert_allclose(e.delay.never, q["exact_never"], rtol=0.01)
    assert_allclose(e.delay_pmf[:80].sum(), q["exact_p_delay_le_79"], rtol=0.01)
    at01 = threshold_design(paper_detector, **PAPER, h=0.1, method="exact")
    assert_allclose(at01.pfa, q["exact_pfa_h_01"], rtol=1e-3)
    d3 = threshold_design(paper_detector, **PAPER, pfa=1e-3, method="exact")
    assert_allclose(d3.h, q["exact_h_pfa_0001"], rtol=2e-4)
    assert d3.delay.median == q["exact_median_pfa_0001"]
    at082 = threshold_design(paper_detector, **PAPER, h=0.82, method="exact")
    assert_allclose(at082.pfa, q["exact_pfa_h_082"], rtol=1e-3)
    d2 = threshold_design(paper_detector, **PAPER, pfa=1e-2, method="exact")
    assert_allclose(d2.h, q["exact_h_pfa_001"], rtol=2e-4)
    # The prose: delay figures, and the false-alarm probabilities to printed precision.
    assert (f"median **{e.delay.median:g}** and 10%-90% range "
            f"**{e.delay.p10:g}-{e.delay.p90:g}**") in text
    p79 = e.delay_pmf[:80].sum()
    assert f"probability about **{_sci(p79, 1)}** (roughly one run in " \
           f"{round(1 / p79, -3):,.0f})" in text
    assert (f"probability is {_sci(e.pfa, 1)} at `h = 3e-3`, {_sci(at01.pfa, 2)} at `h = 0.1`, "
            f"{_sci(1e-3, 1)} at `h = {d3.h:.2f}` and {_sci(at082.pfa, 1)} at "
            f"`h = {d2.h:.2f}`") in text
    assert f"with probability {(1 - at01.pfa) ** 1000:.2f} (`(1 - {_sci(at01.pfa, 2)})^1000`)" \
        in text
    assert f"median delay is {d3.delay.median:g} instead of {e.delay.median:g}" in text
    # The quoted sampled run itself (100,000 paths, seed 2024): every printed figure.
    n = int(q["sampled_paths"])
    s = threshold_design(replace(paper_detector, paths=n, seed=2024), **PAPER)
    assert s.false_alarms == q["sampled_false_alarms"] == 0
    assert f"(95% upper bound {s.pfa_upper:.1e})" in README.read_text(encoding="utf-8")
    assert f"{s.delay.mean:.2f}" == f"{q['sampled_delay_mean']:.2f}"
    assert f"(s.e. {s.delay.mean_stderr:.2f})" in README.read_text(encoding="utf-8")
    for key in ("median", "p10", "p90"):
        assert getattr(s.delay, key) == q[f"sampled_delay_{key}"]
    assert f"{s.delay.never:.3g}" == f"{q['sampled_never']:.3g}"
    assert (f"seed 2024) gives median {s.delay.median:g}, p10 {s.delay.p10:g}, p90 "
            f"{s.delay.p90:g} and \"never\" {s.delay.never:.3g}") in text
    # The log-odds just before the attack: L_699 after the 699 pre-change observations.
    params = DetectorParameters(0.2, 0.3, 5e-6)
    dist = log_odds_distribution(params, 699, lower=-20.0)
    assert dist.below < 1e-9                                   # nothing lost below the grid
    quant = {lv: dist.quantile(lv) for lv in (0.1, 0.5, 0.9)}
    for lv, key in ((0.1, "p10"), (0.5, "median"), (0.9, "p90")):
        assert f"{quant[lv]:.2f}" == f"{q[f'log_odds_699_{key}']:.2f}"
    # ... and an independent simulation agrees within 5-sigma order-statistic intervals.
    m = 20_000
    sim = np.sort(simulate_pre_change(params, paths=m, steps=699,
                                      rng=np.random.default_rng(77)).final_log_odds)
    for lv, v in quant.items():
        half = 5 * math.sqrt(lv * (1 - lv) * m)
        lo, hi = sim[int(lv * m - half)], sim[int(lv * m + half)]
        assert lo - 0.005 <= v <= hi + 0.005, (lv, lo, v, hi)
    assert (f"median **{quant[0.5]:.2f}** (10%-90%: **{quant[0.1]:.2f}-{quant[0.9]:.2f}**"
            in text)
    # The explanation's constants: KL divergences, the balance point, the distance.
    kl0 = 0.8 * math.log(0.8 / 0.7) + 0.2 * math.log(0.2 / 0.3)          # KL(f0 || f1)
    kl1 = 0.7 * math.log(0.7 / 0.8) + 0.3 * math.log(0.3 / 0.2)          # KL(f1 || f0)
    first = math.log((1 - 5e-6) / 5e-6) + math.log(0.8 / 0.7)           # L_1, received
    assert_allclose(float(shiryaev_log_odds(np.ones(1), **PAPER, kappa=5e-6)[0]), first,
                    rtol=1e-12)
    c = float(logit(3e-3))
    gap = quant[0.5] - c
    for phrase in (f"log-odds {first:.1f} after a first received packet",
                   f"`KL(f0 || f1) = {kl0:.3f}`", f"`KL(f1 || f0) = {kl1:.3f}`",
                   f"`L = log({kl0:.3f} / kappa) = {math.log(kl0 / 5e-6):.1f}`",
                   f"covering the {gap:.2f} from the median down to "
                   f"`log(h / (1 - h)) = {c:.2f}` takes about {round(gap / kl1, -1):.0f} steps",
                   f"so the median delay is {e.delay.median:g}"):
        assert phrase in text, phrase


def test_readme_moving_average_false_alarm_rate():
    from eavesguard.models.detection.shiryaev import channel_outcomes, moving_average_stopping_times

    q = _quoted()["ma_false_alarm"]
    lam = channel_outcomes(np.random.default_rng(21), **PAPER, paths=2000, steps=699)
    tau = moving_average_stopping_times(lam, 100, 0.75)
    rate = float(np.mean(tau >= 1))
    assert abs(rate - q) < 5 * math.sqrt(q * (1 - q) / 2000) + 0.005
    assert f"on about {round(100 * q)}% of paths" in _prose()
