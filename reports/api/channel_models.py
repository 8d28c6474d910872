"""The channel models as the Python API sees them: one strategy object per model.

:func:`channel_api` looks up the spec's channel model (``ChannelSpec.model``) and returns
the object that answers for it: the threshold design of its detector, the threshold the
Monte Carlo needs, and the analytic references of a simulation. The commands of
:mod:`eavesguard.reports.api.commands` call it and never branch on the model; a new channel
model is a new class here plus its registration in :data:`CHANNEL_APIS`
(docs/architecture.md).
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from eavesguard.models.base.choices import ChannelModel, DetectorKind
from eavesguard.models.system.channels import ChannelSpec
from eavesguard.models.system.spec import DetectorSpec, Spec
from eavesguard.reports.api.results import SimulateResult, ThresholdResult
from eavesguard.reports.api.weights import require_unweighted

__all__ = ["ChannelApi", "IidApi", "GilbertElliottApi", "CHANNEL_APIS", "channel_api"]


class ChannelApi(Protocol):
    """What the API needs from a channel model."""

    def threshold(self, spec: Spec, det: DetectorSpec, *, pfa: float | None, h: float | None,
                  method: str | None, paths: int | None, seed: int | None,
                  progress: bool) -> ThresholdResult:
        """Design (``pfa``) or evaluate (``h``) the model's detector threshold."""

    def designed_h(self, spec: Spec, det: DetectorSpec) -> float:
        """The threshold designed from ``det.pfa`` with the detector's defaults."""

    def check_weight(self, spec: Spec) -> None:
        """Refuse a plant weight ``W`` if this model's expectations do not weight yet."""

    def simulation_references(self, spec: Spec, r: Any, ss: Any,
                              h: float | None) -> SimulateResult:
        """The Monte Carlo run ``r`` beside its analytic references."""


def _z(mc: float, se: float | None, ref: float | None) -> float | None:
    """``(mc - ref) / se``, the deviation in standard errors (``None`` if undefined)."""
    return None if se is None or ref is None or se == 0 else (mc - ref) / se


def _inside(ci: tuple[float, float] | None, value: float | None) -> bool | None:
    return None if ci is None or value is None else bool(ci[0] <= value <= ci[1])


class IidApi:
    """i.i.d. losses (intervals at their midpoints): the Shiryaev detector, Lemmas 2-3."""

    def threshold(self, spec: Spec, det: DetectorSpec, *, pfa: float | None, h: float | None,
                  method: str | None, paths: int | None, seed: int | None,
                  progress: bool) -> ThresholdResult:
        from eavesguard.design.threshold.design import threshold_design
        from eavesguard.reports.progress import progress_bar

        ch, notes = spec.channel, []
        if ch.is_interval:
            ch = ch.nominal()
            notes.append("channel intervals replaced by their midpoints")
        with progress_bar("eavesguard threshold", enabled=progress) as bar:
            t = threshold_design(det, gamma=ch.gamma, gamma_bar=ch.gamma_bar, pfa=pfa, h=h,
                                 method=method, paths=paths, seed=seed, progress=bar)
        return ThresholdResult(threshold=t, source=spec.source, notes=tuple(notes),
                               dt=spec.dt)

    def check_weight(self, spec: Spec) -> None:
        """Every i.i.d. expectation weights the errors by ``W`` (docs/theory.md §11.3)."""

    def designed_h(self, spec: Spec, det: DetectorSpec) -> float:
        from eavesguard.design.threshold.design import threshold_design

        ch = spec.channel.nominal()
        return threshold_design(det, gamma=ch.gamma, gamma_bar=ch.gamma_bar).h

    def simulation_references(self, spec: Spec, r: Any, ss: Any,
                              h: float | None) -> SimulateResult:
        from eavesguard.models.expectations.steady import eaves_error_trace, legit_error_trace
        from eavesguard.models.expectations.trajectory import expected_covariance_trajectory

        J_run = Je_run = None
        if r.detector == DetectorKind.KNOWN:  # with the Shiryaev alarm: no closed form
            tr = expected_covariance_trajectory(
                ss, gamma=r.gamma, gamma_bar=r.gamma_bar, gamma_e=r.gamma_e, mu=r.mu,
                steps=r.steps, attack_time=r.attack_time, Sigma0=spec.plant.Sigma0,
                sensor=r.sensor)
            J_run = float(np.mean(tr.trace_legit[r.burn_in:]))
            Je_run = float(np.mean(tr.trace_eaves[r.burn_in:]))
        return _references(spec, r, ss, h, J=float(legit_error_trace(ss, r.gamma_bar, r.mu)),
                           J_e=float(eaves_error_trace(ss, r.gamma_e, r.mu)), J_run=J_run,
                           Je_run=Je_run, designed="designed from detector.pfa")


