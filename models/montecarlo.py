"""Monte Carlo of the whole loop: plant, sensor filter, channels, alarm, encoding, estimators.

Simulates many independent paths of the system of the paper on the time line
of :mod:`models.trajectory` and averages the squared errors
``|x_k - x_hat_k|^2`` of the legitimate user (eq:estlegitimate) and of the
naive eavesdropper (eq:eveasdropperestimation) along the simulated
estimators, not the covariance recursions.  The **direct** form samples
``|x - x_hat|^2`` itself; the **innovation** form (the default where it
applies) samples ``|x_s - x_hat|^2`` and adds ``tr P_bar``, since
``E|x - x_hat|^2 = tr P_bar + E|x_s - x_hat|^2`` (docs/theory.md §2, fact 6):
exact in expectation, with a smaller variance, but not the squared error of
one realised ``x``.  Their steady-state averages estimate ``J`` and ``J_e``
(eq:tracelegitimate, eq:treavesdropper); per-step means estimate the traces
of :func:`models.trajectory.expected_covariance_trajectory`.

* The alarm ``nu_k`` is either known (encoding from ``attack_time``) or
  raised by the Shiryaev detector of docs/theory.md §3 on the user's packet
  arrivals ``lambda_k``, ``k >= 1``; with an alarm at ``tau`` the encoding is
  active from ``tau + 1``.
* The indicator ``u_k`` of eq:scheme comes from the keyed PRF of
  :mod:`models.indicator`, never from the simulation generators.
* Paths run in chunks of whole generator blocks (see
  :mod:`models.montecarlo_loop`), so memory is bounded by the chunk and a
  seed gives the same result for every chunk size.  Confidence intervals
  treat paths as independent: the per-path time averages over
  ``k >= burn_in`` are i.i.d. across paths, and the 95 % interval of their
  mean is ``mean +- t se`` with the Student t quantile for ``paths - 1``
  degrees of freedom (exact for normal averages; 1.96 would cover only
  about 88 % with 5 paths).  One path has no interval (``None``, with
  ``ci_note``).
"""

from __future__ import annotations

import multiprocessing
import threading
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .errors import SpecError
from .expectations import SteadyState, steady_state
from .indicator import KeyedIndicator, bernoulli_threshold, parse_key, random_key
from .montecarlo_loop import BLOCK_PATHS, LoopConfig, check_run_size, run_chunk
from .montecarlo_stats import (
    DetectionStats,
    SimulationSamples,
    build_samples,
    detection_stats,
    mean_ci,
    per_step,
    t_quantile,
)
from .trajectory import SENSOR_CHOICES
from .validation import as_choice, as_positive_int, as_probability, check_covariance

__all__ = ["simulate", "simulate_spec", "SimulationResult", "SimulationSamples",
           "DetectionStats", "DETECTOR_CHOICES", "FORM_CHOICES", "DEFAULT_CHUNK_PATHS",
           "CONFIDENCE", "METHODS"]

DETECTOR_CHOICES = ("known", "shiryaev")
FORM_CHOICES = ("auto", "direct", "innovation")
#: Default chunk: 4 blocks of 1024 paths (working arrays stay in the L2 cache for n = 2).
DEFAULT_CHUNK_PATHS = 4 * BLOCK_PATHS
#: Level of the confidence intervals (Student t with ``paths - 1`` degrees of freedom).
CONFIDENCE = 0.95
#: What each form averages (the ``method`` of :meth:`SimulationResult.to_dict`).
METHODS = {
    "direct": "Monte Carlo, direct form: mean of |x - x_hat|^2 over simulated x and estimators",
    "innovation": "Monte Carlo, innovation form: E|x - x_hat|^2 = tr P_bar + E|x_s - x_hat|^2 "
                  "(docs/theory.md §2, fact 6), the second term averaged over simulated "
                  "estimators",
}
_NO_CI_NOTE = ("one path: no standard error or confidence interval exists (they need paths "
               ">= 2); run more paths")


