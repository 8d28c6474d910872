"""One honest bar per long command (issue 23, "Terminal").

Each long command reports ``progress(done, total[, part])`` with a total known at the
first call (the sum of its parts' weighted costs), so the bar's estimate is not the
"finished at the end" kind: the tests record real runs of tiny size and check that
the total never changes, the updates are monotone with intermediate values, the
parts are named and the last update reaches the total; and that the command line
draws it on standard error only when asked (stderr is not a terminal under pytest).
"""

from __future__ import annotations

import pytest

import eavesguard as eg
from eavesguard.reports.document.build import SECTIONS, ReportOptions, build_report
from eavesguard.reports.document.timed import run_sections, section_weight

from conftest import run_cli

KEY = "ab" * 16


class Recorder:
    """A progress callback that keeps every call."""

    def __init__(self) -> None:
        self.calls: list[tuple] = []

    def __call__(self, done, total, part=None) -> None:
        self.calls.append((done, total, part))

    def check(self) -> tuple[int, list[tuple]]:
        """The common assertions; returns the total and the calls."""
        assert self.calls, "no progress reported"
        totals = {c[1] for c in self.calls}
        assert len(totals) == 1, f"the total changed: {sorted(totals)}"
        total = totals.pop()
        done = [c[0] for c in self.calls]
        assert done[0] == 0 and done[-1] == total  # known at the start, reached at the end
        assert all(b >= a for a, b in zip(done, done[1:], strict=False)), done
        assert len({d for d in done if 0 < d < total}) >= 2, done  # it moves in between
        return total, self.calls


def test_sections_are_timed_and_the_bar_is_their_weights():
    order: list[str] = []
    rec = Recorder()
    steps = [(name, w, lambda name=name: order.append(name))
             for name, w in (("a", 3), ("b", 1), ("c", 5))]
    timings = run_sections(steps, rec)
    assert order == ["a", "b", "c"] and list(timings) == order
    assert all(t >= 0.0 for t in timings.values())
    assert rec.calls == [(0, 9, "a"), (3, 9, "b"), (4, 9, "c"), (9, 9, None)]


def test_section_weights_follow_the_work():
    paper, two_mass = eg.Spec.from_toml(), eg.Spec.from_toml("examples/two_mass.toml")
    small = ReportOptions(paths=200, threshold_paths=200)
    large = ReportOptions(paths=20_000, threshold_paths=20_000)
    for name in ("closed_loop", "attack", "detection"):  # Monte Carlo: grows with the paths
        assert section_weight(name, paper, large) > 5 * section_weight(name, paper, small)
    # the transient's grid passes cost steps x grid x (n^2 + 4): 20 / 8 from n = 2 to 4
    ratio = section_weight("transient", two_mass, small) / section_weight("transient", paper,
                                                                          small)
    assert 1.8 < ratio < 2.6  # (3 s of figures + the passes) / (3 s + the passes)
    multi = eg.Spec.from_toml("examples/multiplant.toml")  # sections omitted: weight 1
    assert section_weight("attack", multi, small) == section_weight("transient", multi,
                                                                    small) == 1


@pytest.mark.slow
def test_report_progress_names_every_section_with_a_total_known_at_the_start(tmp_path):
    rec = Recorder()
    options = ReportOptions(paths=10, threshold_paths=10, transient_grid=16, after_attack=20)
    spec = eg.Spec.from_toml()
    r = build_report(spec, tmp_path / "r", options, progress=rec)
    total, calls = rec.check()
    assert total == sum(section_weight(n, spec, options) for n, _ in SECTIONS)
    assert [c[2] for c in calls] == [n for n, _ in SECTIONS] + [None]
    assert list(r.timings) == [n for n, _ in SECTIONS]  # per-section wall times
    assert all(t >= 0.0 for t in r.timings.values())


@pytest.mark.slow
def test_cli_report_bar_names_the_sections_and_reaches_100(capsys, tmp_path):
    """On the short time line of :func:`_quick_spec` (every section but the jammer's runs):
    the bar is the same code on every spec, and this report takes seconds, not half a
    minute of the paper detector's transient."""
    code, _, err = run_cli(capsys, "report", str(_quick_spec(tmp_path)), "--out",
                           str(tmp_path / "r"), "--paths", "10", "--threshold-paths", "10",
                           "--progress")
    assert code == 0
    frames = err.replace("\n", "\r").split("\r")
    named = {f.split(":")[1].strip() for f in frames if f.startswith("eavesguard report: ")
             and f.count(":") >= 2 and "%" not in f.split(":")[1]}
    assert {"design", "transient", "attack"} <= named, named
    done = [f for f in frames if f.startswith("eavesguard report: 100%")]
    assert done and "/" not in done[-1]  # weights, not counts: no "n/total" on the bar


