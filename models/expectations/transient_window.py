"""Window metrics of the transient through the attack (docs/theory.md §9).

From the exact expectations of :mod:`models.expectations.transient` over the window
``k = attack_time .. attack_time + window - 1``:

* ``user_window_mean``, ``eaves_window_mean``: averages of ``E tr P_k`` and
  ``E tr P^e_k``;
* ``leakage``: ``sum_k max(0, tr P_OP - E tr P^e_k)``, what the eavesdropper
  learns beyond open loop;
* ``exposed_steps``: the expected number of window steps with the encoding
  off, ``sum_k P(tau >= k)`` (the encoding is on from ``tau + 1``);
* ``false_alarm_cost``: ``sum_{k < attack_time} (E tr P_k - E tr P_k|_{mu = 0})``,
  the user's expected extra squared error before the attack caused by alarms
  that came too early (``mu = 0`` is the loop without encoding: the alarm
  changes nothing then);
* ``false_alarm_probability``: ``P(tau < attack_time)`` on the grid.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from eavesguard.models.base.errors import SpecError
from eavesguard.models.base.validation import as_positive_int, as_probability
from eavesguard.models.expectations.steady import SteadyState
from eavesguard.models.expectations.transient import (
    TRANSIENT_GRID,
    AlarmStream,
    alarm_stream,
    check_horizon,
    eaves_traces,
    independent_legit_traces,
    legit_traces,
)

__all__ = ["TransientExpectation", "transient_expectation", "WindowMetrics", "check_window",
           "METRIC_NAMES"]

#: The window metrics, in the order of tables and JSON.
METRIC_NAMES = ("user_window_mean", "eaves_window_mean", "leakage", "exposed_steps",
                "false_alarm_cost", "false_alarm_probability")


def check_window(window: int, attack_time: int, steps: int) -> int:
    """Validate ``window`` against the horizon after the attack.

    Raises
    ------
    SpecError
        When ``attack_time + window > steps``, saying what would fit.
    """
    window = as_positive_int(window, "design.window")
    room = steps - attack_time
    if window > room:
        raise SpecError(f"design.window = {window} is longer than the horizon after the attack "
                        f"(detector.horizon - detector.attack_time = {steps} - {attack_time} = "
                        f"{room}); use design.window <= {room} or a detector.horizon >= "
                        f"{attack_time + window}")
    return window


class WindowMetrics:
    """The window metrics of the module docstring as a function of ``mu``, at one ``h``.

    One grid pass (``stream``) serves every ``mu``: the eavesdropper's traces are
    affine in ``mu`` (computed once at ``mu = 0`` and ``mu = 1/2``), the user's
    unencoded traces (``mu = 0``, for the false-alarm cost) once; each call runs
    the user's post-alarm recursion for a batch of ``mu``.

    Parameters
    ----------
    stream : AlarmStream
        Grid pass at the threshold ``h`` (:func:`models.expectations.transient.alarm_stream`).
    ss : SteadyState
    gamma_e : float
        Eavesdropper's dropout probability.
    window : int
        Steps from ``attack_time``.
    """

    def __init__(self, stream: AlarmStream, ss: SteadyState, *, gamma_e: float,
                 window: int) -> None:
        Lam = stream.attack_time
        self.window = check_window(window, Lam, stream.steps)
        self.stream, self.ss = stream, ss
        self.sl = slice(Lam, Lam + self.window)
        e0, e_half = eaves_traces(stream, ss, [0.0, 0.5], gamma_e=gamma_e)
        self.eaves0, self.eaves_slope = e0, 2.0 * (e_half - e0)  # E tr P^e_k affine in mu
        self.unencoded = legit_traces(stream, ss, 0.0)[0, :Lam]
        # tr(W P_OP) with a weight (§11.3); NaN for an unstable plant (no leakage, §13)
        self.trace_open = ss.trace_P_open_loop if ss.stable else float("nan")
        self.exposed = float((1.0 - stream.alarmed_before[self.sl]).sum())  # P(tau >= k)
        self.false_alarm = float(stream.alarm_pmf[:Lam].sum())

    def eaves(self, mu: np.ndarray) -> np.ndarray:
        """``E tr P^e_k`` for each ``mu``, ``(M, steps)``."""
        return self.eaves0 + np.asarray(mu, dtype=float)[:, None] * self.eaves_slope

    def __call__(self, mu: float | np.ndarray) -> dict[str, np.ndarray]:
        """Metrics for each ``mu``: dict of ``(M,)`` arrays keyed by :data:`METRIC_NAMES`
        and ``"objective"`` (eaves minus user window mean)."""
        mus = np.atleast_1d(np.asarray(mu, dtype=float))
        legit = legit_traces(self.stream, self.ss, mus)
        eaves = self.eaves(mus)[:, self.sl]
        Lam, ones = self.stream.attack_time, np.ones(mus.size)
        out = {
            "user_window_mean": legit[:, self.sl].mean(axis=1),
            "eaves_window_mean": eaves.mean(axis=1),
            "leakage": np.clip(self.trace_open - eaves, 0.0, None).sum(axis=1),
            "exposed_steps": self.exposed * ones,
            "false_alarm_cost": (legit[:, :Lam] - self.unencoded).sum(axis=1),
            "false_alarm_probability": self.false_alarm * ones,
        }
        out["objective"] = out["eaves_window_mean"] - out["user_window_mean"]
        return out


@dataclass(frozen=True)
class TransientExpectation:
    """Exact transient expectations at one ``(mu, h)`` and their window metrics.

    Attributes
    ----------
    mu, h : float
        Noise probability and detector threshold.
    window, attack_time, steps, grid : int
        Window length, ``Lambda``, horizon, grid cells.
    gamma, gamma_bar, gamma_e, kappa : float
        Channels and the detector's prior rate.
    trace_P_open_loop : float or None
        ``tr P_OP`` (``None``: an unstable plant, docs/theory.md §13).
    user_window_mean, eaves_window_mean, leakage, exposed_steps, false_alarm_cost,
    false_alarm_probability : float
        The window metrics (:mod:`models.expectations.transient_window`).
    grid_error : dict or None
        Per metric, the largest deviation of the ``N/2``- and ``N/4``-cell results
        from the ``N``-cell one (an empirical error estimate, as in
        :mod:`design.threshold.exact`); ``None`` when not computed.
    trace_legit, trace_eaves, trace_legit_independent : (steps,) ndarray
        ``E tr P_k`` (exact), ``E tr P^e_k``, and the user's independence shortcut.
    alarm_pmf : (steps,) ndarray
        ``P(tau = k)``.
    notes : tuple of str
        Where the inputs came from (e.g. a threshold designed from a target).
    absolute : dict or None
        An unstable plant (docs/theory.md §13, "Transient"): the window in absolute
        terms (``leakage`` is then ``None``, there is no ``tr P_OP``): ``user_peak``
        (largest ``E tr P_k`` of the window), ``legit_max`` and ``user_within_budget``,
        ``horizon`` ``T`` and ``eaves_at_horizon`` (``E tr P^e`` at
        ``k = attack_time + T - 1``), ``growth_rate`` ``rho(A)^2``.
    """

    mu: float
    h: float
    window: int
    attack_time: int
    steps: int
    grid: int
    gamma: float
    gamma_bar: float
    gamma_e: float
    kappa: float
    trace_P_open_loop: float | None
    user_window_mean: float
    eaves_window_mean: float
    leakage: float | None
    exposed_steps: float
    false_alarm_cost: float
    false_alarm_probability: float
    grid_error: dict | None = None
    trace_legit: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    trace_eaves: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    trace_legit_independent: np.ndarray = field(default_factory=lambda: np.zeros(0),
                                                repr=False)
    alarm_pmf: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    notes: tuple[str, ...] = ()
    absolute: dict | None = None

    @property
    def objective(self) -> float:
        """Window average of ``E tr P^e - E tr P`` (what the joint design maximises)."""
        return self.eaves_window_mean - self.user_window_mean

    def metrics(self) -> dict[str, float]:
        """The window metrics with ``mu``, ``h`` and ``window`` (the JSON of ``transient``)."""
        return {"mu": self.mu, "h": self.h, "window": self.window,
                **{k: getattr(self, k) for k in METRIC_NAMES}}

    def to_dict(self, *, series: bool = False) -> dict[str, Any]:
        """JSON-ready fields (``series`` adds the per-step arrays)."""
        out: dict[str, Any] = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, np.ndarray):
                if series:
                    out[f.name] = value.tolist()
            elif f.name == "absolute" and value is None:
                continue  # a stable plant: its JSON as before
            else:
                out[f.name] = list(value) if isinstance(value, tuple) else value
        out["objective"] = self.objective
        return out

    def __str__(self) -> str:
        leak = "undefined" if self.leakage is None else f"{self.leakage:.4g}"
        return (f"TransientExpectation(mu={self.mu:.4g}, h={self.h:.4g}, window={self.window}: "
                f"user {self.user_window_mean:.5g}, eaves {self.eaves_window_mean:.5g}, "
                f"leakage {leak}, exposed {self.exposed_steps:.4g} steps, "
                f"false-alarm cost {self.false_alarm_cost:.4g}, "
                f"P(false alarm) {self.false_alarm_probability:.3g})")


def transient_expectation(ss: SteadyState, *, gamma: float, gamma_bar: float, gamma_e: float,
                          mu: float, kappa: float, h: float, attack_time: int, steps: int,
                          window: int, grid: int = TRANSIENT_GRID, error_estimate: bool = False,
                          Sigma0: np.ndarray | None = None,
                          sensor: str = "steady") -> TransientExpectation:
    """Exact ``E tr P_k``, ``E tr P^e_k`` through the attack and the alarm, and the window metrics.

    Parameters
    ----------
    ss : SteadyState
        Plant, sensor filter, noise covariance (``SteadyState`` or a plant via
        :func:`models.expectations.steady.steady_state`).
    gamma, gamma_bar, gamma_e : float
        Dropout probabilities: user before / from the attack, eavesdropper.
    mu : float
        Noise probability once the encoding is on, in ``[0, 1)``.
    kappa, h : float
        Prior rate and threshold of the Shiryaev detector.
    attack_time, steps, window : int
        ``Lambda``, horizon, window length (``attack_time + window <= steps``).
    grid : int, optional
        Log-odds grid cells.
    error_estimate : bool, optional
        Repeat with ``grid / 2`` and ``grid / 4`` cells for ``grid_error``.
    Sigma0, sensor : optional
        As in :func:`models.expectations.trajectory.expected_covariance_trajectory`.

    Returns
    -------
    TransientExpectation

    Examples
    --------
    >>> from eavesguard.models.expectations.steady import steady_state
    >>> from eavesguard.models.system.plant import PlantSpec
    >>> ss = steady_state(PlantSpec(A=[[0.5, 0.1], [0.4, 0.6]], C=1.0, Q=0.01, R=0.01))
    >>> r = transient_expectation(ss, gamma=0.2, gamma_bar=0.5, gamma_e=0.3, mu=0.8,
    ...                           kappa=1e-3, h=0.05, attack_time=100, steps=200, window=50,
    ...                           grid=512)
    >>> 0 < r.exposed_steps < 50
    True
    """
    m = as_probability(mu, "mu", low_open=False)
    window = check_window(window, *check_horizon(attack_time, steps))
    kw: dict[str, Any] = {"gamma": gamma, "gamma_bar": gamma_bar, "kappa": kappa, "h": h,
                          "attack_time": attack_time, "steps": steps, "Sigma0": Sigma0,
                          "sensor": sensor}
    stream = alarm_stream(ss, grid=grid, **kw)
    values: dict[str, Any]  # floats, passed on as keywords of mixed types
    values = {k: float(v[0]) for k, v in WindowMetrics(stream, ss, gamma_e=gamma_e,
                                                       window=window)(m).items()}
    error = None
    if error_estimate:
        coarse = [WindowMetrics(alarm_stream(ss, grid=max(grid // d, 4), **kw), ss,
                                gamma_e=gamma_e, window=window)(m) for d in (2, 4)]
        error = {k: max(abs(float(c[k][0]) - values[k]) for c in coarse) for k in METRIC_NAMES}
    if not ss.stable:  # no tr P_OP, no leakage (docs/theory.md §13)
        values["leakage"] = None
        if error is not None:
            error["leakage"] = None
    legit = legit_traces(stream, ss, m)[0]
    return TransientExpectation(
        mu=m, h=stream.h, window=window, attack_time=stream.attack_time, steps=stream.steps,
        grid=stream.grid, gamma=stream.gamma, gamma_bar=stream.gamma_bar,
        gamma_e=float(gamma_e), kappa=stream.kappa,
        trace_P_open_loop=ss.trace_P_open_loop if ss.stable else None,
        **{k: values[k] for k in METRIC_NAMES}, grid_error=error, trace_legit=legit,
        trace_eaves=eaves_traces(stream, ss, m, gamma_e=gamma_e)[0],
        trace_legit_independent=independent_legit_traces(stream, ss, m)[0],
        alarm_pmf=stream.alarm_pmf)

