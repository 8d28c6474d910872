"""Monte Carlo of the whole loop (models/montecarlo/) against the analytic results.

Reference values are independent computations: Lemmas 2-3 as fixed points
(models.expectations) and the finite-horizon recursion (models.trajectory).
Bands are 4.5 standard errors of the Monte Carlo estimate (a fixed seed, so a
pass is reproducible; a wrong formula shifts the estimate by many standard
errors, which the "wrong mu" checks show).
"""

import json

import numpy as np
import pytest
from scipy.stats import norm, t

from eavesguard.models.base.errors import SpecError
from eavesguard.models.detection.shiryaev import shiryaev_posterior, stopping_times
from eavesguard.models.expectations.steady import eaves_error_trace, legit_error_trace, steady_state
from eavesguard.models.expectations.trajectory import expected_covariance_trajectory
from eavesguard.models.montecarlo.engine import simulate, simulate_spec
from eavesguard.models.montecarlo.limits import check_run_size, run_memory_bytes
from eavesguard.models.system.channels import ChannelSpec
from eavesguard.models.system.indicator import KeyedIndicator
from eavesguard.models.system.spec import parse_spec

from conftest import random_stable_plant

KEY = "0123456789abcdef" * 4
Z = 4.5
CH = {"gamma": 0.2, "gamma_bar": 0.5, "gamma_e": 0.3}


def assert_within(estimate, se, reference, z=Z):
    assert abs(estimate - reference) <= z * se, (estimate, reference, (estimate - reference) / se)


def assert_outside(estimate, se, reference, z=Z):
    assert abs(estimate - reference) > z * se


@pytest.mark.parametrize("noise", ["paper", "matched"])
@pytest.mark.parametrize("form", ["innovation", "direct"])
def test_steady_state_paper_plant_matches_lemmas_2_3(paper_plant, noise, form):
    ss = steady_state(paper_plant, noise)
    mu = 0.8
    r = simulate(ss, **CH, mu=mu, paths=4096, steps=500, seed=11, burn_in=100, key=KEY,
                 form=form)
    assert r.form == form
    assert_within(r.J_mc, r.J_mc_se, legit_error_trace(ss, 0.5, mu))
    assert_within(r.J_e_mc, r.J_e_mc_se, eaves_error_trace(ss, 0.3, mu))
    # the interval is tight enough to reject a wrong mu
    assert_outside(r.J_mc, r.J_mc_se, legit_error_trace(ss, 0.5, mu - 0.05))
    assert_outside(r.J_e_mc, r.J_e_mc_se, eaves_error_trace(ss, 0.3, mu - 0.05))
    lo, hi = r.J_mc_ci
    half_width_z = (hi - lo) / 2 / r.J_mc_se
    assert abs(half_width_z - t.ppf(0.975, 4095)) < 1e-9  # Student t, paths - 1 dof


def test_few_paths_use_the_student_t_quantile(paper_ss):
    r = simulate(paper_ss, **CH, mu=0.8, paths=5, steps=60, seed=3, burn_in=10, key=KEY)
    q = t.ppf(0.975, 4)
    assert q > 2.7  # 1.96 would cover only ~88 % with 5 paths
    assert r.ci_quantile == pytest.approx(q, rel=1e-12, abs=0) and r.ci_note is None
    for mc, se, ci in ((r.J_mc, r.J_mc_se, r.J_mc_ci), (r.J_e_mc, r.J_e_mc_se, r.J_e_mc_ci)):
        np.testing.assert_allclose(ci, (mc - q * se, mc + q * se), rtol=1e-12, atol=0)
    d = r.to_dict(series=False)
    assert d["ci_method"] == "Student t, 4 degrees of freedom" and d["ci_note"] is None
    # the same interval as scipy's t.interval of the per-path averages (kept paths)
    r5 = simulate(paper_ss, **CH, mu=0.8, paths=5, steps=60, seed=3, burn_in=10, key=KEY,
                  keep_paths=5, form="direct")
    avg = r5.samples.sq_err_legit[:, 10:].mean(axis=1)
    ref = t.interval(0.95, 4, loc=avg.mean(), scale=avg.std(ddof=1) / np.sqrt(5))
    np.testing.assert_allclose(r5.J_mc_ci, ref, rtol=1e-10, atol=0)


