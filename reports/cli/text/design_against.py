"""``eavesguard design`` with ``[design] against = "certified" | "mmse"`` (docs/theory.md §5)."""

from __future__ import annotations

from typing import Any

__all__ = ["run_against"]


def _design(spec, design, args):
    from eavesguard.design.against.design import design_certified, design_mmse
    from eavesguard.reports.api.weights import require_unweighted

    require_unweighted(spec, f"design --against {design.against}")
    from eavesguard.models.expectations.steady import steady_state
    from eavesguard.models.system.indicator import resolve_key

    ch = spec.channel.nominal()
    ss = steady_state(spec.plant)
    if design.against == "certified":
        return design_certified(ss, gamma_bar=ch.gamma_bar, legit_budget=design.legit_budget)
    sim = spec.simulation
    steps = sim.steps if args.steps is None else args.steps
    key, _ = resolve_key(spec.encoding.key, sim.seed)
    return design_mmse(ss, gamma_e=ch.gamma_e, gamma_bar=ch.gamma_bar,
                       legit_budget=design.legit_budget, eaves_epsilon=design.eaves_epsilon,
                       paths=sim.paths if args.paths is None else args.paths, steps=steps,
                       burn_in=min(sim.burn_in, steps // 2), seed=sim.seed, key=key)


def run_against(spec: Any, design: Any, args: Any) -> int:
    """Design against a scheme-aware eavesdropper and print it (text or ``--json``)."""
    from eavesguard.reports.cli.output import format_table, print_json

    d = _design(spec, design, args)
    if args.json:
        out = d.to_dict()
        out["source"] = spec.source
        print_json(out)
        return 0
    tr = d.trace_P_open_loop
    print(f"eavesguard design: {spec.source}")
    print(f"design against: {d.against} eavesdropper; guarantee: {d.guarantee}")
    rows = [("encoding", d.encoding, "decoy:K = K decoy tracks, one of K+1 sent per step"
             if d.decoys else "i.i.d. noise of the estimate's law"),
            ("mu", d.mu, "share of non-real packets"),
            ("J", d.J, f"user, {d.J / tr:.4f} tr P_OP (budget {d.legit_budget:g})")]
    if d.certified_eaves_error is not None:
        rows.append(("certified_eaves_error", d.certified_eaves_error,
                     f"L_K = {d.certified_eaves_error / tr:.4f} tr P_OP: floor for every "
                     "eavesdropper without the key"))
    if d.eaves_error is not None:
        lo, hi = d.eaves_error_ci
        rows.append(("eaves_error", d.eaves_error,
                     f"measured MMSE eavesdropper, {d.eaves_error / tr:.4f} tr P_OP, 95 % CI "
                     f"[{lo / tr:.4f}, {hi / tr:.4f}] (target >= {1 - d.eaves_epsilon:g}); "
                     f"{d.paths} paths x {d.steps} steps, seed {d.seed}"))
    rows.append(("objective", d.objective, "eavesdropper error - J"))
    print(format_table(rows, header=("quantity", "value", "meaning")))
    print(f"{len(d.candidates)} candidates evaluated; the naive eavesdropper's numbers are those "
          "of 'against = \"naive\"'")
    return 0
