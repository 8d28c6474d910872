"""The sections of the design report (see :mod:`reports.document.build`).

Each section is a function ``(ctx) -> (blocks, data)``: it calls the model
and design layers, reads their result objects, draws its figures into
``ctx.figdir`` and returns the document blocks with a JSON-ready dict of
every number it shows.  Nothing here computes the model: ratios to
``tr P_OP`` and sign changes of curves are read off the layers' values.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from eavesguard.models.base.choices import Against
from eavesguard.models.base.errors import InfeasibleDesignError, SolverFailure, SpecError
from eavesguard.models.expectations.analysis import admissible_interval, analyse
from eavesguard.models.expectations.steady import eaves_error_trace, legit_error_trace, mu_open_loop
from eavesguard.reports.document.context import Context, scalars, table
from eavesguard.reports.paper.numbers import equal_traces, worst_case_curves
from eavesguard.reports.render import figures
from eavesguard.reports.render.document import (
    Block,
    BulletList,
    Figure,
    Heading,
    Paragraph,
    Table,
    fmt,
)
from eavesguard.reports.render.folder import package_versions

__all__ = ["intro_text", "summary", "RELPERFORMANCE_CASES", "relative_cases", "section_spec",
           "section_steady_state", "section_design", "section_curves", "section_relative",
           "section_limits", "section_reproducibility"]

#: The channel cases of the paper's fig:relperformance: (label, gamma_bar, gamma_e).
RELPERFORMANCE_CASES = (
    ("eavesdropper worse", 0.5, 0.7),
    ("equal channels", 0.5, 0.5),
    ("eavesdropper better", 0.5, 0.3),
    ("user cut off, eavesdropper perfect", 1.0, 0.0),
)


# -- sections ---------------------------------------------------------------------------------

def section_spec(ctx: Context) -> tuple[list[Block], dict]:
    """The specification the report is for."""
    spec = ctx.spec
    rows: list[tuple[str, Any, str]] = [("source", spec.source, "spec file")]
    plants = []
    for p in spec.plants:
        mats = {k: np.asarray(getattr(p, k)).tolist() for k in ("A", "C", "Q", "R")}
        plants.append({"name": p.name, **mats, "dt": p.dt, "states": list(p.state_names),
                       "form": p.form, "W": None if p.W is None else p.W.tolist()})
        for k, v in mats.items():
            rows.append((f"{p.name}.{k}", "[" + ", ".join(
                "[" + ", ".join(fmt(x) for x in r) + "]" for r in v) + "]", "plant (eq:lti)"))
        if p.form != "discrete":  # how the engineer wrote it (docs/theory.md §11)
            rows.append((f"{p.name} written as", p.form,
                         "sampled exactly (Van Loan) from Ac, G, Qc" if p.form == "continuous"
                         else "Q = G Qw G'"))
        if p.dt is not None:
            rows.append((f"{p.name}.dt", f"{p.dt:g} s", "sampling period: one step"))
        if p.states is not None:
            rows.append((f"{p.name}.states", ", ".join(p.states), "state names"))
        if p.W is not None:
            rows.append((f"{p.name}.W", "[" + ", ".join("[" + ", ".join(fmt(x) for x in r) + "]"
                                                       for r in p.W.tolist()) + "]",
                         "error weight: every trace of this report is tr(W P)"))
    dt = spec.dt
    ch = spec.channel.to_dict()
    for k, meaning in (("gamma", "user dropout before the attack"),
                       ("gamma_bar", "user dropout under attack"),
                       ("gamma_e", "eavesdropper dropout")):
        v = ch[k]
        rows.append((f"channel.{k}", "[" + ", ".join(fmt(x) for x in v) + "]"
                     if isinstance(v, list) else v, meaning))
    enc = spec.encoding
    rows += [("encoding.mu", enc.mu, "noise probability in the spec"),
             ("encoding.noise", enc.noise if isinstance(enc.noise, str) else "matrix",
              "noise covariance Sigma_n")]
    d = spec.design
    rows += [("design.legit_budget", d.legit_budget, "J <= budget tr P_OP"),
             ("design.eaves_margin", d.eaves_margin, "J_e >= (1 + margin) tr P_OP"),
             ("design.objective", d.objective, "what the design maximises")]
    det = None
    if spec.detector is not None:
        det = dataclasses.asdict(spec.detector)
        for k in ("kappa", "attack_time", "horizon", "pfa", "h", "confidence", "window"):
            value = det[k]
            if dt is not None and k in ("attack_time", "horizon", "window"):
                value = f"{value} steps ({value * dt:.6g} s)"  # seconds beside steps
            rows.append((f"detector.{k}", value, "detector (sec:Eavesdropper Detection)"))
    data = {"source": spec.source, "plants": plants, "channel": ch,
            "encoding": {"mu": enc.mu, "noise": enc.noise if isinstance(enc.noise, str)
                         else np.asarray(enc.noise).tolist()},
            "design": dataclasses.asdict(d), "detector": det, "dt": dt,
            "simulation": dataclasses.asdict(spec.simulation)}
    return [Heading("Specification"), table(rows, ("field", "value", "meaning"))], data


def section_steady_state(ctx: Context) -> tuple[list[Block], dict]:
    """Steady-state quantities of every plant (Lemmas 2-3, Theorem 1)."""
    blocks: list[Block] = [Heading("Steady state")]
    mu = ctx.spec.encoding.mu
    out = []
    for i, p in enumerate(ctx.spec.plants):
        a = analyse(p, ctx.spec.channel, mu=mu if mu is not None else 0.0,
                    noise=ctx.spec.encoding.noise, ss=ctx.ss(i))
        d = a.to_dict()
        out.append(d)
        if a.nominal_note:
            blocks.append(Paragraph(f"Note: {a.nominal_note}."))
        blocks.append(table([
            ("plant", a.plant, ""),
            ("rho(A)", a.spectral_radius, "spectral radius, stable if below one"),
            ("tr P_bar", a.trace_P_bar, "sensor, a-posteriori (eq:pbar)"),
            ("tr P_OP", a.trace_P_open_loop, "open loop (eq:openloop)"),
            ("tr P_n", a.trace_P_noise, f"naive eavesdropper after a noise packet ({a.noise})"),
            ("mu analysed", a.mu, "spec's encoding.mu"),
            ("J(mu)", a.J, "user, tr E[P] (Lemma 2)"),
            ("J_e(mu)", a.J_e, "naive eavesdropper, tr E[P^e] (Lemma 3)"),
            ("mu_OP", a.mu_open_loop, "Theorem 1: J_e > tr P_OP for mu_OP < mu < 1"),
        ]))
    return blocks, {"plants": out}


def section_design(ctx: Context) -> tuple[list[Block], dict]:
    """The design of ``mu``, its certificates and the binding constraint."""
    from eavesguard.design.mu.design import design_mu

    spec = ctx.spec
    blocks: list[Block] = [Heading("Design of mu")]
    ch = ctx.channel
    iv = admissible_interval(ctx.ss(0), ch.gamma_bar, ch.gamma_e,
                             legit_budget=spec.design.legit_budget,
                             eaves_margin=spec.design.eaves_margin)
    data: dict[str, Any] = {"available": True,
                            "interval": {"lo": iv.lo, "hi": iv.hi, "empty": iv.empty}}
    ctx.interval = None if iv.empty else (iv.lo, iv.hi)
    data["certified"] = _certified_design(ctx)
    if spec.design.against != Against.NAIVE:  # docs/theory.md §5.4, §5.5
        return _against_design(ctx, blocks, data)
    try:
        d = design_mu(list(spec.plants), spec.channel, spec.design,
                      noise=spec.encoding.noise)
    except (InfeasibleDesignError, SolverFailure) as exc:
        msg = " ".join(str(exc).split())
        kind = "infeasible" if isinstance(exc, InfeasibleDesignError) else "solver failure"
        ctx.notes.append(f"design {kind}: {msg}; the spec's encoding.mu is used")
        data["infeasible"] = msg
        blocks.append(Paragraph(f"**No feasible mu**: {msg}"))
        return blocks, data
    ctx.design = d
    if d.feasible:
        ctx.interval = (float(d.feasible[0]), float(d.feasible[1]))
    ctx.mu = float(d.mu)
    ctx.mu_source = "designed mu"
    ctx.encoding = ctx.encoding_at(ctx.mu)
    per_plant = [scalars(p) for p in d.plants]
    crit = d.critical_plant
    tr_op = next((p["trace_P_open_loop"] for p in per_plant
                  if p.get("name") == crit and p.get("trace_P_open_loop")),
                 ctx.ss(0).trace_P_open_loop)  # tr P_OP of the plant J and J_e are for
    feas = d.feasible
    bplant = d.binding_plant
    rows = [("designed mu", d.mu, f"maximises the {d.objective_name} objective"),
            ("J(mu)", d.J, "user, tr E[P] (Lemma 2)"),
            ("J_e(mu)", d.J_e, "naive eavesdropper, tr E[P^e] (Lemma 3)"),
            ("J / tr P_OP", d.J / tr_op, "at most design.legit_budget"),
            ("J_e / tr P_OP", d.J_e / tr_op, "at least one plus design.eaves_margin"),
            ("mu_OP", d.mu_open_loop,
             "Theorem 1" if d.worst_case is None else
             "true worst-case confidentiality threshold over the channel intervals"),
            ("feasible mu from", feas[0] if feas else None, "confidentiality end"),
            ("feasible mu to", feas[1] if feas else None, "budget end"),
            ("objective value", d.objective, d.objective_name),
            ("binding constraint", d.binding, "which constraint holds with equality"
             + (f", of plant {bplant}" if bplant is not None else "")),
            ("solver", d.solver, "certificate LMIs"), ("status", d.status, "solver status")]
    wc = d.worst_case
    if wc is not None and np.isfinite(wc.mu_open_loop):
        rows.insert(6, ("mu_OP, certified", wc.mu_open_loop_certified,
                        f"the subdivided LMI certificate proves J_e >= tr P_OP from here "
                        f"({fmt(wc.mu_open_loop_gap)} above the true threshold, Theorem 1 at "
                        f"the worst gamma_e = {fmt(wc.gamma_e_threshold)})"))
    blocks.append(table(rows))
    cert = scalars(d.certificate)
    if cert:
        blocks.append(Paragraph("Certificates (linear matrix inequalities whose solutions "
                                "bound the expected covariances, checked with numpy): an "
                                "upper bound on J and a lower bound on J_e at the designed mu."))
        blocks.append(Table(header=("certificate field", "value"),
                            rows=tuple((k, fmt(v)) for k, v in cert.items())))
    worst = scalars(d.worst_case)
    if worst:
        blocks.append(Paragraph("Worst case over the channel intervals:"))
        blocks.append(Table(header=("worst-case field", "value"),
                            rows=tuple((k, fmt(v)) for k, v in worst.items())))
    if len(per_plant) > 1:
        blocks.append(Paragraph(f"Per plant (J and J_e above are for the critical plant "
                                f"{crit}, the one with the smallest objective; the binding "
                                f"{d.binding} constraint is plant {bplant}'s):"
                                if bplant is not None else
                                f"Per plant (J and J_e above are for the critical plant "
                                f"{crit}; no constraint binds):"))
        keys = [k for k in ("name", "J", "J_e", "mu_open_loop", "trace_P_open_loop",
                            "objective", "certificate.valid", "worst_case.gamma_bar",
                            "worst_case.gamma_e") if k in per_plant[0]]
        blocks.append(Table(header=tuple(keys),
                            rows=tuple(tuple(fmt(p.get(k)) for k in keys) for p in per_plant)))
    if spec.channel.is_interval:
        ctx.notes.append("channel intervals: the design is robust over them; the J and J_e "
                         "curves show the worst case (midpoints dotted), the relative "
                         "performance and the time-domain sections use the nominal midpoints")
    blocks += _certified_blocks(data["certified"])
    data.update({"against": "naive", "critical_plant": crit, "mu": d.mu, "J": d.J,
                 "J_e": d.J_e, "J_ratio": d.J / tr_op,
                 "J_e_ratio": d.J_e / tr_op, "mu_open_loop": d.mu_open_loop,
                 "feasible": list(feas) if feas else None, "objective": d.objective,
                 "objective_name": d.objective_name, "binding": d.binding, "binding_plant": bplant,
                 "solver": d.solver,
                 "status": d.status, "certificate": cert, "worst_case": worst,
                 "plants": per_plant, "result": d.to_dict()})
    return blocks, data


def _certified_design(ctx: Context) -> dict[str, Any]:
    """The certified decoy design of the spec's plants (docs/theory.md §5.4), as data."""
    from eavesguard.design.against.certified import CERTIFIED_OBJECTIVES, design_certified

    des = ctx.spec.design
    objective = des.objective if des.objective in CERTIFIED_OBJECTIVES else "difference"
    try:
        d = design_certified(list(ctx.steady_states), ctx.spec.channel,
                             legit_budget=des.legit_budget, objective=objective,
                             aggregate=des.aggregate, eaves_share=des.eaves_share)
    except (InfeasibleDesignError, SpecError) as exc:
        return {"infeasible": " ".join(str(exc).split())}
    tr = d.trace_P_open_loop
    return {"decoys": d.decoys, "mu": d.mu, "J": d.J, "J_ratio": d.J / tr,
            "floor": d.certified_eaves_error, "floor_ratio": d.certified_eaves_error / tr,
            "full_information_floor_ratio": d.full_information_floor / tr,
            "eaves_share_bound": d.eaves_share_bound, "objective": objective,
            "critical_plant": d.plants[0]["name"], "result": d.to_dict()}


