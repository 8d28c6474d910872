"""Designs against an eavesdropper who knows the scheme (docs/theory.md §5, *Design*).

Three guarantees, and every result says which it carries:

* ``"naive"``: the paper's eavesdropper (the design of :mod:`design.mu.design`);
* ``"certified"``: decoy tracks, the integer ``K`` maximising
  ``L_K - J(K / (K + 1))`` under the user budget ``J <= legit_budget tr P_OP``;
  analytic, and ``L_K`` is a floor for **every** eavesdropper without the key;
* ``"mmse"``: the encoding (``matched`` at some ``mu``, or ``decoy:K``)
  maximising the measured ``J_e* - J`` of the exact MMSE eavesdropper under the
  budget and the target ``J_e* >= (1 - eaves_epsilon) tr P_OP``, by Monte Carlo
  on common random numbers (the same paths, channel and key for every candidate)
  over a grid of ``mu`` and a refinement around the best; a measured guarantee
  with confidence intervals, for that eavesdropper only.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from eavesguard.models.base.errors import InfeasibleDesignError, SpecError
from eavesguard.models.base.executors import Mapper
from eavesguard.models.base.validation import present
from eavesguard.models.eavesdroppers.decoys import certificate_steady
from eavesguard.models.eavesdroppers.table import choose_decoy_sizes, choose_window, simulate_attack
from eavesguard.models.expectations.steady import SteadyState, legit_error_trace
from eavesguard.models.system.encoding import decoy_mu

__all__ = ["AgainstDesign", "design_certified", "design_mmse", "GUARANTEE", "MAX_DECOYS"]

#: Largest number of decoy tracks tried (the budget stops the search long before).
MAX_DECOYS = 10_000
GUARANTEE = {
    "certified": "every eavesdropper without the key: its error is at least L_K (proved by "
                 "the exchangeability of the tracks)",
    "mmse": "the exact MMSE eavesdropper (i.i.d. noise; for decoys the i.i.d.-model mixture), "
            "measured by Monte Carlo: an estimate with a 95 % interval, not a bound",
}


@dataclass(frozen=True)
class AgainstDesign:
    """A design against a scheme-aware eavesdropper.

    Attributes
    ----------
    against : {"certified", "mmse"}
    guarantee : str
        What the eavesdropper's number means.
    encoding : str
        ``"matched"`` or ``"decoy:K"``.
    decoys : int or None
    mu : float
    J : float
        The user's steady error (Lemma 2) at ``mu``.
    certified_eaves_error : float or None
        ``L_K`` (decoys), a floor for every eavesdropper.
    eaves_error, eaves_error_ci : float, (float, float) or None
        The measured MMSE error at the chosen point (``"mmse"``).
    objective : float
        ``L_K - J`` or ``J_e* - J``.
    trace_P_open_loop, legit_budget : float
    eaves_epsilon : float or None
    candidates : tuple of dict
        Every point evaluated (encoding, mu, J, eavesdropper error, feasible).
    paths, steps, seed : int or None
        Monte Carlo size (``"mmse"``).
    """

    against: str
    guarantee: str
    encoding: str
    decoys: int | None
    mu: float
    J: float
    certified_eaves_error: float | None
    eaves_error: float | None
    eaves_error_ci: tuple[float, float] | None
    objective: float
    trace_P_open_loop: float
    legit_budget: float
    eaves_epsilon: float | None
    candidates: tuple[dict, ...]
    paths: int | None = None
    steps: int | None = None
    seed: int | None = None

    def __str__(self) -> str:
        tr = self.trace_P_open_loop
        eve = present(self.certified_eaves_error if self.against == "certified"
                      else self.eaves_error, f"the eavesdropper's error against {self.against}")
        return (f"AgainstDesign({self.against}: {self.encoding}, mu = {self.mu:.4g}, "
                f"J = {self.J / tr:.3f} tr P_OP, eavesdropper {eve / tr:.3f} tr P_OP)")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return {f.name: (list(v) if isinstance(v := getattr(self, f.name), tuple) else v)
                for f in fields(self)}


def _budget(ss: SteadyState, legit_budget: float) -> float:
    return legit_budget * ss.trace_P_open_loop


def design_certified(ss: SteadyState, *, gamma_bar: float, legit_budget: float) -> AgainstDesign:
    """The decoy count ``K`` maximising ``L_K - J(K/(K+1))`` with ``J <= budget`` (analytic).

    ``J`` increases with ``mu`` (docs/theory.md §2, fact 2), so the feasible
    ``K`` are ``1 .. K_max``; all are evaluated at once.

    Raises
    ------
    InfeasibleDesignError
        Even one decoy (``mu = 1/2``) exceeds the user budget.
    """
    budget = _budget(ss, legit_budget)
    K = np.arange(1, MAX_DECOYS + 1)
    J = np.asarray(legit_error_trace(ss, gamma_bar, K / (K + 1.0)))
    ok = J <= budget
    if not ok[0]:
        raise InfeasibleDesignError(
            f"no decoy encoding meets the user budget: one decoy (mu = 0.5) gives J = "
            f"{J[0] / ss.trace_P_open_loop:.4g} tr P_OP > legit_budget = {legit_budget:g}; "
            "raise design.legit_budget")
    L = ss.trace_P_bar + K / (K + 1.0) * (ss.trace_P_open_loop - ss.trace_P_bar)
    obj = np.where(ok, L - J, -np.inf)
    i = int(np.argmax(obj))
    k = int(K[i])
    cands = tuple({"encoding": f"decoy:{int(K[j])}", "mu": float(K[j] / (K[j] + 1.0)),
                   "J": float(J[j]), "certified_eaves_error": float(L[j]),
                   "feasible": bool(ok[j])} for j in range(min(int(ok.sum()) + 1, K.size)))
    return AgainstDesign(
        against="certified", guarantee=GUARANTEE["certified"], encoding=f"decoy:{k}",
        decoys=k, mu=decoy_mu(k), J=float(J[i]),
        certified_eaves_error=certificate_steady(ss, k), eaves_error=None,
        eaves_error_ci=None, objective=float(obj[i]),
        trace_P_open_loop=ss.trace_P_open_loop, legit_budget=legit_budget,
        eaves_epsilon=None, candidates=cands)


def _budget_mu(ss: SteadyState, gamma_bar: float, budget: float) -> float:
    """Largest ``mu`` with ``J(mu) <= budget`` (bisection; ``J`` increasing)."""
    lo, hi = 0.0, 1.0 - 1e-9
    if float(legit_error_trace(ss, gamma_bar, hi)) <= budget:
        return hi
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if float(legit_error_trace(ss, gamma_bar, mid)) <= budget else (lo, mid)
    return lo


def _measure(ss: SteadyState, noise: str, mu: float, *, gamma_e: float, gamma_bar: float,
             run: dict[str, Any], window: int, hypotheses: int | None = None) -> dict:
    tab = simulate_attack(ss, gamma_e=gamma_e, gamma_bar=gamma_bar, mu=mu, noises=(noise,),
                          eavesdroppers=("mmse",), window=window, hypotheses=hypotheses, **run)
    c = tab.cell(noise, "mmse")
    return {"encoding": noise, "mu": tab.mu[noise], "J": tab.J[noise], "eaves_error": c.mse,
            "eaves_error_ci": c.mse_ci}


def design_mmse(ss: SteadyState, *, gamma_e: float, gamma_bar: float, legit_budget: float,
                eaves_epsilon: float, paths: int, steps: int, burn_in: int, seed: int,
                key: bytes | str, grid: int = 5, mapper: Mapper | None = None) -> AgainstDesign:
    """The encoding and ``mu`` maximising the measured ``J_e* - J`` (docs/theory.md §5).

    Candidates: ``matched`` at ``grid`` values of ``mu`` up to the budget's
    largest ``mu``, then ``grid - 1`` more between the best one's neighbours;
    ``decoy:K`` for every ``K`` within the budget (at most ``grid``, the
    largest ones).  All on the same seed and key (common random numbers).
    Feasible: ``J <= legit_budget tr P_OP`` and the interval of ``J_e*``
    above ``(1 - eaves_epsilon) tr P_OP``.

    Raises
    ------
    InfeasibleDesignError
        No candidate meets both constraints.
    """
    if not 0.0 <= eaves_epsilon < 1.0:
        raise SpecError(f"eaves_epsilon must be in [0, 1); got {eaves_epsilon}")
    tr = ss.trace_P_open_loop
    budget = _budget(ss, legit_budget)
    mu_max = _budget_mu(ss, gamma_bar, budget)
    run = dict(paths=paths, steps=steps, burn_in=burn_in, seed=seed, key=key, mapper=mapper)
    k_max = int(np.floor(mu_max / (1.0 - mu_max) + 1e-9))
    # one mmse window per encoding, grown at the largest share (the longest memory)
    pilot: dict[str, Any] = dict(gamma_e=gamma_e, key=key, seed=seed, steps=steps,
                                 burn_in=burn_in, paths=paths)
    W = choose_window(ss, "matched", mu=mu_max, **pilot)[0]
    meas: dict[str, Any] = dict(gamma_e=gamma_e, gamma_bar=gamma_bar, run=run, window=W)
    mus = list(np.linspace(mu_max / grid, mu_max, grid))
    cands = [_measure(ss, "matched", m, **meas) for m in mus]
    best = int(np.argmax([c["eaves_error"] - c["J"] for c in cands]))
    lo, hi = mus[max(best - 1, 0)], mus[min(best + 1, len(mus) - 1)]
    cands += [_measure(ss, "matched", m, **meas) for m in np.linspace(lo, hi, grid + 1)[1:-1]
              if all(abs(m - x) > 1e-12 for x in mus)]
    if k_max >= 1:
        # the decoy filter's window and sets, chosen once at the most tracks
        sizes = choose_decoy_sizes(ss, f"decoy:{k_max}", mu=0.5, **pilot)
        meas["window"], meas["hypotheses"] = sizes["window"], sizes["hypotheses"]
        cands += [_measure(ss, f"decoy:{k}", 0.5, **meas)
                  for k in range(max(1, k_max - grid + 1), k_max + 1)]
    target = (1.0 - eaves_epsilon) * tr
    for c in cands:
        c["feasible"] = bool(c["J"] <= budget and c["eaves_error_ci"][0] >= target)
    ok = [c for c in cands if c["feasible"]]
    if not ok:
        top = max(c["eaves_error"] for c in cands) / tr
        raise InfeasibleDesignError(
            f"no encoding meets J_e* >= (1 - eaves_epsilon) tr P_OP = {1 - eaves_epsilon:g} "
            f"tr P_OP within the user budget; the best measured MMSE error is {top:.4g} "
            "tr P_OP: raise design.eaves_epsilon or design.legit_budget")
    pick = max(ok, key=lambda c: c["eaves_error"] - c["J"])
    K = int(pick["encoding"].split(":")[1]) if pick["encoding"].startswith("decoy") else None
    return AgainstDesign(
        against="mmse", guarantee=GUARANTEE["mmse"], encoding=pick["encoding"], decoys=K,
        mu=pick["mu"], J=pick["J"],
        certified_eaves_error=None if K is None else certificate_steady(ss, K),
        eaves_error=pick["eaves_error"], eaves_error_ci=tuple(pick["eaves_error_ci"]),
        objective=pick["eaves_error"] - pick["J"], trace_P_open_loop=tr,
        legit_budget=legit_budget, eaves_epsilon=eaves_epsilon,
        candidates=tuple(sorted(cands, key=lambda c: (c["encoding"], c["mu"]))),
        paths=paths, steps=steps, seed=seed)