@pytest.mark.parametrize("n, noise, seed", [
    (1, "paper", 1), (1, "matched", 2), (2, "paper", 3), (2, "matched", 4),
    (3, "paper", 5), (3, "matched", 6), (4, "paper", 7), (4, "matched", 8),
])
def test_steady_state_random_plants_match_lemmas_2_3(n, noise, seed):
    rng = np.random.default_rng(100 + seed)
    plant = random_stable_plant(rng, n, m=max(1, n - 1) if n > 2 else n)
    ss = steady_state(plant, noise)
    gamma_bar, gamma_e, mu = 0.4, 0.35, 0.6
    form = "direct" if n == 3 else "innovation"
    r = simulate(ss, gamma=0.1, gamma_bar=gamma_bar, gamma_e=gamma_e, mu=mu, paths=2048,
                 steps=400, seed=seed, burn_in=150, key=KEY, form=form)
    J, Je = legit_error_trace(ss, gamma_bar, mu), eaves_error_trace(ss, gamma_e, mu)
    assert_within(r.J_mc, r.J_mc_se, J)
    assert_within(r.J_e_mc, r.J_e_mc_se, Je)
    # the eavesdropper side sees the noise choice: the wrong Sigma_n is rejected
    other = steady_state(plant, "matched" if noise == "paper" else "paper")
    Je_other = eaves_error_trace(other, gamma_e, mu)
    if abs(Je_other - Je) > 12 * r.J_e_mc_se:
        assert_outside(r.J_e_mc, r.J_e_mc_se, Je_other)


def bonferroni_z(tests, alpha=1e-3):
    return float(norm.isf(alpha / (2 * tests)))


@pytest.mark.parametrize("kw", [
    {},                                                   # stationary, steady filter
    {"Sigma0": 0.3 * np.eye(2)},                          # fixed gain from Sigma0
    {"Sigma0": 0.3 * np.eye(2), "sensor": "time-varying"},
    {"sensor": "time-varying"},                           # Riccati from P_OP
])
def test_per_step_means_match_finite_horizon_recursion(paper_ss, kw):
    steps, attack = 70, 20
    r = simulate(paper_ss, **CH, mu=0.7, paths=4096, steps=steps, seed=5, attack_time=attack,
                 key=KEY, form="direct", **kw)
    tr = expected_covariance_trajectory(paper_ss, **CH, mu=0.7, steps=steps,
                                        attack_time=attack, **kw)
    z = bonferroni_z(2 * steps)
    assert z > 4.0
    zl = (r.mse_legit - tr.trace_legit) / r.mse_legit_se
    ze = (r.mse_eaves - tr.trace_eaves) / r.mse_eaves_se
    assert np.all(np.abs(zl) <= z), np.abs(zl).max()
    assert np.all(np.abs(ze) <= z), np.abs(ze).max()
    # the band is tight enough to reject the recursion for a wrong mu or attack time
    wrong = expected_covariance_trajectory(paper_ss, **CH, mu=0.4, steps=steps,
                                           attack_time=attack, **kw)
    assert np.max(np.abs((r.mse_legit - wrong.trace_legit) / r.mse_legit_se)) > z
    late = expected_covariance_trajectory(paper_ss, **CH, mu=0.7, steps=steps,
                                          attack_time=attack + 3, **kw)
    assert np.max(np.abs((r.mse_legit - late.trace_legit) / r.mse_legit_se)) > z


def test_innovation_form_per_step_means_after_attack(paper_ss):
    steps, attack = 60, 20
    r = simulate(paper_ss, **CH, mu=0.7, paths=4096, steps=steps, seed=6, attack_time=attack,
                 key=KEY, form="innovation")
    tr = expected_covariance_trajectory(paper_ss, **CH, mu=0.7, steps=steps,
                                        attack_time=attack)
    z = bonferroni_z(2 * steps)
    assert np.all(np.abs(r.mse_legit - tr.trace_legit) <= z * r.mse_legit_se)
    assert np.all(np.abs(r.mse_eaves - tr.trace_eaves) <= z * r.mse_eaves_se)


def test_direct_and_innovation_forms_agree_and_innovation_has_less_variance(paper_ss):
    kw = dict(**CH, mu=0.75, paths=3072, steps=400, seed=9, burn_in=100, key=KEY)
    d = simulate(paper_ss, form="direct", **kw)
    i = simulate(paper_ss, form="innovation", **kw)
    assert abs(d.J_mc - i.J_mc) <= Z * np.hypot(d.J_mc_se, i.J_mc_se)
    assert abs(d.J_e_mc - i.J_e_mc) <= Z * np.hypot(d.J_e_mc_se, i.J_e_mc_se)
    assert i.J_mc_se < d.J_mc_se and i.J_e_mc_se < d.J_e_mc_se  # docs/theory.md §2, fact 6


