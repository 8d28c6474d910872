"""Design of ``mu`` (or ``K``) for an unstable plant (docs/theory.md §13).

``P_OP`` does not exist: the user's budget is absolute, ``J(mu) <= legit_max``,
and the user must stay bounded, ``a rho(A)^2 < 1`` (``mu < mu_max``).  The
eavesdropper is judged at the horizon ``T``:

* ``against = "naive"``: maximise ``E_naive(T) - J(mu)`` (or its ratio to
  ``J``).  ``E_naive(T)`` is affine in ``mu`` and ``J`` convex and increasing
  (docs/theory.md §2, fact 2), so the objective is concave: a bounded scalar
  search.  The number is against the naive eavesdropper only: one that knows
  the scheme approaches the oracle, reported beside it.
* ``against = "certified"``: decoys, ``mu = K/(K+1)``; the integer ``K`` with
  the largest ``L_lab(T) - J`` among those that meet the budget and keep the
  user bounded.  ``L_lab(T)`` is a floor for every eavesdropper without the key.
* ``against = "mmse"`` is refused: against i.i.d. noise the MMSE eavesdropper
  approaches the oracle, so there is no lasting privacy to design for.

The user's side is certified by the Lyapunov LMI of docs/theory.md §2, fact 4,
``X >= a (A X A' + Q) + (1 - a) P_bar``, feasible iff ``a rho(A)^2 < 1``; its
trace is checked against the analytic ``J``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from eavesguard.models.base.choices import Against, Objective
from eavesguard.models.base.errors import InfeasibleDesignError, SpecError
from eavesguard.models.base.validation import present
from eavesguard.models.eavesdroppers.labelled import labelled_floor_series
from eavesguard.models.expectations.steady import (
    SteadyState,
    legit_error_trace,
    legit_loss_probability,
    steady_state,
)
from eavesguard.models.expectations.unstable import (
    check_horizon,
    check_legit_max,
    mu_max,
    naive_error_series,
    oracle_error_series,
)
from eavesguard.models.system.channels import ChannelSpec
from eavesguard.models.system.plant import PlantSpec
from eavesguard.models.system.spec import DesignSpec

__all__ = ["UnstableDesign", "UserLyapunovCertificate", "design_unstable", "user_certificate",
           "K_SEARCH_MAX"]

#: Largest number of decoy tracks tried by the certified design.
K_SEARCH_MAX = 1000
#: Points of a ``gamma_e`` interval at which the eavesdropper's errors are evaluated.
GAMMA_E_GRID = 33
#: ``mu`` stays this far below ``mu_max`` (the user's error is infinite at ``mu_max``).
MU_MAX_MARGIN = 1e-6


@dataclass(frozen=True)
class UserLyapunovCertificate:
    """``X >= a (A X A' + Q) + (1 - a) P_bar`` from the LMI, checked with numpy.

    Attributes
    ----------
    trace_X : float
        ``tr X`` (an upper bound on ``J`` when ``min_eig >= 0``).
    J : float
        The analytic ``J`` it is checked against.
    min_eig : float
        Smallest eigenvalue of the slack, relative to ``|X|``.
    solver, status : str
    """

    trace_X: float
    J: float
    min_eig: float
    solver: str
    status: str


def user_certificate(ss: SteadyState, a: float) -> UserLyapunovCertificate:
    """Solve ``min tr X`` s.t. ``X >= a (A X A' + Q) + (1 - a) P_bar`` (cvxpy, Clarabel).

    Data in units of ``tr P_bar`` (there is no ``P_OP`` to scale by).  Raises
    :class:`InfeasibleDesignError` when ``a rho(A)^2 >= 1`` (no such ``X``).
    """
    import cvxpy as cp

    from eavesguard.design.lmi.problems import solve_problem

    rho = ss.plant.spectral_radius
    if not a * rho * rho < 1:
        raise InfeasibleDesignError(f"the user's Lyapunov LMI has no solution: a rho(A)^2 = "
                                    f"{a * rho * rho:.6g} >= 1 (the user diverges)")
    scale = ss.trace_P_bar
    A, Q, P = ss.plant.A, ss.plant.Q / scale, ss.P_bar / scale
    n = A.shape[0]
    X = cp.Variable((n, n), symmetric=True)
    S = X - a * (A @ X @ A.T + Q) - (1 - a) * P
    prob = cp.Problem(cp.Minimize(cp.trace(X)), [0.5 * (S + S.T) >> 0])
    info = solve_problem(prob, what="the user's Lyapunov LMI (unstable plant)")
    Xs = present(X.value, "the solution of the solved LMI")
    Xv = 0.5 * (Xs + Xs.T)
    slack = Xv - a * (A @ Xv @ A.T + Q) - (1 - a) * P
    eig = float(np.linalg.eigvalsh(0.5 * (slack + slack.T))[0] / max(np.linalg.norm(Xv), 1e-300))
    J = float(legit_error_trace(ss, a, 0.0))  # gamma_bar = a, mu = 0 gives the same a
    return UserLyapunovCertificate(trace_X=float(np.trace(Xv)) * scale, J=J, min_eig=eig,
                                   solver=info.solver, status=info.status)


@dataclass(frozen=True)
class UnstableDesign:
    """The design of an unstable plant (module notes).

    Attributes
    ----------
    plant : str
    against : str
        ``"naive"`` or ``"certified"``; every number below says which eavesdropper it is for.
    objective : str
    mu : float
    decoys : int or None
        ``K`` of a certified design.
    J : float
        The user's steady error at ``mu`` (Lemma 2).
    legit_max : float
    mu_max : float
    mu_budget : float
        The largest ``mu`` meeting ``J <= legit_max`` (below ``mu_max``).
    horizon : int
    eaves_error : float
        At ``T``: the naive eavesdropper's error (naive) or the labelled floor
        ``L_lab(T)`` (certified: every eavesdropper without the key is above it).
    oracle_error : float
        The oracle (told ``u_k``) at ``T``: what an eavesdropper that knows the
        scheme approaches against i.i.d. noise.
    oracle_bounded : bool
    value : float
        The objective at ``mu``.
    certificate : UserLyapunovCertificate or None
        The user's LMI certificate (``None`` when not asked for).
    notes : tuple of str
    """

    plant: str
    against: str
    objective: str
    mu: float
    decoys: int | None
    J: float
    legit_max: float
    mu_max: float
    mu_budget: float
    horizon: int
    eaves_error: float
    oracle_error: float
    oracle_bounded: bool
    value: float
    certificate: UserLyapunovCertificate | None
    notes: tuple[str, ...]
    stable: bool = False

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        d = {f: getattr(self, f) for f in self.__dataclass_fields__}
        d["certificate"] = None if self.certificate is None else dict(
            self.certificate.__dict__)
        return d


def _objective(name: str, eaves: float, J: float) -> float:
    return eaves - J if name == Objective.DIFFERENCE else (eaves - J) / J


def _budget_mu(ss: SteadyState, gamma_bar: float, legit_max: float, hi: float) -> float:
    """Largest ``mu`` in ``[0, hi]`` with ``J(mu) <= legit_max`` (``J`` increases: bisection)."""
    if float(legit_error_trace(ss, gamma_bar, 0.0)) > legit_max:
        return -math.inf
    if float(legit_error_trace(ss, gamma_bar, hi)) <= legit_max:
        return hi
    lo, up = 0.0, hi
    for _ in range(60):
        mid = 0.5 * (lo + up)
        if float(legit_error_trace(ss, gamma_bar, mid)) <= legit_max:
            lo = mid
        else:
            up = mid
    return lo


def design_unstable(plant: PlantSpec, channel: ChannelSpec, design: DesignSpec, *,
                    noise: object = "paper", certify: bool = True) -> UnstableDesign:
    """Design ``mu`` (naive) or ``K`` (certified) for an unstable plant (module notes).

    Parameters
    ----------
    plant : PlantSpec
        ``rho(A) >= 1``.
    channel : ChannelSpec
        i.i.d. channel (intervals: the worst ``gamma_bar``; over a ``gamma_e``
        interval the eavesdropper's least error on a grid of ``GAMMA_E_GRID`` points).
    design : DesignSpec
        ``legit_max`` and ``horizon`` (needed), ``against``, ``objective``.
    noise : optional
        The i.i.d. noise (naive design).
    certify : bool
        Also solve the user's Lyapunov LMI.

    Returns
    -------
    UnstableDesign
    """
    channel.require_iid("the design of an unstable plant")
    against = Against(design.against)
    if against == Against.MMSE:
        raise SpecError("design.against = 'mmse' has nothing to design for the unstable plant "
                        f"'{plant.name}': against i.i.d. noise the MMSE eavesdropper approaches "
                        "the oracle (told u_k), so no mu gives lasting privacy; use 'certified' "
                        "(decoys) or 'naive'")
    if design.legit_max is None:
        raise SpecError(f"the design of the unstable plant '{plant.name}' needs design.legit_max "
                        "(the user's budget tr E[P] <= legit_max; tr P_OP is undefined) and "
                        "design.horizon")
    gb = channel.interval("gamma_bar").hi  # J increases with gamma_bar
    ge_iv = channel.interval("gamma_e")
    # a gamma_e interval: the eavesdropper's best point of a grid, since its errors need not
    # be monotone in gamma_e (docs/theory.md §5.3)
    ge_grid = (np.linspace(ge_iv.lo, ge_iv.hi, GAMMA_E_GRID) if ge_iv.lo < ge_iv.hi
               else np.array([ge_iv.lo]))
    iid_noise = "paper" if isinstance(noise, str) and noise == "decoy" else noise
    ss = steady_state(plant, "decoy" if against == Against.CERTIFIED else iid_noise)
    T = check_horizon(ss, design.horizon)
    check_legit_max(ss, design.legit_max)
    rho = plant.spectral_radius
    top = mu_max(rho, gb)
    if top <= 0:
        raise InfeasibleDesignError(f"the user diverges for every mu: gamma_bar = {gb:g} >= "
                                    f"rho(A)^-2 = {rho ** -2:.6g} (plant '{plant.name}')")
    hi = min(top - MU_MAX_MARGIN, 1.0 - 1e-9)
    mu_b = _budget_mu(ss, gb, design.legit_max, hi)
    if mu_b < 0:
        raise InfeasibleDesignError(
            f"design.legit_max = {design.legit_max:g} is below J(0) = "
            f"{float(legit_error_trace(ss, gb, 0.0)):.6g} for plant '{plant.name}' (the user's "
            f"error under attack with no noise, gamma_bar = {gb:g}); raise it")
    notes: list[str] = []
    if against == Against.NAIVE:
        n0 = np.array([naive_error_series(ss, g, 0.0, T + 1)[T] for g in ge_grid])
        n1 = np.array([naive_error_series(ss, g, 1.0, T + 1)[T] for g in ge_grid])

        def naive_at(m: float) -> float:  # affine in mu per gamma_e; their minimum is concave
            return float(np.min(n0 + m * (n1 - n0)))

        def score(m: float) -> float:
            return _objective(design.objective, naive_at(m), float(legit_error_trace(ss, gb, m)))

        from scipy.optimize import minimize_scalar
        grid = np.linspace(0.0, mu_b, 33)
        best = float(grid[int(np.argmax([score(m) for m in grid]))])
        if mu_b > 0:
            res = minimize_scalar(lambda m: -score(m), method="bounded",
                                  bounds=(max(0.0, best - mu_b / 32), min(mu_b, best + mu_b / 32)),
                                  options={"xatol": 1e-10})
            best = float(res.x) if -res.fun >= score(best) else best
        mu, K = best, None
        eaves = naive_at(mu)
        notes.append("against the naive eavesdropper only: its error grows like the state "
                     "whatever the packets; one that knows the scheme approaches the oracle "
                     "(oracle_error)")
    else:
        K_top = K_SEARCH_MAX
        cands = [k for k in range(1, K_top + 1) if k / (k + 1) <= mu_b]
        if not cands:
            raise InfeasibleDesignError(
                f"no decoy count K meets the budget for plant '{plant.name}': K = 1 (mu = 1/2) "
                f"needs mu <= {mu_b:.6g} (legit_max = {design.legit_max:g}, mu_max = "
                f"{top:.6g}); raise legit_max or improve the user's channel")
        best_val, K = -math.inf, cands[0]
        for k in cands:
            floor = min(labelled_floor_series(ss, k, g, T + 1)[T] for g in ge_grid)
            v = _objective(design.objective, floor, float(legit_error_trace(ss, gb, k / (k + 1))))
            if v > best_val:
                best_val, K = v, k
        mu = K / (K + 1)
        eaves = float(min(labelled_floor_series(ss, K, g, T + 1)[T] for g in ge_grid))
        notes.append(f"certified: L_lab({T}) is a floor for every eavesdropper without the key; "
                     f"it grows like rho(A)^(2s) = {rho * rho:.6g}^s")
    J = float(legit_error_trace(ss, gb, mu))
    oracle = float(min(oracle_error_series(ss, g, mu, T + 1)[T] for g in ge_grid))
    q = 1 - (1 - mu) * (1 - float(ge_grid[0]))  # the least lossy eavesdropper channel
    cert = user_certificate(ss, float(legit_loss_probability(gb, mu))) if certify else None
    if K is not None and (K + 1) / (K + 2) > mu_b:
        notes.append(f"binding: K + 1 = {K + 1} decoys would break the user's budget or "
                     "boundedness")
    elif K is not None:
        notes.append("the best K is inside the budget")
    elif mu >= mu_b * (1 - 1e-9):
        notes.append("binding: the user's budget legit_max" if mu_b < hi else
                     f"binding: the user's boundedness (mu < mu_max = {top:.6g})")
    else:
        notes.append("the optimum is inside the budget")
    return UnstableDesign(plant=plant.name, against=str(against),
                          objective=str(design.objective), mu=float(mu), decoys=K, J=J,
                          legit_max=float(design.legit_max), mu_max=float(top),
                          mu_budget=float(mu_b), horizon=T, eaves_error=float(eaves),
                          oracle_error=oracle, oracle_bounded=bool(q * rho * rho < 1),
                          value=_objective(design.objective, float(eaves), J),
                          certificate=cert, notes=tuple(notes))