def _certified_blocks(cert: dict[str, Any]) -> list[Block]:
    """The certified decoy design beside the naive one: the guarantee that holds."""
    if "decoys" not in cert:
        return [Paragraph("Certified decoy design (every eavesdropper without the key): "
                          f"not available: {cert['infeasible']}")]
    return [Paragraph("The guarantee that holds against **every eavesdropper without the "
                      "key**: decoy tracks, one of K+1 sent per "
                      "step, the integer K on the labelled floor L_lab under the same budget."),
            table([("certified decoys K", cert["decoys"], f"mu = K/(K+1) = {fmt(cert['mu'])}"),
                   ("certified J / tr P_OP", cert["J_ratio"], "user, at the worst gamma_bar"),
                   ("certified floor L_lab / tr P_OP", cert["floor_ratio"],
                    "every eavesdropper without the key stays above it (labelled floor)"),
                   ("certified eavesdropper share bound", cert["eaves_share_bound"],
                    "(tr P_OP - L_lab) / (tr P_OP - J): at most this share of the user's gain"),
                   ("full-information floor L_K / tr P_OP",
                    cert["full_information_floor_ratio"], "the weaker floor, for comparison")])]


def _against_design(ctx: Context, blocks: list[Block], data: dict) -> tuple[list[Block], dict]:
    """``design.against = "certified" | "mmse"``: the report designs that ``mu``."""
    from eavesguard.reports.api.against import design_against

    spec = ctx.spec
    try:
        d = design_against(spec, spec.design, paths=min(ctx.options.paths, 2000))
    except InfeasibleDesignError as exc:
        msg = " ".join(str(exc).split())
        ctx.notes.append(f"design against the {spec.design.against} eavesdropper infeasible: "
                         f"{msg}; the spec's encoding.mu is used")
        data["infeasible"] = msg
        blocks.append(Paragraph(f"**No feasible design**: {msg}"))
        return blocks, data
    ctx.mu, ctx.encoding = float(d.mu), d.encoding
    ctx.mu_source = f"designed against the {d.against} eavesdropper ({d.encoding})"
    tr = d.trace_P_open_loop
    ch = ctx.channel
    J_e = float(eaves_error_trace(ctx.ss(0), ch.mean_losses().gamma_e, d.mu))
    rows = [("design against", d.against, d.guarantee),
            ("encoding", d.encoding, "decoy:K = K decoy tracks; matched = i.i.d. noise"),
            ("designed mu", d.mu, "share of non-real packets"),
            ("J / tr P_OP", d.J / tr, "user, at the worst gamma_bar, at most the budget"),
            ("naive eavesdropper J_e / tr P_OP", J_e / tr,
             f"the paper's eavesdropper (trusts every packet, {spec.encoding.noise_label} "
             "noise law), for comparison")]
    if d.certified_eaves_error is not None:
        rows.append(("certified floor L_lab / tr P_OP", d.certified_eaves_error / tr,
                     "every eavesdropper without the key stays above it"))
        rows.append(("certified eavesdropper share bound", d.eaves_share_bound,
                     "(tr P_OP - L_lab) / (tr P_OP - J)"))
    if d.eaves_error is not None:
        lo, hi = d.eaves_error_ci
        rows.append(("measured MMSE eavesdropper / tr P_OP", d.eaves_error / tr,
                     f"95 % CI [{fmt(lo / tr)}, {fmt(hi / tr)}], {d.paths} paths x {d.steps} "
                     "steps"))
    blocks.append(table(rows))
    blocks.extend(Paragraph(f"Note: {n}") for n in d.notes)
    data.update({"against": d.against, "encoding": d.encoding, "mu": d.mu, "J": d.J,
                 "J_ratio": d.J / tr, "J_e": J_e, "J_e_ratio": J_e / tr,
                 "binding": f"designed against the {d.against} eavesdropper",
                 "critical_plant": d.plants[0]["name"] if d.plants else None,
                 "result": d.to_dict()})
    return blocks, data


