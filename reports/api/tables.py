"""The rows of each command's tables, in one place.

The command line prints them (``reports/cli/output.format_table``), a notebook
shows them as HTML (:meth:`~eavesguard.reports.api.display.Display._repr_html_`)
and ``to_frame()`` hands them to pandas, so the three always agree.  A table is
``(title, header, rows)``; a row is a tuple of cells (numbers stay numbers).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from eavesguard.models.expectations.analysis import Analysis

__all__ = ["Table", "QUANTITY_HEADER", "UNDEFINED", "seconds", "analysis_tables",
           "unstable_analysis_tables", "unstable_design_tables", "design_tables",
           "markov_design_tables", "threshold_tables",
           "simulate_tables", "MEANINGS", "transient_tables", "transient_rows",
           "transient_design_tables", "reproduce_tables", "attack_tables"]

#: A titled table: ``(title, header, rows)``.
Table = tuple[str, tuple[str, ...], list[tuple[Any, ...]]]

#: Header of the ``quantity / value / meaning`` tables.
QUANTITY_HEADER = ("quantity", "value", "meaning")

#: Where the numbers come from, per channel model: (user, eavesdropper, the three losses).
_WORDING = {
    "iid": ("Lemma 2", "Lemma 3", "dropout probabilities"),
    "gilbert-elliott": ("coupled Lyapunov equations of the bursty channel",) * 2
    + ("stationary loss probabilities (gilbert-elliott)",),
}


def seconds(steps: float, dt: float | None) -> str:
    """``"12 steps"``, or ``"12 steps (0.6 s)"`` when the sampling period is known."""
    text = f"{steps:g} steps"
    return text if dt is None else f"{text} ({steps * dt:.6g} s)"


#: What ``analyse`` shows for a value that does not exist for an unstable plant.
UNDEFINED = "undefined (unstable plant)"


def unstable_analysis_tables(r: Any) -> list[Table]:
    """``eavesguard analyse``'s table for an unstable plant (docs/theory.md §13)."""
    T = r.horizon
    rows: list[tuple[Any, ...]] = [
        ("plant", r.plant, ""),
        ("spectral radius rho(A)", r.spectral_radius, "unstable (>= 1)"),
        ("growth rate rho(A)^2", r.growth_rate, "per step, of every unbounded error"),
        ("tr P_bar", r.trace_P_bar, "sensor, a-posteriori (eq:pbar)"),
        ("tr P_OP", UNDEFINED, "the state has no stationary law"),
        ("gamma, gamma_bar, gamma_e", f"{r.gamma:g}, {r.gamma_bar:g}, {r.gamma_e:g}",
         "dropout probabilities"),
        ("mu", r.mu, "probability of sending noise" if r.decoys is None
         else f"K/(K+1), K = {r.decoys} decoy tracks"),
        ("J(mu)", "undefined (diverges: a rho(A)^2 >= 1)" if r.J is None else r.J,
         "user: steady tr E[P] (Lemma 2)"),
        ("mu_max", r.mu_max if r.mu_max >= 0 else "none (gamma_bar >= rho(A)^-2)",
         "user bounded iff mu < mu_max"),
    ]
    if r.legit_max is not None:
        rows.append(("legit_max", r.legit_max, "met" if r.within_budget else "NOT met"))
    rows += [
        ("horizon T", T, f"steps after the switch (at most {r.horizon_max} in float64)"),
        ("tr Pi_T", r.trace_Pi[-1], "eavesdropper that received nothing"),
        ("oracle error at T", r.oracle_error,
         "told u_k: floor against i.i.d. noise; " + ("bounded" if r.oracle_bounded
                                                     else "diverges")),
    ]
    if r.naive_error is not None:
        rows.append(("naive error at T", r.naive_error, "trusts every packet: diverges"))
    if r.decoy_floor is not None:
        rows.append(("decoy floor L_lab(T)", r.decoy_floor,
                     "certified: every eavesdropper without the key is above it"))
    return [(f"plant {r.plant} (unstable)", QUANTITY_HEADER, rows)]


