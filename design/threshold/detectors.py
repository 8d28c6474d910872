"""One of the three detectors at its designed threshold, with its grid (docs/theory.md §12).

``"shiryaev"``: the Shiryaev detector designed for one attack loss rate
``gamma_bar`` (:mod:`eavesguard.design.threshold.design`); ``"mixture"`` and
``"glr"``: the robust detectors for a range ``[lo, hi]`` of loss rates
(:mod:`eavesguard.design.threshold.robust`).  A :class:`DesignedDetector`
carries what every later computation needs: the threshold, the exact
false-alarm probability, the critical loss rate, and how to build the grid of
its statistic (one axis for the Shiryaev log-odds, a product grid for a pair
of recursions), so that the delays against ``g``
(:func:`eavesguard.design.threshold.attack_loss.loss_sweep`) and the
transient (:func:`eavesguard.models.expectations.transient.alarm_stream`)
run on any of them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.special import logit

from eavesguard.design.threshold.attack_loss import LossSweep, loss_sweep
from eavesguard.design.threshold.exact import DEFAULT_GRID
from eavesguard.models.base.errors import SpecError
from eavesguard.models.detection.drift import critical_loss
from eavesguard.models.detection.log_odds_grid import LogOddsGrid
from eavesguard.models.detection.pair_grid import PAIR_GRID, PairGrid
from eavesguard.models.detection.shiryaev import DetectorParameters
from eavesguard.models.system.channels import ChannelSpec, Interval
from eavesguard.models.system.spec import DetectorSpec

__all__ = ["DesignedDetector", "DETECTOR_KINDS", "shiryaev_detector", "robust_designed",
           "design_detector", "TRANSIENT_PAIR_GRID"]

#: The detectors ``eavesguard jam --detector`` takes.
DETECTOR_KINDS = ("shiryaev", "mixture", "glr")
#: Product-grid cells per axis in the transient (each cell carries an ``n x n`` moment).
TRANSIENT_PAIR_GRID = 192


@dataclass(frozen=True)
class DesignedDetector:
    """A detector at its threshold and the grid of its statistic.

    Attributes
    ----------
    kind : {"shiryaev", "mixture", "glr"}
    threshold_name : {"h", "b"}
    threshold : float
    gamma : float
        The user's loss rate before the attack.
    losses : tuple of float
        The loss rates the detector is designed for: ``(gamma_bar,)`` or ``(lo, hi)``.
    kappa : float
    false_alarm_probability : float
        Exact ``P(tau < attack_time)`` (grid), or ``nan`` when not computed.
    statistic : DetectorParameters or MixtureShiryaev or GridGLR
    notes : tuple of str
        How the threshold was obtained.
    """

    kind: str
    threshold_name: str
    threshold: float
    gamma: float
    losses: tuple[float, ...]
    kappa: float
    false_alarm_probability: float
    statistic: Any
    notes: tuple[str, ...] = ()

    @property
    def critical_loss(self) -> float:
        """Loss rate below which the statistic drifts away from an alarm (docs/theory.md §12.1)."""
        return critical_loss(self.gamma, self.losses[0])

    @property
    def default_grid(self) -> int:
        """Cells (per axis) of the exact false alarms and delays."""
        return DEFAULT_GRID if self.kind == "shiryaev" else PAIR_GRID

    @property
    def transient_grid(self) -> int:
        """Cells (per axis) of the transient's joint propagation."""
        return 2048 if self.kind == "shiryaev" else TRANSIENT_PAIR_GRID

    def grid(self, cells: int) -> LogOddsGrid | PairGrid:
        """The grid of the statistic with ``cells`` cells (per axis)."""
        if self.kind == "shiryaev":
            return LogOddsGrid(self.statistic, float(logit(self.threshold)), max(int(cells), 4))
        return PairGrid(self.statistic, max(int(cells), 4))

    def sweep(self, losses: np.ndarray, *, attack_time: int, horizon: int,
              grid: int | None = None, error_estimate: bool = True) -> LossSweep:
        """Exact false alarms and delays against the true loss rates ``losses``."""
        return loss_sweep(self.grid, detector=self.kind, threshold_name=self.threshold_name,
                          threshold=self.threshold, gamma=self.gamma, losses=losses,
                          attack_time=attack_time, horizon=horizon,
                          grid=self.default_grid if grid is None else grid,
                          critical=self.critical_loss, error_estimate=error_estimate)

    def label(self) -> str:
        """``shiryaev (gamma_bar = 0.5)``, ``mixture on [0.3, 0.5]``, for tables."""
        if self.kind == "shiryaev":
            return f"shiryaev (gamma_bar = {self.losses[0]:g})"
        return f"{self.kind} on [{self.losses[0]:g}, {self.losses[1]:g}]"

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields (without the statistic object)."""
        return {"kind": self.kind, "threshold_name": self.threshold_name,
                "threshold": self.threshold, "losses": list(self.losses),
                "kappa": self.kappa, "false_alarm_probability": self.false_alarm_probability,
                "critical_loss": self.critical_loss, "notes": list(self.notes)}


def shiryaev_detector(*, gamma: float, gamma_bar: float, kappa: float, h: float,
                      false_alarm_probability: float = float("nan"),
                      notes: tuple[str, ...] = ()) -> DesignedDetector:
    """The Shiryaev detector designed for ``gamma_bar`` at threshold ``h``."""
    params = DetectorParameters(gamma, gamma_bar, kappa)
    return DesignedDetector("shiryaev", "h", float(h), params.gamma, (params.gamma_bar,),
                            params.kappa, float(false_alarm_probability), params, notes)


def robust_designed(result: Any) -> DesignedDetector:
    """The :class:`DesignedDetector` of a robust threshold design.

    ``result`` is a :class:`~eavesguard.design.threshold.robust.RobustThreshold`.
    """
    d = result.detector
    if d.name not in ("mixture", "glr"):
        raise SpecError(f"not a robust detector: {d.name!r}")
    return DesignedDetector(d.name, d.threshold_name, result.threshold, d.gamma,
                            tuple(d.losses), getattr(d, "kappa", float("nan")), result.pfa, d,
                            (f"{d.threshold_name} designed for pfa = {result.target_pfa:g} "
                             f"({result.method}; exact false alarms {result.pfa:.4g})",))


def _design_range(channel: ChannelSpec, attack_losses: np.ndarray) -> tuple[tuple[float, float],
                                                                            str]:
    """The robust detectors' grid: ``gamma_bar = [lo, hi]``, else the attack-loss range."""
    gb = channel.gamma_bar
    if isinstance(gb, Interval):
        return (gb.lo, gb.hi), f"designed for channel.gamma_bar = [{gb.lo:g}, {gb.hi:g}]"
    lo, hi = float(np.min(attack_losses)), float(np.max(attack_losses))
    if not lo < hi:
        raise SpecError("the robust detectors need a range of attack loss rates: give "
                        "channel.gamma_bar = [lo, hi] or --attack-loss LO:HI:N; got the one "
                        f"rate {lo:g}")
    return (lo, hi), (f"designed for the attack-loss range [{lo:g}, {hi:g}] "
                      "(channel.gamma_bar is one number)")


