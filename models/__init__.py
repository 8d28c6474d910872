"""eavesguard models: plant, Kalman steady state, Lyapunov solutions, channels,
encoding, expected covariances, detector, keyed indicator, Monte Carlo loop and
spec files.

Nothing here imports ``design`` or ``reports`` (docs/theory.md §7).
"""

from .analysis import Analysis, MuInterval, admissible_interval, analyse
from .channels import ChannelSpec, Interval
from .detector import (
    ShiryaevRecursion,
    moving_average,
    shiryaev_posterior,
    stopping_times,
)
from .encoding import EncodingSpec, noise_covariance
from .errors import (
                     AssumptionWarning,
                     EavesguardError,
                     InaccurateSolutionWarning,
                     InfeasibleDesignError,
                     SolverFailure,
                     SpecError,
                     UnstableSystemError,
)
from .expectations import (
                     SteadyState,
                     eaves_covariance_series,
                     eaves_error_trace,
                     expected_eaves_covariance,
                     expected_legit_covariance,
                     legit_covariance_series,
                     legit_error_trace,
                     legit_loss_probability,
                     mu_open_loop,
                     paper_eaves_covariance,
                     paper_legit_covariance,
                     paper_mu_open_loop,
                     steady_state,
)
from .indicator import KeyedIndicator
from .kalman import SteadyStateFilter, steady_state_filter, time_varying_posteriors
from .lyapunov import ScaledLyapunovTraces, lyapunov_solution
from .markov_channel import GilbertElliott
from .markov_expectations import (
                     CoupledLyapunov,
                     markov_eaves_covariances,
                     markov_eaves_error_trace,
                     markov_legit_covariances,
                     markov_legit_error_trace,
                     markov_mu_open_loop,
)
from .montecarlo import SimulationResult, simulate, simulate_spec
from .plant import PlantSpec
from .specfile import (
                     DesignSpec,
                     DetectorSpec,
                     SimulationSpec,
                     Spec,
                     load_spec,
                     paper_example_path,
                     parse_spec,
)
from .trajectory import CovarianceTrajectory, expected_covariance_trajectory

__all__ = [
    "Analysis", "MuInterval", "admissible_interval", "analyse",
    "ChannelSpec", "Interval", "EncodingSpec", "noise_covariance",
    "AssumptionWarning", "EavesguardError", "InaccurateSolutionWarning",
    "InfeasibleDesignError", "SolverFailure", "SpecError", "UnstableSystemError",
    "SteadyState", "eaves_covariance_series", "eaves_error_trace", "expected_eaves_covariance",
    "expected_legit_covariance", "legit_covariance_series", "legit_error_trace",
    "legit_loss_probability", "mu_open_loop", "paper_eaves_covariance", "paper_legit_covariance",
    "paper_mu_open_loop", "steady_state",
    "SteadyStateFilter", "steady_state_filter", "time_varying_posteriors",
    "ScaledLyapunovTraces", "lyapunov_solution", "PlantSpec",
    "DesignSpec", "DetectorSpec", "SimulationSpec", "Spec", "load_spec", "paper_example_path",
    "parse_spec", "CovarianceTrajectory", "expected_covariance_trajectory",
    "ShiryaevRecursion", "moving_average", "shiryaev_posterior", "stopping_times",
    "KeyedIndicator", "SimulationResult", "simulate", "simulate_spec",
    "GilbertElliott", "CoupledLyapunov", "markov_eaves_covariances", "markov_eaves_error_trace",
    "markov_legit_covariances", "markov_legit_error_trace", "markov_mu_open_loop",
]
