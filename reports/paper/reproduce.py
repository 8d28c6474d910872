"""Reproduction of the paper: every number it prints, and its figures that carry data.

The paper's printed values are the constants of :data:`PAPER_VALUES`, each
with the section or figure it comes from.  The computed values come from
``models`` (steady state, Lemmas 2-3, Theorem 1, the detector) and the
Monte Carlo engine; nothing printed by the paper is used as a result.  The
table shows paper vs computed with the relative difference, and a note
where they disagree (docs/theory.md §4: several printed values do not follow
from the stated parameters).

A printed number "agrees" when the computed value, rounded to the printed
number of decimals, equals it; a claim ("J_e > J for every mu") agrees when
the computed quantity has the claimed property.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from eavesguard.design.threshold.design import threshold_design
from eavesguard.design.threshold.detection_stats import detection_summary, moving_average_statistics
from eavesguard.models.base.choices import DetectorKind
from eavesguard.models.detection.shiryaev import (
    channel_outcomes,
    moving_average,
    shiryaev_posterior,
    stopping_times,
)
from eavesguard.models.expectations.steady import (
    SteadyState,
    eaves_error_trace,
    legit_error_trace,
    mu_open_loop,
    steady_state,
)
from eavesguard.models.montecarlo.engine import simulate
from eavesguard.models.system.spec import Spec, load_spec, paper_example_path
from eavesguard.reports.paper.numbers import (
    PbarScaleFit,
    crossing_mu,
    fit_pbar_scale,
    zero_alarm_edge,
)
from eavesguard.reports.paper.reproduce_transient import (
    transient_blocks,
    transient_data,
    transient_series,
)
from eavesguard.reports.render.folder import package_versions, write_documents, write_folder

__all__ = ["PaperValue", "PAPER_VALUES", "ReproductionRow", "Reproduction", "reproduce_values",
           "ReproduceOptions", "write_reproduction", "share_text"]

def share_text(count: int, total: int) -> str:
    """``"0.05 % (1 of 1997 paths)"``: a fraction with enough digits to be non-zero when it is."""
    if total <= 0:
        return "no paths"
    pct = 100.0 * count / total
    digits = 0 if count == 0 or pct >= 10 else max(1, -int(np.floor(np.log10(pct))))
    return f"{pct:.{digits}f} % ({count} of {total} paths)"


@dataclass(frozen=True)
class PaperValue:
    """A number or claim printed in the paper.

    Attributes
    ----------
    key : str
        Identifier (also the key in ``data.json``).
    quantity : str
        What it is.
    paper : float
        The printed value (for a claim, the number the claim is about).
    source : str
        Where the paper prints it (section or figure label).
    decimals : int or None
        Printed decimals; ``None`` for a claim.
    claim : {">", "<=", "=="} or None
        For a claim: how the computed value must compare with ``paper``.
    """

    key: str
    quantity: str
    paper: float
    source: str
    decimals: int | None
    claim: str | None = None


#: The paper's printed numbers, with their source.
PAPER_VALUES: tuple[PaperValue, ...] = (
    PaperValue("spectral_radius", "rho(A)", 0.7562, "sec:relative", 4),
    PaperValue("trace_P_bar", "tr P_bar", 0.0114, "sec:relative", 4),
    PaperValue("trace_P_noise", "tr P_n", 0.0502, "sec:relative", 4),
    PaperValue("trace_P_open_loop", "tr P_OP", 0.0388, "sec:relative", 4),
    PaperValue("mu_op_0.7", "mu_OP, gamma_bar = 0.5, gamma_e = 0.7", 0.7178,
               "sec:relative, fig:relperformance", 4),
    PaperValue("mu_op_0.5", "mu_OP, gamma_bar = 0.5, gamma_e = 0.5", 0.7125,
               "sec:relative, fig:relperformance", 4),
    PaperValue("mu_op_0.3", "mu_OP, gamma_bar = 0.5, gamma_e = 0.3", 0.7074,
               "sec:relative, fig:relperformance", 4),
    PaperValue("crossing_0.3", "mu where J_e - J changes sign, gamma_bar = 0.5, gamma_e = 0.3",
               0.14, "sec:relative, fig:relperformance", 2),
    PaperValue("mu_cut_off", "smallest mu with J_e > J and J_e > tr P_OP, gamma_bar = 1, "
               "gamma_e = 0", 0.705, "sec:relative, fig:relperformance", 3),
    PaperValue("min_rel_0.7", "min over mu of (J_e - J)/J, gamma_e = 0.7 (claim: > 0)", 0.0,
               "sec:relative, fig:relperformance", None, ">"),
    PaperValue("rel_at_0_0.5", "(J_e - J)/J at mu = 0, gamma_e = gamma_bar = 0.5 (claim: = 0)",
               0.0, "sec:relative, fig:relperformance", 4),
    PaperValue("mean_before", "mean packet arrival without attack, 1 - gamma", 0.8,
               "sec:examples, fig:movav", 1),
    PaperValue("mean_after", "mean packet arrival under attack, 1 - gamma_bar", 0.7,
               "sec:examples, fig:movav", 1),
    PaperValue("movav_false_alarm", "naive moving-average test: false alarm at k", 668,
               "sec:examples, fig:movav", 0),
    PaperValue("h_zero_alarm", "threshold h at the edge of zero false alarms", 3e-3,
               "sec:examples, fig:QCD", 3),
    PaperValue("pfa_at_h", "false-alarm probability at h = 3e-3 (claim: zero)", 0.0,
               "sec:examples, fig:QCD", None, "=="),
    PaperValue("detection_time", "alarm time k at h = 3e-3 (attack at k = 700)", 779,
               "sec:examples, fig:QCD, fig:esterrordirect", 0),
    PaperValue("detection_delay", "detection delay at h = 3e-3", 79, "sec:examples", 0),
    PaperValue("mu_0.8_admissible", "mu = 0.8 satisfies Theorem 1 (gamma_e = 0.3): mu - mu_OP "
               "(claim: > 0)", 0.0, "sec:examples, fig:esterrordirect", None, ">"),
    PaperValue("legit_below_open_loop", "max over k of tr P_k - tr P_OP on simulated paths "
               "(claim: <= 0)", 0.0, "sec:examples, fig:esterrordirect", None, "<="),
    PaperValue("eaves_after_noise", "tr P^e_k after an accepted noise packet (claim: tr P_n)",
               0.0502, "sec:examples, fig:esterrordirect", 4),
)


@dataclass(frozen=True)
class ReproductionRow:
    """One line of the paper-vs-computed table."""

    key: str
    quantity: str
    source: str
    paper: float
    computed: float | None
    relative_difference: float | None
    agrees: bool | None
    note: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return dict(self.__dict__)


@dataclass(frozen=True)
class ReproduceOptions:
    """Sampling sizes and seed of the sampled rows and figures."""

    paths: int = 2000
    threshold_paths: int = 5000
    seed: int = 779
    #: Log-odds grid cells of the transient expectations and the joint design (§9).
    transient_grid: int = 2048


@dataclass(frozen=True)
class Reproduction:
    """The reproduction table and the data behind the figures.

    Attributes
    ----------
    rows : tuple of ReproductionRow
    series : dict
        Arrays for the figures (curves, one sampled path, delays).
    options : ReproduceOptions
    notes : tuple of str
        Parts omitted because a component is missing.
    pbar_scale : PbarScaleFit or None
        The one scale of ``P_bar`` that reproduces the printed ``mu_OP``
        (docs/theory.md §4.1).
    """

    rows: tuple[ReproductionRow, ...]
    series: dict[str, Any] = field(repr=False)
    options: ReproduceOptions
    notes: tuple[str, ...]
    pbar_scale: PbarScaleFit | None = None

    def row(self, key: str) -> ReproductionRow:
        """The row ``key``."""
        for r in self.rows:
            if r.key == key:
                return r
        raise KeyError(key)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (rows only; figures' arrays are separate)."""
        return {"rows": [r.to_dict() for r in self.rows], "options": self.options.__dict__,
                "notes": list(self.notes),
                "pbar_scale": None if self.pbar_scale is None else self.pbar_scale.to_dict()}


