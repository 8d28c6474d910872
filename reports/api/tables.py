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

__all__ = ["Table", "QUANTITY_HEADER", "analysis_tables"]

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


def analysis_tables(r: Analysis) -> list[Table]:
    """``eavesguard analyse``'s tables for one plant: the quantities, then per-state variances."""
    lemma2, lemma3, losses = _WORDING[r.channel_model]
    rows: list[tuple[Any, ...]] = [("plant", r.plant, "")]
    if r.dt is not None:
        rows.append(("sampling period dt", f"{r.dt:g} s", "one step of the discrete plant"))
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
