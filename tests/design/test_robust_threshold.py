"""Thresholds of the robust detectors (mixture Shiryaev, GLR) for a false-alarm target:
exact and sampled, against simulation; their delays against g (theory §12.3-12.4)."""

import math

import numpy as np
import pytest

from eavesguard.design.threshold.attack_loss import shiryaev_loss_sweep
from eavesguard.design.threshold.design import threshold_design
from eavesguard.design.threshold.robust import robust_false_alarm, robust_threshold
from eavesguard.models.detection.robust import running_max
from eavesguard.models.detection.shiryaev import DetectorParameters
from eavesguard.models.system.spec import load_spec


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["mixture", "glr"])
def test_exact_false_alarms_meet_the_target_and_agree_with_simulation(kind):
    attack, pfa, paths = 300, 0.02, 20_000
    r = robust_threshold(kind, gamma=0.2, losses=(0.3, 0.5), kappa=1e-4, pfa=pfa,
                         attack_time=attack, horizon=600, grid=192, delays=False)
    assert abs(r.pfa - pfa) < 1e-4 * pfa + r.pfa_error
    assert r.pfa_error < 0.05 * pfa
    peak, _, _ = running_max(r.detector, gamma=0.2, paths=paths, steps=attack - 1,
                             rng=np.random.default_rng(3))
    mc = np.mean(peak >= r.detector.level)
    assert abs(mc - r.pfa) < 4 * math.sqrt(pfa * (1 - pfa) / paths), (mc, r.pfa)


@pytest.mark.parametrize("kind", ["mixture", "glr"])
def test_sampled_threshold_meets_the_target_exactly(kind):
    attack, pfa = 300, 0.02
    r = robust_threshold(kind, gamma=0.2, losses=(0.3, 0.5), kappa=1e-4, pfa=pfa,
                         attack_time=attack, horizon=600, grid=192, delays=False,
                         method="sampled", paths=5000, seed=1)
    assert r.pfa_upper <= pfa
    assert r.pfa_sampled <= r.pfa_upper
    # the exact false alarms of the sampled threshold: below the target (95 % design)
    assert r.pfa <= pfa + r.pfa_error
    assert r.pfa > 0.25 * pfa                        # and not absurdly conservative
    # the sampled fraction at the threshold against its exact value (same threshold)
    assert abs(r.pfa_sampled - r.pfa) < 4 * math.sqrt(r.pfa * (1 - r.pfa) / 5000) + 2 / 5000


def test_threshold_is_monotone_in_the_false_alarms():
    from eavesguard.models.detection.robust import GridGLR

    fa = [robust_false_alarm(GridGLR(0.2, (0.3, 0.5), b=b), attack_time=200, grid=96)
          for b in (3.0, 4.0, 5.0)]
    assert fa[0] > fa[1] > fa[2] > 0


@pytest.mark.slow
def test_robust_detectors_beat_shiryaev_at_the_covert_rate_on_the_built_in_example():
    """Built-in example (gamma = 0.2, detector designed for gamma_bar = 0.5, kappa = 5e-6,
    attack at 700), every detector's threshold exact for P(tau < 700) = 0.01.  Shiryaev:
    507 steps at g = 0.3 (exact h = 0.8134; 535 at the sampled h = 0.788 of issue 22).
    Robust over [0.3, 0.5]: mixture 215 and GLR 256 steps at g = 0.3, which is their worst
    mean delay over g in [0.3, 0.5]."""
    spec = load_spec(None)
    det = spec.detector
    t = threshold_design(det, gamma=0.2, gamma_bar=0.5, method="exact")
    shiryaev = shiryaev_loss_sweep(DetectorParameters(0.2, 0.5, det.kappa), t.h, [0.3],
                                   attack_time=700, horizon=8000, error_estimate=False)
    base = shiryaev.mean_delay[0]
    assert 480 < base < 600
    grid = np.linspace(0.3, 0.5, 5)
    for kind in ("mixture", "glr"):
        r = robust_threshold(kind, gamma=0.2, losses=(0.3, 0.5), kappa=det.kappa, pfa=0.01,
                             attack_time=700, horizon=2500, attack_losses=grid)
        assert abs(r.pfa - 0.01) < 2e-4
        delays = r.sweep.mean_delay
        assert delays[0] < 0.6 * base, (kind, delays[0], base)
        worst = float(np.max(delays))
        assert worst == pytest.approx(delays[0])            # the worst g is the covert end
        assert np.all(r.sweep.never < 1e-3)
        print(f"{kind}: mean delay at g = 0.3 {delays[0]:.1f} (shiryaev {base:.1f}); worst "
              f"over [0.3, 0.5] {worst:.1f}")
