"""The error-after-the-switch figure draws the labelled floor ``L_lab(s)`` beside ``L_K(s)``."""

from __future__ import annotations

import numpy as np

from eavesguard.models.eavesdroppers.labelled import (
    full_information_floor_series,
    labelled_floor_series,
)
from eavesguard.reports.render import figures_attack


def test_error_after_switch_with_the_labelled_floor(tmp_path, paper_ss, monkeypatch):
    lines = []
    import matplotlib.axes

    inner = matplotlib.axes.Axes.plot

    def spy(self, *args, **kw):
        lines.append(kw.get("label"))
        return inner(self, *args, **kw)

    monkeypatch.setattr(matplotlib.axes.Axes, "plot", spy)
    s = np.arange(40)
    out = figures_attack.error_after_switch(
        tmp_path / "f.png", s=s, series=[("tracks", np.zeros(40), {})],
        certificate=full_information_floor_series(paper_ss, 2, 41)[1:],
        labelled=labelled_floor_series(paper_ss, 2, 0.3, 41)[1:],
        trace_open_loop=paper_ss.trace_P_open_loop, title="t")
    assert out.exists() and out.stat().st_size > 1000
    assert any("L_{lab}(s)" in (lab or "") for lab in lines)
    assert any("L_K(s)" in (lab or "") for lab in lines)
