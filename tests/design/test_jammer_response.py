"""The jammer's gain: exact window metrics against the loss rate it picks (theory §12.2)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from eavesguard.design.threshold.detectors import shiryaev_detector
from eavesguard.design.transient.jammer import jammer_response
from eavesguard.models.expectations.steady import steady_state
from eavesguard.models.expectations.transient import alarm_stream
from eavesguard.models.expectations.transient_window import transient_expectation
from eavesguard.models.system.jamming import EavesLossCurve
from eavesguard.models.system.plant import PlantSpec

PLANT = PlantSpec(A=[[0.5, 0.1], [0.4, 0.6]], C=1.0, Q=0.01, R=0.01)
KW = {"attack_time": 150, "window": 60}


@pytest.fixture(scope="module")
def ss():
    return steady_state(PLANT, "paper")


def test_response_at_the_designed_rate_is_the_transient(ss):
    det = shiryaev_detector(gamma=0.2, gamma_bar=0.5, kappa=1e-3, h=0.3)
    curve = EavesLossCurve(0.2, 0.5, 0.3, passive=0.6)
    r = jammer_response(ss, det, curve, mu=0.8, losses=[0.5], horizon=400, grid=512, **KW)
    ref = transient_expectation(ss, gamma=0.2, gamma_bar=0.5, gamma_e=0.3, mu=0.8, kappa=1e-3,
                                h=0.3, steps=210, grid=512, **KW)
    for k in ("leakage", "exposed_steps", "user_window_mean", "eaves_window_mean"):
        assert_allclose(r.metrics[k][0], getattr(ref, k), rtol=1e-12)


def test_alarm_law_at_another_rate_matches_the_delay_sweep(ss):
    det = shiryaev_detector(gamma=0.2, gamma_bar=0.5, kappa=1e-3, h=0.3)
    g = 0.33
    stream = alarm_stream(ss, gamma=0.2, gamma_bar=0.5, kappa=1e-3, h=0.3, attack_time=150,
                          steps=600, grid=1024, attack_loss=g)
    sweep = det.sweep([g], attack_time=150, horizon=600, grid=1024, error_estimate=False)
    fa = stream.alarm_pmf[:150].sum()
    assert_allclose(fa, sweep.false_alarm_probability, rtol=1e-10)
    post = stream.alarm_pmf[150:] / (1 - fa)
    assert_allclose(np.arange(post.size) @ post / post.sum(), sweep.delay[0].mean, rtol=1e-9)


def test_covert_jamming_leaks_more_and_the_best_rate_is_reported(ss):
    det = shiryaev_detector(gamma=0.2, gamma_bar=0.5, kappa=1e-3, h=0.3)
    curve = EavesLossCurve(0.2, 0.5, 0.3)                      # jamming buys no link quality
    r = jammer_response(ss, det, curve, mu=0.8, losses=np.linspace(0.25, 0.5, 6), horizon=600,
                        grid=512, **KW)
    exposed = r.metrics["exposed_steps"]
    assert np.all(np.diff(exposed) < 0)                       # harder jamming, earlier alarm
    assert r.best_loss == pytest.approx(r.losses[int(np.argmax(r.metrics["leakage"]))])
    assert r.best_loss < r.critical_loss                       # the covert side of g*
    rows = r.rows()
    assert {"detector", "loss", "mean_delay", "false_alarm_probability",
            "leakage"} <= set(rows[0])
