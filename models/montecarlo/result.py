"""The result of a Monte Carlo run of :func:`models.montecarlo.engine.simulate`.

:class:`SimulationResult` holds the per-step means of the squared errors of
the user and of the naive eavesdropper with their standard errors, the
steady-state averages estimating ``J`` and ``J_e`` (eq:tracelegitimate,
eq:treavesdropper) with Student t intervals, the detection summary and how
the indicator key was made.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from eavesguard.models.base.choices import Form
from eavesguard.models.base.records import record_dict
from eavesguard.models.base.run import Execution, Run, RunView
from eavesguard.models.montecarlo.stats import DetectionStats, SimulationSamples

__all__ = ["SimulationResult", "CONFIDENCE", "METHODS", "NO_CI_NOTE"]

#: Level of the confidence intervals (Student t with ``paths - 1`` degrees of freedom).
CONFIDENCE = 0.95
#: What each form averages (the ``method`` of :meth:`SimulationResult.to_dict`).
METHODS: dict[str, str] = {  # keyed by Form, looked up by the result's form string
    Form.DIRECT: "Monte Carlo, direct form: mean of |x - x_hat|^2 over simulated x and estimators",
    Form.INNOVATION: "Monte Carlo, innovation form: E|x - x_hat|^2 = tr P_bar + E|x_s - x_hat|^2 "
                  "(the sensor's error is orthogonal to its estimates), the second term "
                  "averaged over simulated estimators",
}
NO_CI_NOTE = ("one path: no standard error or confidence interval exists (they need paths "
               ">= 2); run more paths")


#: The fields of the run in the JSON of a result (``keep_paths`` and the key stay out).
_RUN_JSON = ("paths", "steps", "seed", "burn_in", "attack_time", "detector", "h", "kappa",
             "sensor", "form")
#: Field metadata: large per-step or per-path arrays that ``to_dict`` leaves out
#: (the series are added with ``series=True``).
_SERIES = _NO_JSON = {"json": False}


@dataclass(frozen=True)
class SimulationResult(RunView):
    """Monte Carlo estimates of the user's and the eavesdropper's squared errors.

    Attributes
    ----------
    run : Run
        The run as it ran (:class:`models.base.run.Run`: ``form`` resolved to
        ``"direct"`` or ``"innovation"``, ``burn_in`` set, the key left out); its
        fields ``paths``, ``steps``, ``seed``, ``burn_in``, ``attack_time``,
        ``detector``, ``h``, ``kappa``, ``sensor``, ``form`` also read as attributes
        of the result, and appear at the top level of :meth:`to_dict`.
    execution : Execution or None
        Where it ran (:class:`models.base.run.Execution`, ``processes`` resolved); not
        in :meth:`to_dict` (the numbers do not depend on it).
    gamma, gamma_bar, gamma_e, mu : float
        Channel dropout probabilities and the noise probability.
    noise : str
        Noise choice.
    key_fingerprint, key_source : str
        Fingerprint of the indicator key, and how the key was made
        (:class:`models.base.choices.KeySource`: ``"derived from seed"`` by
        default, ``"given"``, ``"spec"`` or ``"random"``).
    key_hex : str or None
        The key itself, only when it was drawn at random (so the run can be
        repeated with it); never for a given, spec or derived key.
    mse_legit, mse_eaves : (steps,) ndarray
        Per-step means of ``|x_k - x_hat_k|^2`` over paths (user, eavesdropper);
        in the innovation form of ``tr P_bar + |x_s,k - x_hat_k|^2`` (same
        expectation, docs/theory.md §2, fact 6).
    mse_legit_se, mse_eaves_se : (steps,) ndarray
        Their standard errors.
    J_mc, J_e_mc : float
        Means over paths of the per-path averages over ``k >= burn_in``.
    J_mc_se, J_e_mc_se : float or None
        Standard errors (``None`` for one path).
    J_mc_ci, J_e_mc_ci : (float, float) or None
        95 % confidence intervals ``mean +- t se`` with the Student t quantile
        ``t = t_{0.975, paths - 1}`` (``ci_quantile``); ``None`` for one path.
    detection_times : (paths,) int ndarray or None
        Alarm step ``tau`` per path (-1: none); ``None`` for ``"known"``.
    detection : DetectionStats or None
        Summary of ``detection_times``.
    samples : SimulationSamples or None
        Trajectories of the first ``keep_paths`` paths.
    chunk_paths, block_paths : int
        Paths per chunk and per generator block.
    confidence : float
        Level of the confidence intervals.
    ci_quantile : float or None
        The Student t quantile used (``None`` for one path).
    ci_note : str or None
        Why there is no interval (one path).
    nominal_note : str or None
        Set by :func:`simulate_spec` when the spec had interval channels and
        the simulation ran at their nominal midpoints.
    """

    run: Run = field(metadata=_NO_JSON)
    execution: Execution | None = field(repr=False, metadata=_NO_JSON)
    gamma: float
    gamma_bar: float
    gamma_e: float
    mu: float
    noise: str
    key_fingerprint: str
    key_source: str
    key_hex: str | None
    mse_legit: np.ndarray = field(repr=False, metadata=_SERIES)
    mse_eaves: np.ndarray = field(repr=False, metadata=_SERIES)
    mse_legit_se: np.ndarray = field(repr=False, metadata=_SERIES)
    mse_eaves_se: np.ndarray = field(repr=False, metadata=_SERIES)
    J_mc: float
    J_mc_se: float | None
    J_mc_ci: tuple[float, float] | None
    J_e_mc: float
    J_e_mc_se: float | None
    J_e_mc_ci: tuple[float, float] | None
    detection_times: np.ndarray | None = field(repr=False, metadata=_NO_JSON)
    detection: DetectionStats | None
    samples: SimulationSamples | None = field(repr=False, metadata=_NO_JSON)
    chunk_paths: int
    block_paths: int
    confidence: float = CONFIDENCE
    ci_quantile: float | None = None
    ci_note: str | None = None
    nominal_note: str | None = None

    def to_dict(self, *, series: bool = True) -> dict[str, Any]:
        """JSON-ready summary from the fields; ``series`` adds the per-step means and
        standard errors (the per-path alarm times and kept trajectories stay out)."""
        out: dict[str, Any] = {"method": METHODS[self.form],
                               **{k: getattr(self.run, k) for k in _RUN_JSON},
                               **record_dict(self)}
        out["ci_method"] = (None if self.ci_quantile is None else
                            f"Student t, {self.paths - 1} degrees of freedom")
        if series:  # standard errors are undefined (None) for a single path
            out.update({k: [float(v) if np.isfinite(v) else None for v in getattr(self, k)]
                        for k in ("mse_legit", "mse_eaves", "mse_legit_se", "mse_eaves_se")})
        return out