@pytest.mark.slow
def test_transient_design_progress_is_weighted_and_named():
    from dataclasses import replace

    from eavesguard.design.transient.design import SEARCHED, design_transient

    spec = eg.Spec.from_toml()
    det = replace(spec.detector, attack_time=60, horizon=100, paths=500, pfa=0.05)
    rec = Recorder()
    d = design_transient(spec.plant, spec.channel, replace(spec.design, window=30),
                         detector=det, grid=16, progress=rec)
    total, calls = rec.check()
    parts = [c[2] for c in calls]
    assert parts[0] == "steady design and threshold" and parts[-1] == "done"
    assert {"scan of h", "refining h", "final expectations"} <= set(parts)
    assert d.evaluations == SEARCHED  # the search's passes were counted in the total
    # the weights: a tenth of a grid pass per unit, each pass 10 units
    passes = [b[0] - a[0] for a, b in zip(calls, calls[1:], strict=False)
              if b[2] in ("scan of h", "refining h")]
    assert passes[1:].count(10) == SEARCHED - 1 and set(passes[1:]) <= {0, 10}


_QUICK_DETECTOR = """
[detector]
kappa = 0.01
attack_time = 60
horizon = 160
pfa = 0.1
paths = 2000
"""


def _quick_spec(tmp_path):
    """The built-in example with a short time line (the docstring's ``quick`` spec, window 40)."""
    text = eg.example_path().read_text(encoding="utf-8").split("[detector]")[0]  # to [design]
    body = eg.example_path().read_text(encoding="utf-8").split("[simulation]")[1]
    spec = tmp_path / "quick.toml"
    spec.write_text(text + "window = 40\n" + _QUICK_DETECTOR + "\n[simulation]" + body,
                    encoding="utf-8")
    return spec


@pytest.mark.slow
def test_cli_design_transient_draws_a_bar(capsys, tmp_path):
    """On the paper's plant with a short time line (the docstring's ``quick`` spec): the
    bar is the same code on every spec, and this one designs in a few seconds."""
    spec = _quick_spec(tmp_path)
    code, out, err = run_cli(capsys, "design", str(spec), "--transient", "--progress")
    assert code == 0 and "eavesguard design --transient: done: 100%" in err, err
    code, out, err = run_cli(capsys, "design", str(spec), "--transient")
    assert code == 0 and err == ""  # stderr is not a terminal here: no bar


def test_mmse_design_progress_counts_skipped_candidates_and_pilots(paper_ss):
    from eavesguard.design.against.design import design_mmse
    from eavesguard.design.against.mmse import PILOT_CANDIDATES

    rec = Recorder()
    design_mmse(paper_ss, gamma_e=0.3, gamma_bar=0.5, legit_budget=0.9, eaves_epsilon=0.3,
                seed=1, key=KEY, paths=16, steps=30, burn_in=10, grid=3, progress=rec)
    total, calls = rec.check()
    # every candidate of the two grids in mu, and the pilots, counted from the first call
    assert total >= 2 * 3 - 1 + PILOT_CANDIDATES["matched"] and len(calls) >= 2 * 3


@pytest.mark.slow
@pytest.mark.parametrize("example, builder, names", [
    ("examples/unstable.toml", "eavesguard.reports.document.sections.unstable:"
     "build_unstable_report", ["spec", "analysis", "design", "attack"]),
    ("examples/bursty.toml", "eavesguard.reports.document.sections.bursty:build_bursty_report",
     ["channels", "steady_state", "design", "detection", "closed_loop", "bursts"]),
])
def test_the_unstable_and_bursty_reports_name_their_sections(tmp_path, example, builder,
                                                             names):
    import importlib

    module, name = builder.split(":")
    build = getattr(importlib.import_module(module), name)
    rec = Recorder()
    r = build(eg.Spec.from_toml(example), tmp_path / "r",
              ReportOptions(paths=20, threshold_paths=400), progress=rec)
    total, calls = rec.check()  # before: one progress(1, 1) at the very end
    assert [c[2] for c in calls] == [*names, None]
    assert list(r.timings) == names


def test_threshold_and_study_already_count_equal_units_to_a_known_total(paper_plant):
    """The two commands that nearly did it before: steps of the sampled recursion, row
    batches of equal size (each the same cost), the total the same from the first call.
    The threshold's bar stopped at 816 of 1,999 (41 %) when every path had alarmed before
    the horizon; it now ends at 100 %."""
    import numpy as np

    from eavesguard.design.studies.channel_grid import run_study
    from eavesguard.design.threshold.design import threshold_design

    det = eg.Spec.from_toml().detector
    rec = Recorder()
    threshold_design(det, gamma=0.2, gamma_bar=0.5, h=3e-3, method="sampled", paths=50,
                     seed=1, progress=rec)
    rec.calls.insert(0, (0, rec.calls[0][1], None))  # its bar opens at the first step
    total, calls = rec.check()
    assert total == det.horizon - 1 and calls[-1][0] == total
    rec = Recorder()
    run_study(paper_plant, gamma_bar=np.linspace(0.3, 0.9, 9), gamma_e=np.linspace(0.1, 0.5, 3),
              gamma=0.2, progress=rec)
    rec.calls.insert(0, (0, rec.calls[0][1], None))
    total, calls = rec.check()
    assert [c[0] for c in calls] == list(range(total + 1))