def design_detector(kind: str, detector: DetectorSpec, channel: ChannelSpec,
                    attack_losses: np.ndarray, *, grid: int | None = None) -> DesignedDetector:
    """Design the threshold of one detector for the spec's ``[detector]`` (module docstring).

    Parameters
    ----------
    kind : {"shiryaev", "mixture", "glr"}
    detector : DetectorSpec
        ``kappa``, ``attack_time``, ``horizon`` and ``pfa`` (or ``h``, Shiryaev only).
    channel : ChannelSpec
        i.i.d. channels; ``gamma_bar`` a number (Shiryaev at it; interval: its midpoint)
        or an interval ``[lo, hi]`` (the robust detectors' grid).
    attack_losses : (G,) ndarray
        The loss rates the detector will face (the robust grid when ``gamma_bar`` is a
        number).
    grid : int, optional
        Cells (per axis) of the exact computations.

    Returns
    -------
    DesignedDetector

    Raises
    ------
    SpecError
        An unknown kind, bursty channels, or a robust detector without ``detector.pfa``.
    """
    from eavesguard.design.threshold.design import threshold_design
    from eavesguard.design.threshold.robust import robust_threshold

    if kind not in DETECTOR_KINDS:
        raise SpecError(f"detector must be one of {', '.join(DETECTOR_KINDS)}; got {kind!r}")
    channel.require_iid("the attack-loss analysis (the detector against the jammer's loss "
                        "rate)")
    gamma = channel.gamma.nominal if isinstance(channel.gamma, Interval) else channel.gamma
    if kind == "shiryaev":
        gb = channel.gamma_bar
        note: tuple[str, ...] = ()
        if isinstance(gb, Interval):
            gb = gb.nominal
            note = (f"shiryaev detector designed for the midpoint gamma_bar = {gb:g} of "
                    "channel.gamma_bar",)
        t = threshold_design(detector, gamma=gamma, gamma_bar=gb,
                             grid=DEFAULT_GRID if grid is None else grid)
        how = ("h given" if t.target_pfa is None else
               f"h designed for pfa = {t.target_pfa:g} ({t.method}: false alarms {t.pfa:.4g})")
        return shiryaev_detector(gamma=gamma, gamma_bar=gb, kappa=detector.kappa, h=t.h,
                                 false_alarm_probability=t.pfa, notes=note + (how,))
    if detector.pfa is None:
        raise SpecError(f"the {kind} detector designs its threshold for a false-alarm target: "
                        "give detector.pfa in [detector] (detector.h is the Shiryaev "
                        "threshold)")
    losses, how = _design_range(channel, attack_losses)
    r = robust_threshold(kind, gamma=gamma, losses=losses, kappa=detector.kappa,
                         pfa=detector.pfa, attack_time=detector.attack_time,
                         horizon=detector.horizon, attack_losses=None,
                         grid=PAIR_GRID if grid is None else grid, delays=False)
    d = robust_designed(r)
    return DesignedDetector(d.kind, d.threshold_name, d.threshold, d.gamma, d.losses, d.kappa,
                            d.false_alarm_probability, d.statistic, (how,) + d.notes)
