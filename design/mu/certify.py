"""Certificates and true worst cases of one design at a given ``mu`` (docs/theory.md §2, fact 4).

For each plant, the LMI certificates ``X >= E[P]`` and ``Y <= E[P^e]`` valid on
the whole channel intervals, checked with numpy against the analytic values
(point channel) or against the true worst case by dense evaluation over the
intervals (interval channel); the worst-case thresholds beside the certified ones.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from eavesguard.design.lmi.pieces import EavesPieces, subdivided_eaves_bound
from eavesguard.design.mu.outer import objective_and_slope
from eavesguard.design.mu.plants import AnalyticPlant
from eavesguard.design.mu.results import Certificate, PlantDesign, WorstCase
from eavesguard.design.settings import CERT_RTOL, WORST_CASE_POINTS
from eavesguard.models.base.validation import present
from eavesguard.models.expectations.steady import eaves_error_trace, legit_error_trace

__all__ = ["plant_designs", "shared_worst_case", "certified_threshold"]


def _certify(p: AnalyticPlant, mu: float, points: int) -> tuple[Certificate, WorstCase | None]:
    from eavesguard.design.lmi.problems import EavesLowerLMI, LegitUpperLMI, cached_lmi

    lmi_x = cached_lmi(LegitUpperLMI, p.ss, vertices=len(p.gb_vertices))
    bx = lmi_x.solve(tuple(g + (1.0 - g) * mu for g in p.gb_vertices), solver_options=p.opts)
    robust = len(p.gb_vertices) == 2 or p.robust_e
    gbs = np.linspace(p.gb_vertices[0], p.gb_vertices[-1], points if len(p.gb_vertices) == 2 else 1)
    # dense, analytic (Lemma 2)
    Js = np.asarray(legit_error_trace(p.ss, gbs, np.full_like(gbs, mu)))
    i = int(np.argmax(Js))
    J_ref = float(Js[i])
    pieces = None
    slack_Y: tuple[float, ...]
    if p.robust_e:  # subdivided certificate, tight to EAVES_CERT_RTOL (design.eaves_pieces)
        pieces = _pieces(p, mu)
        crit = pieces.critical
        lower, Y, y_solve = pieces.bound, (crit.Y_lo if np.trace(crit.Y_lo) <= np.trace(
            crit.Y_hi) else crit.Y_hi), pieces.solve
        min_eig_Y, slack_Y = tuple(pc.min_eig for pc in pieces.pieces), ()
        Je_ref, g_ref = pieces.worst_case, pieces.gamma_e
    else:
        by = cached_lmi(EavesLowerLMI, p.ss, vertices=1).solve(p.ge_vertices, mu,
                                                               solver_options=p.opts)
        lower, Y, y_solve, min_eig_Y, slack_Y = by.J_e_lower, by.Y, by.solve, by.min_eig, \
            by.slack_norm
        Je_ref = float(eaves_error_trace(p.ss, p.ge_vertices[0], mu))  # analytic (Lemma 3)
        g_ref = p.ge_vertices[0]
    # a certificate is a bound or it is not valid: no deficit against the reference is
    # tolerated (the numpy checks add the rounding of the slack eigenvalues to the bounds)
    valid = bool(bx.J_upper >= J_ref and lower <= Je_ref)
    inacc = bx.solve.inaccurate or y_solve.inaccurate
    status = ("optimal_inaccurate" if "optimal_inaccurate" in (bx.solve.status, y_solve.status)
              else "optimal")
    solver = "+".join(sorted({bx.solve.solver, y_solve.solver}))
    cert = Certificate(J_upper=bx.J_upper, J_e_lower=lower, X=bx.X, Y=Y,
                       gamma_bar_vertices=p.gb_vertices, gamma_e_vertices=p.ge_vertices,
                       min_eig_X=bx.min_eig, min_eig_Y=min_eig_Y, slack_X=bx.slack_norm,
                       slack_Y=slack_Y, J_reference=J_ref, J_e_reference=Je_ref,
                       J_gap=bx.J_upper - J_ref, J_e_gap=Je_ref - lower, valid=valid,
                       solver=solver, status=status, inaccurate=inacc, pieces=pieces)
    if not robust:
        return cert, None
    mu_op, g_op = _threshold_pair(p, p.tr)
    mu_lo, _ = (mu_op, g_op) if p.target_e == p.tr else _threshold_pair(p, p.target_e)
    cert_op = certified_threshold(p, p.tr, mu_op)
    cert_lo = cert_op if p.target_e == p.tr else certified_threshold(p, p.target_e, mu_lo)
    worst = WorstCase(J=J_ref, gamma_bar=float(gbs[i]), J_e=Je_ref, gamma_e=float(g_ref),
                      objective=float("nan"), points=points, J_gap=cert.J_gap,
                      J_e_gap=cert.J_e_gap,
                      budget_met=bool(J_ref <= p.target_j * (1 + CERT_RTOL)),
                      confidentiality_met=bool(Je_ref >= p.target_e * (1 - CERT_RTOL)),
                      mu_open_loop=mu_op, gamma_e_threshold=g_op,
                      mu_open_loop_certified=cert_op, mu_open_loop_gap=cert_op - mu_op,
                      feasible_lo=mu_lo, feasible_lo_certified=cert_lo,
                      feasible_lo_gap=cert_lo - mu_lo)
    return cert, worst


def _threshold_pair(p: AnalyticPlant, level: float) -> tuple[float, float]:
    """True smallest ``mu`` with ``J_e >= level`` on the whole ``gamma_e`` interval, and where."""
    if p.robust_e:
        return p.worst.threshold(level)
    return p.min_mu_for(level) if p.J_e_at_one >= level else float("nan"), p.ge_vertices[0]


def _pieces(p: AnalyticPlant, mu: float) -> EavesPieces:
    """The subdivided certificate of plant ``p`` at ``mu``, computed once per design."""
    memo = p.__dict__.setdefault("_pieces_at", {})
    if mu not in memo:
        lo, hi = p.ge_vertices
        memo[mu] = subdivided_eaves_bound(p.ss, lo, hi, mu, p.worst, solver_options=p.opts)
    return memo[mu]


def certified_threshold(p: AnalyticPlant, level: float, mu_true: float) -> float:
    """A ``mu`` from which the LMI certificate proves ``J_e >= level`` on the ``gamma_e`` set.

    The certificate is built at the true threshold ``mu_true`` (the subdivided
    one to ``EAVES_CERT_RTOL`` for an interval, the one-vertex LMI for a point)
    and re-solved on the same pieces at ``mu = 1``.  The certified bound is
    concave in ``mu`` (each LMI, with its proven deficit, is jointly linear in its
    matrices and ``mu``, so a convex combination of the two certificates
    certifies the combined ``mu``), hence it lies above the chord, and the chord
    reaches ``level`` at the returned ``mu`` (``mu_true`` itself when the
    certificate already does), rounded up by a few ulps.  NaN when ``mu_true`` is
    NaN or the chord stays below ``level``.
    """
    if not np.isfinite(mu_true):
        return mu_true
    if p.robust_e:
        lo, hi = p.ge_vertices
        at = _pieces(p, mu_true)
        b0 = at.bound
        if b0 >= level:
            return float(mu_true)
        keys = tuple((pc.lo, pc.hi) for pc in at.pieces)
        b1 = subdivided_eaves_bound(p.ss, lo, hi, 1.0, p.worst, solver_options=p.opts,
                                    pieces=keys).bound
    else:
        from eavesguard.design.lmi.problems import EavesLowerLMI, cached_lmi

        lmi = cached_lmi(EavesLowerLMI, p.ss, vertices=1)
        b0 = lmi.solve(p.ge_vertices, mu_true, solver_options=p.opts).J_e_lower
        if b0 >= level:
            return float(mu_true)
        b1 = lmi.solve(p.ge_vertices, 1.0, solver_options=p.opts).J_e_lower
    if b1 < level:
        return float("nan")
    t = (level - b0) / (b1 - b0) * (1.0 + 8 * np.finfo(float).eps)
    mu = mu_true + t * (1.0 - mu_true)
    return float(min(1.0, np.nextafter(np.nextafter(mu, 2.0), 2.0)))


def plant_designs(probs: Sequence[AnalyticPlant], mu: float, name: str) -> list[PlantDesign]:
    """Certify every plant at ``mu`` and collect its :class:`PlantDesign`."""
    designs = []
    for p in probs:
        cert, worst = _certify(p, mu, WORST_CASE_POINTS)
        if worst is not None:  # interval channel: the true worst case (bounds in cert)
            J, J_e = worst.J, worst.J_e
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
    ws = [present(d.worst_case, "the worst case of an interval channel") for d in designs]
    k = int(np.argmax([w.mu_open_loop for w in ws]))
    mu_op = max(w.mu_open_loop for w in ws)
    cert_op = max(w.mu_open_loop_certified for w in ws)
    mu_lo = max(w.feasible_lo for w in ws)
    cert_lo = max(w.feasible_lo_certified for w in ws)
    return dataclasses.replace(worst, mu_open_loop=mu_op, gamma_e_threshold=ws[k].gamma_e_threshold,
                               mu_open_loop_certified=cert_op, mu_open_loop_gap=cert_op - mu_op,
                               feasible_lo=mu_lo, feasible_lo_certified=cert_lo,
                               feasible_lo_gap=cert_lo - mu_lo)