def _agree(pv: PaperValue, value: float | None) -> bool | None:
    if value is None:
        return None
    if pv.claim == ">":
        return bool(value > pv.paper)
    if pv.claim == "<=":
        return bool(value <= pv.paper + 1e-12 * max(1.0, abs(pv.paper)))
    if pv.claim == "==":
        return bool(value == pv.paper)
    if pv.decimals is None:
        return None
    return bool(round(value, pv.decimals) == round(pv.paper, pv.decimals))


@dataclass
class _Values:
    """What the steps of :func:`reproduce_values` compute: values and notes by row key."""

    values: dict[str, float | None] = field(default_factory=dict)
    notes: dict[str, str] = field(default_factory=dict)
    series: dict[str, Any] = field(default_factory=dict)


def reproduce_values(options: ReproduceOptions | None = None, *,
                     progress: Callable[[int, int], None] | None = None) -> Reproduction:
    """Compute every number the paper prints (see :data:`PAPER_VALUES`).

    Parameters
    ----------
    options : ReproduceOptions, optional
        Sampling sizes and the root seed.
    progress : callable, optional
        ``progress(done, total)`` after each of the steps below.

    Returns
    -------
    Reproduction
        The steps, in order: the steady state and Theorem 1's thresholds
        (:func:`_steady_values`), fig:relperformance (:func:`_relative_values`),
        the detection example (:func:`_detection_values`), the false-alarm
        probability at the paper's ``h`` (:func:`_threshold_values`) and the
        closed-loop paths (:func:`_closed_loop_values`).
    """
    opt = options or ReproduceOptions()
    relative: Spec = load_spec(None)
    detection: Spec = load_spec(paper_example_path("paper_detection.toml"))
    ss = steady_state(relative.plant, "paper")
    out = _Values(series={"mu": np.linspace(0.0, 1.0, 401)})
    steps: list[Callable[[], Any]] = [
        lambda: _steady_values(out, relative.plant.spectral_radius, ss),
        lambda: _relative_values(out, ss),
        lambda: _detection_values(out, detection, opt),
        lambda: _threshold_values(out, detection, opt, ss),
        lambda: _closed_loop_values(out, detection, opt, ss),
        lambda: out.series.update(transient=transient_series(
            detection, ss, seed=opt.seed + 3, grid=opt.transient_grid)),
    ]
    for i, step in enumerate(steps):
        step()
        if progress is not None:
            progress(i + 1, len(steps))
    keys = ("mu_op_0.7", "mu_op_0.5", "mu_op_0.3")
    printed = {pv.key: pv.paper for pv in PAPER_VALUES}
    fit = fit_pbar_scale(ss, (0.7, 0.5, 0.3), tuple(printed[k] for k in keys))
    for k, f in zip(keys, fit.fitted, strict=True):
        out.notes[k] = (f"reproduced as {f:.4f} with P_bar scaled by {fit.scale:.4f} "
                        f"(tr P_bar = {fit.trace_P_bar:.5f}), the one scale fitted to the three "
                        "printed mu_OP")
    return Reproduction(rows=_rows(out), series=out.series, options=opt, notes=(),
                        pbar_scale=fit)


