"""``eavesguard analyse``: steady-state expectations of a spec (Lemmas 2-3, Theorem 1)."""

from __future__ import annotations

import argparse

HELP = "steady-state J, J_e, mu_open_loop and traces for a spec (default: the paper example)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``analyse``."""
    p.add_argument("spec", nargs="?", help="TOML spec file (default: built-in paper example)")
    p.add_argument("--mu", type=float, help="noise probability to analyse (default: encoding.mu)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


#: Where the numbers come from, per channel model: (user, eavesdropper, the three losses).
_WORDING = {
    "iid": ("Lemma 2", "Lemma 3", "dropout probabilities"),
    "gilbert-elliott": ("coupled Lyapunov equations of the bursty channel",) * 2
    + ("stationary loss probabilities (gilbert-elliott)",),
}


def run(args: argparse.Namespace) -> int:
    """Run ``analyse``."""
    from eavesguard.models.base.validation import as_probability
    from eavesguard.models.system.spec import load_spec
    from eavesguard.reports.api.commands import analyse
    from eavesguard.reports.cli.output import format_table, print_json

    spec = load_spec(args.spec)
    mu = None if args.mu is None else as_probability(args.mu, "--mu", low_open=False)
    result = analyse(spec, mu=mu)
    if args.json:
        print_json(result.to_dict())
        return 0
    print(f"eavesguard analyse: {spec.source}")
    for r in result.plants:
        if r.nominal_note:
            print(f"note: {r.nominal_note}")
        if not getattr(r, "stable", True):  # an UnstableAnalysis (docs/theory.md §13)
            _print_unstable(r, format_table)
            continue
        lemma2, lemma3, losses = _WORDING[r.channel_model]
        rows = [
            ("plant", r.plant, ""),
            ("spectral radius rho(A)", r.spectral_radius, "stable if < 1"),
            ("tr P_bar", r.trace_P_bar, "sensor, a-posteriori (eq:pbar)"),
            ("tr P_OP", r.trace_P_open_loop, "open loop (eq:openloop)"),
            ("tr P_n", r.trace_P_noise, f"eavesdropper after a noise packet ({r.noise} noise)"),
            ("gamma, gamma_bar, gamma_e", f"{r.gamma:g}, {r.gamma_bar:g}, {r.gamma_e:g}",
             losses),
            ("mu", r.mu, "probability of sending noise"),
            ("J(mu)", r.J, f"user: tr E[P] ({lemma2})"),
            ("J_e(mu)", r.J_e, f"naive eavesdropper: tr E[P^e] ({lemma3})"),
            ("J / tr P_OP", r.J / r.trace_P_open_loop, "below 1: the user beats open loop"),
            ("J_e / tr P_OP", r.J_e / r.trace_P_open_loop,
             "above 1: the eavesdropper does worse than open loop"),
            ("mu_open_loop", r.mu_open_loop, "Theorem 1: confidential for mu_OP < mu < 1"),
            ("boundedness margin", r.boundedness_margin,
             "1 - rho(Lyapunov operators); finite iff > 0"),
        ]
        print(format_table(rows, header=("quantity", "value", "meaning")))
        verdict = ("confidential" if r.J_e > r.trace_P_open_loop else "NOT confidential")
        print(f"verdict at mu = {r.mu:g}: {verdict} against the naive eavesdropper of the paper "
              "(one that knows the scheme can ignore the packets, so it never does worse than "
              "open loop)\n")
    return 0


#: What ``analyse`` prints for a value that does not exist for an unstable plant.
UNDEFINED = "undefined (unstable plant)"


def _print_unstable(r, format_table) -> None:
    """The analysis of an unstable plant (docs/theory.md §13): no ``P_OP``, errors at ``T``."""
    diverges = "undefined (diverges: a rho(A)^2 >= 1)"
    T = r.horizon
    rows = [
        ("plant", r.plant, ""),
        ("spectral radius rho(A)", r.spectral_radius, "unstable (>= 1)"),
        ("growth rate rho(A)^2", r.growth_rate, "per step, of every unbounded error"),
        ("tr P_bar", r.trace_P_bar, "sensor, a-posteriori (eq:pbar)"),
        ("tr P_OP", UNDEFINED, "the state has no stationary law"),
        ("gamma, gamma_bar, gamma_e", f"{r.gamma:g}, {r.gamma_bar:g}, {r.gamma_e:g}",
         "dropout probabilities"),
        ("mu", r.mu, "probability of sending noise" if r.decoys is None
         else f"K/(K+1), K = {r.decoys} decoy tracks"),
        ("J(mu)", diverges if r.J is None else r.J, "user: steady tr E[P] (Lemma 2)"),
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
    print(format_table(rows, header=("quantity", "value", "meaning")))
    print(f"verdict at mu = {r.mu:g}: {r.verdict}\n")