def section_curves(ctx: Context) -> tuple[list[Block], dict]:
    """``J`` and ``J_e`` against ``mu`` with the marks, per plant."""
    blocks: list[Block] = [Heading("J and J_e against mu")]
    ch = ctx.channel
    mu = np.linspace(0.0, 1.0, ctx.options.mu_points)
    out = []
    robust = ctx.spec.channel.is_interval
    for i, p in enumerate(ctx.spec.plants):
        ss = ctx.ss(i)
        J = np.asarray(legit_error_trace(ss, ch.gamma_bar, mu))
        Je = np.asarray(eaves_error_trace(ss, ch.gamma_e, mu))
        mop = float(mu_open_loop(ss, ch.gamma_e))
        name = f"j_vs_mu_{i}.png" if len(ctx.spec.plants) > 1 else "j_vs_mu.png"
        mdes = ctx.mu if ctx.design is not None else None
        feasible = ctx.interval if i == 0 else None
        entry: dict[str, Any] = {"plant": p.name, "mu": mu, "J": J, "J_e": Je,
                                 "mu_open_loop": mop,
                                 "trace_P_open_loop": ss.trace_P_open_loop, "mu_design": mdes}
        if robust:
            # the robust design is held to the worst channel of the intervals: plot those
            # curves (dense evaluation, design.reproduction), the midpoint ones thin
            sc = ctx.spec.channel
            w = worst_case_curves(ss, sc.gamma_bar, sc.gamma_e, mu)
            gb, ge = w.gamma_bar_interval, w.gamma_e_interval
            figures.j_vs_mu(
                ctx.figure(name), mu=mu, J=w.J, J_e=w.J_e, feasible=feasible,
                trace_open_loop=ss.trace_P_open_loop, mu_open_loop=w.mu_open_loop,
                budget=ctx.spec.design.legit_budget, mu_design=mdes,
                J_label=rf"worst-case $J$ user, $\bar\gamma$ = {gb[1]:g} (Lemma 2)",
                J_e_label=rf"worst-case $J_e$, min over $\gamma_e$ in [{ge[0]:g}, {ge[1]:g}]",
                mu_open_loop_label="worst-case Theorem 1",
                extra=[(rf"midpoint $J$, $\bar\gamma$ = {ch.gamma_bar:g}", J,
                        {"color": "tab:blue", "ls": ":", "alpha": 0.7}),
                       (rf"midpoint $J_e$, $\gamma_e$ = {ch.gamma_e:g}", Je,
                        {"color": "tab:orange", "ls": ":", "alpha": 0.7})],
                title=rf"plant {p.name}: worst case over $\bar\gamma$ in [{gb[0]:g}, "
                      rf"{gb[1]:g}], $\gamma_e$ in [{ge[0]:g}, {ge[1]:g}]")
            caption = (f"Worst-case J (user, at gamma_bar = {gb[1]:g}, the top of its interval) "
                       f"and worst-case J_e (naive eavesdropper of the paper, the minimum over "
                       f"gamma_e in [{ge[0]:g}, {ge[1]:g}] at each mu) against mu for plant "
                       f"{p.name}: the curves the robust design is held to, with tr P_OP, the "
                       "worst-case mu_OP, the user budget, the robust admissible interval "
                       "(true worst case) and the designed mu. Dotted: the curves at the nominal "
                       f"midpoints gamma_bar = {ch.gamma_bar:g}, gamma_e = {ch.gamma_e:g}.")
            entry["worst_case"] = w.to_dict()
        else:
            figures.j_vs_mu(ctx.figure(name), mu=mu, J=J, J_e=Je, feasible=feasible,
                            trace_open_loop=ss.trace_P_open_loop, mu_open_loop=mop,
                            budget=ctx.spec.design.legit_budget, mu_design=mdes,
                            title=rf"plant {p.name}: $\bar\gamma$ = {ch.gamma_bar:g}, "
                                  rf"$\gamma_e$ = {ch.gamma_e:g}")
            caption = (f"J (user) and J_e (naive eavesdropper of the paper) against mu for "
                       f"plant {p.name}, with tr P_OP, mu_OP, the user budget and the designed "
                       "mu.")
        blocks.append(Figure(f"figures/{name}", caption, f"J and J_e against mu, {p.name}"))
        out.append(entry)
    return blocks, {"plants": out}