def _steady_values(out: _Values, spectral_radius: float, ss: SteadyState) -> None:
    """rho(A), the traces of eq:pbar/eq:openloop/eq:covuppereavesdropper, mu_OP (Theorem 1)."""
    v = out.values
    v["spectral_radius"] = spectral_radius
    v["trace_P_bar"], v["trace_P_noise"] = ss.trace_P_bar, ss.trace_P_noise
    v["trace_P_open_loop"] = ss.trace_P_open_loop
    for ge in (0.7, 0.5, 0.3):
        v[f"mu_op_{ge}"] = float(mu_open_loop(ss, ge))


def _relative_values(out: _Values, ss: SteadyState) -> None:
    """fig:relperformance: ``(J_e - J) / J`` for the four channel cases and its crossings."""
    v, mu = out.values, out.series["mu"]
    cross = crossing_mu(ss, 0.5, 0.3)
    v["crossing_0.3"] = cross.mu
    cut = crossing_mu(ss, 1.0, 0.0).mu
    v["mu_cut_off"] = None if cut is None else max(cut, float(mu_open_loop(ss, 0.0)))
    rel = {}
    for gb, ge in ((0.5, 0.7), (0.5, 0.5), (0.5, 0.3), (1.0, 0.0)):
        J = np.asarray(legit_error_trace(ss, gb, mu))
        rel[(gb, ge)] = (np.asarray(eaves_error_trace(ss, ge, mu)) - J) / J
    out.series.update(relative=rel, crossing=cross.to_dict())
    v["min_rel_0.7"] = float(np.min(rel[(0.5, 0.7)]))
    v["rel_at_0_0.5"] = float(rel[(0.5, 0.5)][0])
    out.notes["min_rel_0.7"] = ("claim holds: J_e > J for every mu" if v["min_rel_0.7"] > 0
                                else "claim fails")


