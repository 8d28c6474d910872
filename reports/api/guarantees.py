"""The three eavesdroppers side by side at a designed ``mu`` (docs/theory.md §5.4).

Every design's headline is for one eavesdropper.  :func:`compare_guarantees`
puts beside it the other two, so that no number reads as a guarantee it is
not: the paper's **naive** eavesdropper (Lemma 3, analytic), the **MMSE**
eavesdropper who knows the scheme (measured by Monte Carlo, with its 95 %
interval; an estimate above ``tr P_OP`` is sampling noise and is said so), and
the **certified** decoy design (the integer ``K`` on the labelled floor, a
floor for every eavesdropper without the key).  ``eg.design_scheme`` and
``eavesguard design`` attach it to their result; ``eg.report`` shows the same
three in its Summary.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any

from eavesguard.models.base.choices import ChannelModel, Noise
from eavesguard.models.base.errors import InfeasibleDesignError, SpecError
from eavesguard.models.system.channels import ChannelSpec
from eavesguard.models.system.spec import Spec

__all__ = ["Guarantees", "compare_guarantees", "COMPARE_PATHS", "COMPARE_STEPS",
           "COMPARE_BURN_IN"]

#: Monte Carlo size of the measured MMSE eavesdropper beside a design (a few seconds).
COMPARE_PATHS, COMPARE_STEPS, COMPARE_BURN_IN = 1000, 150, 50


@dataclass(frozen=True)
class Guarantees:
    """A designed ``mu`` against the naive, the measured MMSE and the certified eavesdropper.

    Attributes
    ----------
    mu : float
        The designed share of non-real packets.
    encoding : str or None
        ``"paper"``, ``"matched"`` or ``"decoy:K"`` (``None``: a noise matrix).
    trace_P_open_loop, J : float
        Open loop and the user's error at ``mu`` (first plant).
    naive_eaves_error : float
        The paper's eavesdropper, ``J_e`` (Lemma 3).
    mmse_eaves_error, mmse_eaves_error_ci : float, (float, float) or None
        The MMSE eavesdropper measured at ``mu`` and its 95 % interval.
    mmse_gain : float or None
        Its share of the user's gain over open loop, ``(tr P_OP - J_e*) / (tr P_OP - J)``.
    mmse_paths, mmse_steps, mmse_seed : int or None
        The measurement's size and seed.
    certified : dict
        The certified decoy design (``decoys``, ``mu``, ``J``, ``floor``,
        ``eaves_share_bound``, ratios to ``tr P_OP``) or ``{"infeasible": why}``.
    notes : tuple of str
        What the measurement stands for, or why it is missing.
    """

    mu: float
    encoding: str | None
    trace_P_open_loop: float
    J: float
    naive_eaves_error: float
    mmse_eaves_error: float | None
    mmse_eaves_error_ci: tuple[float, float] | None
    mmse_gain: float | None
    mmse_paths: int | None
    mmse_steps: int | None
    mmse_seed: int | None
    certified: dict
    notes: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields (tuples as lists)."""
        return {f.name: (list(v) if isinstance(v := getattr(self, f.name), tuple) else v)
                for f in fields(self)}


def _iid_channel(channel: ChannelSpec) -> tuple[ChannelSpec, tuple[str, ...]]:
    if channel.is_interval:
        return channel.nominal(), ("channel intervals: the MMSE eavesdropper is measured at "
                                   "their midpoints",)
    return channel, ()


def _gilbert_elliott_channel(channel: ChannelSpec) -> tuple[ChannelSpec, tuple[str, ...]]:
    return channel.nominal().mean_losses(), (
        "gilbert-elliott channels: the MMSE eavesdropper is measured with i.i.d. losses of the "
        "chains' mean rates (its filter is i.i.d.)",)


#: Per channel model: the i.i.d. point channel the MMSE eavesdropper is measured on.
MEASURED_CHANNEL: dict[ChannelModel, Callable[[ChannelSpec], tuple[ChannelSpec, tuple]]] = {
    ChannelModel.IID: _iid_channel,
    ChannelModel.GILBERT_ELLIOTT: _gilbert_elliott_channel,
}


def _encoding(spec: Spec, design: Any) -> str | None:
    """The design's encoding as the attack table names it."""
    if getattr(design, "encoding", None):
        return design.encoding
    label = spec.encoding.noise_label
    if label == Noise.DECOY:
        return f"decoy:{design.decoys}"
    return label if label in (Noise.PAPER, Noise.MATCHED) else None


