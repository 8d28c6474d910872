"""gamma_e(g): the eavesdropper's loss against the jamming rate, and its spec keys (§12.2)."""

import pytest
from numpy.testing import assert_allclose

from eavesguard.models.base.errors import SpecError
from eavesguard.models.system.channels import ChannelSpec
from eavesguard.models.system.jamming import EavesLossCurve
from eavesguard.models.system.spec import Spec

PLANT = {"A": 0.5, "C": 1.0, "Q": 1.0, "R": 1.0}


def _spec(**channel):
    return Spec.from_dict({"plant": PLANT, "channel": {"gamma": 0.2, "gamma_bar": 0.5,
                                                       "gamma_e": 0.3, **channel}})


def test_default_curve_is_the_line_through_passive_and_attack_values():
    c = _spec(gamma_e_passive=0.7).channel.eaves_loss_curve()
    # (0.2, 0.7) and (0.5, 0.3): slope -4/3
    assert_allclose(c([0.2, 0.35, 0.5, 0.6]), [0.7, 0.5, 0.3, 0.3 - 0.4 / 3], rtol=1e-12)
    assert_allclose(c(0.9), 0.0)                              # clipped at 0
    flat = _spec().channel.eaves_loss_curve()
    assert_allclose(flat([0.25, 0.5, 0.8]), 0.3)              # default passive = gamma_e


def test_interval_gamma_bar_puts_gamma_e_at_its_upper_end():
    ch = ChannelSpec(0.2, [0.3, 0.6], 0.3, gamma_e_passive=0.6)
    assert_allclose(ch.eaves_loss_curve()([0.2, 0.6]), [0.6, 0.3], rtol=1e-12)


def test_table_is_interpolated_and_sorted():
    c = _spec(gamma_e_table=[[0.5, 0.2], [0.2, 0.8], [0.3, 0.4]]).channel.eaves_loss_curve()
    assert_allclose(c([0.2, 0.25, 0.3, 0.4, 0.5]), [0.8, 0.6, 0.4, 0.3, 0.2], rtol=1e-12)
    assert "gamma_e_table" in c.source
    with pytest.raises(SpecError, match=r"covers g in \[0.2, 0.5\]"):
        c(0.6)


@pytest.mark.parametrize("table, match", [
    ([[0.3, 0.4], [0.3, 0.5]], "not a function of g: g = 0.3 is given twice"),
    ([[0.3, 0.4]], "at least two"),
    ([[0.3, 0.4], [0.5]], "row 2 must be two numbers"),
    ([[0.3, 0.4], [1.5, 0.2]], "must be in \\(0, 1\\)"),
    ([[0.3, 0.4], [0.5, -0.1]], "gamma_e must be in \\[0, 1\\]"),
])
def test_bad_tables_are_refused(table, match):
    with pytest.raises(SpecError, match=match):
        _spec(gamma_e_table=table)


def test_passive_value_is_checked_and_kept_in_the_dict():
    with pytest.raises(SpecError, match="gamma_e_passive must be in"):
        _spec(gamma_e_passive=1.5)
    ch = _spec(gamma_e_passive=0.6).channel
    assert ch.to_dict()["gamma_e_passive"] == 0.6
    assert "gamma_e_table" not in ch.to_dict()
    assert ch.nominal().gamma_e_passive == 0.6


def test_curve_example_values():
    c = EavesLossCurve(0.2, 0.5, 0.3, passive=0.6)
    assert_allclose(c([0.2, 0.35, 0.5]), [0.6, 0.45, 0.3], rtol=1e-12)
