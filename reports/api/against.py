"""The designs against an eavesdropper who knows the scheme, as the API computes them.

:func:`design_against` is what ``eg.design_scheme(spec, against="certified" | "mmse")``,
``eg.report`` and ``eavesguard design --against`` all call (docs/theory.md §5.4,
§5.5), so the script, the report and the command line give the same numbers;
the command line's text module only renders the result.  The channel model
answers through :data:`MEASURED_EAVES_CHANNEL` (no branch on the model).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from eavesguard.models.base.choices import Against, ChannelModel
from eavesguard.models.base.errors import SpecError
from eavesguard.models.system.channels import ChannelSpec
from eavesguard.models.system.spec import DesignSpec, Spec

__all__ = ["design_against", "MEASURED_EAVES_CHANNEL"]


def _iid_eaves(channel: ChannelSpec) -> tuple[float | None, tuple[str, ...]]:
    return None, ()


def _gilbert_elliott_eaves(channel: ChannelSpec) -> tuple[float | None, tuple[str, ...]]:
    mean = channel.eaves_chain().mean_loss
    return mean, (f"gilbert-elliott eavesdropper channel: the MMSE filter and its Monte Carlo "
                  f"are i.i.d., at the chain's mean loss {mean:.4g}; the labelled floor and "
                  "the user's J use the chains",)


#: Per channel model: the i.i.d. loss the measured MMSE eavesdropper runs at (``None``: the
#: channel's own ``gamma_e``), and the note that says so.
MEASURED_EAVES_CHANNEL: dict[ChannelModel, Callable[[ChannelSpec], tuple[Any, tuple]]] = {
    ChannelModel.IID: _iid_eaves,
    ChannelModel.GILBERT_ELLIOTT: _gilbert_elliott_eaves,
}


def design_against(spec: Spec, settings: DesignSpec, *, paths: int | None = None,
                   steps: int | None = None, progress: bool = False) -> Any:
    """The design of ``settings.against`` (``"certified"`` or ``"mmse"``) for a spec.

    Parameters
    ----------
    spec : Spec
        The specification (several plants share ``K`` with ``"certified"``).
    settings : DesignSpec
        The ``[design]`` section with any overrides.
    paths, steps : int, optional
        ``"mmse"``: Monte Carlo size (default :data:`~eavesguard.design.against.mmse.MMSE_PATHS`
        x :data:`~eavesguard.design.against.mmse.MMSE_STEPS`, about a minute on the
        paper example; the notes estimate the spec's ``[simulation]`` size).
    progress : bool
        ``"mmse"``: a progress bar on standard error, one step per candidate.

    Returns
    -------
    eavesguard.design.against.results.AgainstDesign
    """
    from eavesguard.design.against.certified import USER_CHANNEL_UNDER_ATTACK, design_certified
    from eavesguard.design.against.mmse import MMSE_BURN_IN, MMSE_PATHS, MMSE_STEPS, design_mmse
    from eavesguard.models.base.validation import as_positive_int
    from eavesguard.models.expectations.steady import steady_state
    from eavesguard.models.system.indicator import resolve_key
    from eavesguard.reports.progress import progress_bar

    # L_lab and J do not use the noise; a weight W makes them tr(W .) (docs/theory.md §11.3)
    states = [steady_state(p) for p in spec.plants]
    if settings.against == Against.CERTIFIED:
        return design_certified(states, spec.channel, legit_budget=settings.legit_budget,
                                objective=settings.objective, aggregate=settings.aggregate,
                                eaves_share=settings.eaves_share)
    if len(states) > 1:
        raise SpecError(f"design.against = 'mmse' measures one plant; the spec has "
                        f"{len(states)}: use against = 'certified' (several plants share K) "
                        "or one [plant]")
    ch = spec.channel
    measured, notes = MEASURED_EAVES_CHANNEL[ch.model](ch)
    sim = spec.simulation
    n_paths = MMSE_PATHS if paths is None else as_positive_int(paths, "paths", minimum=2)
    n_steps = MMSE_STEPS if steps is None else as_positive_int(steps, "steps", minimum=2)
    key, _ = resolve_key(spec.encoding.key, sim.seed)
    with progress_bar("eavesguard design --against mmse", enabled=progress) as bar:
        return design_mmse(states[0], gamma_e=ch.gamma_e,
                           gamma_bar=USER_CHANNEL_UNDER_ATTACK[ch.model](ch),
                           legit_budget=settings.legit_budget,
                           eaves_epsilon=settings.eaves_epsilon, seed=sim.seed, key=key,
                           paths=n_paths, steps=n_steps,
                           burn_in=min(MMSE_BURN_IN, n_steps // 2),
                           objective=settings.objective, progress=bar,
                           larger=(sim.paths, sim.steps), measured_gamma_e=measured,
                           notes=notes)