def _detection_values(out: _Values, detection: Spec, opt: ReproduceOptions) -> None:
    """sec:examples: sampled packet outcomes, moving average, Shiryaev posterior, delays."""
    v, notes = out.values, out.notes
    det, ch = detection.detector, detection.channel
    attack, T = det.attack_time, det.horizon
    rng = np.random.default_rng(np.random.SeedSequence(opt.seed, spawn_key=(1,)))
    lam = channel_outcomes(rng, gamma=ch.gamma, gamma_bar=ch.gamma_bar, paths=opt.paths,
                           steps=T, change_time=attack)
    ma = moving_average_statistics(lam, window=det.window, gamma=ch.gamma,
                                   gamma_bar=ch.gamma_bar, attack_time=attack)
    v["mean_before"], v["mean_after"] = ma.mean_before, ma.mean_after
    v["movav_false_alarm"] = ma.first_false_alarm_median
    notes["movav_false_alarm"] = (
        f"one draw in the paper, alarm level unstated; computed: median first false alarm of "
        f"the moving-average test at level {ma.level:g} on the {ma.summary.false_alarms} of "
        f"{opt.paths} sampled paths that raise one")
    M = shiryaev_posterior(lam, gamma=ch.gamma, gamma_bar=ch.gamma_bar, kappa=det.kappa)
    edge = zero_alarm_edge(M, attack)
    v["h_zero_alarm"] = edge.h
    notes["h_zero_alarm"] = (f"largest h without false alarm on {opt.paths} sampled paths "
                             "(depends on the number of paths)")
    tau = stopping_times(M, det.h)
    stats = detection_summary(tau, attack)
    out.series.update({"lam": lam[0], "posterior": M[0], "tau": int(tau[0]),
                       "delays": stats.delays, "false_alarms": stats.false_alarms,
                       "missed": stats.missed, "average": moving_average(lam[0], det.window),
                       "h": det.h, "level": ma.level, "attack_time": attack, "gamma": ch.gamma,
                       "gamma_bar": ch.gamma_bar, "window": det.window,
                       "detection": stats.to_dict(), "detection_stats": stats,
                       "moving_average": ma.to_dict(), "zero_alarm_edge": edge.to_dict()})
    med = stats.delay_median
    v["detection_delay"] = med
    v["detection_time"] = None if med is None else attack + med
    if not stats.detections:
        notes["detection_delay"] = notes["detection_time"] = "no detection on the sampled paths"
        return
    within = share_text(*stats.within(79))
    notes["detection_delay"] = (
        f"the paper's 79 is far in the lower tail, atypical of the stated parameters; "
        f"computed: median over {stats.detections} detections (10-90 % range "
        f"{stats.delay_p10:g}-{stats.delay_p90:g}); {within} detect within 79 steps")
    notes["detection_time"] = (
        f"the paper's 779 is far in the lower tail, atypical of the stated parameters; "
        f"computed: {attack} + median delay over {stats.detections} detections (alarm "
        f"time 10-90 % range {stats.alarm_p10:g}-{stats.alarm_p90:g}); {within} alarm "
        f"by k = 779")


def _threshold_values(out: _Values, detection: Spec, opt: ReproduceOptions,
                      ss: SteadyState) -> None:
    """The false-alarm probability at the paper's ``h`` and the admissibility of mu = 0.8."""
    det, ch = detection.detector, detection.channel
    td = threshold_design(det, gamma=ch.gamma, gamma_bar=ch.gamma_bar, h=det.h,
                          paths=opt.threshold_paths, seed=opt.seed)
    out.values["pfa_at_h"] = float(td.pfa)
    out.notes["pfa_at_h"] = (f"{td.method} estimate on {td.paths} pre-change paths"
                             + (f", one-sided {100 * td.confidence:g} % upper bound "
                                f"{td.pfa_upper:.3g}" if td.pfa_upper is not None else ""))
    admissible = 0.8 - float(mu_open_loop(ss, ch.gamma_e))
    out.values["mu_0.8_admissible"] = admissible
    out.notes["mu_0.8_admissible"] = "claim holds" if admissible > 0 else "claim fails"