def unstable_design_tables(d: Any) -> list[Table]:
    """``eavesguard design``'s table for an unstable plant (docs/theory.md §13)."""
    who = ("naive eavesdropper (trusts every packet)" if d.against == "naive" else
           "certified floor L_lab(T): every eavesdropper without the key")
    rows: list[tuple[Any, ...]] = [
        ("plant", d.plant, f"unstable; tr P_OP {UNDEFINED}"),
        ("against", d.against, who),
        ("mu", d.mu, "designed" + ("" if d.decoys is None else f": K/(K+1), K = {d.decoys}")),
        ("J(mu)", d.J, "user: steady tr E[P] (Lemma 2)"),
        ("legit_max", d.legit_max, "the user's absolute budget"),
        ("mu_max", d.mu_max, "user bounded iff mu < mu_max"),
        ("horizon T", d.horizon, "steps after the switch at which the eavesdropper is judged"),
        ("eavesdropper error at T", d.eaves_error, who),
        ("oracle error at T", d.oracle_error, "told u_k: what a scheme-aware eavesdropper "
         "approaches against i.i.d. noise; " + ("bounded" if d.oracle_bounded else "diverges")),
        (d.objective, d.value, "objective at mu"),
    ]
    if d.certificate is not None:
        c = d.certificate
        rows.append(("user LMI tr X", c.trace_X, f"{c.solver} {c.status}; slack min eig "
                     f"{c.min_eig:.2g} (relative); analytic J {c.J:.6g}"))
    return [(f"plant {d.plant} (unstable): design", QUANTITY_HEADER, rows)]


def analysis_tables(r: Analysis) -> list[Table]:
    """``eavesguard analyse``'s tables for one plant: the quantities, then per-state variances."""
    if not getattr(r, "stable", True):  # an UnstableAnalysis (docs/theory.md §13)
        return unstable_analysis_tables(r)
    lemma2, lemma3, losses = _WORDING[r.channel_model]
    rows: list[tuple[Any, ...]] = [("plant", r.plant, "")]
    if r.dt is not None:
        rows.append(("sampling period dt", f"{r.dt:g} s", "one step of the discrete plant"))
    if r.weight is not None:
        rows.append(("error weight W", r.weight, "every tr below, J and J_e are tr(W P)"))
    rows += [
        ("spectral radius rho(A)", r.spectral_radius, "stable if < 1"),
        ("tr P_bar", r.trace_P_bar, "sensor, a-posteriori (eq:pbar)"),
        ("tr P_OP", r.trace_P_open_loop, "open loop (eq:openloop)"),
        ("tr P_n", r.trace_P_noise, f"eavesdropper after a noise packet ({r.noise} noise)"),
        ("gamma, gamma_bar, gamma_e", f"{r.gamma:g}, {r.gamma_bar:g}, {r.gamma_e:g}", losses),
        ("mu", r.mu, "probability of sending noise"),
        ("J(mu)", r.J, f"user: tr E[P] ({lemma2})"),
        ("J_e(mu)", r.J_e, f"naive eavesdropper: tr E[P^e] ({lemma3})"),
        ("J / tr P_OP", r.J / r.trace_P_open_loop, "below 1: the user beats open loop"),
        ("J_e / tr P_OP", r.J_e / r.trace_P_open_loop,
         "above 1: the naive eavesdropper does worse than open loop"),
        ("mu_open_loop", r.mu_open_loop,
         "Theorem 1: confidential against the naive eavesdropper for mu_OP < mu < 1"),
        ("boundedness margin", r.boundedness_margin,
         "1 - rho(Lyapunov operators); finite iff > 0"),
    ]
    tables: list[Table] = [(f"plant {r.plant}", QUANTITY_HEADER, rows)]
    if r.states:
        tables.append((f"plant {r.plant}: error variance per state",
                       ("state", "P_bar", "P_OP", "user E[P]", "naive eavesdropper E[P^e]"),
                       [(s.state, s.P_bar, s.P_open_loop, s.user, s.naive_eavesdropper)
                        for s in r.states]))
    return tables


