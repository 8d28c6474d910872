"""Sweep of the burst length at a fixed average loss rate (docs/theory.md §10.6).

The user's chain keeps its losses ``(l_good, l_bad)`` and its stationary bad
share ``pi_b`` (so its average loss), and its mean burst ``1 / p_bg`` (mean
sojourn in the bad state) runs over the sweep: ``p_bg = 1 / burst``,
``p_gb = pi_b / (1 - pi_b) p_bg``.  The pre-attack chain shares the state,
so it takes the same transitions.  Every point is one
:func:`design.mu.gilbert_elliott.design_mu_markov`.  ``burst = 1 / (1 - pi_b)``
makes the rows of the transition matrix equal: independent states, the
i.i.d. channel at the same average loss.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from eavesguard.design.mu.gilbert_elliott import design_mu_markov
from eavesguard.models.base.errors import InfeasibleDesignError, SpecError
from eavesguard.models.base.records import record_dict
from eavesguard.models.expectations.steady import steady_state
from eavesguard.models.system.channels import ChannelSpec
from eavesguard.models.system.gilbert_elliott import GilbertElliott
from eavesguard.models.system.plant import PlantSpec
from eavesguard.models.system.spec import DesignSpec

__all__ = ["BurstPoint", "BurstSweep", "burst_sweep", "bursty_channel"]


@dataclass(frozen=True)
class BurstPoint:
    """The design at one burst length (``None`` values: infeasible, see ``reason``)."""

    burst: float
    p_gb: float
    p_bg: float
    mu: float | None
    J: float | None
    J_e: float | None
    mu_open_loop: float | None
    binding: str | None
    reason: str | None = None


@dataclass(frozen=True)
class BurstSweep:
    """Designs over burst lengths of the user's chain at a fixed average loss.

    Attributes
    ----------
    plant : str
    mean_loss : float
        The user's average loss under attack, the same at every point.
    bad_share : float
        ``pi_b``, the same at every point.
    iid_burst : float
        ``1 / (1 - pi_b)``: the burst length at which the states are independent.
    trace_P_open_loop : float
    points : tuple of BurstPoint
    seconds : float
    """

    plant: str
    mean_loss: float
    bad_share: float
    iid_burst: float
    trace_P_open_loop: float
    points: tuple[BurstPoint, ...]
    seconds: float = field(default=0.0)

    def __str__(self) -> str:
        return (f"BurstSweep({self.plant}: {len(self.points)} burst lengths at mean loss "
                f"{self.mean_loss:.4g})")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return record_dict(self)


def bursty_channel(channel: ChannelSpec, burst: float) -> ChannelSpec:
    """``channel`` with the user's mean burst set to ``burst`` at the same average loss.

    Raises
    ------
    SpecError
        If the user's chain under attack is not a point Gilbert-Elliott chain with
        a bad share in ``(0, 1)``, or the burst is out of reach
        (``burst >= max(1, pi_b / (1 - pi_b))``).
    """
    before, after = channel.user_chains()
    if not isinstance(channel.gamma_bar, GilbertElliott) or after.is_interval:
        raise SpecError("a burst sweep needs channel.gamma_bar as a gilbert-elliott chain with "
                        "point probabilities (the bursts of the user's channel under attack)")
    share = float(after.stationary[1])
    if not 0.0 < share < 1.0:
        raise SpecError(f"a burst sweep needs a bad-state share in (0, 1); got {share:g}")
    low = max(1.0, share / (1.0 - share))
    if not burst >= low:
        raise SpecError(f"burst length {burst:g} is below {low:g}: with the bad share "
                        f"{share:g} that would need p_bg or p_gb above 1")
    p_bg = 1.0 / burst
    p_gb = share / (1.0 - share) * p_bg
    moved = [GilbertElliott(ch.loss_good, ch.loss_bad, p_gb, p_bg, name=ch.name)
             for ch in (before, after)]
    return ChannelSpec(moved[0], moved[1], channel.gamma_e)


def burst_sweep(plant: PlantSpec, channel: ChannelSpec, design: DesignSpec, *,
                bursts: np.ndarray, noise: object = "paper") -> BurstSweep:
    """Design ``mu`` at each mean burst length of the user's channel (module docstring).

    Parameters
    ----------
    plant : PlantSpec
    channel : ChannelSpec
        With ``gamma_bar`` a point Gilbert-Elliott chain.
    design : DesignSpec
    bursts : (N,) array_like
        Mean burst lengths (steps), each ``>= max(1, pi_b / (1 - pi_b))``.
    noise : optional
        Noise choice.

    Returns
    -------
    BurstSweep
    """
    t0 = time.perf_counter()
    points = []
    after = channel.user_chains()[1]
    for b in np.asarray(bursts, dtype=float):
        ch = bursty_channel(channel, float(b))
        user = ch.user_chains()[1]
        try:
            d = design_mu_markov(plant, ch, design, noise=noise)
        except InfeasibleDesignError as exc:
            points.append(BurstPoint(float(b), user.p_gb, user.p_bg, None, None, None, None,
                                     None, str(exc)))
            continue
        p = d.plants[0]
        points.append(BurstPoint(float(b), user.p_gb, user.p_bg, d.mu, p.J_upper, p.J_e_lower,
                                 p.mu_open_loop, d.binding))
    share = float(after.stationary[1])
    return BurstSweep(plant=plant.name, mean_loss=after.mean_loss, bad_share=share,
                      iid_burst=1.0 / (1.0 - share),
                      trace_P_open_loop=steady_state(plant, noise).trace_P_open_loop,
                      points=tuple(points), seconds=time.perf_counter() - t0)