def _closed_loop_values(out: _Values, detection: Spec, opt: ReproduceOptions,
                        ss: SteadyState) -> None:
    """The claims of fig:esterrordirect on 200 simulated paths with the alarm at the paper's
    ``h`` (the figure itself: :mod:`reports.paper.reproduce_transient`)."""
    det, ch = detection.detector, detection.channel
    tr_op = ss.trace_P_open_loop
    one = simulate(ss, gamma=ch.gamma, gamma_bar=ch.gamma_bar, gamma_e=ch.gamma_e,
                   mu=detection.encoding.mu, paths=200, steps=1000, seed=opt.seed + 2,
                   attack_time=det.attack_time, detector=DetectorKind.SHIRYAEV, h=det.h,
                   kappa=det.kappa, keep_paths=200)
    s = one.samples
    tl, te = np.asarray(s.trace_P_legit), np.asarray(s.trace_P_eaves)
    out.values["legit_below_open_loop"] = float(np.max(tl) - tr_op)
    out.notes["legit_below_open_loop"] = (f"over {tl.shape[0]} simulated paths of 1000 steps; "
                                          + ("claim holds" if np.max(tl) <= tr_op * (1 + 1e-12)
                                             else "claim fails"))
    noise_rx = (np.asarray(s.nu) == 0) & (np.asarray(s.u) == 0) & (np.asarray(s.lam_e) == 1)
    out.values["eaves_after_noise"] = float(np.mean(te[noise_rx])) if noise_rx.any() else None
    out.notes["eaves_after_noise"] = (f"mean over {int(noise_rx.sum())} accepted noise packets; "
                                      f"the computed tr P_n is {ss.trace_P_noise:.4g}")


def _rows(out: _Values) -> tuple[ReproductionRow, ...]:
    """The paper-vs-computed table, one row per :data:`PAPER_VALUES` entry."""
    rows = []
    for pv in PAPER_VALUES:
        c = out.values.get(pv.key)
        rd = None if c is None or pv.paper == 0 else (c - pv.paper) / abs(pv.paper)
        ag = _agree(pv, c)
        note = out.notes.get(pv.key, "")
        if ag is False and not note:
            note = "does not follow from the stated parameters (computed here from them)"
        rows.append(ReproductionRow(key=pv.key, quantity=pv.quantity, source=pv.source,
                                    paper=pv.paper, computed=c, relative_difference=rd,
                                    agrees=ag, note=note))
    return tuple(rows)


