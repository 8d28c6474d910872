"""fig:esterrordirect as an expectation over alarm times, and the transient metrics table.

The paper shows one simulated run of the covariance traces through the attack and
the alarm.  Here (docs/theory.md §9) the figure shows the exact expectations
``E tr P_k``, ``E tr P^e_k`` over the channels, the indicator and the alarm time
(:mod:`models.expectations.transient`) on top of the 10-90 % band of the per-step squared errors
over simulated paths of the whole loop, for two designs: the paper's example
(``mu = 0.8``, ``h = 3e-3``) and the joint ``(mu, h)`` design
(:func:`design.transient.design.design_transient`) for the paper's false-alarm target
``pfa = 0.01`` (``examples/paper.toml``) on the detection example; a table gives the
window metrics of both.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from eavesguard.design.transient.design import design_transient
from eavesguard.models.expectations.steady import SteadyState
from eavesguard.models.expectations.transient_window import METRIC_NAMES, transient_expectation
from eavesguard.models.montecarlo.engine import simulate
from eavesguard.models.system.spec import Spec

__all__ = ["transient_series", "transient_blocks", "transient_data", "band_case",
           "PAPER_PFA", "BAND_PATHS"]

#: The false-alarm target of the paper's design spec (examples/paper.toml).
PAPER_PFA = 0.01
#: Simulated paths behind each band.
BAND_PATHS = 400


def band_case(label: str, ss: SteadyState, detection: Spec, mu: float, h: float, *, seed: int,
              grid: int, channel: Any = None) -> dict[str, Any]:
    """Exact expectations at ``(mu, h)`` and the 10-90 % bands of :data:`BAND_PATHS` paths."""
    det, ch = detection.detector, channel or detection.channel
    steps, window = det.attack_time + detection.design.window, detection.design.window
    kw = dict(gamma=ch.gamma, gamma_bar=ch.gamma_bar, gamma_e=ch.gamma_e, mu=mu,
              kappa=det.kappa, h=h, attack_time=det.attack_time)
    exact = transient_expectation(ss, **kw, steps=steps, window=window, grid=grid)
    sim = simulate(ss, **kw, paths=BAND_PATHS, steps=steps, seed=seed, detector="shiryaev",
                   keep_paths=BAND_PATHS)
    s = sim.samples
    return {"label": label, "exact": exact, "seed": seed,
            "band_legit": tuple(np.quantile(s.sq_err_legit, [0.1, 0.9], axis=0)),
            "band_eaves": tuple(np.quantile(s.sq_err_eaves, [0.1, 0.9], axis=0)),
            "mc_user_window_mean": float(s.sq_err_legit[:, det.attack_time:].mean()),
            "mc_eaves_window_mean": float(s.sq_err_eaves[:, det.attack_time:].mean())}


def transient_series(detection: Spec, ss: SteadyState, *, seed: int,
                     grid: int) -> dict[str, Any]:
    """The two cases of the module docstring: exact expectations, bands, the joint design.

    Parameters
    ----------
    detection : Spec
        The paper's detection example (``examples/paper_detection.toml``).
    ss : SteadyState
        Its steady state.
    seed : int
        Root seed of the band simulations (``seed`` and ``seed + 1``).
    grid : int
        Log-odds grid cells of the exact expectations and the design.

    Returns
    -------
    dict
        ``cases`` (paper's example, joint design) and ``design`` (the joint design).
    """
    det = dataclasses.replace(detection.detector, h=None, pfa=PAPER_PFA)
    joint = design_transient(detection.plant, detection.channel, detection.design,
                             detector=det, noise=detection.encoding.noise, grid=grid)
    cases = [band_case("paper's example", ss, detection, detection.encoding.mu,
                       detection.detector.h, seed=seed, grid=grid),
             band_case("joint design", ss, detection, joint.mu, joint.h, seed=seed + 1,
                       grid=grid)]
    return {"cases": cases, "design": joint}


def transient_data(series: dict[str, Any]) -> dict[str, Any]:
    """What ``data.json`` records of the transient (every number the report prints)."""
    d = series["design"]
    return {"cases": [{"label": c["label"], **c["exact"].metrics(),
                       "objective": c["exact"].objective, "band_paths": BAND_PATHS,
                       "band_percent": [10, 90],
                       "band_seed": c["seed"],
                       "mc_user_window_mean": c["mc_user_window_mean"],
                       "mc_eaves_window_mean": c["mc_eaves_window_mean"]}
                      for c in series["cases"]],
            "joint_design": {"mu": d.mu, "h": d.h, "h_max": d.h_max, "pfa_target": d.pfa_target,
                             "pfa_sampled": d.pfa_sampled, "pfa_upper": d.pfa_upper,
                             "separate_mu": d.separate.mu, "gain": d.gain,
                             "binding": d.binding, "h_binding": d.h_binding}}


def transient_blocks(fig_dir: Path | Any, series: dict[str, Any],
                     names: tuple[str, ...] = ("esterrordirect.png", "esterrordirect_joint.png")
                     ) -> tuple[list[str], list[Any]]:
    """Write one figure per case and return ``(file names, report blocks)``.

    ``fig_dir`` is a folder, or a callable giving the path of a new figure by name.
    """
    from eavesguard.reports.render.document import Figure, Paragraph, Table, fmt
    from eavesguard.reports.render.figures_transient import transient_figure

    path = fig_dir if callable(fig_dir) else (lambda name: fig_dir / name)
    blocks = []
    for name, c in zip(names, series["cases"], strict=True):
        e = c["exact"]
        transient_figure(path(name), trace_legit=e.trace_legit, trace_eaves=e.trace_eaves,
                         trace_open_loop=e.trace_P_open_loop, attack_time=e.attack_time,
                         window=e.window, alarm_pmf=e.alarm_pmf, band_legit=c["band_legit"],
                         band_eaves=c["band_eaves"], band_paths=BAND_PATHS,
                         start=max(e.attack_time - 100, 0),
                         title=f"fig:esterrordirect over alarm times, {c['label']} "
                               f"(mu = {fmt(e.mu)}, h = {fmt(e.h)})")
        blocks.append(Figure(
            "figures/" + name, f"fig:esterrordirect, {c['label']}: the exact expected squared "
            "errors over the channels, the indicator and the alarm time (lines), on the 10-90 % "
            f"band of the per-step squared errors of {BAND_PATHS} simulated paths (seed "
            f"{c['seed']}), from 100 steps before the attack; instead of the paper's one run.",
            "fig:esterrordirect"))
    d, cases = series["design"], series["cases"]
    rows = [(name, *(fmt(getattr(c["exact"], name)) for c in cases))
            for name in ("mu", "h", *METRIC_NAMES)]
    rows.append(("objective", *(fmt(c["exact"].objective) for c in cases)))
    blocks.append(Table(header=("transient metric", *(c["label"] for c in cases)),
                        rows=tuple(rows)))
    blocks.append(Paragraph(
        f"Window: {cases[0]['exact'].window} steps from the attack. The joint design maximises "
        "the window average of E tr P^e - E tr P under the user's window budget, the steady "
        f"constraints and the false-alarm target pfa = {fmt(d.pfa_target)} (sampled "
        f"{fmt(d.pfa_sampled)}, upper bound {fmt(d.pfa_upper)}); the separate design (mu "
        f"{fmt(d.separate.mu)} from the steady design, h {fmt(d.h_max)} from the target) "
        f"reaches an objective lower by {fmt(d.gain)}."))
    return list(names), blocks