def _certified(spec: Spec, states: list) -> dict:
    from eavesguard.design.against.certified import CERTIFIED_OBJECTIVES, design_certified

    des = spec.design
    try:
        d = design_certified(states, spec.channel, legit_budget=des.legit_budget,
                             objective=des.objective if des.objective in CERTIFIED_OBJECTIVES
                             else "difference", aggregate=des.aggregate,
                             eaves_share=des.eaves_share)
    except (InfeasibleDesignError, SpecError) as exc:
        return {"infeasible": " ".join(str(exc).split())}
    tr = d.trace_P_open_loop
    return {"decoys": d.decoys, "mu": d.mu, "J": d.J, "J_ratio": d.J / tr,
            "floor": d.certified_eaves_error, "floor_ratio": d.certified_eaves_error / tr,
            "eaves_share_bound": d.eaves_share_bound, "critical_plant": d.plants[0]["name"]}


def compare_guarantees(spec: Spec, design: Any, *, paths: int = COMPARE_PATHS,
                       steps: int = COMPARE_STEPS) -> Guarantees:
    """The naive, measured MMSE and certified eavesdroppers beside a design (module docstring).

    Parameters
    ----------
    spec : Spec
    design : MuDesign, MarkovMuDesign or AgainstDesign
        The design whose ``mu`` is compared.
    paths, steps : int
        Monte Carlo size of the MMSE measurement.

    Returns
    -------
    Guarantees
    """
    from eavesguard.models.eavesdroppers.table import simulate_attack
    from eavesguard.models.expectations.steady import (
        eaves_error_trace,
        legit_error_trace,
        steady_state,
    )
    from eavesguard.models.system.indicator import resolve_key

    mu = float(design.mu)
    encoding = _encoding(spec, design)
    channel, notes = MEASURED_CHANNEL[spec.channel.model](spec.channel)
    law = (encoding if encoding in (Noise.PAPER, Noise.MATCHED) else spec.encoding.noise
           if encoding is None else Noise.DECOY)  # the noise law of the designed encoding
    ss = steady_state(spec.plant if not spec.multi_plant else spec.plants[0], law)
    tr = ss.trace_P_open_loop
    J = float(design.J)
    naive = float(getattr(design, "J_e", None) or eaves_error_trace(ss, channel.gamma_e, mu))
    certified = _certified(spec, [steady_state(p) for p in spec.plants])
    if getattr(design, "eaves_error", None) is not None:  # against = "mmse": measured already
        return Guarantees(mu, encoding, tr, J, naive, design.eaves_error,
                          tuple(design.eaves_error_ci), (tr - design.eaves_error) / (tr - J),
                          design.paths, design.steps, design.seed, certified, notes)
    why = ("several plants: the MMSE eavesdropper is measured for one plant" if spec.multi_plant
           else "a noise matrix: the attack table has no MMSE filter for it"
           if encoding is None else
           f"mu = {mu:g}: no noise is sent, so there is no encoding to attack"
           if not 0.0 < mu < 1.0 else None)
    if why is not None:
        return Guarantees(mu, encoding, tr, J, naive, None, None, None, None, None, None,
                          certified, notes + (why,))
    key, _ = resolve_key(spec.encoding.key, spec.simulation.seed)
    tab = simulate_attack(ss, gamma_e=channel.gamma_e, gamma_bar=channel.gamma_bar,
                          mu=0.5 if encoding.startswith(Noise.DECOY) else mu,
                          noises=(encoding,), eavesdroppers=("mmse",), paths=paths,
                          steps=steps, burn_in=COMPARE_BURN_IN, seed=spec.simulation.seed,
                          key=key)
    c = tab.cell(encoding, "mmse")
    J_tab = float(legit_error_trace(ss, channel.gamma_bar, mu))
    if c.mse > tr:  # the exact MMSE error is at most tr P_OP
        notes += (f"the measured MMSE error {c.mse / tr:.4f} tr P_OP is above open loop: "
                  f"sampling noise (95 % interval [{c.mse_ci[0] / tr:.4f}, "
                  f"{c.mse_ci[1] / tr:.4f}]), not a gain",)
    return Guarantees(mu, encoding, tr, J, naive, c.mse, tuple(c.mse_ci),
                      (tr - min(c.mse, tr)) / (tr - J_tab), paths, steps,
                      spec.simulation.seed, certified, notes)