def _threshold_meaning(d: Any) -> str:
    """Meaning of the mu_open_loop row: Theorem 1, or the true robust threshold."""
    many = " (largest over plants)" if len(d.plants) > 1 else ""
    w = d.worst_case
    if w is None:
        return "Theorem 1 threshold" + many
    if len(d.certificate.gamma_e_vertices) < 2:  # gamma_bar interval only: no gap
        return "Theorem 1 threshold (gamma_e is a point)" + many
    return ("true worst-case confidentiality threshold over the gamma_e interval" + many
            + f" (Theorem 1 at the worst gamma_e = {w.gamma_e_threshold:.6g}; the LMI "
            f"certificate proves it from mu = {w.mu_open_loop_certified:.6g})")


def design_tables(d: Any) -> list[Table]:
    """``eavesguard design``'s tables (i.i.d. channels): the design, the true worst case of a
    robust design, the plants of a multi-plant one."""
    from eavesguard.models.base.choices import Binding

    c = d.certificate
    bind = {Binding.BUDGET: "the user budget J <= legit_budget tr P_OP",
            Binding.CONFIDENTIALITY: "confidentiality J_e >= (1 + eaves_margin) tr P_OP",
            Binding.NONE: "none (interior optimum)"}[d.binding]
    if d.binding_plant and len(d.plants) > 1:
        bind += f" of plant '{d.binding_plant}'"
    rows = [
        ("mu", d.mu, "designed probability of sending noise"),
        ("feasible mu", f"[{d.feasible[0]:.6g}, {d.feasible[1]:.6g}]", "meets both constraints"
         + (" at the true worst case over the channel intervals" if d.robust else "")),
        ("binding constraint", d.binding, bind),
        ("mu_open_loop", d.mu_open_loop, _threshold_meaning(d)),
        ("J", d.J, "user: " + ("true worst case" if d.robust else "tr E[P] (Lemma 2)")),
        ("J_e", d.J_e, "naive eavesdropper: " + ("true worst case" if d.robust
                                            else "tr E[P^e] (Lemma 3)")),
        ("objective", d.objective, d.objective_name),
        ("certificate J_upper", c.J_upper, f"LMI X >= E[P], min eig {min(c.min_eig_X):.2g}"),
        ("certificate J_e_lower", c.J_e_lower, f"LMI Y <= E[P^e], min eig {min(c.min_eig_Y):.2g}"),
        ("certificate valid", c.valid,
         "checked against " + ("the true worst case" if d.robust else "analytic values")
         + (f"; {c.pieces}" if c.pieces is not None else "")),
        ("solver / status", f"{d.solver} / {d.status}", d.method),
    ]
    tables: list[Table] = [("design", QUANTITY_HEADER, rows)]
    if d.worst_case is not None:
        w = d.worst_case
        tables.append((
            "true worst case (J at the top of the gamma_bar interval, checked at "
            f"{w.points} points; J_e minimised over gamma_e by a dense grid and Newton)",
            QUANTITY_HEADER, [
                ("J", w.J, f"at gamma_bar = {w.gamma_bar:g}; certified bound - truth = "
                           f"{w.J_gap:.3g}"),
                ("J_e", w.J_e, f"at gamma_e = {w.gamma_e:g}; truth - certified bound = "
                               f"{w.J_e_gap:.3g}"),
                ("mu_open_loop", w.mu_open_loop,
                 f"true worst-case threshold (Theorem 1 at gamma_e = "
                 f"{w.gamma_e_threshold:.6g}); certified from {w.mu_open_loop_certified:.6g}, "
                 f"certified - truth = {w.mu_open_loop_gap:.3g}"),
                ("feasible mu lower end", w.feasible_lo,
                 f"true worst case; certified {w.feasible_lo_certified:.6g}, "
                 f"certified - truth = {w.feasible_lo_gap:.3g}"),
                ("constraints met", w.budget_met and w.confidentiality_met,
                 "budget and confidentiality at the true worst case"),
            ]))
    if len(d.plants) > 1:
        tables.append(("plants (one shared mu, each its own Kalman filter)",
                       ("plant", "J", "J_e", "J/trP_OP", "J_e/trP_OP", "mu_open_loop",
                        "objective"),
                       [(p.name, p.J, p.J_e, p.J / p.trace_P_open_loop,
                         p.J_e / p.trace_P_open_loop, p.mu_open_loop, p.objective)
                        for p in d.plants]))
    return tables


