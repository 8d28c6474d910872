"""Gilbert-Elliott channels in specs: parsing, strict checks, the i.i.d. special case
(docs/theory.md §10)."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from eavesguard.models.base.errors import SpecError
from eavesguard.models.system.channels import ChannelSpec, Interval
from eavesguard.models.system.gilbert_elliott import GilbertElliott
from eavesguard.models.system.spec import load_spec, parse_spec

from conftest import assert_one_line_error, run_cli

GE = {"model": "gilbert-elliott", "loss": [0.05, 0.8], "p_gb": 0.05, "p_bg": 0.2}


def _doc(**channel):
    doc = copy.deepcopy(load_spec(None).raw)
    doc.pop("detector", None)
    doc["channel"].update(channel)
    return doc


def test_bursty_example_parses_to_three_chains():
    spec = load_spec("examples/bursty.toml")
    ch = spec.channel
    assert ch.model == "gilbert-elliott" and not ch.is_interval
    before, after = ch.user_chains()
    assert isinstance(before, GilbertElliott) and isinstance(after, GilbertElliott)
    # stationary bad share p_gb / (p_gb + p_bg) = 0.2, mean losses 0.2 / 0.5 / 0.3
    assert before.stationary == pytest.approx([0.8, 0.2], abs=1e-15)
    assert (before.mean_loss, after.mean_loss, ch.eaves_chain().mean_loss) == pytest.approx(
        (0.2, 0.5, 0.3), abs=1e-12)
    assert after.mean_burst == pytest.approx(5.0)
    assert ChannelSpec(**ch.to_dict()) == ch  # round trip through the spec form


def test_iid_side_takes_the_markov_sides_transitions():
    ch = ChannelSpec(gamma=0.1, gamma_bar=GE, gamma_e=0.3)
    before, after = ch.user_chains()
    assert (before.loss_good, before.loss_bad) == (0.1, 0.1)
    assert (before.p_gb, before.p_bg) == (after.p_gb, after.p_bg) == (0.05, 0.2)
    assert ch.eaves_chain().is_iid
    assert ChannelSpec(gamma=0.1, gamma_bar={"model": "iid", "loss": 0.5},
                       gamma_e=0.3) == ChannelSpec(0.1, 0.5, 0.3)


def test_interval_probabilities_give_vertices_and_nominal():
    ge = GilbertElliott([0.0, 0.1], 0.9, [0.02, 0.08], 0.25, name="channel.gamma_e")
    assert ge.is_interval
    assert ge.loss_good == Interval(0.0, 0.1)
    verts = ge.vertices()
    assert len(verts) == 4 and all(not v.is_interval for v in verts)
    assert ge.nominal().p_gb == pytest.approx(0.05)
    lo, hi = ge.mean_loss_range()
    grid = [GilbertElliott(lg, 0.9, p, 0.25).mean_loss for lg in np.linspace(0, 0.1, 7)
            for p in np.linspace(0.02, 0.08, 7)]
    assert lo == pytest.approx(min(grid)) and hi == pytest.approx(max(grid))
    with pytest.raises(SpecError, match="has interval probabilities"):
        ge.transition_matrix  # noqa: B018


@pytest.mark.parametrize("value, match", [
    ({**GE, "loss": [0.05, 1.5]}, r"channel.gamma_bar.loss\[1\] \(bad state\) must be in \[0, 1\]"),
    ({**GE, "p_gb": -0.1}, r"channel.gamma_bar.p_gb must be in \[0, 1\]; got -0.1"),
    ({**GE, "p_bg": [0.3, 0.2]}, r"channel.gamma_bar.p_bg interval must have lo <= hi"),
    ({**GE, "p_bg": [0.3, 1.2]}, r"p_bg\[1\] \(upper end\) must be in \[0, 1\]"),
    ({**GE, "p_gb": "x"}, r"p_gb must be a number in \[0, 1\]"),
    ({**GE, "burst": 3}, r"unknown key 'burst' in channel.gamma_bar; valid keys: model, loss"),
    ({**GE, "model": "markov"}, r"channel.gamma_bar.model must be one of 'gilbert-elliott'"),
    ({"model": "gilbert-elliott", "loss": [0.1, 0.9], "p_gb": 0.1},
     r"channel.gamma_bar is missing the key 'p_bg'"),
    ({**GE, "loss": 0.5}, r"channel.gamma_bar.loss must be \[l_good, l_bad\]"),
    ({"model": "iid", "loss": 0.5, "p_gb": 0.1}, r"model 'iid' takes only 'loss'"),
    ({**GE, "p_gb": [0.0, 0.1], "p_bg": 0.0}, r"channel.gamma_bar: the chain is reducible"),
    ({**GE, "p_gb": 1.0, "p_bg": [0.5, 1.0]}, r"channel.gamma_bar: the user's chain under "
     r"attack is periodic"),
    ({**GE, "loss": [0.0, 0.5]}, r"channel.gamma_bar must be greater than channel.gamma"),
])
def test_bad_markov_channel_names_the_field(value, match):
    with pytest.raises(SpecError, match=match):
        parse_spec(_doc(gamma_bar=value))


def test_periodic_chain_is_allowed_where_it_does_not_matter():
    # the eavesdropper's chain starts stationary and stays so: alternating is harmless
    ch = ChannelSpec(0.2, 0.5, {**GE, "p_gb": 1.0, "p_bg": 1.0})
    assert ch.eaves_chain().periodic and ch.eaves_chain().mean_loss == pytest.approx(0.425)


def test_commands_without_a_markov_form_refuse_it_in_one_line(capsys):
    code, _, err = run_cli(capsys, "study", "examples/bursty.toml")
    assert_one_line_error(code, err, "eavesguard study without --burst does not support gilbert")


def test_bad_probability_on_the_command_line(tmp_path, capsys):
    text = open("examples/bursty.toml").read().replace("p_gb = 0.1, p_bg = 0.3",
                                                        "p_gb = 0.1, p_bg = 1.3")
    (tmp_path / "bad.toml").write_text(text)
    code, _, err = run_cli(capsys, "analyse", str(tmp_path / "bad.toml"))
    assert_one_line_error(code, err, "channel.gamma_e.p_bg must be in [0, 1]; got 1.3")
