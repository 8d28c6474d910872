"""The Python API of the jammer's choice of loss rate (docs/theory.md §12).

``eg.jam(spec, attack_loss="0.25:0.5:11")`` is the command ``eavesguard jam``:
for each detector asked for (the Shiryaev detector designed for
``channel.gamma_bar``, the mixture Shiryaev and the GLR detectors for a range of
loss rates), the exact delay, false-alarm probability and window metrics
(leakage, exposed steps, both errors) against the loss rate ``g`` the jammer
chooses, and the jammer's best ``g``.  The result's ``to_dict()`` is the
command's ``--json``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from eavesguard.models.base.errors import SpecError
from eavesguard.models.base.records import record_dict
from eavesguard.models.base.validation import as_positive_int, as_probability
from eavesguard.models.system.channels import Interval
from eavesguard.models.system.spec import Spec
from eavesguard.reports.api.commands import _spec

__all__ = ["jam", "JamResult", "design_against_jammer", "AgainstJammerResult"]

_HIDDEN = {"json": False}


@dataclass(frozen=True)
class JamResult:
    """Delays, false alarms and window metrics against the jammer's loss rate (:func:`jam`).

    Attributes
    ----------
    critical_loss : float
        The first detector's critical loss rate: below it its statistic drifts away
        from an alarm (docs/theory.md §12.1).
    best_loss : float
        The loss rate of largest leakage against the first detector (the jammer's best
        response on the grid of ``g``).
    rows : list of dict
        One per detector and ``g``: ``detector``, ``loss``, ``gamma_e``,
        ``mean_delay`` (given no false alarm, over the detected mass),
        ``never_detected``, ``false_alarm_probability``, ``leakage``, ``exposed_steps``,
        ``user_window_mean``, ``eaves_window_mean``, ``false_alarm_cost``, ``objective``.
    detectors : list of dict
        Each detector's kind, threshold, design range, false alarms (exact, on the grid
        of the delays), critical rate, best loss rate and worst mean delay over ``g``.
    mu, window : float, int
    eavesdropper : str
        Which eavesdropper the leakage and the errors are for.
    gamma_e_curve : dict
        ``gamma_e(g)`` and where it came from.
    source : str
    notes : tuple of str
    responses : tuple of JammerResponse
        The full results (not in JSON).

    References
    ----------
    .. [1] M. J. Crimson, J. M. Kennedy and D. E. Quevedo, "Remote State Estimation with
       Privacy Against Active Eavesdroppers", arXiv:2211.13411, 2022,
       doi:10.48550/arXiv.2211.13411.
    .. [2] docs/theory.md §12: the jammer.

    Examples
    --------
    >>> import eavesguard as eg
    >>> doc = eg.Spec.from_toml(None).raw
    >>> quick = eg.Spec.from_dict({**doc, "detector": {"kappa": 0.01, "attack_time": 60,
    ...                                                "horizon": 160, "pfa": 0.1,
    ...                                                "paths": 2000}})
    >>> r = eg.jam(quick, attack_loss="0.3:0.5:3", window=40)
    >>> isinstance(r, eg.JamResult), round(r.critical_loss, 3), r.best_loss
    (True, 0.339, 0.3)
    """

    critical_loss: float
    best_loss: float
    rows: list
    detectors: list
    mu: float
    window: int
    eavesdropper: str
    gamma_e_curve: dict
    source: str
    notes: tuple[str, ...] = ()
    responses: tuple = field(default=(), repr=False, metadata=_HIDDEN)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (the command's ``--json``)."""
        return record_dict(self)

    def __str__(self) -> str:
        return (f"jam: critical loss {self.critical_loss:.4g}, jammer's best loss "
                f"{self.best_loss:.4g} ({len(self.rows)} rows)")


def _kinds(detector: str | list | tuple) -> tuple[str, ...]:
    from eavesguard.design.threshold.detectors import DETECTOR_KINDS

    if isinstance(detector, str):
        kinds = DETECTOR_KINDS if detector == "all" else tuple(
            k.strip() for k in detector.split(","))
    else:
        kinds = tuple(detector)
    for k in kinds:
        if k not in DETECTOR_KINDS:
            raise SpecError(f"detector must be one of {', '.join(DETECTOR_KINDS)} or 'all'; "
                            f"got {k!r}")
    return kinds


def _worst_delay(resp: Any) -> float | None:
    means = [d.mean for d in resp.sweep.delay if d.mean is not None]
    return max(means) if means else None