class GilbertElliottApi:
    """Gilbert-Elliott chains: the hidden-Markov detector, coupled Lyapunov equations
    (docs/theory.md §10)."""

    def threshold(self, spec: Spec, det: DetectorSpec, *, pfa: float | None, h: float | None,
                  method: str | None, paths: int | None, seed: int | None,
                  progress: bool) -> ThresholdResult:
        from eavesguard.design.threshold.hidden_markov import hmm_threshold_design

        b = hmm_threshold_design(det, spec.channel, pfa=pfa, h=h, method=method, paths=paths,
                                 seed=seed)
        return ThresholdResult(threshold=b.design, source=spec.source, notes=b.notes,
                               hidden_markov=b, dt=spec.dt)

    def check_weight(self, spec: Spec) -> None:
        """The coupled Lyapunov equations (§10) still use ``tr P``: a weight is refused."""
        require_unweighted(spec, "a Gilbert-Elliott (bursty) channel")

    def designed_h(self, spec: Spec, det: DetectorSpec) -> float:
        from eavesguard.design.threshold.hidden_markov import hmm_threshold_design

        return hmm_threshold_design(det, spec.channel, iid_check=False).design.h

    def simulation_references(self, spec: Spec, r: Any, ss: Any,
                              h: float | None) -> SimulateResult:
        from eavesguard.models.expectations.coupled import (
            markov_eaves_error_trace,
            markov_legit_error_trace,
        )
        from eavesguard.models.expectations.coupled_trajectory import (
            markov_covariance_trajectory,
        )

        before, after, eaves = spec.channel.nominal().loss_chains()
        J_run = Je_run = None
        if r.detector == DetectorKind.KNOWN:  # with the alarm: no closed form
            tr = markov_covariance_trajectory(ss, before, after, eaves, mu=r.mu, steps=r.steps,
                                              attack_time=r.attack_time)
            J_run, Je_run = tr.mean(r.burn_in)
        return _references(spec, r, ss, h, J=float(markov_legit_error_trace(ss, after, r.mu)),
                           J_e=float(markov_eaves_error_trace(ss, eaves, r.mu)), J_run=J_run,
                           Je_run=Je_run, designed="designed from detector.pfa (hidden-Markov)")


def _references(spec: Spec, r: Any, ss: Any, h: float | None, *, J: float, J_e: float,
                J_run: float | None, Je_run: float | None, designed: str) -> SimulateResult:
    """The result of a run beside its references ``J``, ``J_e`` and the run's expectation."""
    return SimulateResult(
        simulation=r, J=J, J_e=J_e, J_run_expected=J_run, J_e_run_expected=Je_run,
        J_z=_z(r.J_mc, r.J_mc_se, J_run), J_e_z=_z(r.J_e_mc, r.J_e_mc_se, Je_run),
        J_inside_ci=_inside(r.J_mc_ci, J_run), J_e_inside_ci=_inside(r.J_e_mc_ci, Je_run),
        trace_P_open_loop=ss.trace_P_open_loop, source=spec.source,
        h_source=None if r.h is None else ("detector.h" if h is None else designed))


#: The API's strategy for each channel model.
CHANNEL_APIS: dict[ChannelModel, ChannelApi] = {
    ChannelModel.IID: IidApi(),
    ChannelModel.GILBERT_ELLIOTT: GilbertElliottApi(),
}


def channel_api(channel: ChannelSpec) -> ChannelApi:
    """The strategy object of ``channel``'s model (:data:`CHANNEL_APIS`)."""
    return CHANNEL_APIS[channel.model]