@dataclass(frozen=True)
class SimulationResult:
    """Monte Carlo estimates of the user's and the eavesdropper's squared errors.

    Attributes
    ----------
    paths, steps, seed, burn_in, attack_time : int
        Run size, root seed of the ``SeedSequence``, steps left out of the
        steady-state averages, first attacked step.
    gamma, gamma_bar, gamma_e, mu : float
        Channel dropout probabilities and the noise probability.
    detector : str
        ``"known"`` or ``"shiryaev"``; ``h``, ``kappa`` the detector's threshold and prior.
    noise, sensor, form : str
        Noise choice, sensor filter, ``"direct"`` or ``"innovation"`` simulation.
    key_fingerprint, key_source : str
        Fingerprint of the indicator key (never the key), ``"given"`` or ``"random"``.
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

    paths: int
    steps: int
    seed: int
    burn_in: int
    attack_time: int
    gamma: float
    gamma_bar: float
    gamma_e: float
    mu: float
    detector: str
    h: float | None
    kappa: float | None
    noise: str
    sensor: str
    form: str
    key_fingerprint: str
    key_source: str
    mse_legit: np.ndarray = field(repr=False)
    mse_eaves: np.ndarray = field(repr=False)
    mse_legit_se: np.ndarray = field(repr=False)
    mse_eaves_se: np.ndarray = field(repr=False)
    J_mc: float
    J_mc_se: float | None
    J_mc_ci: tuple[float, float] | None
    J_e_mc: float
    J_e_mc_se: float | None
    J_e_mc_ci: tuple[float, float] | None
    detection_times: np.ndarray | None = field(repr=False)
    detection: DetectionStats | None
    samples: SimulationSamples | None = field(repr=False)
    chunk_paths: int
    block_paths: int
    confidence: float = CONFIDENCE
    ci_quantile: float | None = None
    ci_note: str | None = None
    nominal_note: str | None = None

    def to_dict(self, *, series: bool = True) -> dict[str, Any]:
        """JSON-ready summary; ``series`` adds the per-step means and standard errors."""
        out: dict[str, Any] = {
            "method": METHODS[self.form],
            "paths": self.paths, "steps": self.steps, "seed": self.seed,
            "burn_in": self.burn_in, "attack_time": self.attack_time,
            "gamma": self.gamma, "gamma_bar": self.gamma_bar, "gamma_e": self.gamma_e,
            "mu": self.mu, "detector": self.detector, "h": self.h, "kappa": self.kappa,
            "noise": self.noise, "sensor": self.sensor, "form": self.form,
            "key_fingerprint": self.key_fingerprint, "key_source": self.key_source,
            "confidence": self.confidence, "ci_quantile": self.ci_quantile,
            "ci_method": None if self.ci_quantile is None else
            f"Student t, {self.paths - 1} degrees of freedom", "ci_note": self.ci_note,
            "J_mc": self.J_mc, "J_mc_se": self.J_mc_se,
            "J_mc_ci": None if self.J_mc_ci is None else list(self.J_mc_ci),
            "J_e_mc": self.J_e_mc, "J_e_mc_se": self.J_e_mc_se,
            "J_e_mc_ci": None if self.J_e_mc_ci is None else list(self.J_e_mc_ci),
            "detection": None if self.detection is None else self.detection.to_dict(),
            "chunk_paths": self.chunk_paths, "block_paths": self.block_paths,
            "nominal_note": self.nominal_note,
        }
        if series:  # standard errors are undefined (None) for a single path
            out.update({k: [float(v) if np.isfinite(v) else None for v in getattr(self, k)]
                        for k in ("mse_legit", "mse_eaves", "mse_legit_se", "mse_eaves_se")})
        return out


def _sqrt_psd(M: np.ndarray) -> np.ndarray:
    """``L`` with ``L L' = M`` for a symmetric positive semidefinite ``M``."""
    w, V = np.linalg.eigh(0.5 * (M + M.T))
    return V * np.sqrt(np.clip(w, 0.0, None))