def jam(spec: Spec, *, attack_loss: Any, detector: str | list | tuple = "shiryaev",
        mu: float | None = None, window: int | None = None,
        grid: int | None = None) -> JamResult:
    """Exact delays, false alarms and window metrics against the jammer's loss rate ``g``.

    Parameters
    ----------
    spec : Spec
        One plant, i.i.d. channels, a ``[detector]`` with ``pfa`` (or ``h`` for the
        Shiryaev detector); ``[channel] gamma_e_passive`` / ``gamma_e_table`` shape
        ``gamma_e(g)`` (docs/theory.md §12.2).
    attack_loss : str or float or sequence
        ``"LO:HI:N"``, one rate, or rates; each in ``(gamma, 1)``.
    detector : {"shiryaev", "mixture", "glr", "all"} or list of them
        The detectors to evaluate (``"a,b"`` also works).
    mu : float, optional
        Noise probability once the encoding is on (default ``encoding.mu``).
    window : int, optional
        Window of the metrics from the attack (default ``design.window``).
    grid : int, optional
        Cells (per axis) of the exact false alarms and delays.

    Returns
    -------
    JamResult

    Raises
    ------
    SpecError
        Bad rates (``LO >= HI``, outside ``(gamma, 1)``), bursty channels, no
        ``[detector]``, no ``mu``, a window beyond the horizon.

    References
    ----------
    .. [1] M. J. Crimson, J. M. Kennedy and D. E. Quevedo, "Remote State Estimation with
       Privacy Against Active Eavesdroppers", arXiv:2211.13411, 2022,
       doi:10.48550/arXiv.2211.13411.
    .. [2] docs/theory.md §12: the jammer.

    Examples
    --------
    >>> import eavesguard as eg
    >>> doc = eg.Spec.from_toml(None).raw
    >>> quick = eg.Spec.from_dict({**doc, "detector": {"kappa": 0.01, "attack_time": 60,
    ...                                                "horizon": 160, "pfa": 0.1,
    ...                                                "paths": 2000}})
    >>> print(eg.jam(quick, attack_loss="0.3:0.5:3", window=40))
    jam: critical loss 0.339, jammer's best loss 0.3 (3 rows)
    """
    from eavesguard.design.threshold.attack_loss import check_attack_losses, parse_attack_loss
    from eavesguard.design.threshold.detectors import design_detector
    from eavesguard.design.transient.jammer import jammer_response
    from eavesguard.models.expectations.steady import steady_state
    from eavesguard.models.expectations.transient_window import check_window

    spec = _spec(spec)
    spec.channel.require_iid("eavesguard jam (the jammer's choice of loss rate)")
    if spec.detector is None:
        raise SpecError(f"spec '{spec.source}' has no [detector] section; add one with kappa, "
                        "attack_time, horizon and pfa")
    det = spec.detector
    kinds = _kinds(detector)
    ch = spec.channel
    gamma = ch.gamma.nominal if isinstance(ch.gamma, Interval) else ch.gamma
    losses = check_attack_losses(parse_attack_loss(attack_loss, "attack_loss"), gamma,
                                 "attack_loss")
    mu = spec.encoding.mu if mu is None else mu
    if mu is None:
        raise SpecError("encoding.mu is not set in the spec; give mu (--mu) or design it first "
                        "('eavesguard design')")
    mu = as_probability(mu, "mu", low_open=False)
    window = spec.design.window if window is None else as_positive_int(window, "window")
    window = check_window(window, det.attack_time, det.horizon)
    curve = ch.eaves_loss_curve()
    notes: list[str] = [f"gamma_e(g): {curve.source}"]
    if isinstance(ch.gamma_e, Interval) or isinstance(ch.gamma, Interval):
        notes.append("channel.gamma and channel.gamma_e intervals replaced by their midpoints")
    ss = steady_state(spec.plant, spec.encoding.noise)
    responses = []
    for kind in kinds:
        d = design_detector(kind, det, ch, losses, grid=grid)
        responses.append(jammer_response(ss, d, curve, mu=mu, losses=losses,
                                         attack_time=det.attack_time, horizon=det.horizon,
                                         window=window))
        notes.extend(f"{kind}: {n}" for n in d.notes)
    rows = [row for r in responses for row in r.rows()]
    first = responses[0]
    detectors = [{**r.detector.to_dict(), "label": r.detector.label(),
                  "false_alarm_probability": r.sweep.false_alarm_probability,
                  "best_loss": r.best_loss, "worst_mean_delay": _worst_delay(r),
                  "largest_leakage": float(np.max(r.metrics["leakage"]))} for r in responses]
    return JamResult(critical_loss=first.critical_loss, best_loss=first.best_loss, rows=rows,
                     detectors=detectors, mu=mu, window=window,
                     eavesdropper=first.eavesdropper, gamma_e_curve=curve.to_dict(),
                     source=spec.source, notes=tuple(notes), responses=tuple(responses))


