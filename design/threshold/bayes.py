"""The Bayesian criterion of eq:cost: false alarms and Bayes risk under the geometric prior.

Under the prior ``P(Lambda = k) = (1 - kappa)^(k-1) kappa`` the Shiryaev rule
``tau = inf{k >= 1 : M_k <= h}`` satisfies ``P(tau < Lambda) <= h`` (since
``P(tau < Lambda) = E[M_tau; tau < inf]``; docs/theory.md §3).  The functions
here estimate ``P(tau < Lambda)`` and the Bayes risk

    J(tau) = c E[(tau - Lambda)^+] + P(tau < Lambda)          (eq:cost)

by simulation, drawing ``Lambda`` from the prior for every path.

Truncation.  A path is simulated for ``k = 1 .. horizon`` only.  When neither
the alarm nor the change happened by then (``tau > horizon`` and
``Lambda > horizon``) the path's outcome is unknown: it is counted as *no*
false alarm in ``pfa`` (a lower estimate) and as a false alarm in
``pfa_upper_censored``; the fraction of such paths is ``unknown``.  A path
changed but not detected by ``horizon`` contributes its delay so far,
``horizon + 1 - Lambda``, to ``E[(tau - Lambda)^+]`` (a lower estimate; the
fraction is ``undetected``).  Choose ``horizon`` well beyond ``1 / kappa``
plus the typical delay to make both fractions negligible; for the paper's
``kappa = 5e-6`` that means ~10^6 steps per path.

A non-sampling counterpart, with the same truncation, is
:func:`design.threshold.exact.bayes_passage` (grid propagation of the unchanged and
changed masses); the tests check the two against each other.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.special import logit

from eavesguard.design.threshold.design import check_work
from eavesguard.design.threshold.sampled import clopper_pearson_lower, clopper_pearson_upper
from eavesguard.models.base.errors import SpecError
from eavesguard.models.base.validation import as_positive_int, as_probability, present
from eavesguard.models.detection.shiryaev import DetectorParameters

__all__ = ["BayesRiskCurve", "BayesRiskDesign", "bayes_risk_curve", "bayes_false_alarm",
           "minimise_bayes_risk"]


@dataclass(frozen=True)
class BayesRiskCurve:
    """False alarms, delays and Bayes risk under the prior at several thresholds.

    Attributes
    ----------
    h : (H,) ndarray
        Thresholds, ascending.
    pfa : (H,) ndarray
        ``P(tau < Lambda)`` (lower estimate; see the module docstring).
    pfa_lower, pfa_upper : (H,) ndarray
        One-sided Clopper-Pearson bounds at ``confidence`` of ``pfa`` (the upper
        one counting unknown paths as false alarms).
    mean_delay : (H,) ndarray
        ``E[(tau - Lambda)^+]`` (lower estimate) and its standard error ``delay_stderr``.
    risk : (H,) ndarray or None
        ``c * mean_delay + pfa`` when a cost ``c`` was given.
    unknown, undetected : (H,) ndarray
        Censored fractions (see the module docstring).
    """

    h: np.ndarray
    pfa: np.ndarray
    pfa_lower: np.ndarray
    pfa_upper: np.ndarray
    mean_delay: np.ndarray
    delay_stderr: np.ndarray
    unknown: np.ndarray
    undetected: np.ndarray
    risk: np.ndarray | None
    cost: float | None
    kappa: float
    horizon: int
    paths: int
    seed: int
    confidence: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        keys = ("h", "pfa", "pfa_lower", "pfa_upper", "mean_delay", "delay_stderr", "unknown",
                "undetected", "risk", "cost", "kappa", "horizon", "paths", "seed", "confidence")
        return {k: getattr(self, k) for k in keys}


@dataclass(frozen=True)
class BayesRiskDesign:
    """The threshold minimising the sampled Bayes risk of eq:cost over a grid of ``h``."""

    h: float
    risk: float
    pfa: float
    mean_delay: float
    cost: float
    curve: BayesRiskCurve

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return {"h": self.h, "risk": self.risk, "pfa": self.pfa, "mean_delay": self.mean_delay,
                "cost": self.cost, "curve": self.curve.to_dict()}


def _alarm_times(params: DetectorParameters, cs_desc: np.ndarray, change: np.ndarray,
                 horizon: int, rng: np.random.Generator) -> np.ndarray:
    """``tau`` (1-based, -1 if none by ``horizon``) for each path and each threshold."""
    n, H = change.size, cs_desc.size
    tau = np.full((n, H), -1, dtype=np.int64)
    crossed = np.zeros(n, dtype=np.int64)        # thresholds already crossed (largest c first)
    asc = cs_desc[::-1]
    L = np.full(n, np.inf)
    rows = np.arange(n)
    for k in range(1, horizon + 1):
        q = np.where(k >= change, 1.0 - params.gamma_bar, 1.0 - params.gamma)
        lam = rng.random(n) < q                                # f0 before Lambda, f1 from it
        L = params.prior_map(L) + np.where(lam, params.llr_received, params.llr_lost)
        # number of thresholds c with L_k <= c, i.e. M_k <= h
        now = H - np.searchsorted(asc, L, side="left")
        while True:
            m = now > crossed
            if not m.any():
                break
            r = rows[m]
            tau[r, crossed[r]] = k
            crossed[r] += 1
    return tau


def bayes_risk_curve(h: np.ndarray, *, gamma: float, gamma_bar: float, kappa: float,
                     paths: int, horizon: int, seed: int, cost: float | None = None,
                     confidence: float = 0.95) -> BayesRiskCurve:
    """Estimate ``P(tau < Lambda)``, ``E[(tau - Lambda)^+]`` and eq:cost for thresholds ``h``.

    One simulation (common random numbers) serves every threshold.

    Parameters
    ----------
    h : (H,) array_like
        Thresholds in ``(0, 1)``.
    gamma, gamma_bar, kappa : float
        Channel before/after the change and the prior rate.
    paths, horizon, seed : int
        Paths, steps per path (truncation, see the module docstring), root seed.
    cost : float, optional
        ``c``, the cost per step of delay.
    confidence : float
        Of the Clopper-Pearson bounds.

    Raises
    ------
    SpecError
        Bad parameters, or ``paths x horizon`` beyond the limits of
        :func:`design.threshold.design.check_work`.
    """
    params = DetectorParameters(gamma, gamma_bar, kappa)
    paths = as_positive_int(paths, "paths")
    horizon = as_positive_int(horizon, "horizon")
    confidence = as_probability(confidence, "confidence")
    h = np.sort(np.atleast_1d(np.asarray(h, dtype=float)))
    for v in h:
        as_probability(float(v), "h")
    check_work(steps=horizon, steps_name="horizon", paths=paths)
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    change = rng.geometric(kappa, size=paths)                  # Lambda ~ prior, support 1, 2, ..
    cs_desc = logit(h)[::-1]
    tau = _alarm_times(params, cs_desc, change, horizon, rng)[:, ::-1]   # columns as h
    lam = change[:, None]
    alarm = tau >= 1
    fa = alarm & (tau < lam)                                   # tau < Lambda
    unknown = ~alarm & (lam > horizon)
    undetected = ~alarm & (lam <= horizon)
    delay = np.where(alarm, np.maximum(tau - lam, 0),          # (tau - Lambda)^+
                     np.where(undetected, horizon + 1 - lam, 0)).astype(float)
    n_fa = fa.sum(axis=0)
    mean_delay = delay.mean(axis=0)
    stderr = delay.std(axis=0, ddof=1) / np.sqrt(paths) if paths > 1 else np.zeros(h.size)
    pfa = n_fa / paths
    risk = None if cost is None else cost * mean_delay + pfa
    return BayesRiskCurve(
        h=h, pfa=pfa, pfa_lower=clopper_pearson_lower(n_fa, paths, confidence),
        pfa_upper=clopper_pearson_upper(n_fa + unknown.sum(axis=0), paths, confidence),
        mean_delay=mean_delay, delay_stderr=stderr, unknown=unknown.mean(axis=0),
        undetected=undetected.mean(axis=0), risk=risk, cost=cost, kappa=params.kappa,
        horizon=horizon, paths=paths, seed=seed, confidence=confidence)


def bayes_false_alarm(h: float, *, gamma: float, gamma_bar: float, kappa: float, paths: int,
                      horizon: int, seed: int, confidence: float = 0.95) -> BayesRiskCurve:
    """``P(tau < Lambda)`` under the prior at one threshold (a one-point :func:`bayes_risk_curve`).

    The Shiryaev bound says the result should not exceed ``h``.
    """
    return bayes_risk_curve(np.array([h]), gamma=gamma, gamma_bar=gamma_bar, kappa=kappa,
                            paths=paths, horizon=horizon, seed=seed, confidence=confidence)


def minimise_bayes_risk(cost: float, *, gamma: float, gamma_bar: float, kappa: float,
                        paths: int, horizon: int, seed: int,
                        h_grid: np.ndarray | None = None) -> BayesRiskDesign:
    """The ``h`` minimising ``c E[(tau - Lambda)^+] + P(tau < Lambda)`` (eq:cost) on a grid.

    Parameters
    ----------
    cost : float
        ``c > 0``, the penalty per step of undetected attack.
    gamma, gamma_bar, kappa, paths, horizon, seed
        As in :func:`bayes_risk_curve`.
    h_grid : array_like, optional
        Thresholds to search (default: 97 points log-spaced on ``[1e-5, 0.9]``).
        Common random numbers make the sampled risk curve smooth in ``h``.
    """
    cost = float(cost)
    if not (np.isfinite(cost) and cost > 0):
        raise SpecError(f"cost c must be a finite number > 0; got {cost}")
    grid = np.geomspace(1e-5, 0.9, 97) if h_grid is None else np.asarray(h_grid, dtype=float)
    curve = bayes_risk_curve(grid, gamma=gamma, gamma_bar=gamma_bar, kappa=kappa, paths=paths,
                             horizon=horizon, seed=seed, cost=cost)
    risk = present(curve.risk, "the risk of a curve computed with a cost")
    i = int(np.argmin(risk))
    return BayesRiskDesign(h=float(curve.h[i]), risk=float(risk[i]),
                           pfa=float(curve.pfa[i]), mean_delay=float(curve.mean_delay[i]),
                           cost=cost, curve=curve)
