"""Text of ``eavesguard design`` against a scheme-aware eavesdropper (docs/theory.md §5.4).

Renders an :class:`~eavesguard.design.against.results.AgainstDesign` computed by
:func:`eavesguard.reports.api.against.design_against` (through ``eg.design``); it
computes nothing.
"""

from __future__ import annotations

from typing import Any

__all__ = ["render_against"]


def _rows(d: Any) -> list[tuple]:
    tr = d.trace_P_open_loop
    rows = [("encoding", d.encoding, "decoy:K = K decoy tracks, one of K+1 sent per step"
             if d.decoys else "i.i.d. noise of the estimate's law"),
            ("mu", d.mu, "share of non-real packets" + (" = K/(K+1)" if d.decoys else "")),
            ("J", d.J, f"user, {d.J / tr:.4f} tr P_OP (budget {d.legit_budget:g}"
             + (f", at the worst gamma_bar = {d.gamma_bar_at:g})" if d.gamma_bar_at is not None
                else ")"))]
    if d.certified_eaves_error is not None:
        at = f" at the worst gamma_e = {d.gamma_e_at:.4g}" if d.gamma_e_at is not None else ""
        rows.append(("certified_eaves_error", d.certified_eaves_error,
                     f"labelled floor L_lab = {d.certified_eaves_error / tr:.4f} tr P_OP{at}: "
                     "every eavesdropper without the key stays above it"))
        rows.append(("full_information_floor", d.full_information_floor,
                     f"L_K = {d.full_information_floor / tr:.4f} tr P_OP (weaker floor: an "
                     "eavesdropper that sees every track)"))
        rows.append(("eaves_share_bound", d.eaves_share_bound,
                     "certified: (tr P_OP - L_lab)/(tr P_OP - J), the largest share of the "
                     "user's gain any eavesdropper without the key gets"
                     + (f" (bound {d.eaves_share:g})" if d.eaves_share is not None else "")))
    if d.eaves_error is not None:
        lo, hi = d.eaves_error_ci
        rows.append(("eaves_error", d.eaves_error,
                     f"measured MMSE eavesdropper, {d.eaves_error / tr:.4f} tr P_OP, 95 % CI "
                     f"[{lo / tr:.4f}, {hi / tr:.4f}] (target >= {1 - d.eaves_epsilon:g}); "
                     f"{d.paths} paths x {d.steps} steps, seed {d.seed}"))
    what = "L_lab" if d.against == "certified" else "measured MMSE error"
    rows.append(("objective", d.objective, f"{d.objective_name}: {what} "
                 + ("- J" if d.objective_name == "difference" else "/ J")
                 + (f", {d.aggregate} over plants" if len(d.plants) > 1 else "")))
    return rows


def render_against(result: Any, *, json: bool) -> None:
    """Print a design against a scheme-aware eavesdropper (text, or one JSON object)."""
    from eavesguard.reports.cli.output import format_table, print_json
    from eavesguard.reports.cli.text.guarantees import print_guarantees

    if json:
        print_json(result.to_dict())
        return
    d = result.design
    print(f"eavesguard design: {result.source}")
    print(f"design against: {d.against} eavesdropper; guarantee: {d.guarantee}")
    print_guarantees(result.guarantees)  # the three eavesdroppers first
    print()
    print(format_table(_rows(d), header=("quantity", "value", "meaning")))
    if len(d.plants) > 1:
        print("\nplants (one shared K, each its own Kalman filter; critical plant first):")
        print(format_table([(p["name"], p["J"] / p["trace_P_open_loop"],
                             p["floor"] / p["trace_P_open_loop"], p["eaves_share"],
                             p["objective"]) for p in d.plants],
                           header=("plant", "J/trP_OP", "L_lab/trP_OP", "eaves share",
                                   "objective")))
    for note in d.notes:
        print(f"note: {note}")
    print(f"{len(d.candidates)} candidates evaluated")
    if d.seconds is not None:
        more = ("" if d.larger_run_seconds is None else
                f"; {d.larger_run[0]} paths x {d.larger_run[1]} steps (the spec's "
                f"[simulation] size) would take about {d.larger_run_seconds / 60:.0f} min")
        print(f"Monte Carlo: {d.seconds:.0f} s at {d.paths} paths x {d.steps} steps{more} "
              "(--paths, --steps)")