def relative_cases(channel: Any, nominal: Any) -> tuple[tuple[str, float, float], ...]:
    """The spec's channels for fig:relperformance: ``(label, gamma_bar, gamma_e)``.

    The spec's (nominal) channel; for intervals also the corner worst for privacy
    (``gamma_bar`` high, ``gamma_e`` low) and the best one; and, as a reference, equal
    channels (``gamma_e = gamma_bar``, where ``J_e = J`` at ``mu = 0``).  The paper's
    own cases (:data:`RELPERFORMANCE_CASES`) are drawn by ``eavesguard reproduce``.
    """
    gb, ge = float(nominal.gamma_bar), float(nominal.gamma_e)
    cases = [("spec", gb, ge)]
    gbi, gei = channel.interval("gamma_bar"), channel.interval("gamma_e")
    if (gbi.lo, gei.lo) != (gbi.hi, gei.hi):
        cases += [("spec, worst corner", gbi.hi, gei.lo), ("spec, best corner", gbi.lo, gei.hi)]
    if ge != gb:
        cases.append(("equal channels", gb, gb))
    return tuple(cases)


def section_relative(ctx: Context) -> tuple[list[Block], dict]:
    """``(J_e - J) / J`` for the spec's channels (fig:relperformance, :func:`relative_cases`)."""
    ss = ctx.ss(0)
    mu = np.linspace(0.0, 1.0, ctx.options.mu_points)
    cases, rows, curves = [], [], []
    for label, gb, ge in relative_cases(ctx.spec.channel, ctx.channel):
        J = np.asarray(legit_error_trace(ss, gb, mu))
        Je = np.asarray(eaves_error_trace(ss, ge, mu))
        rel = (Je - J) / J
        cross = list(equal_traces(ss, gb, ge).mu)
        mop = float(mu_open_loop(ss, ge))
        curves.append((f"{label}: gamma_bar = {gb:g}, gamma_e = {ge:g}", rel))
        cases.append({"label": label, "gamma_bar": gb, "gamma_e": ge, "mu": mu,
                      "relative": rel, "mu_open_loop": mop, "crossings": cross})
        rows.append((label, fmt(gb), fmt(ge), fmt(mop),
                     ", ".join(fmt(c) for c in cross) or "none"))
    name = "relperformance.png"
    figures.relative_performance(ctx.figure(name), mu=mu, cases=curves,
                                 title=f"plant {ctx.spec.plants[0].name}: (J_e - J)/J")
    blocks: list[Block] = [
        Heading("Relative performance (fig:relperformance)"),
        Figure(f"figures/{name}", "Relative difference (J_e - J)/J against mu for the spec's "
               "channels (with intervals, their corners worst and best for privacy) and equal "
               "channels for reference, naive eavesdropper (the paper's fig:relperformance "
               "drawn for this spec).",
               "relative performance"),
        Table(header=("case", "gamma_bar", "gamma_e", "mu_OP", "J_e = J at mu (in [0, 1])"),
              rows=tuple(rows))]
    return blocks, {"cases": cases}


