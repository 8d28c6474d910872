"""Certificates and true worst cases of one design at a given ``mu`` (docs/theory.md §2, fact 4).

For each plant, the LMI certificates ``X >= E[P]`` and ``Y <= E[P^e]`` valid on
the whole channel intervals, checked with numpy against the analytic values
(point channel) or against the true worst case by dense evaluation over the
intervals (interval channel); the worst-case thresholds beside the certified ones.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from eavesguard.models.expectations import SteadyState, eaves_error_trace, legit_error_trace

from .curves import EavesLine
from .outer import objective_and_slope
from .results import Certificate, PlantDesign, WorstCase
from .settings import CERT_RTOL, WORST_CASE_POINTS

__all__ = ["plant_designs", "shared_worst_case"]


def _certify(p: Any, mu: float, points: int) -> tuple[Certificate, WorstCase | None]:
    from .lmi import EavesLowerLMI, LegitUpperLMI, cached_lmi

    lmi_x = cached_lmi(LegitUpperLMI, p.ss, vertices=len(p.gb_vertices))
    bx = lmi_x.solve(tuple(g + (1.0 - g) * mu for g in p.gb_vertices), solver_options=p.opts)
    lmi_y = p.eaves_lmi if p.robust_e else cached_lmi(EavesLowerLMI, p.ss, vertices=1)
    by = lmi_y.solve(p.ge_vertices, mu, solver_options=p.opts)
    robust = len(p.gb_vertices) == 2 or p.robust_e
    gbs = np.linspace(p.gb_vertices[0], p.gb_vertices[-1], points if len(p.gb_vertices) == 2 else 1)
    ges = np.linspace(p.ge_vertices[0], p.ge_vertices[-1], points if p.robust_e else 1)
    Js = legit_error_trace(p.ss, gbs, np.full_like(gbs, mu))  # dense, analytic (Lemma 2)
    Jes = eaves_error_trace(p.ss, ges, np.full_like(ges, mu))  # dense, analytic (Lemma 3)
    i, k = int(np.argmax(Js)), int(np.argmin(Jes))
    J_ref, Je_ref = float(Js[i]), float(Jes[k])
    valid = bool(bx.J_upper >= J_ref * (1 - CERT_RTOL) and by.J_e_lower <= Je_ref * (1 + CERT_RTOL))
    inacc = bx.solve.inaccurate or by.solve.inaccurate
    status = ("optimal_inaccurate" if "optimal_inaccurate" in (bx.solve.status, by.solve.status)
              else "optimal")
    solver = "+".join(sorted({bx.solve.solver, by.solve.solver}))
    cert = Certificate(J_upper=bx.J_upper, J_e_lower=by.J_e_lower, X=bx.X, Y=by.Y,
                       gamma_bar_vertices=p.gb_vertices, gamma_e_vertices=p.ge_vertices,
                       min_eig_X=bx.min_eig, min_eig_Y=by.min_eig, slack_X=bx.slack_norm,
                       slack_Y=by.slack_norm, J_reference=J_ref, J_e_reference=Je_ref,
                       J_gap=bx.J_upper - J_ref, J_e_gap=Je_ref - by.J_e_lower, valid=valid,
                       solver=solver, status=status, inaccurate=inacc)
    worst = None
    if robust:
        mu_op, g_op = _true_threshold(p.ss, ges, p.tr)
        mu_lo = mu_op if p.target_e == p.tr else _true_threshold(p.ss, ges, p.target_e)[0]
        worst = WorstCase(J=J_ref, gamma_bar=float(gbs[i]), J_e=Je_ref, gamma_e=float(ges[k]),
                          objective=float("nan"), points=points, J_gap=cert.J_gap,
                          J_e_gap=cert.J_e_gap,
                          budget_met=bool(J_ref <= p.target_j * (1 + CERT_RTOL)),
                          confidentiality_met=bool(Je_ref >= p.target_e * (1 - CERT_RTOL)),
                          mu_open_loop=mu_op, gamma_e_threshold=g_op,
                          mu_open_loop_certified=p.mu_open_loop,
                          mu_open_loop_gap=p.mu_open_loop - mu_op, feasible_lo=mu_lo,
                          feasible_lo_certified=p.lo, feasible_lo_gap=p.lo - mu_lo)
    return cert, worst


def _true_threshold(ss: SteadyState, gamma_e: np.ndarray, level: float) -> tuple[float, float]:
    """Smallest ``mu`` in ``[0, 1)`` with ``J_e(g, mu) >= level`` at every ``g`` (dense truth).

    ``J_e`` is affine in ``mu`` at each ``gamma_e`` (Lemma 3), so each point
    gives ``mu_g = (level - J_e(g, 0)) / (J_e(g, 1) - J_e(g, 0))`` exactly
    (Theorem 1 for ``level = tr P_OP``); the answer is the largest, and where.
    NaN if some ``g`` cannot reach ``level`` for any ``mu < 1``.
    """
    line = EavesLine(ss, gamma_e)
    with np.errstate(divide="ignore", invalid="ignore"):
        mu_g = np.where(line.c0 >= level, 0.0, (level - line.c0) / line.slope)
    mu_g = np.where((line.c0 < level) & (line.c0 + line.slope < level), np.inf, mu_g)
    k = int(np.argmax(mu_g))
    mu = float(mu_g[k])
    return (mu if np.isfinite(mu) and mu < 1.0 else float("nan")), float(gamma_e[k])


def plant_designs(probs: list[Any], mu: float, name: str) -> list[PlantDesign]:
    """Certify every plant at ``mu`` and collect its :class:`PlantDesign`."""
    designs = []
    for p in probs:
        cert, worst = _certify(p, mu, WORST_CASE_POINTS)
        if worst is not None:  # interval channel: report the certified bounds
            J, J_e = cert.J_upper, cert.J_e_lower
            w_obj = float(objective_and_slope(name, np.array(worst.J), 0.0,
                                              np.array(worst.J_e), 0.0)[0])
            worst = WorstCase(**{**worst.__dict__, "objective": w_obj})
        else:
            J = float(legit_error_trace(p.ss, p.gb_worst, mu))
            J_e = float(eaves_error_trace(p.ss, p.ge_vertices[0], mu))
        obj = float(objective_and_slope(name, np.array(J), 0.0, np.array(J_e), 0.0)[0])
        designs.append(PlantDesign(name=p.name, J=J, J_e=J_e, mu_open_loop=p.mu_open_loop,
                                   trace_P_open_loop=p.tr, objective=obj,
                                   feasible=(p.lo, p.hi), certificate=cert, worst_case=worst))
    return designs


def shared_worst_case(worst: WorstCase | None, designs: list[PlantDesign], lo: float
                       ) -> WorstCase | None:
    """The critical plant's worst case with the thresholds shared over the plants."""
    if worst is None or len(designs) == 1:
        return worst
    ws = [d.worst_case for d in designs]
    k = int(np.argmax([w.mu_open_loop for w in ws]))
    mu_op = max(w.mu_open_loop for w in ws)
    cert_op = max(d.mu_open_loop for d in designs)
    mu_lo = max(w.feasible_lo for w in ws)
    return dataclasses.replace(worst, mu_open_loop=mu_op, gamma_e_threshold=ws[k].gamma_e_threshold,
                               mu_open_loop_certified=cert_op, mu_open_loop_gap=cert_op - mu_op,
                               feasible_lo=mu_lo, feasible_lo_certified=lo,
                               feasible_lo_gap=lo - mu_lo)
