"""The design report of a spec with an unstable plant (docs/theory.md §13).

``P_OP`` does not exist, so the sections of the stable report (ratios to
``tr P_OP``, Theorem 1, the detector) do not apply.  This report says what is
bounded and what diverges: the specification, the analysis (the user's ``J``
and ``mu_max``, the eavesdroppers' errors at the horizon and their growth),
the two designs (against the naive eavesdropper, and certified with decoys),
the attack table measured on common random numbers, and one log-scale figure
of each eavesdropper's error against the steps since the switch with the
certified decoy floor.  Like :mod:`reports.document.build` it reads result
objects and lays them out; the folder is written atomically.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from eavesguard.models.base.choices import Against
from eavesguard.models.base.errors import InfeasibleDesignError
from eavesguard.reports.document.context import ReportOptions
from eavesguard.reports.document.timed import run_sections, unstable_weight
from eavesguard.reports.render.document import (
    Block,
    BulletList,
    Figure,
    Heading,
    Paragraph,
    Table,
    fmt,
)
from eavesguard.reports.render.folder import package_versions, write_documents, write_folder

__all__ = ["build_unstable_report", "FIGURE"]

#: The report's figure.
FIGURE = "unstable_errors.png"
UNDEFINED = "undefined (unstable plant)"


def _rows(rows) -> tuple[tuple[str, ...], ...]:
    return tuple(tuple(fmt(c) if not isinstance(c, str) else c for c in r) for r in rows)


def _spec(spec: Any) -> tuple[list[Block], dict]:
    p, ch, enc, d = spec.plant, spec.channel, spec.encoding, spec.design
    rows = [("source", spec.source, "spec file")]
    for k in ("A", "C", "Q", "R"):
        m = np.asarray(getattr(p, k))
        rows.append((f"{p.name}.{k}", "[" + ", ".join("[" + ", ".join(fmt(x) for x in r) + "]"
                                                       for r in m) + "]", "plant (eq:lti)"))
    rows += [("spectral radius rho(A)", p.spectral_radius, "unstable (>= 1)"),
             ("tr P_OP", UNDEFINED, "the state has no stationary law"),
             ("channel gamma, gamma_bar, gamma_e", ", ".join(
                 str(v) for v in ch.to_dict().values()), "dropout probabilities"),
             ("encoding", "decoys" if enc.decoys else str(enc.noise_label),
              f"K = {enc.decoys}" if enc.decoys else f"mu = {enc.mu}"),
             ("design.legit_max", "-" if d.legit_max is None else d.legit_max,
              "the user's absolute budget, tr E[P] <= legit_max"),
             ("design.horizon", d.horizon, "the step after the switch at which an "
              "eavesdropper is judged")]
    data = {"source": spec.source, "plant": p.to_dict(), "channel": ch.to_dict(),
            "encoding": {"mu": enc.mu, "decoys": enc.decoys, "noise": enc.noise_label},
            "design": dataclasses.asdict(d)}
    return [Heading("Specification"), Table(("field", "value", "meaning"), _rows(rows))], data


def _analysis(spec: Any, api: Any) -> tuple[list[Block], dict, Any]:
    r = api.analyse(spec).plants[0]
    from eavesguard.reports.api.tables import unstable_analysis_tables

    (_, header, rows), = unstable_analysis_tables(r)
    bounded = ["the user" if r.user_bounded else None,
               "the oracle (told u_k)" if r.oracle_bounded and r.decoys is None else None]
    bounded = [b for b in bounded if b]
    diverge = ["the naive eavesdropper" if r.decoys is None else
               "every eavesdropper without the key (certified: L_lab(s) >= "
               f"{r.decoys}/{r.decoys + 1} tr Pi_s)"]
    if not r.user_bounded:
        diverge.append("the user (mu >= mu_max)")
    blocks: list[Block] = [
        Heading("What is bounded and what diverges"),
        Paragraph(f"The plant is unstable (rho(A) = {fmt(r.spectral_radius)}), so P_OP and "
                  "every ratio to tr P_OP are undefined; errors that grow do so like "
                  f"rho(A)^(2s) = {fmt(r.growth_rate)}^s, s the steps since the switch. "
                  f"Judged at the horizon T = {r.horizon}."),
        Table(tuple(header), _rows(rows)),
        BulletList((f"Bounded: {', '.join(bounded) if bounded else 'nothing'}.",
                    f"Diverges: {', '.join(diverge)}.",
                    f"Verdict: {r.verdict}."))]
    return blocks, r.to_dict(), r


def _designs(spec: Any, api: Any) -> tuple[list[Block], dict]:
    from eavesguard.reports.api.tables import unstable_design_tables

    blocks: list[Block] = [Heading("Design")]
    data: dict[str, Any] = {}
    if spec.design.legit_max is None:
        blocks.append(Paragraph("No design: the spec gives no design.legit_max (the user's "
                                "absolute budget)."))
        return blocks, {"skipped": "no design.legit_max"}
    for against in (Against.NAIVE, Against.CERTIFIED):
        try:
            res = api.design_unstable_spec(spec, against=against)
        except InfeasibleDesignError as exc:
            blocks.append(Paragraph(f"Against {against}: infeasible: {exc}"))
            data[against] = {"infeasible": str(exc)}
            continue
        (_, header, rows), = unstable_design_tables(res.design)
        blocks += [Paragraph(f"Against the {against} eavesdropper:"),
                   Table(tuple(header), _rows(rows)),
                   BulletList(tuple(res.design.notes))]
        data[against] = res.design.to_dict()
    return blocks, data


def _attack(spec: Any, options: ReportOptions, figdir: Path, analysis: Any
            ) -> tuple[list[Block], dict]:
    from eavesguard.reports.api.attack import unstable_attack
    from eavesguard.reports.render.unstable_figures import errors_after_switch_log

    seed = options.seed if options.seed is not None else spec.simulation.seed
    res = unstable_attack(spec, paths=options.paths, seed=seed)
    t = res.table
    s = np.arange(1, t.horizon + 1)
    rows = [(r.column, r.eavesdropper, r.at_horizon, r.half_width[-1],
             "-" if r.analytic is None else r.analytic[-1], r.growth_rate) for r in t.rows]
    styles = {("iid", "naive"): {"color": "tab:orange", "marker": "o"},
              ("iid", "mmse"): {"color": "tab:red", "marker": "s"},
              ("iid", "oracle"): {"color": "tab:green", "marker": "^"},
              (f"decoy:{t.decoys}", "naive"): {"color": "tab:purple", "marker": "v"},
              (f"decoy:{t.decoys}", "labelled"): {"color": "tab:brown", "marker": "D"}}
    names = {"iid": "i.i.d. noise", f"decoy:{t.decoys}": f"{t.decoys} decoy(s)"}
    bands = [(f"{r.eavesdropper} vs {names[r.column]} (measured, 95 % band)", r.mean,
              r.mean - r.half_width, r.mean + r.half_width, styles[(r.column, r.eavesdropper)])
             for r in t.rows if (r.column, r.eavesdropper) in styles]
    prior = next(r for r in t.rows if r.eavesdropper == "prior")
    curves = [("no packet: tr Pi_s (closed form)", prior.analytic, {"color": "gray", "ls": "--"})]
    for r in t.rows:
        if r.column == "iid" and r.eavesdropper in ("naive", "oracle") and r.analytic is not None:
            curves.append((f"{r.eavesdropper} vs i.i.d. noise (closed form)", r.analytic,
                           {"color": styles[(r.column, r.eavesdropper)]["color"], "lw": 1.0}))
    errors_after_switch_log(figdir / FIGURE, s=s, curves=curves, bands=bands,
                            floor=t.decoy_floor, user=res.J,
                            title=f"plant {t.plant}: eavesdroppers' errors after the switch "
                                  f"(mu = {t.mu:.3g})")
    blocks: list[Block] = [
        Heading("Attack"),
        Paragraph(f"Every eavesdropper on the same {t.paths} paths, from one step before the "
                  f"switch to the horizon T = {t.horizon} (seed {t.seed}, key fingerprint "
                  f"{t.key_fingerprint}); i.i.d. noise at mu = {fmt(t.mu)}"
                  + (f" beside {t.decoys} decoy track(s)." if t.decoys else ".")),
        Table(("encoding", "eavesdropper", f"error at s = {t.horizon}", "95% half width",
               "closed form", "growth / step"), _rows(rows)),
        Figure(f"figures/{FIGURE}", "Each eavesdropper's expected squared error against the "
               "steps since the switch, log scale: closed forms as lines, measured errors as "
               "markers with their 95 % bands, the certified decoy floor L_lab(s) in black and "
               "the user's bounded J dotted.", "errors after the switch, log scale"),
        BulletList(tuple(res.notes))]
    return blocks, res.to_dict()


def build_unstable_report(spec: Any, out: Path | str, options: ReportOptions | None = None,
                          *, progress: Callable[..., None] | None = None) -> Any:
    """Write the report of a spec with an unstable plant into ``out`` (atomically).

    Parameters
    ----------
    spec : Spec
        A single-plant spec whose plant has ``rho(A) >= 1``, with ``design.horizon``.
    out : path
    options : ReportOptions, optional
        ``paths`` (Monte Carlo paths of the attack) and ``seed``.
    progress : callable, optional
        ``progress(done, total, name)`` as each section starts and at the end
        (:func:`~eavesguard.reports.document.timed.run_sections`).

    Returns
    -------
    reports.document.build.ReportResult
    """
    from eavesguard.reports.api import commands as api
    from eavesguard.reports.document.build import ReportResult

    options = options or ReportOptions()
    start = time.perf_counter()
    spec.channel.require_iid("the report of an unstable plant")
    _ = spec.plant  # one plant
    holder: dict[str, Any] = {}

    def build(tmp: Path) -> list[str]:
        (tmp / "figures").mkdir()
        blocks: list[Block] = [Heading("eavesguard design report (unstable plant)", 1),
                               Paragraph(f"Design report for the spec {spec.source}: an "
                                         "unstable plant (the state grows without bound). "
                                         "Every number names the eavesdropper it holds "
                                         "against.")]
        data: dict[str, Any] = {"generated": _dt.datetime.now(_dt.UTC).isoformat(
            timespec="seconds"), "versions": package_versions(), "source": spec.source}
        found: dict[str, Any] = {}

        def analysis() -> None:
            b, data["analysis"], found["analysis"] = _analysis(spec, api)
            blocks.extend(b)

        def part(name: str, fn: Callable[[], tuple[list[Block], dict]]) -> Callable[[], None]:
            def run() -> None:
                b, data[name] = fn()
                blocks.extend(b)
            return run

        holder["timings"] = run_sections([
            ("spec", 1, part("spec", lambda: _spec(spec))),
            ("analysis", unstable_weight("analysis", spec, options), analysis),
            ("design", unstable_weight("design", spec, options),
             part("design", lambda: _designs(spec, api))),
            ("attack", unstable_weight("attack", spec, options),
             part("attack", lambda: _attack(spec, options, tmp / "figures",
                                            found["analysis"])))], progress)
        blocks += [Heading("Limits"), BulletList((
            "The analysis starts at the switch with a public branch point (the state one step "
            "before has covariance P_bar); the detector and the transient through the attack "
            "are not part of this report.",
            "Against i.i.d. noise an eavesdropper that knows the scheme approaches the oracle, "
            "which is bounded when q rho(A)^2 < 1: the naive eavesdropper's divergence is no "
            "privacy.",
            "With decoys the floor L_lab(s) is proved, for every eavesdropper without the key."))]
        return write_documents(tmp, blocks, data, title="eavesguard design report",
                               figures=[f"figures/{FIGURE}"])

    files = write_folder(out, build)
    return ReportResult(out=Path(out), files=tuple(files), notes=(),
                        seconds=time.perf_counter() - start, timings=holder["timings"])