@dataclass(frozen=True)
class AgainstJammerResult:
    """The design against the worst jammer (:func:`design_against_jammer`).

    Attributes
    ----------
    design : AgainstJammerDesign
        ``best`` (detector, threshold, ``mu``, worst objective and its ``g``), the best
        of each detector kind, the always-on encoding, the scanned thresholds.
    source : str
    """

    design: Any = field(metadata={"flatten": True})
    source: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict: the design's fields and ``source``."""
        return record_dict(self)

    def __str__(self) -> str:
        b, a = self.design.best, self.design.always_on
        return (f"{b.label}, {b.threshold_name} = {b.threshold:.4g}, mu = {b.mu:.6g}: worst "
                f"objective {b.worst_objective:.6g} at g = {b.worst_loss:.4g}; always-on "
                f"{a.worst_objective:.6g}")


def _default_losses(spec: Spec) -> np.ndarray:
    gb = spec.channel.gamma_bar
    if isinstance(gb, Interval):
        return np.array([gb.lo, gb.nominal, gb.hi])
    raise SpecError("the design against the worst jammer needs the jammer's loss rates: give "
                    "attack_loss (--attack-loss LO:HI:N) or channel.gamma_bar = [lo, hi]")


def design_against_jammer(spec: Spec, *, attack_loss: Any = None,
                          detector: str | list | tuple = "all",
                          legit_budget: float | None = None,
                          window: int | None = None) -> AgainstJammerResult:
    """``(mu, h, detector)`` maximising the worst window objective over the jammer's ``g``.

    ``eavesguard design --against-jammer`` (docs/theory.md §12.5).

    Parameters
    ----------
    spec : Spec
        One plant, i.i.d. channels, a ``[detector]`` with the target ``pfa``.
    attack_loss : str or float or sequence, optional
        The jammer's rates (``"LO:HI:N"``); default the ends and midpoint of
        ``channel.gamma_bar = [lo, hi]``.
    detector : {"shiryaev", "mixture", "glr", "all"} or list of them
    legit_budget, window : optional
        Override the ``[design]`` section.

    Returns
    -------
    AgainstJammerResult

    References
    ----------
    .. [1] M. J. Crimson, J. M. Kennedy and D. E. Quevedo, "Remote State Estimation with
       Privacy Against Active Eavesdroppers", arXiv:2211.13411, 2022,
       doi:10.48550/arXiv.2211.13411.
    .. [2] docs/theory.md §12.5: the design against the worst jammer.

    Examples
    --------
    >>> import eavesguard as eg
    >>> doc = eg.Spec.from_toml(None).raw
    >>> quick = eg.Spec.from_dict({**doc, "detector": {"kappa": 0.01, "attack_time": 60,
    ...                                                "horizon": 160, "pfa": 0.1,
    ...                                                "paths": 2000}})
    >>> print(eg.design_against_jammer(quick, attack_loss="0.3:0.5:2", detector="shiryaev",
    ...                                window=40))
    shiryaev (gamma_bar = 0.5), h = 0.2007, mu = 0.835659: worst objective 0.00270147
    at g = 0.3; always-on 0.00837353
    """
    import dataclasses

    from eavesguard.design.threshold.attack_loss import parse_attack_loss
    from eavesguard.design.transient.against_jammer import design_against_jammer as design

    spec = _spec(spec)
    spec.channel.require_iid("the design against the worst jammer")
    losses = (_default_losses(spec) if attack_loss is None
              else parse_attack_loss(attack_loss, "attack_loss"))
    overrides = {k: v for k, v in (("legit_budget", legit_budget), ("window", window))
                 if v is not None}
    settings = dataclasses.replace(spec.design, **overrides)
    d = design(spec.plant, spec.channel, settings, detector=spec.detector, losses=losses,
               detectors=_kinds(detector), noise=spec.encoding.noise)
    return AgainstJammerResult(design=d, source=spec.source)
