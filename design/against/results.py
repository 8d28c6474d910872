"""The result of a design against an eavesdropper who knows the scheme (docs/theory.md §5.4).

Kept apart from the searches (:mod:`.certified`, :mod:`.design`) so that both
import it and neither imports the other's result.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

from eavesguard.models.base.validation import present

__all__ = ["AgainstDesign", "GUARANTEE", "CERTIFICATE"]

GUARANTEE = {
    "certified": "every eavesdropper without the key: its error is at least the labelled floor "
                 "L_lab (the exact error of an eavesdropper told each received packet's track "
                 "and the branch point; proved by the exchangeability of the tracks)",
    "mmse": "the exact MMSE eavesdropper (i.i.d. noise; for decoys the i.i.d.-model mixture), "
            "measured by Monte Carlo: an estimate with a 95 % interval, not a bound",
}
#: The floor a decoy design is certified by (docs/theory.md §5.3).
CERTIFICATE = "labelled"


@dataclass(frozen=True)
class AgainstDesign:
    """A design against a scheme-aware eavesdropper.

    Attributes
    ----------
    against : {"certified", "mmse"}
        The eavesdropper designed against.
    guarantee : str
        What the eavesdropper's number means, in words.
    certificate : str or None
        ``"labelled"`` for a decoy design (the floor ``L_lab``), ``None`` for matched noise.
    encoding : str
        ``"decoy:K"`` or ``"matched"``.
    decoys : int or None
        ``K``.
    mu : float
        The share of non-real packets, ``K / (K + 1)`` with decoys.
    J : float
        The user's steady error (Lemma 2) at ``mu``, at the worst ``gamma_bar``.
    certified_eaves_error : float or None
        The labelled floor ``L_lab`` at the worst ``gamma_e``: every eavesdropper
        without the key has at least this error.
    full_information_floor : float or None
        The weaker floor ``L_K`` of an eavesdropper that sees every track.
    eaves_share_bound : float or None
        ``(tr P_OP - L_lab) / (tr P_OP - J)``: the certified largest share of the
        user's gain over open loop the eavesdropper gets (largest over plants).
    eaves_share : float or None
        The design's bound on that share (``design.eaves_share``), if any.
    eaves_error, eaves_error_ci : float, (float, float) or None
        The measured MMSE error and its 95 % interval (``"mmse"``).
    objective : float
        The aggregated objective at the design.
    objective_name : {"difference", "ratio"}
    aggregate : {"min", "sum"}
    trace_P_open_loop, legit_budget : float
        Of the critical plant (the one with the lowest objective).
    eaves_epsilon : float or None
    gamma_bar_at, gamma_e_at : float or None
        The worst channel points of intervals (``None``: Gilbert-Elliott chains).
    plants : tuple of dict
        Each plant at the design (critical first).
    candidates : tuple of dict
        Every point evaluated.
    notes : tuple of str
        What the numbers do not cover.
    paths, steps, seed : int or None
        Monte Carlo size (``"mmse"``).
    seconds : float or None
        Wall time of the Monte Carlo search (``"mmse"``).
    larger_run, larger_run_seconds : (int, int), float or None
        Paths and steps of a larger run (the spec's ``[simulation]`` size) and the
        estimated seconds it would take (the time grows with paths x steps).
    """

    against: str
    guarantee: str
    certificate: str | None
    encoding: str
    decoys: int | None
    mu: float
    J: float
    certified_eaves_error: float | None
    full_information_floor: float | None
    eaves_share_bound: float | None
    eaves_share: float | None
    eaves_error: float | None
    eaves_error_ci: tuple[float, float] | None
    objective: float
    objective_name: str
    aggregate: str
    trace_P_open_loop: float
    legit_budget: float
    eaves_epsilon: float | None
    gamma_bar_at: float | None
    gamma_e_at: float | None
    plants: tuple[dict, ...]
    candidates: tuple[dict, ...]
    notes: tuple[str, ...] = ()
    paths: int | None = None
    steps: int | None = None
    seed: int | None = None
    seconds: float | None = None
    larger_run: tuple[int, int] | None = None
    larger_run_seconds: float | None = None

    def __str__(self) -> str:
        tr = self.trace_P_open_loop
        if self.against == "certified":
            floor = present(self.certified_eaves_error, "certified_eaves_error")
            eve = f"labelled floor {floor / tr:.3f} tr P_OP"
        else:
            error = present(self.eaves_error, "eaves_error")
            eve = f"measured MMSE eavesdropper {error / tr:.3f} tr P_OP"
        return (f"AgainstDesign({self.against}: {self.encoding}, mu = {self.mu:.4g}, "
                f"J = {self.J / tr:.3f} tr P_OP, {eve})")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields (tuples as lists)."""
        return {f.name: (list(v) if isinstance(v := getattr(self, f.name), tuple) else v)
                for f in fields(self)}