def section_limits(ctx: Context) -> tuple[list[Block], dict]:
    """The limits of the guarantee (docs/theory.md §5)."""
    items = (
        "Every J_e in this report is for the **naive eavesdropper of the paper**, which trusts "
        "every packet (eq:esteavesdropper). The confidentiality guarantee (Theorem 1) is a "
        "statement about that eavesdropper only.",
        "An eavesdropper that knows the scheme (Kerckhoffs: everything but the key is public) "
        "can ignore or gate packets; its minimum-mean-square error never exceeds tr P_OP, so "
        "against it the scheme can at best hold the eavesdropper at open loop, never beyond.",
        "The indicator u_k must come from the keyed generator shared by sensor and user; a "
        "predictable generator voids the guarantee.",
        "Channels are modelled as i.i.d. Bernoulli dropouts with the stated probabilities; the "
        "robustness study (eavesguard study) shows how the design moves when they differ.",
        "Detection numbers come from sampled paths; the threshold's false-alarm bound is a "
        "one-sided Clopper-Pearson bound at the stated confidence, not a certainty.",
    )
    return [Heading("Limits of the guarantee"), BulletList(items)], {"items": list(items)}


def summary(data: dict[str, Any]) -> tuple[list[Block], dict]:
    """The headline numbers, read from the sections' data."""
    des, det, cl = data.get("design", {}), data.get("detection", {}), data.get("closed_loop", {})
    # the guarantee that holds leads: the certified decoy design, then the designed mu with
    # the measured scheme-aware eavesdropper, and the paper's naive eavesdropper last
    rows: list[tuple[str, Any, str]] = _certified_rows(des)
    if "mu" in des:
        bp = des.get("binding_plant")
        why = (f"{des['binding']} constraint binds" + (
            f" (plant {bp})" if bp is not None and len(des.get("plants") or ()) > 1 else "")
            if des.get("against", "naive") == "naive" else des["binding"])
        rows += [("designed mu", des["mu"], why),
                 ("J / tr P_OP", des["J_ratio"], "user, at most the budget")]
        rows += _measured_rows(data.get("attack", {}))
        rows += [("naive eavesdropper J_e / tr P_OP", des["J_e_ratio"],
                  "the paper's eavesdropper (trusts every packet) at the designed mu; above "
                  "one: confidential against the naive eavesdropper only")]
    else:
        rows.append(("designed mu", None, des.get("infeasible", "design not available")))
        rows += _measured_rows(data.get("attack", {}))
    stats = det.get("statistics")
    if stats:
        thr = det.get("threshold", {})
        rows += [("threshold h", det["h"], "no-change posterior alarm level"),
                 ("false-alarm bound", thr.get("pfa_upper"), "one-sided Clopper-Pearson"),
                 ("median detection delay", stats["delay_median"], "samples after the attack")]
    steady = cl.get("steady")
    if steady:
        rows += [("J, Monte Carlo", steady["J_mc"], "closed loop, against Lemma 2"),
                 ("naive eavesdropper J_e, Monte Carlo", steady["J_e_mc"],
                  "closed loop, against Lemma 3")]
    out = {k: v for k, v, _ in rows}
    return [Heading("Summary"), table(rows)], out