def markov_design_tables(d: Any) -> list[Table]:
    """``eavesguard design``'s table for Gilbert-Elliott channels (docs/theory.md §10.4)."""
    return [("plants (coupled-Lyapunov LMIs)",
             ("plant", "J", "J certified <=", "J_e", "J_e certified >=", "J/trP_OP",
              "J_e/trP_OP", "mu_open_loop"),
             [(p.name, p.J, p.J_upper, p.J_e, p.J_e_lower, p.J / p.trace_P_open_loop,
               p.J_e / p.trace_P_open_loop, p.mu_open_loop) for p in d.plants])]


def _iid_rows(iid) -> list[tuple]:
    """Rows for the i.i.d. detector measured under bursty losses."""
    return [
        ("i.i.d. detector h", iid.h, f"designed as if losses were i.i.d. ({iid.gamma:g}, "
         f"{iid.gamma_bar:g})"),
        ("i.i.d. pfa, designed", iid.designed_pfa, "its estimate on i.i.d. paths"),
        ("i.i.d. pfa, under bursts", iid.measured_pfa,
         f"measured on {iid.paths} bursty paths; {iid.confidence:g} Clopper-Pearson "
         f"[{iid.measured_lower:.3g}, {iid.measured_upper:.3g}]"),
    ]


def threshold_tables(result: Any) -> list[Table]:
    """``eavesguard threshold``'s table: ``h``, its false-alarm probability and the delays."""
    from eavesguard.models.base.choices import ThresholdMethod

    design = result.threshold
    d = design.delay
    sampled = design.method == ThresholdMethod.SAMPLED
    how = (f"{design.paths} pre-change paths, seed {design.seed}" if sampled
           else f"grid of {design.grid} cells on the log-odds axis")
    bursty = result.hidden_markov
    if bursty is not None and bursty.exact is not None:
        how = "grid {} x {} x {} of (u, v, L)".format(*bursty.exact.grid)
    rows = [
        ("method", design.method, how),
        ("gamma, gamma_bar, kappa", f"{design.gamma:g}, {design.gamma_bar:g}, {design.kappa:g}",
         "dropout before/after the attack, prior rate" if bursty is None
         else "stationary loss before/after (gilbert-elliott), prior rate"),
        ("attack_time, horizon", f"{design.attack_time}, {design.horizon}",
         "false alarm: tau < attack_time" + ("" if result.dt is None else
                                             f"; steps of {result.dt:g} s: "
                                             f"{design.attack_time * result.dt:g} s, "
                                             f"{design.horizon * result.dt:g} s")),
        ("target pfa", "-" if design.target_pfa is None else design.target_pfa,
         "h given" if design.target_pfa is None else "designed: largest h meeting it"),
        ("h", design.h, "alarm when M_k <= h (eq:stop)"),
        ("pfa", design.pfa, "estimate" if sampled
         else f"grid error ~ {design.pfa_error:.2g}"),
    ]
    if design.pfa_upper is not None:
        rows.append(("pfa upper bound", design.pfa_upper,
                     f"one-sided Clopper-Pearson, {design.confidence:g} confidence "
                     f"({design.false_alarms} false alarms)"))

    def num(x):
        return "-" if x is None else f"{x:g}"

    if d.never is None:
        rows.append(("delay statistics", "undefined", "conditional on no false alarm: see note"))
    else:
        rows += [
            ("delay mean", num(d.mean), "tau - attack_time, given no false alarm"
             + (f" (+/- {d.mean_stderr:.2g} s.e.)" if d.mean_stderr else "")
             + ("" if result.dt is None or d.mean is None else
                f"; {d.mean * result.dt:.4g} s")),
            ("delay median", num(d.median), ""),
            ("delay p10, p90", f"{num(d.p10)}, {num(d.p90)}", "10% and 90% quantiles"),
            ("never detected", d.never, f"fraction not detected by k = {design.horizon - 1}"),
        ]
    if bursty is not None:
        rows.insert(0, ("detector", "hidden-markov", "Shiryaev filter over (change, channel "
                        "state)"))
        if bursty.iid is not None:
            rows += _iid_rows(bursty.iid)
    return [("detector threshold", QUANTITY_HEADER, rows)]


