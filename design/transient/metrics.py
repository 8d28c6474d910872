"""Exact transient metrics of a spec at its (or the given) ``mu`` and ``h`` (docs/theory.md §9).

What ``eavesguard transient`` and ``eavesguard.transient`` compute: the spec's
plant, point channels and noise, ``[detector]`` ``kappa``, ``attack_time`` and
``horizon``, ``[design] window``; ``mu`` from ``[encoding]`` unless given; ``h``
given, or ``detector.h``, or designed from ``detector.pfa`` by
:func:`design.threshold.design.threshold_design` (sampled, as ``eavesguard threshold``).
"""

from __future__ import annotations

from dataclasses import replace

from eavesguard.design.threshold.design import threshold_design
from eavesguard.models.base.errors import SpecError
from eavesguard.models.expectations.steady import steady_state
from eavesguard.models.expectations.transient import TRANSIENT_GRID, check_transient_size
from eavesguard.models.expectations.transient_window import (
    TransientExpectation,
    transient_expectation,
)
from eavesguard.models.system.spec import Spec

__all__ = ["transient_from_spec"]


def _threshold(spec: Spec, h: float | None) -> tuple[float, tuple[str, ...]]:
    if h is not None:
        return h, ("h given",)
    det = spec.detector
    if det is not None and det.h is not None:
        return det.h, ("h from detector.h",)
    if det is None or det.pfa is None:
        raise SpecError("no threshold: give h (--h), or detector.h or a false-alarm target "
                        "detector.pfa in [detector]")
    t = threshold_design(det, gamma=spec.channel.gamma, gamma_bar=spec.channel.gamma_bar)
    bound = "" if t.pfa_upper is None else f", upper bound {t.pfa_upper:.4g}"
    return t.h, (f"h designed from detector.pfa = {det.pfa:g} ({t.method}: false alarms "
                 f"{t.pfa:.4g}{bound})",)


def transient_from_spec(spec: Spec, *, mu: float | None = None, h: float | None = None,
                        window: int | None = None, grid: int = TRANSIENT_GRID,
                        error_estimate: bool = True) -> TransientExpectation:
    """Exact transient expectations and window metrics of a spec (module docstring).

    Parameters
    ----------
    spec : Spec
        One plant, point (or interval: nominal midpoint) i.i.d. channels, a ``[detector]``.
    mu, h : float, optional
        Override ``encoding.mu`` and the threshold.
    window : int, optional
        Override ``design.window``.
    grid : int, optional
        Log-odds grid cells.
    error_estimate : bool, optional
        Add the grid error estimate (two coarser runs).

    Returns
    -------
    TransientExpectation

    Raises
    ------
    SpecError
        No ``[detector]``, no ``mu``, no threshold, a window longer than the horizon
        after the attack, or any invalid value.
    """
    spec.channel.require_iid("the transient through the attack")
    _check_unstable(spec)
    if spec.detector is None:
        raise SpecError("the transient needs a [detector] section (kappa, attack_time, horizon "
                        "and h or pfa)")
    mu = spec.encoding.mu if mu is None else mu
    if mu is None:
        raise SpecError("encoding.mu is not set in the spec; give mu (--mu) or design it first "
                        "('eavesguard design')")
    check_transient_size(spec.detector.horizon, spec.plant.A.shape[0], grid)  # before h
    notes: tuple[str, ...] = ()
    channel = spec.channel
    if channel.is_interval:
        channel = channel.nominal()
        notes += ("channel has intervals; evaluated at the nominal midpoint",)
    h, how = _threshold(replace(spec, channel=channel), h)
    det = spec.detector
    result = transient_expectation(
        steady_state(spec.plant, spec.encoding.noise), gamma=channel.gamma,
        gamma_bar=channel.gamma_bar, gamma_e=channel.gamma_e, mu=mu, kappa=det.kappa, h=h,
        attack_time=det.attack_time, steps=det.horizon,
        window=spec.design.window if window is None else window, grid=grid,
        error_estimate=error_estimate, Sigma0=spec.plant.Sigma0)
    result = replace(result, notes=notes + how)
    if not spec.plant.stable:
        result = replace(result, absolute=absolute_window(result, spec))
    return result


def _check_unstable(spec: Spec) -> None:
    """What the transient of an unstable plant needs (docs/theory.md §13, "Transient")."""
    p = spec.plant
    if p.stable:
        return
    if p.W is not None:  # as every computation of an unstable plant (docs/theory.md §13)
        raise SpecError(f"plant '{p.name}'.W (an error weight) is not supported for an "
                        "unstable plant yet: its errors are judged by tr P; drop W")
    if spec.encoding.decoys or str(spec.encoding.noise) == "matched":
        raise SpecError(f"the transient of the unstable plant '{p.name}' needs i.i.d. noise of "
                        "a finite covariance (encoding.noise = 'paper' or a matrix): decoys and "
                        "matched noise have the covariance P_OP - P_bar, which does not exist")
    T = spec.design.horizon
    det = spec.detector
    if T is not None and det is not None and det.attack_time + T > det.horizon:
        raise SpecError(f"design.horizon = {T} steps after the attack go past detector.horizon "
                        f"= {det.horizon} (attack at {det.attack_time}): use design.horizon <= "
                        f"{det.horizon - det.attack_time}")


def absolute_window(r: TransientExpectation, spec: Spec) -> dict:
    """The window of an unstable plant in absolute terms (docs/theory.md §13, "Transient").

    ``user_peak``: the largest ``E tr P_k`` of the window, against ``[design] legit_max``;
    ``eaves_at_horizon``: ``E tr P^e_k`` at ``k = attack_time + T - 1`` (``T`` the
    ``[design] horizon``, ``s = T`` steps of listening), or ``None`` without a horizon.
    """
    sl = slice(r.attack_time, r.attack_time + r.window)
    peak = float(r.trace_legit[sl].max())
    lm, T = spec.design.legit_max, spec.design.horizon
    rho = spec.plant.spectral_radius
    return {"user_peak": peak, "legit_max": lm,
            "user_within_budget": None if lm is None else bool(peak <= lm),
            "horizon": T,
            "eaves_at_horizon": None if T is None else float(
                r.trace_eaves[r.attack_time + T - 1]),
            "growth_rate": rho * rho}