def _measured_rows(att: dict[str, Any]) -> list[tuple[str, Any, str]]:
    """The measured MMSE eavesdropper at the designed mu (the attack section's cell)."""
    at = att.get("at_designed_mu")
    if not at:
        return []
    return [("MMSE eavesdropper / tr P_OP, measured", at["ratio"],
             f"knows the scheme, {at['encoding']} at mu = {fmt(at['mu'])}; 95 % CI "
             f"[{fmt(at['ci_ratio'][0])}, {fmt(at['ci_ratio'][1])}]; gets "
             f"{fmt(at['gain'])} of the user's gain over open loop")]


def _certified_rows(des: dict[str, Any]) -> list[tuple[str, Any, str]]:
    """The certified decoy design: its K, the user's J and the labelled floor."""
    cert = des.get("certified") or {}
    if "decoys" in cert:
        return [("certified decoys K", cert["decoys"],
                 f"every eavesdropper without the key (labelled floor); mu = K/(K+1) = "
                 f"{fmt(cert['mu'])}"),
                ("certified J / tr P_OP", cert["J_ratio"], "user with K decoys"),
                ("certified floor L_lab / tr P_OP", cert["floor_ratio"],
                 "no eavesdropper without the key does better"),
                ("certified eavesdropper share bound", cert["eaves_share_bound"],
                 "at most this share of the user's gain, for any eavesdropper without the key")]
    if cert:
        return [("certified decoys K", None, cert.get("infeasible", "not available"))]
    return []