def simulate_tables(out: Any) -> list[Table]:
    """``eavesguard simulate``'s table: Monte Carlo beside the analytic values."""
    result = out.simulation
    J, Je, J_run, Je_run = out.J, out.J_e, out.J_run_expected, out.J_e_run_expected

    def ci_text(ci):
        return "-" if ci is None else f"[{ci[0]:.6g}, {ci[1]:.6g}]"

    def yes_no(flag):
        return "-" if flag is None else ("yes" if flag else "NO")

    def z_text(z):
        return "-" if z is None else f"{z:+.2f}"

    rows = [("J (user)", result.J_mc, ci_text(result.J_mc_ci), J, "-" if J_run is None else J_run,
             yes_no(out.J_inside_ci), z_text(out.J_z)),
            ("J_e (naive eavesdropper)", result.J_e_mc, ci_text(result.J_e_mc_ci), Je,
             "-" if Je_run is None else Je_run, yes_no(out.J_e_inside_ci), z_text(out.J_e_z))]
    return [("Monte Carlo against the analytic values",
             ("quantity", "Monte Carlo", "95% CI", "analytic (steady)", "analytic (this run)",
              "inside CI (this run's expectation)", "(MC - analytic) / se"), rows)]


#: What each transient metric means (docs/theory.md §9.5).
MEANINGS = {
    "user_window_mean": "user: window average of E tr P_k",
    "eaves_window_mean": "naive eavesdropper: window average of E tr P^e_k",
    "leakage": "sum over the window of max(0, tr P_OP - E tr P^e_k)",
    "exposed_steps": "expected window steps with the encoding off (true estimates sent)",
    "false_alarm_cost": "user's expected extra squared error before the attack, summed "
                        "(encoding minus none)",
    "false_alarm_probability": "P(tau < attack_time), exact (grid)",
}


def transient_tables(r: Any) -> list[Table]:
    """``eavesguard transient``'s table: the window metrics (docs/theory.md §9.5)."""
    err = r.grid_error or {}
    rows = [(name, getattr(r, name), err.get(name, ""), meaning)
            for name, meaning in MEANINGS.items()]
    if r.absolute is not None:  # an unstable plant (docs/theory.md §13, "Transient")
        rows = [row if row[0] != "leakage" else
                ("leakage", "undefined", "", "no tr P_OP: the plant is unstable") for row in rows]
        rows += [(name, r.absolute[name], "", meaning) for name, meaning in ABSOLUTE.items()
                 if r.absolute.get(name) is not None]
    return [("window metrics", ("metric", "value", "grid error", "meaning"), rows)]


#: The absolute window rows of an unstable plant (docs/theory.md §13, "Transient").
ABSOLUTE = {
    "user_peak": "user: largest E tr P_k of the window",
    "legit_max": "the user's absolute budget ([design] legit_max)",
    "user_within_budget": "user_peak <= legit_max",
    "horizon": "T: steps of listening at which the eavesdropper is judged",
    "eaves_at_horizon": "naive eavesdropper: E tr P^e at k = attack_time + T - 1",
    "growth_rate": "rho(A)^2: growth of the state's covariance per step",
}


def transient_rows(joint: Any, separate: Any) -> list[tuple]:
    """Rows ``(metric, joint, separate, meaning)`` of the window metrics of two designs."""
    rows = [("mu", joint.mu, separate.mu, "probability of sending noise"),
            ("h", joint.h, separate.h, "detector threshold")]
    rows += [(name, getattr(joint, name), getattr(separate, name), meaning)
             for name, meaning in MEANINGS.items()]
    rows.append(("objective", joint.objective, separate.objective,
                 "window average of E tr P^e - E tr P (maximised)"))
    return rows


