"""The burst-length sweep at a fixed average loss (docs/theory.md §10.6)."""

from __future__ import annotations

import json

import pytest

from eavesguard.design.mu.design import design_mu
from eavesguard.design.studies.burst_sweep import burst_sweep, bursty_channel
from eavesguard.models.base.errors import SpecError
from eavesguard.models.system.channels import ChannelSpec
from eavesguard.models.system.spec import DesignSpec, load_spec

from conftest import assert_one_line_error, run_cli

USER = {"model": "gilbert-elliott", "loss": [0.375, 1.0], "p_gb": 0.05, "p_bg": 0.2}


def test_sweep_keeps_the_average_loss_and_meets_the_iid_design(paper_plant):
    ch = ChannelSpec(0.2, USER, 0.3)
    sweep = burst_sweep(paper_plant, ch, DesignSpec(), bursts=[1.25, 4.0, 20.0])
    assert sweep.mean_loss == pytest.approx(0.5) and sweep.iid_burst == pytest.approx(1.25)
    for p in sweep.points:
        user = bursty_channel(ch, p.burst).user_chains()[1]
        assert user.mean_loss == pytest.approx(0.5) and user.mean_burst == pytest.approx(p.burst)
    # independent states: the i.i.d. design of today's code at the same average loss
    iid = design_mu(paper_plant, ChannelSpec(0.2, 0.5, 0.3), DesignSpec())
    assert sweep.points[0].mu == pytest.approx(iid.mu, abs=1e-8)
    assert sweep.points[0].J == pytest.approx(iid.J, rel=1e-7)


def test_burst_out_of_reach_is_refused(paper_plant):
    with pytest.raises(SpecError, match="burst length 0.5 is below 1"):
        bursty_channel(ChannelSpec(0.2, USER, 0.3), 0.5)
    with pytest.raises(SpecError, match="needs channel.gamma_bar as a gilbert-elliott chain"):
        bursty_channel(ChannelSpec(0.2, 0.5, 0.3), 3.0)


def test_study_command_sweeps_bursts(capsys):
    code, out, _ = run_cli(capsys, "study", "examples/bursty.toml", "--burst", "2:10:2",
                           "--json")
    assert code == 0
    res = json.loads(out)
    assert [p["burst"] for p in res["points"]] == [2.0, 10.0]
    code, _, err = run_cli(capsys, "study", "examples/bursty.toml", "--burst", "2:x:3")
    assert_one_line_error(code, err, "burst lengths must be LO:HI:N")
    code, _, err = run_cli(capsys, "study", "examples/bursty.toml")
    assert_one_line_error(code, err, "eavesguard study without --burst does not support")
    assert load_spec("examples/bursty.toml").channel.model == "gilbert-elliott"


def test_the_burst_study_is_public_and_writes_its_out_folder(tmp_path, capsys):
    """eg.burst_study is the function behind `study --burst`; both write the same folder."""
    import json

    import eavesguard as eg

    spec = eg.Spec.from_toml("examples/bursty.toml")
    sweep = eg.burst_study(spec, bursts="1:6:3", out=tmp_path / "api")
    data = json.loads((tmp_path / "api" / "data.json").read_text())
    assert [p["burst"] for p in data["burst_study"]["points"]] == \
        [p.burst for p in sweep.points]
    assert (tmp_path / "api" / "figures" / "bursts.png").stat().st_size > 0
    code, out, err = run_cli(capsys, "study", "examples/bursty.toml", "--burst", "1:6:3",
                             "--out", str(tmp_path / "cli"))
    assert code == 0, err
    cli = json.loads((tmp_path / "cli" / "data.json").read_text())
    for a, b in zip(cli["burst_study"]["points"], data["burst_study"]["points"], strict=True):
        assert a["burst"] == b["burst"] and a["binding"] == b["binding"]
        assert a["mu"] == pytest.approx(b["mu"], rel=1e-12, abs=0)
        assert a["J"] == pytest.approx(b["J"], rel=1e-12, abs=0)
    assert "burst" in (tmp_path / "cli" / "report.md").read_text()
