"""Report section "Against an eavesdropper who knows the scheme" (docs/theory.md §5)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from eavesguard.models.eavesdroppers.decoys import certificate_steady
from eavesguard.models.system.spec import load_spec
from eavesguard.reports.document.context import Context, ReportOptions
from eavesguard.reports.document.sections.attack import DECOY_GRID, section_attack
from eavesguard.reports.render.document import Figure, Heading, Table


@pytest.mark.slow
def test_section_table_figures_and_data(tmp_path: Path, paper_ss):
    ctx = Context(spec=load_spec(None), options=ReportOptions(paths=40), figdir=tmp_path)
    blocks, data = section_attack(ctx)
    assert isinstance(blocks[0], Heading) and "knows the scheme" in blocks[0].text
    table = next(b for b in blocks if isinstance(b, Table))
    assert {r[0] for r in table.rows} == {"paper", "matched", "decoy:4"}
    assert any(r[1] == "naive (the paper's)" for r in table.rows)  # the naive says naive
    for b in blocks:
        if isinstance(b, Figure):
            assert (tmp_path / Path(b.path).name).is_file()
    assert data["available"] and set(data["table"]["certificate"]) == {"decoy:4"}
    # the figure's floor is the analytic certificate
    assert np.allclose(data["against_mu"]["decoy"]["certificate"],
                       [certificate_steady(paper_ss, k) for k in DECOY_GRID])


def test_section_omitted_without_mu(tmp_path: Path):
    spec = load_spec(None)
    ctx = Context(spec=spec, options=ReportOptions(paths=20), figdir=tmp_path)
    ctx.mu = None
    blocks, data = section_attack(ctx)
    assert data == {"available": False} and "Omitted" in blocks[1].text
    assert any("no mu" in n for n in ctx.notes)
