"""Text of the three eavesdroppers beside a design (docs/theory.md §5.4).

Renders :class:`~eavesguard.reports.api.guarantees.Guarantees`; computes nothing.
"""

from __future__ import annotations

from typing import Any

__all__ = ["print_guarantees"]


def print_guarantees(g: Any) -> None:
    """Print the naive, measured MMSE and certified eavesdroppers side by side."""
    from eavesguard.reports.cli.output import format_table

    if g is None:
        return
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
    print(f"\neavesdroppers at the design (error / tr P_OP; user J = {g.J / tr:.4f} tr P_OP):")
    print(format_table(rows, header=("eavesdropper", "error/trP_OP", "what it means")))
    for note in g.notes:
        print(f"note: {note}")
