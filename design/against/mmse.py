"""The design against the measured MMSE eavesdropper (docs/theory.md §5.5).

Candidates, all on common random numbers (the same paths, channel and key):

* ``decoy:K`` from the certified optimum ``K*`` (:mod:`.certified`) outward:
  ``K*, K* - 1, ..., 1`` and ``K* + 1, K* + 2, ...`` while the bound
  ``tr P_OP - J(K)`` (no eavesdropper does worse than open loop in
  expectation) can still beat the best measured objective, within the budget;
* ``matched`` noise at ``grid`` shares up to the budget's largest ``mu``, then
  ``grid - 1`` between the best one's neighbours.

A measured error above ``tr P_OP`` is sampling noise (the exact MMSE error
is at most ``tr P_OP``): the objective counts it as ``tr P_OP``, and the
candidate carries a note with its interval.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from eavesguard.models.base.errors import InfeasibleDesignError, SpecError
from eavesguard.models.eavesdroppers.decoys import certificate_steady
from eavesguard.models.eavesdroppers.table import (
    choose_decoy_sizes,
    choose_window,
    simulate_attack,
)
from eavesguard.models.expectations.steady import SteadyState
from eavesguard.models.system.indicator import parse_key
from eavesguard.models.system.interval import Interval

from .certified import certified_objective, certified_search, floor_worst, user_error_worst
from .results import CERTIFICATE, GUARANTEE, AgainstDesign

__all__ = ["MMSE_PATHS", "MMSE_STEPS", "MMSE_BURN_IN", "MMSE_GRID", "MMSE_MAX_DECOYS_UP",
           "design_mmse", "design_mmse_search"]

#: Default Monte Carlo size of ``design --against mmse`` (about a minute on the paper example,
#: benchmarks/README.md); ``--paths`` and ``--steps`` change it.
MMSE_PATHS, MMSE_STEPS, MMSE_BURN_IN = 2000, 200, 50
#: Shares of matched noise tried on the first pass.
MMSE_GRID = 4


def _budget_mu(ss: SteadyState, gamma_bar: Any, budget: float) -> float:
    """Largest ``mu`` with ``J(mu) <= budget`` at the worst ``gamma_bar`` (bisection)."""
    def J(m: float) -> float:
        return float(user_error_worst(ss, gamma_bar, np.array([m]))[0][0])
    lo, hi = 0.0, 1.0 - 1e-9
    if J(hi) <= budget:
        return hi
    for _ in range(60):  # J increases with mu (docs/theory.md §2, fact 2)
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if J(mid) <= budget else (lo, mid)
    return lo


class _Runner:
    """One Monte Carlo measurement per candidate, on common random numbers, with progress."""

    def __init__(self, ss: SteadyState, *, gamma_e: float, gamma_bar_at: float, run: dict,
                 progress: Callable[[int, int], None] | None, total: int) -> None:
        self.ss, self.gamma_e, self.gamma_bar_at, self.run = ss, gamma_e, gamma_bar_at, run
        self.progress, self.total, self.done = progress, total, 0
        self.sizes: dict[str, Any] = {}

    def advance(self, units: int) -> None:
        """Count ``units`` of work done (a candidate measured or skipped, a pilot run)."""
        self.done += units
        if self.progress is not None:
            self.total = max(self.total, self.done)  # never past the end
            self.progress(self.done, self.total)

    def measure(self, noise: str, mu: float) -> dict:
        sizes = self.sizes.get("decoy" if noise.startswith("decoy") else "matched", {})
        tab = simulate_attack(self.ss, gamma_e=self.gamma_e, gamma_bar=self.gamma_bar_at,
                              mu=mu, noises=(noise,), eavesdroppers=("mmse",), **sizes,
                              **self.run)
        c = tab.cell(noise, "mmse")
        self.advance(1)
        return {"encoding": noise, "mu": tab.mu[noise], "J": tab.J[noise],
                "eaves_error": c.mse, "eaves_error_ci": list(c.mse_ci)}


def _counted(c: dict, tr: float, objective: str) -> dict:
    """The objective of a measured candidate, an excess above ``tr P_OP`` counted as zero."""
    e = c["eaves_error"]
    lo, hi = c["eaves_error_ci"]
    c["above_open_loop"] = bool(e > tr)
    if e > tr:  # the exact MMSE error is at most tr P_OP: the excess is sampling noise
        c["note"] = (f"measured {e / tr:.4f} tr P_OP, above open loop: sampling noise (95 % "
                     f"interval [{lo / tr:.4f}, {hi / tr:.4f}] tr P_OP); counted as tr P_OP, "
                     "never as a gain")
    c["objective"] = float(certified_objective(objective, min(e, tr), c["J"]))
    return c

#: Cost of the pilots that choose the mmse filter's sizes, in candidate measurements
#: (the decoy sets and window, the matched window: a few short runs on one block each).
PILOT_CANDIDATES = {"decoy": 3, "matched": 1}
#: Most decoy counts measured above the certified optimum (the bound usually stops sooner).
MMSE_MAX_DECOYS_UP = 24


def _decoy_order(k_star: int, k_max: int) -> list[int]:
    """``K*``, then alternately one below and one above, outward (docs/theory.md §5.5)."""
    order, d = [k_star], 1
    while k_star - d >= 1 or k_star + d <= min(k_max, k_star + MMSE_MAX_DECOYS_UP):
        order += [k for k in (k_star - d, k_star + d)
                  if 1 <= k <= min(k_max, k_star + MMSE_MAX_DECOYS_UP)]
        d += 1
    return order


def design_mmse_search(ss: SteadyState, *, gamma_e: Any, gamma_bar: Any, legit_budget: float,
                       eaves_epsilon: float, seed: int, key: bytes | str,
                       paths: int = MMSE_PATHS, steps: int = MMSE_STEPS,
                       burn_in: int = MMSE_BURN_IN, grid: int = MMSE_GRID,
                       objective: str = "difference", mapper: Any = None,
                       progress: Callable[[int, int], None] | None = None,
                       larger: tuple[int, int] | None = None,
                       measured_gamma_e: float | None = None) -> dict:
    """The encoding and ``mu`` maximising the measured objective (module docstring).

    Parameters
    ----------
    ss : SteadyState
        One plant.
    gamma_e : float, Interval or GilbertElliott
        The eavesdropper's channel: the labelled floor is taken at its worst
        point; the MMSE filter and the Monte Carlo are i.i.d., at the number,
        at the worst ``gamma_e`` of the floor of the certified optimum (an
        interval, a note says so), or at ``measured_gamma_e``.
    gamma_bar : float, Interval or GilbertElliott
        The user's channel under attack; the budget is met at its worst point.
    legit_budget, eaves_epsilon : float
        ``J <= legit_budget tr P_OP``; target ``J_e* >= (1 - eaves_epsilon) tr P_OP``
        (the lower end of its 95 % interval).
    seed, key, paths, steps, burn_in : int, bytes
        Monte Carlo (common random numbers for every candidate).
    grid : int
        Shares of matched noise on the first pass.
    objective : {"difference", "ratio"}
    mapper, progress : optional
        Where the paths run; ``progress(done, total)`` after each candidate measured or
        skipped and each pilot, ``total`` the same from the first call (the first is
        ``progress(0, total)``, the last ``progress(total, total)``).
    larger : (int, int), optional
        Paths and steps of a larger run whose duration the notes estimate.
    measured_gamma_e : float, optional
        The i.i.d. loss probability the Monte Carlo runs at, when ``gamma_e`` is
        not a number (a Gilbert-Elliott chain: its mean loss).

    Returns
    -------
    dict
        ``candidates``, ``notes``, ``seconds``, ``decoys_star``, ``measured_at`` and
        ``larger_run_seconds`` (the estimate for ``larger``).
    """
    if not 0.0 <= eaves_epsilon < 1.0:
        raise SpecError(f"design.eaves_epsilon must be in [0, 1); got {eaves_epsilon}")
    t0 = time.perf_counter()
    tr = ss.trace_P_open_loop
    budget = legit_budget * tr
    notes: list[str] = []
    floor_ge = gamma_e
    k_star, k_max = 0, 0
    try:
        cert = certified_search([ss], gamma_bar=gamma_bar, gamma_e=gamma_e,
                                legit_budget=legit_budget, objective=objective)
        k_star, k_max = cert.decoys, cert.decoys_max
        floor_ge = cert.plants[0].gamma_e_at
    except InfeasibleDesignError:
        notes.append("no decoy count meets the budget (one decoy is mu = 0.5): matched noise only")
    if measured_gamma_e is not None:
        ge = float(measured_gamma_e)
    elif isinstance(gamma_e, Interval):
        ge = float(gamma_e.nominal if floor_ge is None else floor_ge)
        notes.append(f"gamma_e interval: the MMSE eavesdropper is measured at gamma_e = "
                     f"{ge:.6g}, the worst point of the labelled floor at the certified "
                     "optimum; the measured error is not a worst case over the interval")
    else:
        ge = float(gamma_e)
    mu_max = _budget_mu(ss, gamma_bar, budget)
    if mu_max <= 0.0:
        raise InfeasibleDesignError(
            f"no encoding meets the user budget legit_budget = {legit_budget:g}: even mu = 0 "
            "(no noise) exceeds it at the worst gamma_bar; raise design.legit_budget")
    gb_at = user_error_worst(ss, gamma_bar, np.array([0.5]))[1]
    run = dict(paths=paths, steps=steps, burn_in=burn_in, seed=seed, key=key, mapper=mapper)
    order = _decoy_order(k_star, k_max) if k_star else []
    pilots = {"decoy": PILOT_CANDIDATES["decoy"] if order else 0,
              "matched": PILOT_CANDIDATES["matched"]}  # the sizes chosen on pilots
    runner = _Runner(ss, gamma_e=ge, gamma_bar_at=0.5 if gb_at is None else gb_at, run=run,
                     progress=progress, total=len(order) + 2 * grid - 1 + sum(pilots.values()))
    if progress is not None:
        progress(0, runner.total)  # the total is known before the first run
    pilot_key = parse_key(key)  # the bytes the measured runs parse the key into
    target = (1.0 - eaves_epsilon) * tr

    def measured(noise: str, mu: float) -> dict:
        c = runner.measure(noise, mu)
        c["J"] = float(user_error_worst(ss, gamma_bar, np.array([c["mu"]]))[0][0])
        c = _counted(c, tr, objective)
        c["feasible"] = bool(c["J"] <= budget and c["eaves_error_ci"][0] >= target)
        return c

    cands: list[dict] = []
    if order:  # decoys from the certified optimum outward (docs/theory.md §5.5)
        sizes = choose_decoy_sizes(ss, f"decoy:{k_star}", mu=0.5, gamma_e=ge, key=pilot_key,
                                   seed=seed, steps=steps, burn_in=burn_in, paths=paths)
        runner.sizes["decoy"] = {"window": sizes["window"], "hypotheses": sizes["hypotheses"]}
        runner.advance(pilots["decoy"])
        J_of = user_error_worst(ss, gamma_bar, np.array([k / (k + 1.0) for k in order]))[0]
        for k, J in zip(order, J_of, strict=True):
            best = max((c["objective"] for c in cands if c["feasible"]), default=-math.inf)
            if k > k_star and certified_objective(objective, tr, J) < best:
                runner.advance(1)  # counted in the total: the bar does not stall
                continue  # no eavesdropper does worse than open loop: K cannot win
            cands.append(measured(f"decoy:{k}", 0.5))
    window, _ = choose_window(ss, "matched", mu=mu_max, gamma_e=ge, key=pilot_key, seed=seed,
                              steps=steps, burn_in=burn_in, paths=paths)
    runner.sizes["matched"] = {"window": window}
    runner.advance(pilots["matched"])
    mus = list(np.linspace(mu_max / grid, mu_max, grid))
    first = [measured("matched", m) for m in mus]
    i = int(np.argmax([c["objective"] for c in first]))
    lo, hi = mus[max(i - 1, 0)], mus[min(i + 1, len(mus) - 1)]
    refined = np.linspace(lo, hi, grid + 1)[1:-1]
    new = [m for m in refined if all(abs(m - x) > 1e-12 for x in mus)]
    runner.advance(len(refined) - len(new))  # points measured already: counted, not run
    cands += first + [measured("matched", m) for m in new]
    if progress is not None and runner.done < runner.total:
        progress(runner.total, runner.total)
    seconds = time.perf_counter() - t0
    notes += [c["note"] for c in cands if "note" in c]
    larger_s = None
    if larger is not None and runner.done:  # the time grows with paths x steps
        larger_s = seconds * larger[0] * larger[1] / (paths * steps)
    return {"candidates": cands, "notes": notes, "seconds": seconds, "decoys_star": k_star,
            "measured_at": ge, "larger_run_seconds": larger_s}


def design_mmse(ss: SteadyState, *, gamma_e: Any, gamma_bar: Any, legit_budget: float,
                eaves_epsilon: float, seed: int, key: bytes | str, paths: int = MMSE_PATHS,
                steps: int = MMSE_STEPS, burn_in: int = MMSE_BURN_IN, grid: int = MMSE_GRID,
                objective: str = "difference", mapper: Any = None,
                progress: Callable[[int, int], None] | None = None,
                larger: tuple[int, int] | None = None, measured_gamma_e: float | None = None,
                notes: tuple[str, ...] = ()) -> AgainstDesign:
    """The encoding and ``mu`` maximising the measured objective of the MMSE eavesdropper.

    Candidates and rules as :func:`design_mmse_search` (module docstring).
    Feasible: ``J <= legit_budget tr P_OP`` at the worst ``gamma_bar`` and the
    lower end of the 95 % interval of ``J_e*`` at least
    ``(1 - eaves_epsilon) tr P_OP``.

    Parameters
    ----------
    ss, gamma_e, gamma_bar, legit_budget, eaves_epsilon, seed, key, paths, steps, burn_in,
    grid, objective, mapper, progress, larger, measured_gamma_e
        As :func:`design_mmse_search`.
    notes : tuple of str
        Notes of the caller (for instance the channel the measurement stands for).

    Returns
    -------
    AgainstDesign

    Raises
    ------
    InfeasibleDesignError
        No candidate meets both constraints.
    """
    found = design_mmse_search(ss, gamma_e=gamma_e, gamma_bar=gamma_bar,
                               legit_budget=legit_budget, eaves_epsilon=eaves_epsilon,
                               seed=seed, key=key, paths=paths, steps=steps, burn_in=burn_in,
                               grid=grid, objective=objective, mapper=mapper,
                               progress=progress, larger=larger,
                               measured_gamma_e=measured_gamma_e)
    tr = ss.trace_P_open_loop
    cands = found["candidates"]
    ok = [c for c in cands if c["feasible"]]
    if not ok:
        top = max(c["eaves_error"] for c in cands) / tr
        raise InfeasibleDesignError(
            f"no encoding meets J_e* >= (1 - eaves_epsilon) tr P_OP = {1 - eaves_epsilon:g} "
            f"tr P_OP (the lower end of its 95 % interval) within the user budget; the best "
            f"measured MMSE error is {top:.4g} tr P_OP ({paths} paths x {steps} steps): raise "
            "design.eaves_epsilon or design.legit_budget, or measure on more paths")
    pick = max(ok, key=lambda c: c["objective"])
    K = int(pick["encoding"].split(":")[1]) if pick["encoding"].startswith("decoy") else None
    floor = full = share = None
    if K is not None:
        floor = floor_worst(ss, K, gamma_e)[0]
        full = certificate_steady(ss, K)
        share = (tr - floor) / (tr - pick["J"])  # certified share of the user's gain
    gb_at = user_error_worst(ss, gamma_bar, np.array([pick["mu"]]))[1]
    return AgainstDesign(
        against="mmse", guarantee=GUARANTEE["mmse"],
        certificate=None if K is None else CERTIFICATE, encoding=pick["encoding"], decoys=K,
        mu=pick["mu"], J=pick["J"], certified_eaves_error=floor, full_information_floor=full,
        eaves_share_bound=share, eaves_share=None, eaves_error=pick["eaves_error"],
        eaves_error_ci=tuple(pick["eaves_error_ci"]), objective=pick["objective"],
        objective_name=objective, aggregate="min", trace_P_open_loop=tr,
        legit_budget=legit_budget, eaves_epsilon=eaves_epsilon, gamma_bar_at=gb_at,
        gamma_e_at=found["measured_at"], plants=(), notes=tuple(notes) + tuple(found["notes"]),
        candidates=tuple(sorted(cands, key=lambda c: (c["encoding"].split(":")[0],
                                                      int(c["encoding"].split(":")[1])
                                                      if ":" in c["encoding"] else 0, c["mu"]))),
        paths=paths, steps=steps, seed=seed, seconds=found["seconds"],
        larger_run=None if larger is None else (larger[0], larger[1]),
        larger_run_seconds=found["larger_run_seconds"])