def transient_design_tables(d: Any) -> list[Table]:
    """``eavesguard design --transient``'s table: the joint design beside the separate one."""
    return [("joint and separate designs", ("quantity", "joint", "separate", "meaning"),
             transient_rows(d.transient, d.separate))]


def reproduce_tables(rep: Any) -> list[Table]:
    """``eavesguard reproduce``'s table: the paper's printed numbers against computed ones."""
    return [("the paper's numbers", ("quantity", "paper", "computed", "rel. diff.", "agrees"),
             [(r.quantity, r.paper, r.computed, r.relative_difference, r.agrees)
              for r in rep.rows])]


def attack_cell_text(c: Any) -> list[str]:
    """An attack table's cells: error, its 95 % interval, ratio to tr P_OP, gain vs user."""
    return [f"{c.mse:.5g}", f"[{c.mse_ci[0]:.5g}, {c.mse_ci[1]:.5g}]", f"{c.ratio:.3f}",
            f"{c.gain:+.2f}"]


def attack_level_text(c: Any) -> str:
    """A gate's threshold, or what an infinite one does (never ``inf``/``-inf``)."""
    if c.level is None:
        return "-"
    return f"{c.level:.3g}" if c.gate == "threshold" else c.gate


def attack_tables(result: Any) -> list[Table]:
    """``eavesguard attack``'s tables, one per noise: every eavesdropper on the same paths."""
    t = result.table
    tables: list[Table] = []
    for nz in t.noises:
        cells = [c for c in t.cells if c.noise == nz]
        gates = any(c.level is not None for c in cells)
        rows = [tuple([c.eavesdropper, *attack_cell_text(c)]
                      + ([attack_level_text(c)] if gates else []))
                for c in cells]
        tables.append((f"{nz} (mu = {t.mu[nz]:.4g})",
                       ("eavesdropper", "error", "95% CI", "/ tr P_OP", "gain vs user")
                       + (("best threshold",) if gates else ()), rows))
    return tables


def guarantee_table(g: Any) -> Table:
    """The naive, measured MMSE and certified eavesdroppers at a design, side by side
    (:mod:`eavesguard.reports.api.guarantees`): the table ``eavesguard design`` leads with."""
    tr = g.trace_P_open_loop
    enc = g.encoding or "noise matrix"
    rows = [("naive (the paper's: trusts every packet)", f"{g.naive_eaves_error / tr:.4f}",
             f"{enc} at mu = {g.mu:.4g}; analytic (Lemma 3); above 1: confidential against "
             "the naive eavesdropper only")]
    if g.mmse_eaves_error is not None:
        lo, hi = g.mmse_eaves_error_ci
        rows.append(("MMSE (knows the scheme, not the key)", f"{g.mmse_eaves_error / tr:.4f}",
                     f"{enc} at mu = {g.mu:.4g}; measured, 95 % CI [{lo / tr:.4f}, "
                     f"{hi / tr:.4f}] ({g.mmse_paths} paths x {g.mmse_steps} steps, seed "
                     f"{g.mmse_seed}); gets {100 * g.mmse_gain:.0f} % of the user's gain"))
    c = g.certified
    if "decoys" in c:
        rows.append(("certified decoys (every eavesdropper without the key)",
                     f"{c['floor_ratio']:.4f}",
                     f"K = {c['decoys']} (mu = {c['mu']:.4g}): floor L_lab for J = "
                     f"{c['J_ratio']:.4f} tr P_OP; at most {100 * c['eaves_share_bound']:.0f} % "
                     "of the user's gain"))
    else:
        rows.append(("certified decoys (every eavesdropper without the key)", "-",
                     c.get("infeasible", "not available")))
    # the guarantee that holds leads: certified, then measured, then naive
    rows = [rows[-1], *rows[1:-1], rows[0]]
    return (f"eavesdroppers at the design (error / tr P_OP; user J = {g.J / tr:.4f} tr P_OP)",
            ("eavesdropper", "error/trP_OP", "what it means"), rows)
