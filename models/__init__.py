"""eavesguard models: plant, Kalman steady state, Lyapunov solutions, channels,
encoding, expected covariances, detector, keyed indicator, Monte Carlo loop and
spec files.

Nothing here imports ``design`` or ``reports`` (docs/architecture.md).
"""

from __future__ import annotations

from eavesguard._lazy import lazy_exports

#: Exported name -> the module that defines it, imported on first access.
_EXPORTS: dict[str, str] = {
    "Analysis": "eavesguard.models.expectations.analysis",
    "MuInterval": "eavesguard.models.expectations.analysis",
    "admissible_interval": "eavesguard.models.expectations.analysis",
    "analyse": "eavesguard.models.expectations.analysis",
    "ChannelSpec": "eavesguard.models.system.channels",
    "Interval": "eavesguard.models.system.channels",
    "ShiryaevRecursion": "eavesguard.models.detection.shiryaev",
    "moving_average": "eavesguard.models.detection.shiryaev",
    "shiryaev_posterior": "eavesguard.models.detection.shiryaev",
    "stopping_times": "eavesguard.models.detection.shiryaev",
    "EncodingSpec": "eavesguard.models.system.encoding",
    "noise_covariance": "eavesguard.models.system.encoding",
    "AssumptionWarning": "eavesguard.models.base.errors",
    "EavesguardError": "eavesguard.models.base.errors",
    "InaccurateSolutionWarning": "eavesguard.models.base.errors",
    "InfeasibleDesignError": "eavesguard.models.base.errors",
    "SolverFailure": "eavesguard.models.base.errors",
    "SpecError": "eavesguard.models.base.errors",
    "UnstableSystemError": "eavesguard.models.base.errors",
    "SteadyState": "eavesguard.models.expectations.steady",
    "eaves_covariance_series": "eavesguard.models.expectations.steady",
    "eaves_error_trace": "eavesguard.models.expectations.steady",
    "expected_eaves_covariance": "eavesguard.models.expectations.steady",
    "expected_legit_covariance": "eavesguard.models.expectations.steady",
    "legit_covariance_series": "eavesguard.models.expectations.steady",
    "legit_error_trace": "eavesguard.models.expectations.steady",
    "legit_loss_probability": "eavesguard.models.expectations.steady",
    "mu_open_loop": "eavesguard.models.expectations.steady",
    "paper_eaves_covariance": "eavesguard.models.expectations.steady",
    "paper_legit_covariance": "eavesguard.models.expectations.steady",
    "paper_mu_open_loop": "eavesguard.models.expectations.steady",
    "steady_state": "eavesguard.models.expectations.steady",
    "KeyedIndicator": "eavesguard.models.system.indicator",
    "SteadyStateFilter": "eavesguard.models.system.kalman",
    "steady_state_filter": "eavesguard.models.system.kalman",
    "time_varying_posteriors": "eavesguard.models.system.kalman",
    "ScaledLyapunovTraces": "eavesguard.models.linalg.lyapunov",
    "lyapunov_solution": "eavesguard.models.linalg.lyapunov",
    "GilbertElliott": "eavesguard.models.system.gilbert_elliott",
    "CoupledLyapunov": "eavesguard.models.expectations.coupled",
    "markov_eaves_covariances": "eavesguard.models.expectations.coupled",
    "markov_eaves_error_trace": "eavesguard.models.expectations.coupled",
    "markov_legit_covariances": "eavesguard.models.expectations.coupled",
    "markov_legit_error_trace": "eavesguard.models.expectations.coupled",
    "markov_mu_open_loop": "eavesguard.models.expectations.coupled",
    "SimulationResult": "eavesguard.models.montecarlo.engine",
    "simulate": "eavesguard.models.montecarlo.engine",
    "simulate_spec": "eavesguard.models.montecarlo.engine",
    "PlantSpec": "eavesguard.models.system.plant",
    "DesignSpec": "eavesguard.models.system.spec",
    "DetectorSpec": "eavesguard.models.system.spec",
    "SimulationSpec": "eavesguard.models.system.spec",
    "Spec": "eavesguard.models.system.spec",
    "load_spec": "eavesguard.models.system.spec",
    "paper_example_path": "eavesguard.models.system.spec",
    "parse_spec": "eavesguard.models.system.spec",
    "CovarianceTrajectory": "eavesguard.models.expectations.trajectory",
    "expected_covariance_trajectory": "eavesguard.models.expectations.trajectory",
}

__all__ = sorted(_EXPORTS)


__getattr__, __dir__ = lazy_exports(globals(), _EXPORTS)