@pytest.mark.parametrize("form, detector", [("innovation", "known"), ("direct", "shiryaev")])
def test_same_seed_same_result_for_any_chunk_size(paper_ss, form, detector):
    kw = dict(gamma=0.2, gamma_bar=0.45, gamma_e=0.3, mu=0.8, paths=2500, steps=150, seed=3,
              attack_time=40, burn_in=20, key=KEY, form=form, keep_paths=3, detector=detector,
              h=0.05, kappa=0.01)
    a = simulate(paper_ss, chunk_paths=1024, workers=1, **kw)
    b = simulate(paper_ss, chunk_paths=5000, workers=1, **kw)
    assert a.chunk_paths != b.chunk_paths
    for name in ("mse_legit", "mse_eaves", "mse_legit_se", "mse_eaves_se"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert (a.J_mc, a.J_mc_ci, a.J_e_mc, a.J_e_mc_ci) == (b.J_mc, b.J_mc_ci, b.J_e_mc,
                                                          b.J_e_mc_ci)
    np.testing.assert_array_equal(a.samples.sq_err_eaves, b.samples.sq_err_eaves)
    if detector == "shiryaev":
        np.testing.assert_array_equal(a.detection_times, b.detection_times)
    t = simulate(paper_ss, chunk_paths=1024, workers=2, **kw)  # threads: same numbers
    np.testing.assert_array_equal(t.mse_eaves, a.mse_eaves)
    assert t.J_mc == a.J_mc
    c = simulate(paper_ss, chunk_paths=1024, **{**kw, "seed": 4})
    assert c.J_mc != a.J_mc  # and the seed matters


@pytest.mark.slow
def test_worker_processes_give_the_same_numbers(paper_ss):
    kw = dict(**CH, mu=0.8, paths=2100, steps=100, seed=12, burn_in=10, key=KEY,
              chunk_paths=1024)
    one = simulate(paper_ss, **kw)
    seen = []
    two = simulate(paper_ss, processes=2, progress=lambda d, t: seen.append((d, t)), **kw)
    np.testing.assert_array_equal(one.mse_legit, two.mse_legit)
    assert (one.J_mc, one.J_e_mc_ci) == (two.J_mc, two.J_e_mc_ci)
    assert seen[-1] == (2100 * 100, 2100 * 100) and len(seen) == 3  # one tick per chunk


def test_shiryaev_alarm_times_and_encoding_start(paper_ss):
    h, kappa, attack = 0.2, 0.01, 30
    r = simulate(paper_ss, gamma=0.2, gamma_bar=0.6, gamma_e=0.3, mu=0.8, paths=300,
                 steps=120, seed=2, attack_time=attack, detector="shiryaev", h=h, kappa=kappa,
                 key=KEY, keep_paths=300)
    s = r.samples
    # the loop's detector equals the batch detector on the same arrivals lambda_1..
    M = shiryaev_posterior(s.lam[:, 1:], gamma=0.2, gamma_bar=0.6, kappa=kappa)
    np.testing.assert_array_equal(r.detection_times, stopping_times(M, h))
    assert r.detection.alarms > 250 and r.detection.false_alarms > 0  # both outcomes occur
    assert r.detection.alarms + r.detection.never == 300
    for p in range(300):  # nu_k = 0 exactly from tau + 1
        tau = r.detection_times[p]
        expected = np.ones(120, dtype=np.int8)
        if tau >= 0:
            expected[tau + 1:] = 0
        np.testing.assert_array_equal(s.nu[p], expected)
    delays = r.detection_times[r.detection_times >= attack] - attack
    assert r.detection.delay_mean == pytest.approx(delays.mean(), rel=1e-12, abs=0)


def test_samples_follow_the_indicator_and_the_paper_estimators(paper_ss):
    mu, attack = 0.6, 10
    r = simulate(paper_ss, **CH, mu=mu, paths=200, steps=80, seed=8, attack_time=attack,
                 key=KEY, keep_paths=200, form="innovation")
    s = r.samples
    u = KeyedIndicator(bytes.fromhex(KEY), mu).u(range(200), 0, 80)
    np.testing.assert_array_equal(s.u, u)  # the PRF, not the simulation generator
    noise = (s.nu == 0) & (u == 0)
    got = (s.lam == 1) & ~noise
    tPb = paper_ss.trace_P_bar
    # eq:estlegitimate: an estimate resets the error to the sensor's, exactly
    np.testing.assert_allclose(s.sq_err_legit[got], tPb, rtol=1e-12, atol=0)
    assert np.all(s.sq_err_legit[~got] > tPb)
    np.testing.assert_allclose(s.trace_P_legit[got], tPb, rtol=1e-12, atol=0)
    # the eavesdropper receives nothing before the attack and copies estimates after
    assert not s.lam_e[:, :attack].any()
    est_e = (s.lam_e == 1) & ~noise
    np.testing.assert_allclose(s.sq_err_eaves[est_e], tPb, rtol=1e-12, atol=0)
    np.testing.assert_allclose(s.trace_P_eaves[(s.lam_e == 1) & noise],
                               np.trace(paper_ss.P_noise), rtol=1e-12, atol=0)
    # the covariance recursions along the paths average to the expected trajectory
    tr = expected_covariance_trajectory(paper_ss, **CH, mu=mu, steps=80, attack_time=attack)
    sd = s.trace_P_eaves.std(axis=0, ddof=1) / np.sqrt(200) + 1e-12
    assert np.all(np.abs(s.trace_P_eaves.mean(axis=0) - tr.trace_eaves) <= 4.5 * sd + 1e-12)


def test_mu_zero_sends_no_noise(paper_ss):
    r = simulate(paper_ss, **CH, mu=0.0, paths=2048, steps=300, seed=1, burn_in=100, key=KEY)
    assert_within(r.J_e_mc, r.J_e_mc_se, eaves_error_trace(paper_ss, 0.3, 0.0))
    assert_within(r.J_mc, r.J_mc_se, legit_error_trace(paper_ss, 0.5, 0.0))


def test_result_to_dict_is_strict_json_and_hides_the_key(paper_ss):
    r = simulate(paper_ss, **CH, mu=0.8, paths=1024, steps=50, seed=1, burn_in=10, key=KEY)
    text = json.dumps(r.to_dict(), allow_nan=False)
    assert KEY not in text and r.key_fingerprint in text and r.key_source == "given"
    d = json.loads(text)
    assert d["paths"] == 1024 and d["seed"] == 1 and len(d["mse_legit"]) == 50
    assert d["J_mc_ci"][0] < d["J_mc"] < d["J_mc_ci"][1]
    assert d["key_hex"] is None  # a given key is never echoed
    rand = simulate(paper_ss, **CH, mu=0.8, paths=1024, steps=50, seed=1, burn_in=10,
                    key="random")
    assert rand.key_source == "random" and rand.key_fingerprint != r.key_fingerprint
    # the random key changes the indicator, not the simulation noise: close, not equal
    assert rand.J_mc != r.J_mc


def test_single_path_has_no_interval_and_edge_channels(paper_ss):
    r = simulate(paper_ss, **CH, mu=0.8, paths=1, steps=20, seed=1, key=KEY)
    assert r.J_mc_se is None and r.J_mc_ci is None and r.ci_quantile is None
    assert "no standard error or confidence interval" in r.ci_note
    d = json.loads(json.dumps(r.to_dict(), allow_nan=False))
    assert d["mse_legit_se"] == [None] * 20 and d["J_e_mc_ci"] is None
    assert d["ci_quantile"] is None and "paths >= 2" in d["ci_note"]
    # an attack after the horizon: the eavesdropper never listens, it predicts from 0
    late = simulate(paper_ss, **CH, mu=0.8, paths=1024, steps=40, seed=1, key=KEY,
                    attack_time=100, keep_paths=4)
    assert not late.samples.lam_e.any() and late.samples.nu.all()
    np.testing.assert_allclose(late.samples.trace_P_eaves, paper_ss.trace_P_open_loop,
                               rtol=1e-12, atol=0)
    # gamma_bar = gamma_e = 1: nothing arrives after k = 0, both stay at open loop
    blind = simulate(paper_ss, gamma=0.2, gamma_bar=1.0, gamma_e=1.0, mu=0.8, paths=2048,
                     steps=200, seed=2, burn_in=50, key=KEY)
    assert_within(blind.J_mc, blind.J_mc_se, paper_ss.trace_P_open_loop)
    assert_within(blind.J_e_mc, blind.J_e_mc_se, paper_ss.trace_P_open_loop)


def test_simulate_spec_defaults_overrides_and_interval_midpoint(paper_spec):
    r = simulate_spec(paper_spec, paths=1024, steps=120, burn_in=20)
    assert (r.seed, r.mu, r.paths, r.steps, r.gamma_bar) == (2024, 0.8, 1024, 120, 0.5)
    assert r.nominal_note is None and r.to_dict()["nominal_note"] is None
    doc = dict(paper_spec.raw)
    doc["channel"] = {"gamma": 0.1, "gamma_bar": [0.4, 0.6], "gamma_e": [0.2, 0.4]}
    doc["encoding"] = {"noise": "matched", "key": KEY}
    spec = parse_spec(doc)
    assert isinstance(spec.channel, ChannelSpec) and spec.channel.is_interval
    with pytest.raises(SpecError, match="encoding.mu is not set"):
        simulate_spec(spec, paths=1024, steps=120, burn_in=20)
    r2 = simulate_spec(spec, mu=0.5, paths=1024, steps=120, burn_in=20, seed=7)
    assert (r2.mu, r2.noise, r2.seed) == (0.5, "matched", 7)
    np.testing.assert_allclose([r2.gamma_bar, r2.gamma_e], [0.5, 0.3], rtol=1e-15, atol=0)
    assert r2.key_source == "spec"
    note = r2.to_dict()["nominal_note"]
    assert "gamma_bar = [0.4, 0.6]" in note and "gamma_e = [0.2, 0.4]" in note
    assert "nominal midpoint" in note
    with pytest.raises(SpecError, match="simulation.burn_in must be shorter"):
        simulate_spec(paper_spec, steps=50, burn_in=50)


def test_run_size_estimate_of_the_benchmark_run_is_small():
    # 100,000 paths x 1,000 steps (benchmarks/montecarlo.md: peak RSS about 104 MB)
    parts = run_memory_bytes(paths=100_000, steps=1000, n=2, m=2, blocks_per_chunk=4)
    assert 10 * 2**20 < sum(parts.values()) < 100 * 2**20
    assert check_run_size(paths=100_000, steps=1000, n=2, m=2, blocks_per_chunk=4) == sum(
        parts.values())
    # one padded block of 1024 paths is what runs: its work counts
    # 9,999,999 x 10^5 < 10^12, but whole blocks of 1024 paths are simulated
    with pytest.raises(SpecError, match=r"paths 9,999,999 run as 10,000,384, whole blocks"):
        check_run_size(paths=9_999_999, steps=10**5, n=2, m=2, blocks_per_chunk=4)
    with pytest.raises(SpecError, match=r"the caller's reserve: 8 GiB"):
        check_run_size(paths=10, steps=10, n=2, m=2, blocks_per_chunk=1, extra_bytes=2**33)


@pytest.mark.parametrize("kw, match", [
    ({"paths": 0}, "paths must be an integer >= 1"),
    ({"paths": -5}, "paths must be an integer >= 1"),
    ({"steps": 0}, "steps must be an integer >= 1"),
    ({"mu": 1.0}, r"mu must be in \[0, 1\)"),
    ({"mu": -0.2}, r"mu must be in \[0, 1\)"),
    ({"burn_in": 50}, "burn_in must be shorter than the run"),
    ({"detector": "cusum"}, "detector must be one of 'known', 'shiryaev'"),
    ({"detector": "shiryaev"}, "needs the threshold h and the prior rate kappa"),
    ({"form": "innovation", "Sigma0": np.eye(2)}, "form 'innovation' needs the steady"),
    ({"form": "fast"}, "form must be one of"),
    ({"sensor": "exact"}, "sensor must be one of"),
    ({"keep_paths": 11}, "keep_paths must be at most paths"),
    ({"key": "abc"}, "key must be a hex string"),
    ({"steps": 2_000_000_000}, r"steps = 2,000,000,000 is above the limit of 100,000,000"),
    ({"paths": 10**11, "steps": 10}, r"needs about .*e\+03 GiB of memory \(most of it per "
                                     r"path.*above the limit of 4 GiB; lower paths"),
    ({"paths": 10**9, "steps": 10**4}, r"paths x steps = .* above the limit of 1e\+12"),
    ({"paths": 1, "steps": 10**8}, r"\(most of it per step: .* above the limit of 4 GiB"),
])
def test_bad_input_raises_spec_error_naming_the_field(paper_ss, kw, match):
    args = dict(**CH, mu=0.5, paths=10, steps=50, seed=0, key=KEY) | kw
    with pytest.raises(SpecError, match=match):
        simulate(paper_ss, **args)