def write_reproduction(out: Path | str, rep: Reproduction) -> list[str]:
    """Write the folder of a reproduction (``report.md``, ``report.html``, ``data.json``, figures).

    Parameters
    ----------
    out : path
        Folder (written atomically, :func:`~eavesguard.reports.render.folder.write_folder`).
    rep : Reproduction
        From :func:`reproduce_values`.

    Returns
    -------
    list of str
        The files written, relative to ``out``.
    """
    from eavesguard.reports.render import figures
    from eavesguard.reports.render.document import Figure, Heading, Paragraph, Table, fmt

    s = rep.series

    def build(tmp: Path) -> list[str]:
        fig = tmp / "figures"
        fig.mkdir()
        names = ["relperformance.png", "movav.png", "qcd.png", "delays.png"]
        labels = {(0.5, 0.7): "worse", (0.5, 0.5): "equal", (0.5, 0.3): "better",
                  (1.0, 0.0): "much better"}
        figures.relative_performance(
            fig / names[0], mu=s["mu"], title="fig:relperformance, (J_e - J)/J",
            cases=[(f"eavesdropper {labels[k]}: gamma_bar = {k[0]:g}, gamma_e = {k[1]:g}", r)
                   for k, r in s["relative"].items()])
        k = np.arange(1, len(s["lam"]) + 1)
        figures.moving_average_figure(fig / names[1], k=k, average=s["average"],
                                      attack_time=s["attack_time"], mean_before=1 - s["gamma"],
                                      mean_after=1 - s["gamma_bar"], window=s["window"],
                                      title="fig:movav, one sampled path")
        figures.posterior_figure(fig / names[2], k=k, posterior=s["posterior"],
                                 attack_time=s["attack_time"], h=s["h"],
                                 detection_time=s["tau"] if s["tau"] > 0 else None,
                                 title="fig:QCD, the same path")
        figures.delay_histogram(fig / names[3], delays=s["delays"], h=s["h"],
                                paths=rep.options.paths, missed=s["missed"],
                                false_alarms=s["false_alarms"],
                                title="detection delays at h = 3e-3",
                                marker=(79, "the paper's single run: 79 (far in the lower tail)"))
        blocks = [Heading("Reproduction of the paper", 1),
                  Paragraph("Paper vs computed for every number the paper prints. Computed "
                            "values come from the models (never from the printed ones); "
                            f"sampled rows use {rep.options.paths} paths with root seed "
                            f"{rep.options.seed}. All eavesdropper numbers are for the naive "
                            "eavesdropper of the paper."),
                  Table(header=("quantity", "source", "paper", "computed", "rel. diff.",
                                "agrees", "note"),
                        rows=tuple((r.quantity, r.source, fmt(r.paper), fmt(r.computed),
                                    fmt(r.relative_difference), fmt(r.agrees), r.note)
                                   for r in rep.rows)),
                  Heading("Figures"),
                  Figure("figures/" + names[0], "fig:relperformance for the paper's plant.",
                         "fig:relperformance"),
                  Figure("figures/" + names[1], "fig:movav: moving average of one sampled "
                         "path (the paper shows one draw too); the shaded warm-up "
                         f"k < {s['window']} averages partial windows.", "fig:movav"),
                  Figure("figures/" + names[2], "fig:QCD: the no-change posterior of the same "
                         "path with h = 3e-3.", "fig:QCD"),
                  Figure("figures/" + names[3], "Detection delays over the sampled paths. The "
                         "paper's delay of 79 is far in the lower tail of this distribution "
                         "and atypical of the stated parameters: the lower decile is "
                         f"{fmt(s['detection']['delay_p10'])} and "
                         f"{share_text(*s['detection_stats'].within(79))} detect within 79 steps.",
                         "delays")]
        if "transient" in s:  # fig:esterrordirect over alarm times (docs/theory.md §9)
            more, tblocks = transient_blocks(fig, s["transient"])
            names += more
            blocks += tblocks
        if rep.pbar_scale is not None:  # why the printed mu_OP differ (docs/theory.md §4.1)
            fit = rep.pbar_scale
            pairs = ", ".join(f"{fmt(f)} (printed {fmt(p)})"
                              for f, p in zip(fit.fitted, fit.printed, strict=True))
            blocks.append(Paragraph(
                f"The printed mu_OP: one scale of P_bar, s = {fmt(fit.scale)} (tr P_bar = "
                f"{fmt(fit.trace_P_bar)} instead of {fmt(fit.trace_P_bar_computed)}), gives "
                f"mu_OP = {pairs}. The filter covariance is the only input "
                "of Theorem 1's threshold that differs; this suggests the paper computed mu_OP "
                "with a different (larger) sensor covariance than the a-posteriori solution of "
                "the filtering DARE, while tr P_OP (which does not involve the filter) agrees."))
        for n in rep.notes:
            blocks.append(Paragraph(f"Note: {n}."))
        data = {"reproduction": rep.to_dict(), "versions": package_versions(),
                "transient": transient_data(s["transient"]) if "transient" in s else None,
                "detection_counts": {"false_alarms": s["false_alarms"], "missed": s["missed"],
                                     "detections": int(len(s["delays"]))},
                "detection": s["detection"], "moving_average": s["moving_average"],
                "zero_alarm_edge": s["zero_alarm_edge"], "crossing": s["crossing"],
                "seed": rep.options.seed}
        return write_documents(tmp, blocks, data, title="eavesguard reproduction",
                               figures=[f"figures/{n}" for n in names])

    return write_folder(out, build)

