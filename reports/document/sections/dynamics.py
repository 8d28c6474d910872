"""The time-domain sections of the design report: detection and closed-loop traces.

Detection (sec:Eavesdropper Detection): the threshold ``h`` from
:func:`design.threshold.design.threshold_design`, then sampled packet outcomes
(:func:`models.detection.shiryaev.channel_outcomes`), their moving average
(fig:movav), the no-change posterior (fig:QCD) and the histogram of
detection delays at ``h``.

Closed loop (fig:esterrordirect): the Monte Carlo engine
:func:`models.montecarlo.engine.simulate`; its mean squared errors against the
analytic expectation :func:`models.expectations.trajectory.expected_covariance_trajectory`,
its steady-state averages against Lemmas 2-3, and one path's covariance
traces around the attack and the alarm.

Seeds: the root seed ``s`` gives the detection paths
``SeedSequence(s, spawn_key=(1,))`` and the simulations ``s``, ``s + 1``
and ``s + 2``; all are recorded in ``data.json``.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from typing import Any

import numpy as np

from eavesguard.design.threshold.design import threshold_design
from eavesguard.design.threshold.detection_stats import detection_summary, moving_average_statistics
from eavesguard.models.base.choices import DetectorKind
from eavesguard.models.base.errors import InfeasibleDesignError, SolverFailure
from eavesguard.models.detection.shiryaev import (
    channel_outcomes,
    moving_average,
    shiryaev_posterior,
    stopping_times,
)
from eavesguard.models.expectations.steady import eaves_error_trace, legit_error_trace
from eavesguard.models.expectations.trajectory import expected_covariance_trajectory
from eavesguard.models.montecarlo.engine import simulate
from eavesguard.reports.document.context import Context, scalars, table
from eavesguard.reports.render import figures
from eavesguard.reports.render.document import Block, Figure, Heading, Paragraph, Table, fmt

__all__ = ["section_detection", "section_closed_loop"]


def section_detection(ctx: Context) -> tuple[list[Block], dict]:
    """Threshold design, moving average, posterior and delay histogram."""
    det = ctx.spec.detector
    blocks: list[Block] = [Heading("Detection")]
    ctx.h = None
    if det is None:
        ctx.notes.append("the spec has no [detector] section: detection omitted, and the "
                         "closed-loop traces assume the alarm at the attack time")
        blocks.append(Paragraph("The spec has no detector section; detection is omitted."))
        return blocks, {"available": False}
    ch = ctx.channel
    data: dict[str, Any] = {"available": True}
    h = det.h
    td = None
    if det.pfa is None and det.h is None:
        ctx.notes.append("[detector] gives neither pfa (a false-alarm target) nor h (a fixed "
                         "threshold): detection omitted")
        blocks.append(Paragraph("The detector section gives neither a false-alarm target "
                                "(pfa) nor a threshold (h); detection is omitted."))
        return blocks, {**data, "available": False}
    try:
        # detector.paths and detector.seed unless --threshold-paths: the same h as
        # `eavesguard design` (design_mu designs it with the spec's defaults)
        td = threshold_design(det, gamma=ch.gamma, gamma_bar=ch.gamma_bar,
                              paths=ctx.options.threshold_paths, seed=det.seed)
        ctx.threshold = td
    except (InfeasibleDesignError, SolverFailure) as exc:
        msg = " ".join(str(exc).split())
        ctx.notes.append(f"threshold design failed: {msg}")
        data["threshold_error"] = msg
        blocks.append(Paragraph(f"**Threshold design failed**: {msg}"))
    if td is not None:
        h = float(td.h)
        tds = {k: v for k, v in scalars(td).items()
               if v is not None and not k.startswith("timings.")}
        data["threshold"] = tds
        blocks.append(Paragraph(f"Threshold design ({tds.get('method')}, {tds.get('paths')} "
                                f"pre-change paths, seed {tds.get('seed')}):"))
        blocks.append(Table(header=("threshold field", "value"),
                            rows=tuple((k, fmt(v)) for k, v in tds.items())))
    elif h is None:
        blocks.append(Paragraph("No threshold: the threshold design is missing or failed "
                                "and the spec fixes none; detection is omitted."))
        return blocks, {**data, "available": False}
    ctx.h = h
    ctx.detection_ran = True
    paths, T, attack = ctx.options.paths, det.horizon, det.attack_time
    seed_seq = np.random.SeedSequence(ctx.seed, spawn_key=(1,))
    lam = channel_outcomes(np.random.default_rng(seed_seq), gamma=ch.gamma,
                           gamma_bar=ch.gamma_bar, paths=paths, steps=T, change_time=attack)
    M = shiryaev_posterior(lam, gamma=ch.gamma, gamma_bar=ch.gamma_bar, kappa=det.kappa)
    stats = detection_summary(stopping_times(M, h), attack).to_dict(with_delays=True)
    ma = moving_average_statistics(lam, window=det.window, gamma=ch.gamma,
                                   gamma_bar=ch.gamma_bar, attack_time=attack)
    level, ma_stats = ma.level, ma.to_dict()
    k = np.arange(1, T + 1)
    tau0 = int(stopping_times(M[:1], h)[0])
    avg0 = moving_average(lam[0], det.window)
    figures.moving_average_figure(ctx.figure("movav.png"), k=k, average=avg0, attack_time=attack,
                                  mean_before=1 - ch.gamma, mean_after=1 - ch.gamma_bar,
                                  window=det.window, title="one path: moving average (fig:movav)")
    figures.posterior_figure(ctx.figure("posterior.png"), k=k, posterior=M[0], attack_time=attack,
                             h=h, detection_time=tau0 if tau0 > 0 else None,
                             title="one path: no-change posterior (fig:QCD)")
    figures.delay_histogram(ctx.figure("delays.png"), delays=stats["delays"], h=h, paths=paths,
                            missed=stats["missed"], false_alarms=stats["false_alarms"],
                            title=f"detection delay at h = {h:.3g}, attack at k = {attack}")
    rows = [("paths", stats["paths"], f"sampled with root seed {ctx.seed} (spawn key 1)"),
            ("threshold h", h, "alarm when the no-change posterior falls to h"),
            ("false alarms", stats["false_alarms"], "alarms before the attack"),
            ("missed", stats["missed"], f"no alarm by k = {T}"),
            ("mean delay", stats["delay_mean"], "samples after the attack"),
            ("median delay", stats["delay_median"], "samples"),
            ("delay, lower decile", stats["delay_p10"], "samples"),
            ("delay, upper decile", stats["delay_p90"], "samples"),
            ("alarm of the path shown", tau0, "k (minus one: never)"),
            ("moving-average level", level, "naive test: alarm when the average falls to it"),
            ("moving-average false alarms", ma_stats["false_alarms"], "same paths"),
            ("moving-average median delay", ma_stats["delay_median"], "samples")]
    blocks += [
        table(rows),
        Figure("figures/movav.png", f"Moving average (window {det.window}) of one sampled "
               "path of the user's packet outcomes, with the means before and under attack; "
               f"the shaded warm-up k < {det.window} averages partial windows (the test "
               "ignores it).", "moving average"),
        Figure("figures/posterior.png", "No-change posterior of the same path (log scale) "
               "with the threshold h and the alarm.", "no-change posterior"),
        Figure("figures/delays.png", f"Detection delays over {paths} sampled paths at the "
               "designed h.", "delay histogram")]
    data.update({"h": h, "seed": ctx.seed, "spawn_key": 1, "statistics": stats,
                 "moving_average": ma_stats, "path_alarm": tau0,
                 "path_lambda": lam[0].astype(int), "path_average": avg0,
                 "path_posterior": M[0]})
    return blocks, data


@dataclass(frozen=True)
class _Window:
    """The time axis of the closed-loop section: attack, run length, the steps shown."""

    attack: int
    steps: int
    lo: int

    @property
    def k(self) -> np.ndarray:
        """The steps shown, ``lo .. steps - 1``."""
        return np.arange(self.lo, self.steps)


def section_closed_loop(ctx: Context) -> tuple[list[Block], dict]:
    """Closed-loop error traces around attack and detection (fig:esterrordirect).

    Named steps: the analytic expected trajectory (:func:`_expected_trajectory`),
    the Monte Carlo means against it (:func:`_mean_against_analytic`), the
    steady state under attack against Lemmas 2-3 (:func:`_steady_under_attack`),
    the figure of the means (:func:`_mean_figure`) and one path with the
    Shiryaev alarm (:func:`_one_path`).
    """
    blocks: list[Block] = [Heading("Closed loop around attack and detection")]
    if ctx.mu is None:
        ctx.notes.append("no mu (no design and no encoding.mu): closed-loop traces omitted")
        blocks.append(Paragraph("No mu to simulate; closed-loop traces are omitted."))
        return blocks, {"available": False}
    det, spec = ctx.spec.detector, ctx.spec
    attack = det.attack_time if det is not None else max(spec.simulation.attack_time, 100)
    win = _Window(attack=attack, steps=attack + ctx.options.after_attack, lo=max(0, attack - 50))
    key = _simulation_key(spec, ctx.seed)
    known, data = _expected_trajectory(ctx, win)
    data["indicator_key"] = ("encoding.key of the spec" if spec.encoding.key else
                             "derived from the root seed (a simulation key, not for deployment)")
    series, mean_blocks, mean_data = _mean_against_analytic(ctx, win, known, key)
    steady_blocks, data["steady"] = _steady_under_attack(ctx, key)
    blocks += mean_blocks + steady_blocks + [_mean_figure(ctx, win, series)]
    data.update(mean_data)
    if ctx.h is not None and det is not None:
        path_blocks, path_data = _one_path(ctx, win, key)
        blocks += path_blocks
        data.update(path_data)
    else:
        ctx.notes.append("no detector threshold: the single-path trace with the Shiryaev "
                         "alarm is omitted")
    return blocks, data


def _expected_trajectory(ctx: Context, win: _Window) -> tuple[Any, dict[str, Any]]:
    """Step 1: ``E tr P_k`` and ``E tr P^e_k`` with the alarm at the attack (models.trajectory)."""
    ch = ctx.channel
    known = expected_covariance_trajectory(ctx.ss(0), gamma=ch.gamma, gamma_bar=ch.gamma_bar,
                                           gamma_e=ch.gamma_e, mu=ctx.mu, steps=win.steps,
                                           attack_time=win.attack, detection_time=win.attack)
    data: dict[str, Any] = {"mu": ctx.mu, "mu_source": ctx.mu_source, "attack_time": win.attack,
                            "steps": win.steps, "window": [int(win.lo), int(win.steps - 1)],
                            "analytic_legit": known.trace_legit[win.lo:],
                            "analytic_eaves": known.trace_eaves[win.lo:]}
    return known, data


def _mean_against_analytic(ctx: Context, win: _Window, known: Any, key: bytes
                           ) -> tuple[list, list[Block], dict[str, Any]]:
    """Step 2: Monte Carlo means over time (seed ``s + 1``) and their largest deviation."""
    ch, P, lo = ctx.channel, ctx.options.paths, win.lo
    mc = simulate(ctx.ss(0), gamma=ch.gamma, gamma_bar=ch.gamma_bar, gamma_e=ch.gamma_e,
                  mu=ctx.mu, paths=P, steps=win.steps, seed=ctx.seed + 1,
                  attack_time=win.attack, detector=DetectorKind.KNOWN, key=key)
    series = [("E tr P_k user, analytic", known.trace_legit[lo:],
               {"color": "tab:blue", "lw": 2}),
              ("E tr P^e_k naive eavesdropper, analytic", known.trace_eaves[lo:],
               {"color": "tab:orange", "lw": 2, "ls": "-."}),
              ("MC mean squared error, user", np.asarray(mc.mse_legit)[lo:],
               {"color": "tab:blue", "lw": 1, "alpha": 0.7}),
              ("MC mean squared error, eavesdropper", np.asarray(mc.mse_eaves)[lo:],
               {"color": "tab:orange", "lw": 1, "alpha": 0.7})]
    z = {}
    for who, mean, se, ref in (("legit", mc.mse_legit, mc.mse_legit_se, known.trace_legit),
                               ("eaves", mc.mse_eaves, mc.mse_eaves_se, known.trace_eaves)):
        se = np.asarray(se)[lo:]
        ok = se > 0
        z[who] = float(np.max(np.abs(np.asarray(mean)[lo:] - ref[lo:])[ok] / se[ok]))
    ctx.simulation_seeds.update({"closed_loop_mean": ctx.seed + 1, "steady_state": ctx.seed})
    data = {"mc_paths": P, "mc_seed": ctx.seed + 1, "mc_legit": np.asarray(mc.mse_legit)[lo:],
            "mc_eaves": np.asarray(mc.mse_eaves)[lo:], "max_z": z, "steps_shown": len(win.k)}
    text = (f"Monte Carlo means over time ({P} paths, seed {ctx.seed + 1}) against the "
            f"analytic trajectory over the {len(win.k)} steps shown: the largest deviation is "
            f"{fmt(z['legit'])} standard errors for the user and {fmt(z['eaves'])} for the "
            "eavesdropper (for independent steps, values up to about four are expected).")
    return series, [Paragraph(text)], data


def _steady_under_attack(ctx: Context, key: bytes) -> tuple[list[Block], dict[str, Any]]:
    """Step 3: 600 steps attacked throughout (seed ``s``) against Lemmas 2-3 at ``mu``."""
    ss, ch, mu, P = ctx.ss(0), ctx.channel, ctx.mu, ctx.options.paths
    st = simulate(ss, gamma=ch.gamma, gamma_bar=ch.gamma_bar, gamma_e=ch.gamma_e, mu=mu,
                  paths=P, steps=600, seed=ctx.seed, attack_time=0, detector=DetectorKind.KNOWN,
                  burn_in=100, key=key)
    J, Je = legit_error_trace(ss, ch.gamma_bar, mu), eaves_error_trace(ss, ch.gamma_e, mu)
    steady = {"paths": P, "steps": 600, "burn_in": 100, "seed": ctx.seed, "J": J,
              "J_mc": st.J_mc, "J_mc_ci": list(st.J_mc_ci), "J_e": Je,
              "J_e_mc": st.J_e_mc, "J_e_mc_ci": list(st.J_e_mc_ci)}
    blocks: list[Block] = [
        Paragraph(f"Steady state under attack with the alarm known at the attack time: Monte "
                  f"Carlo of the closed loop ({P} paths, 600 steps, burn-in 100, seed "
                  f"{ctx.seed}) against Lemmas 2-3 at mu = {fmt(mu)}."),
        Table(header=("quantity", "analytic", "Monte Carlo", "confidence interval of the mean"),
              rows=(("J", fmt(J), fmt(st.J_mc), f"[{fmt(st.J_mc_ci[0])}, {fmt(st.J_mc_ci[1])}]"),
                    ("J_e", fmt(Je), fmt(st.J_e_mc),
                     f"[{fmt(st.J_e_mc_ci[0])}, {fmt(st.J_e_mc_ci[1])}]")))]
    return blocks, steady


def _mean_figure(ctx: Context, win: _Window, series: list) -> Figure:
    """Step 4: the analytic and Monte Carlo means around the attack, as a figure."""
    figures.closed_loop_traces(ctx.figure("closed_loop_mean.png"), k=win.k, series=series,
                               attack_time=win.attack, detection_time=win.attack,
                               trace_open_loop=ctx.ss(0).trace_P_open_loop,
                               title=f"expected squared errors, mu = {ctx.mu:.4f}, alarm at "
                                     "attack",
                               ylabel="expected squared error (state units)$^2$")
    return Figure("figures/closed_loop_mean.png", "Expected squared errors of the user and the "
                  "naive eavesdropper with the alarm at the attack time: the analytic "
                  "trajectory (models.trajectory) and the Monte Carlo mean over "
                  f"{ctx.options.paths} closed-loop paths (seed {ctx.seed + 1}).",
                  "expected squared errors over time")


def _one_path(ctx: Context, win: _Window, key: bytes) -> tuple[list[Block], dict[str, Any]]:
    """Step 5: one simulated path (seed ``s + 2``) with the Shiryaev alarm at ``h``."""
    ss, ch, det, h = ctx.ss(0), ctx.channel, ctx.spec.detector, ctx.h
    one = simulate(ss, gamma=ch.gamma, gamma_bar=ch.gamma_bar, gamma_e=ch.gamma_e, mu=ctx.mu,
                   paths=min(ctx.options.paths, 200), steps=win.steps, seed=ctx.seed + 2,
                   attack_time=win.attack, detector=DetectorKind.SHIRYAEV, h=h, kappa=det.kappa,
                   keep_paths=1, key=key)
    tau = int(one.detection_times[0])
    ctx.simulation_seeds["closed_loop_path"] = ctx.seed + 2
    on = tau + 1 if tau >= 0 else None
    lo, hi = win.lo, min(win.steps, win.attack + 150)  # the paper's window: 50 before, 150 after
    tl = np.asarray(one.samples.trace_P_legit)[0][lo:hi]
    te = np.asarray(one.samples.trace_P_eaves)[0][lo:hi]
    series = [("tr P_k user, one path (eq:estlegitimate)", tl, {"color": "tab:blue", "lw": 1.5}),
              ("tr P^e_k naive eavesdropper, one path (eq:esteavesdropper)", te,
               {"color": "tab:orange", "lw": 1.2, "ls": "-.", "alpha": 0.9})]
    figures.closed_loop_traces(ctx.figure("closed_loop_path.png"), k=np.arange(lo, hi),
                               series=series, attack_time=win.attack, detection_time=on,
                               trace_open_loop=ss.trace_P_open_loop,
                               title=f"one path with the Shiryaev alarm, h = {h:.3g}")
    block = Figure("figures/closed_loop_path.png", "Covariance traces along one simulated "
                   "closed-loop path (fig:esterrordirect; not the path of the detection "
                   "figures) with the Shiryaev detector at the designed h; the encoding starts "
                   "the step after the alarm.", "one path of covariance traces")
    return [block], {"path_seed": ctx.seed + 2, "path_alarm": tau, "path_encoding_on": on,
                     "path_legit": tl, "path_eaves": te}


def _simulation_key(spec: Any, seed: int) -> bytes:
    """The indicator key of the report's simulations.

    The spec's ``encoding.key`` when it has one; otherwise a key derived from
    the root seed, so that the same seed reproduces every number of the
    report.  A derived key is fine for a simulation and useless for a
    deployment (anyone who knows the seed knows it; docs/theory.md §6).
    """
    if spec.encoding.key:
        return bytes.fromhex(spec.encoding.key)
    return hashlib.blake2b(f"eavesguard report simulation key, seed {seed}".encode(),
                           digest_size=32).digest()
