"""The report section on the jammer's choice of loss rate (reports/document/sections/jammer.py)."""

from pathlib import Path

import numpy as np
import pytest

from eavesguard.models.system.spec import Spec, load_spec
from eavesguard.reports.document.context import Context, ReportOptions
from eavesguard.reports.document.sections.jammer import report_losses, section_jammer
from eavesguard.reports.render.document import Figure, Heading, Table

DOC = {"plant": {"A": [[0.5, 0.1], [0.4, 0.6]], "C": 1.0, "Q": 0.01, "R": 0.01},
       "channel": {"gamma": 0.2, "gamma_bar": [0.3, 0.5], "gamma_e": 0.3,
                   "gamma_e_passive": 0.6},
       "encoding": {"mu": 0.8}, "design": {"window": 60},
       # a short time line (the window of 60 fits after the attack): the section's cost is
       # the exact sweep of three detectors over six rates, which grows with the horizon
       "detector": {"kappa": 1e-3, "attack_time": 100, "horizon": 250, "pfa": 0.05,
                    "paths": 4000}}


@pytest.mark.slow
def test_section_has_both_figures_a_row_per_detector_and_rate(tmp_path: Path):
    spec = Spec.from_dict(DOC)
    ctx = Context(spec=spec, options=ReportOptions(paths=20), figdir=tmp_path)
    blocks, data = section_jammer(ctx)
    assert isinstance(blocks[0], Heading) and data["available"]
    figs = [b for b in blocks if isinstance(b, Figure)]
    assert [Path(f.path).name for f in figs] == ["jammer_delay.png", "jammer_leakage.png"]
    assert all((tmp_path / Path(f.path).name).exists() for f in figs)
    table = next(b for b in blocks if isinstance(b, Table))
    assert len(table.rows) == 3 * 6
    assert {r[0] for r in table.rows} == {"shiryaev", "mixture", "glr"}
    assert data["best_loss"] in [r["loss"] for r in data["rows"]]


def test_section_rates_and_omission(tmp_path: Path):
    assert np.allclose(report_losses(Spec.from_dict(DOC)), np.linspace(0.3, 0.5, 6))
    assert np.allclose(report_losses(load_spec(None)), np.linspace(0.275, 0.5, 6))
    spec = Spec.from_dict({k: v for k, v in DOC.items() if k != "detector"})
    ctx = Context(spec=spec, options=ReportOptions(paths=20), figdir=tmp_path)
    blocks, data = section_jammer(ctx)
    assert data == {"available": False} and "Omitted" in blocks[1].text


def test_a_spec_with_one_attack_loss_rate_points_to_the_jam_command(tmp_path: Path):
    """The sweep costs about a minute: the built-in example (one fixed gamma_bar) omits it
    from the report and says how to get it."""
    ctx = Context(spec=load_spec(None), options=ReportOptions(paths=20), figdir=tmp_path)
    blocks, data = section_jammer(ctx)
    assert data == {"available": False}
    assert "eavesguard jam --attack-loss" in blocks[1].text
    assert any("jammer" in n for n in ctx.notes)