def intro_text(ctx: Context) -> str:
    """The paragraph under the title."""
    omitted = (" Parts omitted or degraded: " + "; ".join(ctx.notes) + ".") if ctx.notes else ""
    return (f"Design report for the spec {ctx.spec.source} (root seed {ctx.seed}). "
            "All figures of J_e are for the naive eavesdropper of the paper; see the section "
            "on the limits of the guarantee." + omitted)


def section_reproducibility(ctx: Context) -> tuple[list[Block], dict]:
    """Seeds, sample sizes and package versions behind the numbers."""
    o = ctx.options
    det, td = ctx.spec.detector, ctx.threshold
    s = ctx.seed
    seeds: dict[str, Any] = {"root": s}
    rows = [("root seed", s, "spec simulation.seed unless --seed")]
    if det is not None:
        tseed = td.seed if td is not None else det.seed
        tpaths = td.paths if td is not None else (o.threshold_paths or det.paths)
        seeds["threshold_design"] = tseed
        rows += [("threshold design seed", tseed, "detector.seed (as eavesguard design)"),
                 ("threshold design paths", tpaths, "pre-change paths (detector.paths unless "
                  "--threshold-paths)")]
        if ctx.detection_ran:
            seeds["detection_paths"] = {"seed": s, "spawn_key": [1]}
            rows.append(("detection paths seed", s, "SeedSequence(root, spawn_key=(1,)): "
                         "packet outcomes of the detection section"))
    else:
        tpaths = None
    for key, seed, use in (("closed_loop_mean", s + 1, "closed-loop Monte Carlo means over time"),
                           ("steady_state", s, "steady-state Monte Carlo under attack"),
                           ("closed_loop_path", s + 2, "one closed-loop path with the alarm")):
        if key in ctx.simulation_seeds:
            seeds[key] = seed
            rows.append((f"simulation seed, {key.replace('_', ' ')}", seed, use))
    rows += [("Monte Carlo paths", o.paths, "closed loop and detection sections"),
             ("mu grid points", o.mu_points, "curves"),
             ("steps after the attack", o.after_attack, "closed-loop simulations")]
    versions = package_versions()
    blocks: list[Block] = [Heading("Reproducibility"), table(rows, ("item", "value", "use")),
                           Table(header=("package", "version"),
                                 rows=tuple((k, v) for k, v in versions.items()))]
    return blocks, {"seed": s, "seeds": seeds, "paths": o.paths, "threshold_paths": tpaths,
                    "mu_points": o.mu_points, "after_attack": o.after_attack,
                    "versions": versions}