def _gains(ss: SteadyState, steps: int, sensor: str, prior: np.ndarray) -> np.ndarray:
    """Sensor gains ``K_k`` (steady, or the Riccati recursion from ``prior``)."""
    if sensor == "steady":
        return np.broadcast_to(ss.filter.K, (steps,) + ss.filter.K.shape)
    A, C, Q, R = ss.plant.A, ss.plant.C, ss.plant.Q, ss.plant.R
    out, M = np.empty((steps,) + ss.filter.K.shape), np.array(prior, dtype=float)
    for k in range(steps):
        K = np.linalg.solve(C @ M @ C.T + R, C @ M).T  # K_k = M C' (C M C' + R)^-1
        out[k] = K
        P = M - K @ C @ M  # measurement update
        M = A @ (0.5 * (P + P.T)) @ A.T + Q  # time update
    return out



def simulate(ss: SteadyState, *, gamma: float, gamma_bar: float, gamma_e: float, mu: float,
             paths: int, steps: int, seed: int, attack_time: int = 0, detector: str = "known",
             h: float | None = None, kappa: float | None = None, burn_in: int = 0,
             key: str | bytes | None = None, sensor: str = "steady",
             Sigma0: np.ndarray | None = None, keep_paths: int = 0,
             chunk_paths: int | None = None, progress: Callable[[int, int], None] | None = None,
             form: str = "auto", workers: int | None = None,
             processes: int = 1, memory_reserve: int = 0) -> SimulationResult:
    """Simulate the whole loop on many paths and estimate ``J`` and ``J_e``.

    Parameters
    ----------
    ss : SteadyState
        Plant, sensor filter and noise covariance ``Sigma_n`` (``ss.Sigma_noise``).
    gamma, gamma_bar : float
        User's dropout probability before / from ``attack_time`` (eq:legitchannel).
    gamma_e : float
        Eavesdropper's dropout probability from ``attack_time`` (eq:eavesdropperchannel).
    mu : float
        ``P(u_k = 0)``, probability of sending noise once the encoding is on, in ``[0, 1)``.
    paths, steps : int
        Independent paths and steps ``k = 0 .. steps-1``.
    seed : int
        Root of the ``SeedSequence`` of the simulation noise.
    attack_time : int, optional
        First attacked step ``Lambda``.
    detector : {"known", "shiryaev"}
        Alarm at ``attack_time``, or from the Shiryaev detector with threshold
        ``h`` and prior rate ``kappa`` (encoding from ``tau + 1``).
    burn_in : int, optional
        Steps left out of the steady-state averages, ``< steps``.
    key : str or bytes, optional
        Indicator key (hex or bytes); ``None`` draws a random key.
    sensor : {"steady", "time-varying"}
        Sensor filter; the time-varying one starts from ``Sigma0`` (or ``P_OP``).
    Sigma0 : (n, n) array_like, optional
        Initial state covariance; ``None``: stationary start.
    keep_paths : int, optional
        Keep the trajectories of the first ``keep_paths`` paths (``samples``).
    chunk_paths : int, optional
        Paths per chunk (rounded up to whole blocks of 1024); memory grows with it.
    progress : callable, optional
        ``progress(done, total)`` in path-steps, called during the run.
    form : {"auto", "direct", "innovation"}
        Plant side: simulate ``x`` directly, or in innovation form (docs/theory.md section
        2, fact 6; steady filter and stationary start only).  ``"auto"``: the
        innovation form where it applies.
    workers : int, optional
        Threads running chunks at once (default 1).  numpy releases the GIL in
        the random draws and the array arithmetic, but the PRF calls and the
        per-step Python work hold it; on the 2-CPU benchmark machine two
        threads were no faster (benchmarks/montecarlo.md).  The result does
        not depend on ``workers``.
    processes : int, optional
        Worker processes running chunks at once (default 1: none).  Each
        starts its own interpreter (about half a second), so this pays off for
        long runs; it is what uses a second CPU (benchmarks/montecarlo.md).
        The result does not depend on ``processes``.  As with any
        ``multiprocessing`` code, a script calling this must guard its entry
        point with ``if __name__ == "__main__":``.
    memory_reserve : int, optional
        Bytes the caller needs besides the run (e.g. an analytic trajectory
        over the same steps), counted against the memory limit.

    Returns
    -------
    SimulationResult

    Raises
    ------
    SpecError
        Bad input, or a run beyond the size limits of
        :func:`models.montecarlo_loop.check_run_size` (steps above 10^8,
        paths x steps above 10^12, or more than 4 GiB of memory).
    """
    paths = as_positive_int(paths, "paths")
    steps = as_positive_int(steps, "steps")
    seed = as_positive_int(seed, "seed", minimum=0)
    attack = as_positive_int(attack_time, "attack_time", minimum=0)
    burn_in = as_positive_int(burn_in, "burn_in", minimum=0)
    if burn_in >= steps:
        raise SpecError(f"burn_in must be shorter than the run: got burn_in = {burn_in}, "
                        f"steps = {steps}; lower burn_in or run more steps")
    g = as_probability(gamma, "gamma", low_open=False)
    gb = as_probability(gamma_bar, "gamma_bar", low_open=False, high_open=False)
    ge = as_probability(gamma_e, "gamma_e", low_open=False, high_open=False)
    m = as_probability(mu, "mu", low_open=False)
    as_choice(detector, "detector", DETECTOR_CHOICES)
    as_choice(sensor, "sensor", SENSOR_CHOICES)
    as_choice(form, "form", FORM_CHOICES)
    keep = as_positive_int(keep_paths, "keep_paths", minimum=0)
    if keep > paths:
        raise SpecError(f"keep_paths must be at most paths = {paths}; got {keep}")
    chunk = DEFAULT_CHUNK_PATHS if chunk_paths is None else as_positive_int(chunk_paths,
                                                                            "chunk_paths")
    workers = 1 if workers is None else as_positive_int(workers, "workers")
    processes = as_positive_int(processes, "processes")
    n_blocks = -(-paths // BLOCK_PATHS)
    # enough chunks to keep every worker busy; chunking does not change the result
    blocks_per_chunk = max(1, min(-(-chunk // BLOCK_PATHS),
                                  -(-n_blocks // max(workers, processes))))
    check_run_size(paths=paths, steps=steps, n=ss.plant.A.shape[0], m=ss.plant.C.shape[0],
                   blocks_per_chunk=blocks_per_chunk, concurrent=max(workers, processes),
                   keep_paths=keep, shiryaev=detector == "shiryaev",
                   time_varying=sensor != "steady", extra_bytes=memory_reserve)
    det_args = None
    if detector == "shiryaev":
        if h is None or kappa is None:
            raise SpecError("detector 'shiryaev' needs the threshold h and the prior rate kappa "
                            "(set detector.h and detector.kappa in the spec)")
        h = as_probability(h, "h")
        kappa = as_probability(kappa, "kappa")
        det_args = {"gamma": g, "gamma_bar": gb, "kappa": kappa}
    stationary = Sigma0 is None and sensor == "steady"
    if form == "innovation" and not stationary:
        raise SpecError("form 'innovation' needs the steady sensor filter and a stationary "
                        "start (no Sigma0); use form 'direct'")
    form = ("innovation" if stationary else "direct") if form == "auto" else form
    prior = ss.P_open_loop if Sigma0 is None else check_covariance(
        np.asarray(Sigma0, dtype=float), "Sigma0")
    if key is None:
        key_bytes, key_source = random_key(), "random"
    else:
        key_bytes, key_source = parse_key(key, "key"), "given"
    indicator = KeyedIndicator(key_bytes, m)
    kf = ss.filter
    cfg = LoopConfig(
        A=np.array(ss.plant.A), C=np.array(ss.plant.C),
        L_Q=np.linalg.cholesky(ss.plant.Q), L_R=np.linalg.cholesky(ss.plant.R),
        L_noise=_sqrt_psd(ss.Sigma_noise), gains=_gains(ss, steps, sensor, prior),
        G_innov=kf.K @ np.linalg.cholesky(kf.innovation_cov),  # K eps, eps ~ N(0, C M C' + R)
        L_est0=_sqrt_psd(ss.P_open_loop - ss.P_bar) if stationary else None,
        L_err0=_sqrt_psd(ss.P_bar) if stationary else None,
        L_state0=np.linalg.cholesky(prior), trace_P_bar=ss.trace_P_bar, form=form,
        stationary=stationary, paths=paths, steps=steps, burn_in=burn_in, attack_time=attack,
        seed=seed, t_gamma=bernoulli_threshold(g), t_gamma_bar=_lossless(gb),
        t_gamma_e=_lossless(ge), indicator=indicator, detector=detector,
        detector_args=det_args, h=h, keep_paths=keep)
    done, total, lock = [0], paths * steps, threading.Lock()

    def tick(count: int) -> None:
        with lock:
            done[0] += count
            progress(done[0], total)

    chunks = [range(b0, min(b0 + blocks_per_chunk, n_blocks))
              for b0 in range(0, n_blocks, blocks_per_chunk)]
    tick_or_none = tick if progress is not None else None
    if processes > 1 and len(chunks) > 1:
        parts = _run_in_processes(cfg, chunks, processes, tick_or_none)
    elif workers == 1 or len(chunks) == 1:
        parts = [run_chunk(cfg, blocks, tick_or_none) for blocks in chunks]
    else:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            parts = list(pool.map(lambda blocks: run_chunk(cfg, blocks, tick_or_none), chunks))
    stack = {name: np.concatenate([getattr(p, name) for p in parts])
             for name in ("step_legit", "step_legit_sq", "step_eaves", "step_eaves_sq",
                          "path_legit", "path_eaves")}
    mse_l, mse_l_se = per_step(stack["step_legit"], stack["step_legit_sq"], paths)
    mse_e, mse_e_se = per_step(stack["step_eaves"], stack["step_eaves_sq"], paths)
    avg = steps - burn_in
    J, J_se, J_ci = mean_ci(stack["path_legit"] / avg, CONFIDENCE)
    Je, Je_se, Je_ci = mean_ci(stack["path_eaves"] / avg, CONFIDENCE)
    tau = np.concatenate([p.detection for p in parts]) if detector == "shiryaev" else None
    samples = None
    if keep:
        samples = build_samples(ss, [p.kept for p in parts if p.kept is not None], indicator,
                                steps=steps, attack_time=attack, Sigma0=Sigma0, sensor=sensor,
                                form=form)
    return SimulationResult(
        paths=paths, steps=steps, seed=seed, burn_in=burn_in, attack_time=attack, gamma=g,
        gamma_bar=gb, gamma_e=ge, mu=m, detector=detector, h=h, kappa=kappa, noise=ss.noise,
        sensor=sensor, form=form, key_fingerprint=indicator.fingerprint, key_source=key_source,
        mse_legit=mse_l, mse_eaves=mse_e, mse_legit_se=mse_l_se, mse_eaves_se=mse_e_se,
        J_mc=J, J_mc_se=J_se, J_mc_ci=J_ci, J_e_mc=Je, J_e_mc_se=Je_se, J_e_mc_ci=Je_ci,
        detection_times=tau,
        detection=None if tau is None else detection_stats(tau, attack, steps),
        samples=samples, chunk_paths=blocks_per_chunk * BLOCK_PATHS, block_paths=BLOCK_PATHS,
        confidence=CONFIDENCE, ci_quantile=t_quantile(paths, CONFIDENCE),
        ci_note=_NO_CI_NOTE if paths < 2 else None)


def _run_in_processes(cfg: LoopConfig, chunks: list[range], processes: int,
                      tick: Callable[[int], None] | None) -> list:
    """Run the chunks in a pool of worker processes (``forkserver``, else ``spawn``).

    The configuration (with the indicator key) goes to the workers by pickling
    on this machine; progress is reported as chunks complete.
    """
    methods = multiprocessing.get_all_start_methods()
    ctx = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
    with ProcessPoolExecutor(max_workers=processes, mp_context=ctx) as pool:
        futures = [pool.submit(run_chunk, cfg, blocks) for blocks in chunks]
        parts = []
        for fut, blocks in zip(futures, chunks, strict=True):
            parts.append(fut.result())
            if tick is not None:
                tick(min(cfg.paths - blocks.start * BLOCK_PATHS, len(blocks) * BLOCK_PATHS)
                     * cfg.steps)
    return parts


def _lossless(p: float) -> int:
    """Threshold for a dropout probability in ``[0, 1]`` (1 never receives)."""
    return (1 << 64) - 1 if p >= 1.0 else bernoulli_threshold(p)


def simulate_spec(spec: Any, *, mu: float | None = None, paths: int | None = None,
                  steps: int | None = None, seed: int | None = None,
                  attack_time: int | None = None, detector: str | None = None,
                  burn_in: int | None = None, keep_paths: int = 0,
                  progress: Callable[[int, int], None] | None = None,
                  key: str | bytes | None = None, h: float | None = None,
                  chunk_paths: int | None = None, form: str = "auto",
                  processes: int = 1, memory_reserve: int = 0) -> SimulationResult:
    """:func:`simulate` with the defaults of a :class:`~models.specfile.Spec`.

    ``[simulation]`` gives paths, steps, seed, burn-in, attack time, detector
    and sensor; ``[encoding]`` mu, noise and key; ``[detector]`` kappa and h;
    interval channels use their nominal midpoints, and the result says so in
    ``nominal_note``.  Keyword arguments that are not ``None`` override the spec.

    Parameters
    ----------
    spec : Spec
        A single-plant spec.
    mu, paths, steps, seed, attack_time, detector, burn_in : optional
        Overrides of ``encoding.mu`` and of the ``[simulation]`` section.
    keep_paths, progress, key, h, chunk_paths, form, processes, memory_reserve : optional
        Passed to :func:`simulate` (``key`` and ``h`` default to the spec's).

    Returns
    -------
    SimulationResult
    """
    overrides = {k: v for k, v in (("paths", paths), ("steps", steps), ("seed", seed),
                                   ("attack_time", attack_time), ("detector", detector),
                                   ("burn_in", burn_in)) if v is not None}
    sim = replace(spec.simulation, **overrides) if overrides else spec.simulation
    mu = spec.encoding.mu if mu is None else mu
    if mu is None:
        raise SpecError("encoding.mu is not set in the spec; give mu (--mu) or design it first "
                        "('eavesguard design')")
    plant = spec.plant
    channel = spec.channel.nominal()
    note = None
    if spec.channel.is_interval:
        note = ("channel has intervals " + ", ".join(
            f"{k} = {v}" for k, v in spec.channel.to_dict().items() if isinstance(v, list))
            + "; simulated at the nominal midpoint")
    kappa = None
    if sim.detector == "shiryaev":
        if spec.detector is None:
            raise SpecError("simulation.detector 'shiryaev' needs a [detector] section with "
                            "kappa and h")
        kappa = spec.detector.kappa
        h = spec.detector.h if h is None else h
        if h is None:
            raise SpecError("simulation.detector 'shiryaev' needs a threshold: set detector.h, "
                            "or design it from detector.pfa with 'eavesguard threshold'")
    ss = steady_state(plant, spec.encoding.noise)
    result = simulate(ss, gamma=channel.gamma, gamma_bar=channel.gamma_bar,
                    gamma_e=channel.gamma_e, mu=mu, paths=sim.paths, steps=sim.steps,
                    seed=sim.seed, attack_time=sim.attack_time, detector=sim.detector, h=h,
                    kappa=kappa, burn_in=sim.burn_in,
                    key=spec.encoding.key if key is None else key, sensor=sim.sensor,
                    Sigma0=plant.Sigma0, keep_paths=keep_paths, chunk_paths=chunk_paths,
                    progress=progress, form=form, processes=processes,
                    memory_reserve=memory_reserve)
    return result if note is None else replace(result, nominal_note=note)
