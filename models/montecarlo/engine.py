"""Monte Carlo of the whole loop: plant, sensor filter, channels, alarm, encoding, estimators.

Simulates many independent paths of the system of the paper on the time line
of :mod:`models.expectations.trajectory` and averages the squared errors
``|x_k - x_hat_k|^2`` of the legitimate user (eq:estlegitimate) and of the
naive eavesdropper (eq:eveasdropperestimation) along the simulated
estimators, not the covariance recursions.  The **direct** form samples
``|x - x_hat|^2`` itself; the **innovation** form (the default where it
applies) samples ``|x_s - x_hat|^2`` and adds ``tr P_bar``, since
``E|x - x_hat|^2 = tr P_bar + E|x_s - x_hat|^2`` (docs/theory.md §2, fact 6):
exact in expectation, with a smaller variance, but not the squared error of
one realised ``x``.  Their steady-state averages estimate ``J`` and ``J_e``
(eq:tracelegitimate, eq:treavesdropper); per-step means estimate the traces
of :func:`models.expectations.trajectory.expected_covariance_trajectory`.

* The alarm ``nu_k`` is either known (encoding from ``attack_time``) or
  raised by the Shiryaev detector of docs/theory.md §3 on the user's packet
  arrivals ``lambda_k``, ``k >= 1``; with an alarm at ``tau`` the encoding is
  active from ``tau + 1``.
* The indicator ``u_k`` of eq:scheme comes from the keyed PRF of
  :mod:`models.system.indicator`, never from the simulation generators.
* Paths run in chunks of whole generator blocks (see
  :mod:`models.montecarlo.loop`), so memory is bounded by the chunk and a
  seed gives the same result for every chunk size.  Confidence intervals
  treat paths as independent: the per-path time averages over
  ``k >= burn_in`` are i.i.d. across paths, and the 95 % interval of their
  mean is ``mean +- t se`` with the Student t quantile for ``paths - 1``
  degrees of freedom (exact for normal averages; 1.96 would cover only
  about 88 % with 5 paths).  One path has no interval (``None``, with
  ``ci_note``).
"""

from __future__ import annotations

import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import partial
from typing import TYPE_CHECKING, Any

import numpy as np

from eavesguard.models.base.choices import DetectorKind, Form, KeySource, Sensor
from eavesguard.models.base.errors import SpecError, SpecTypeError
from eavesguard.models.base.executors import (
    Mapper,
    available_cpus,
    elastic_map,
    shared_map,
    thread_pool_mapper,
)
from eavesguard.models.base.run import (  # the processes rule: re-exported, the one rule
    AUTO_PROCESSES_WORK,
    AUTO_THREADS_WORK,
    LOOPS,
    Execution,
    Run,
    auto_processes,
    auto_threads,
    default_processes,
    settings,
)
from eavesguard.models.base.validation import (
    as_probability,
    check_covariance,
    present,
    require_finite,
)
from eavesguard.models.expectations.steady import SteadyState, steady_state
from eavesguard.models.linalg.factor import psd_factor
from eavesguard.models.montecarlo.limits import check_run_size
from eavesguard.models.montecarlo.loop import (
    BLOCK_PATHS,
    ChunkOutput,
    LoopConfig,
    MarkovLoss,
    run_chunk,
)
from eavesguard.models.montecarlo.result import CONFIDENCE, METHODS, NO_CI_NOTE, SimulationResult
from eavesguard.models.montecarlo.stats import (
    DetectionStats,
    SimulationSamples,
    build_samples,
    detection_stats,
    mean_ci,
    per_step,
    t_quantile,
)
from eavesguard.models.system.gilbert_elliott import GilbertElliott
from eavesguard.models.system.indicator import KeyedIndicator, bernoulli_threshold, resolve_key

if TYPE_CHECKING:  # the spec module loads tomllib (about 0.1 s): not for the workers
    from eavesguard.models.system.spec import Spec

__all__ = ["simulate", "simulate_spec", "run_of_spec", "SimulationResult", "SimulationSamples",
           "DetectionStats", "DEFAULT_CHUNK_PATHS",
           "CONFIDENCE", "METHODS", "AUTO_PROCESSES_WORK", "AUTO_THREADS_WORK",
           "default_processes", "auto_processes",
           "AUTO_COMPILED_WORK", "LOOPS"]

#: Default chunk: 4 blocks of 1024 paths (working arrays stay in the L2 cache for n = 2).
DEFAULT_CHUNK_PATHS = 4 * BLOCK_PATHS
#: ``loop="auto"`` runs the compiled kernels for runs of at least this many path-steps
#: (importing numba and loading the kernels from its cache costs about 0.7 CPU-s in a
#: fresh process, what the kernels save on about 2e7 path-steps), or of at least
#: :data:`AUTO_COMPILED_WARM_WORK` once they are loaded in this process.
AUTO_COMPILED_WORK = 2 * 10**7
AUTO_COMPILED_WARM_WORK = 10**5
def _sqrt_psd(M: np.ndarray) -> np.ndarray:
    """``L`` with ``L L' = M`` for a symmetric positive semidefinite ``M``."""
    w, V = np.linalg.eigh(0.5 * (M + M.T))
    return V * np.sqrt(np.clip(w, 0.0, None))


def _gains(ss: SteadyState, steps: int, sensor: str, prior: np.ndarray) -> np.ndarray:
    """Sensor gains ``K_k`` (steady, or the Riccati recursion from ``prior``)."""
    if sensor == Sensor.STEADY:
        return np.broadcast_to(ss.filter.K, (steps,) + ss.filter.K.shape)
    A, C, Q, R = ss.plant.A, ss.plant.C, ss.plant.Q, ss.plant.R
    out, M = np.empty((steps,) + ss.filter.K.shape), np.array(prior, dtype=float)
    for k in range(steps):
        K = np.linalg.solve(C @ M @ C.T + R, C @ M).T  # K_k = M C' (C M C' + R)^-1
        out[k] = K
        P = M - K @ C @ M  # measurement update
        M = A @ (0.5 * (P + P.T)) @ A.T + Q  # time update
    return out



@dataclass(frozen=True)
class _Checked:
    """A run checked against its system: the resolved :class:`Run` (``form`` as it
    runs, ``burn_in`` set), the channel and encoding, and the detector's arguments."""

    run: Run
    gamma: float
    gamma_bar: float
    gamma_e: float
    mu: float
    stationary: bool
    detector_args: dict | None


def _check_run(run: Run, *, gamma, gamma_bar, gamma_e, mu, Sigma0,
               float32_ok) -> _Checked:
    """Check ``run`` against the system of :func:`simulate` and resolve ``form="auto"``.

    The fields of ``run`` are valid already (:class:`models.base.run.Run`); here: the
    channel and ``mu``, the detector's ``h`` and ``kappa``, the form against the
    start and the float32 range.  ``float32_ok``: the covariances fit the float32
    state of the innovation form (:func:`_fits_float32`); otherwise ``"auto"`` runs
    the direct form in float64.
    """
    g = as_probability(gamma, "gamma", low_open=False)
    gb = as_probability(gamma_bar, "gamma_bar", low_open=False, high_open=False)
    det_args = None
    if run.detector is DetectorKind.SHIRYAEV:
        if run.h is None or run.kappa is None:
            raise SpecError("detector 'shiryaev' needs the threshold h and the prior rate kappa "
                            "(set detector.h and detector.kappa in the spec)")
        det_args = {"gamma": g, "gamma_bar": gb, "kappa": run.kappa}
    stationary = Sigma0 is None and run.sensor is Sensor.STEADY
    if run.form is Form.INNOVATION and not stationary:
        raise SpecError("form 'innovation' needs the steady sensor filter and a stationary "
                        "start (no Sigma0); use form 'direct'")
    if run.form is Form.INNOVATION and not float32_ok:
        raise SpecError(f"form 'innovation' runs in float32, whose range cannot hold this run "
                        f"(tr P_OP, tr P_n outside [{_FLOAT32_SAFE[0]:g}, "
                        f"{_FLOAT32_SAFE[1]:g}]); use form 'direct' (float64)")
    form = run.form
    if form is Form.AUTO:
        form = Form.INNOVATION if stationary and float32_ok else Form.DIRECT
    return _Checked(run=replace(run, form=form, burn_in=run.burn_in or 0), gamma=g,
                    gamma_bar=gb,
                    gamma_e=as_probability(gamma_e, "gamma_e", low_open=False, high_open=False),
                    mu=as_probability(mu, "mu", low_open=False), stationary=stationary,
                    detector_args=det_args)


#: Covariance traces the float32 state of the innovation form holds with room for the
#: squares of 6.7-sigma draws (float32 spans about 1.2e-38 to 3.4e38).
_FLOAT32_SAFE = (1e-15, 1e15)


def _fits_float32(ss: SteadyState) -> bool:
    """Whether ``tr P_OP`` and ``tr P_n`` lie in :data:`_FLOAT32_SAFE`."""
    lo, hi = _FLOAT32_SAFE
    return all(lo <= t <= hi for t in (ss.trace_P_open_loop, ss.trace_P_noise))


def _use_compiled(loop: str, cfg: LoopConfig) -> bool:
    """Whether the run takes the compiled kernels (:mod:`models.montecarlo.compiled`).

    ``"numpy"``: never; ``"compiled"``: always (the kernels cover every run,
    weighted errors included); ``"auto"``: where they reach
    (:func:`~models.montecarlo.compiled_support.supports`) and the run has at
    least :data:`AUTO_COMPILED_WORK` path-steps (:data:`AUTO_COMPILED_WARM_WORK`
    once loaded), so that small runs do not wait for numba.
    """
    if loop not in LOOPS:
        raise SpecError(f"loop must be one of {', '.join(LOOPS)}; got {loop!r}")
    if loop == "numpy":
        return False
    if loop == "compiled":
        return True
    from eavesguard.models.montecarlo.compiled_support import supports
    warm = "eavesguard.models.montecarlo.compiled" in sys.modules
    work = cfg.paths * cfg.steps
    return supports(cfg) and work >= (AUTO_COMPILED_WARM_WORK if warm else AUTO_COMPILED_WORK)


def _plan_chunks(run: Run, ss: SteadyState, *, chunk_paths: int | None, concurrent: int,
                 memory_reserve: int) -> list[range]:
    """Split the generator blocks into chunks (enough to keep every worker busy) and
    refuse runs beyond the size limits.  Chunking does not change the result."""
    chunk = DEFAULT_CHUNK_PATHS if chunk_paths is None else chunk_paths
    n_blocks = -(-run.paths // BLOCK_PATHS)
    per_chunk = max(1, min(-(-chunk // BLOCK_PATHS), -(-n_blocks // concurrent)))
    check_run_size(paths=run.paths, steps=run.steps, n=ss.plant.A.shape[0],
                   m=ss.plant.C.shape[0], blocks_per_chunk=per_chunk, concurrent=concurrent,
                   keep_paths=run.keep_paths, shiryaev=run.detector is DetectorKind.SHIRYAEV,
                   time_varying=run.sensor is not Sensor.STEADY, extra_bytes=memory_reserve)
    return [range(b0, min(b0 + per_chunk, n_blocks)) for b0 in range(0, n_blocks, per_chunk)]


def _markov_loss(chains: tuple | None) -> MarkovLoss | None:
    """64-bit thresholds of the Gilbert-Elliott chains ``(before, after, eaves)``."""
    if chains is None:
        return None

    def thresholds(ch: GilbertElliott) -> tuple[int, int, int, int, int]:
        if ch.is_interval:
            raise SpecError(f"{ch.name} has interval probabilities; simulate a point chain "
                            "(its nominal())")
        t_bad_start, t_gb, t_bg, t_loss_good, t_loss_bad = (
            _lossless(float(p))
            for p in (ch.stationary[1], ch.p_gb, ch.p_bg, ch.loss_good, ch.loss_bad))
        return t_bad_start, t_gb, t_bg, t_loss_good, t_loss_bad
    return MarkovLoss(*(thresholds(ch) for ch in chains))


def _loop_config(ss: SteadyState, checked: _Checked, prior: np.ndarray,
                 indicator: KeyedIndicator, markov: tuple | None = None) -> LoopConfig:
    """The prepared matrices, square roots, gains and thresholds of the loop."""
    kf, st, run = ss.filter, checked.stationary, checked.run
    return LoopConfig(
        A=np.array(ss.plant.A), C=np.array(ss.plant.C),
        L_Q=psd_factor(ss.plant.Q), L_R=np.linalg.cholesky(ss.plant.R),  # Q may be singular
        L_noise=_sqrt_psd(ss.Sigma_noise), gains=_gains(ss, run.steps, run.sensor, prior),
        G_innov=kf.K @ np.linalg.cholesky(kf.innovation_cov),  # K eps, eps ~ N(0, C M C' + R)
        L_est0=_sqrt_psd(ss.P_open_loop - ss.P_bar) if st else None,
        L_err0=_sqrt_psd(ss.P_bar) if st else None,
        L_state0=np.linalg.cholesky(prior), trace_P_bar=ss.trace_P_bar, run=run,
        stationary=st, t_gamma=bernoulli_threshold(checked.gamma),
        t_gamma_bar=_lossless(checked.gamma_bar), t_gamma_e=_lossless(checked.gamma_e),
        indicator=indicator, detector_args=checked.detector_args, markov=_markov_loss(markov),
        W_factor=None if ss.plant.W is None else psd_factor(ss.plant.W).T)  # F' F = W


def _prepare_worker(compiled: bool) -> None:
    """A worker process's first task: load the loop (and the compiled kernels)."""
    if compiled:
        from eavesguard.models.montecarlo import compiled as _  # noqa: F401
        from eavesguard.models.system import blake2b as _b  # noqa: F401


def _chunk_task(task: tuple[LoopConfig, range]) -> ChunkOutput:
    """One mapper task: :func:`models.montecarlo.loop.run_chunk` on ``(cfg, blocks)``."""
    cfg, blocks = task
    return run_chunk(cfg, blocks)


def _run_chunks(cfg: LoopConfig, chunks: list[range], *, mapper: Mapper | None,
                processes: int, workers: int | None,
                progress: Callable[[int, int], None] | None) -> tuple[list[ChunkOutput], int]:
    """Run the chunks on ``mapper``, or in this process / a local pool: the results in
    order and the threads of this process that ran them (``workers=None``: as many as
    :func:`models.base.run.auto_threads` allows, joining as the run goes)."""
    done, total, lock = [0], cfg.paths * cfg.steps, threading.Lock()

    def tick(count: int) -> None:  # passed on only when there is a progress callback
        with lock:
            done[0] += count
            present(progress, "progress")(done[0], total)

    def chunk_done(i: int) -> None:  # progress of a mapper: whole chunks as they finish
        if progress is not None:
            tick(min(cfg.paths - chunks[i].start * BLOCK_PATHS, len(chunks[i]) * BLOCK_PATHS)
                 * cfg.steps)

    tasks = [(cfg, blocks) for blocks in chunks]
    if mapper is not None:
        return mapper(_chunk_task, tasks, done=chunk_done), workers or 1
    if processes > 1 and len(chunks) > 1:  # this process and processes - 1 workers
        return shared_map(_chunk_task, tasks, processes, done=chunk_done,
                          prepare=partial(_prepare_worker, cfg.compiled)), workers or 1
    step_tick = tick if progress is not None else None

    def one(task: tuple[LoopConfig, range]) -> ChunkOutput:
        return run_chunk(task[0], task[1], step_tick)
    if workers is None and len(chunks) > 1:  # threads joining as the idle CPUs allow
        return elastic_map(one, tasks, lambda: auto_threads(cfg.paths, cfg.steps) - 1)
    if workers is None or workers == 1 or len(chunks) == 1:
        return [one(task) for task in tasks], 1
    with thread_pool_mapper(workers) as thread_map:
        return thread_map(one, tasks), workers


def _summarise(ss: SteadyState, checked: _Checked, parts: list[ChunkOutput], *,
               indicator: KeyedIndicator, key_source: str, Sigma0: np.ndarray | None,
               chunk_paths: int, execution: Execution) -> SimulationResult:
    """Per-step means, steady-state averages with intervals, detection and samples."""
    run = checked.run
    stack = {name: np.concatenate([getattr(p, name) for p in parts])
             for name in ("step_legit", "step_legit_sq", "step_eaves", "step_eaves_sq",
                          "path_legit", "path_eaves")}
    with np.errstate(over="ignore", invalid="ignore"):  # refused below, in one line
        mse_l, mse_l_se = per_step(stack["step_legit"], stack["step_legit_sq"], run.paths)
        mse_e, mse_e_se = per_step(stack["step_eaves"], stack["step_eaves_sq"], run.paths)
        avg = run.steps - present(run.burn_in, "burn_in of a run that ran")
        J, J_se, J_ci = mean_ci(stack["path_legit"] / avg, CONFIDENCE)
        Je, Je_se, Je_ci = mean_ci(stack["path_eaves"] / avg, CONFIDENCE)
    require_finite([mse_l, mse_e, J, Je] + [x for x in (J_se, Je_se) if x is not None],
                   f"the simulated squared errors (tr P_n = {ss.trace_P_noise:.3g}; their sums "
                   "of squares give the standard errors)",
                   "use a smaller encoding.noise; the analytic J and J_e ('eavesguard analyse') "
                   "need no simulation")
    tau = (np.concatenate([p.detection for p in parts]) if run.detector is DetectorKind.SHIRYAEV
           else None)
    samples = None
    if run.keep_paths:
        samples = build_samples(ss, [p.kept for p in parts if p.kept is not None], indicator,
                                steps=run.steps, attack_time=run.attack_time, Sigma0=Sigma0,
                                sensor=run.sensor, form=run.form)
    return SimulationResult(
        run=replace(run, key=None), execution=execution, gamma=checked.gamma,
        gamma_bar=checked.gamma_bar, gamma_e=checked.gamma_e, mu=checked.mu, noise=ss.noise,
        key_fingerprint=indicator.fingerprint, key_source=key_source,
        key_hex=indicator.key.hex() if key_source == KeySource.RANDOM else None,
        mse_legit=mse_l, mse_eaves=mse_e, mse_legit_se=mse_l_se, mse_eaves_se=mse_e_se,
        J_mc=J, J_mc_se=J_se, J_mc_ci=J_ci, J_e_mc=Je, J_e_mc_se=Je_se, J_e_mc_ci=Je_ci,
        detection_times=tau,
        detection=None if tau is None else detection_stats(tau, run.attack_time, run.steps),
        samples=samples, chunk_paths=chunk_paths, block_paths=BLOCK_PATHS,
        confidence=CONFIDENCE, ci_quantile=t_quantile(run.paths, CONFIDENCE),
        ci_note=NO_CI_NOTE if run.paths < 2 else None)


def simulate(ss: SteadyState, *, gamma: float, gamma_bar: float, gamma_e: float, mu: float,
             paths: int | None = None, steps: int | None = None, seed: int | None = None,
             attack_time: int | None = None, detector: str | None = None,
             h: float | None = None, kappa: float | None = None, burn_in: int | None = None,
             key: str | bytes | None = None, sensor: str | None = None,
             Sigma0: np.ndarray | None = None, keep_paths: int | None = None,
             chunk_paths: int | None = None, progress: Callable[[int, int], None] | None = None,
             form: str | None = None, workers: int | None = None,
             processes: int | None = None, mapper: Mapper | None = None,
             memory_reserve: int | None = None, markov: tuple | None = None,
             run: Run | None = None, execution: Execution | None = None,
             loop: str | None = None) -> SimulationResult:
    """Simulate the whole loop on many paths and estimate ``J`` and ``J_e``.

    The steps: check the settings, plan the chunks (and refuse runs beyond
    the size limits), make the indicator key, prepare the loop
    configuration, run the chunks (:func:`models.montecarlo.loop.run_chunk`)
    on a mapper (:mod:`models.base.executors`), summarise.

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
        Root of the ``SeedSequence`` of the simulation noise (and of the key
        when ``key`` is ``None``).
    attack_time : int, optional
        First attacked step ``Lambda``.
    detector : {"known", "shiryaev"}
        Alarm at ``attack_time``, or from the Shiryaev detector with threshold
        ``h`` and prior rate ``kappa`` (encoding from ``tau + 1``).
    burn_in : int, optional
        Steps left out of the steady-state averages, ``< steps``.
    key : str or bytes, optional
        Indicator key (hex or bytes).  ``None`` (default): derived from
        ``seed`` (:func:`models.system.indicator.key_from_seed`), so the same seed
        gives the same numbers; ``"random"``: a fresh random key, returned in
        ``key_hex`` so that the run can be repeated.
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
        Plant side: simulate ``x`` directly, or in innovation form (docs/theory.md §2,
        fact 6; steady filter and stationary start only).  ``"auto"``: the
        innovation form where it applies and the covariance traces fit its
        float32 state (``1e-15 <= tr P_OP, tr P_n <= 1e15``), else direct.
    workers : int, optional
        Threads running chunks at once.  ``None`` (default): on the compiled loop
        with ``processes`` not given, one per idle CPU for runs of at least
        :data:`AUTO_THREADS_WORK` path-steps (:func:`models.base.run.auto_threads`,
        measured while the first thread already works; its kernels and numpy's
        generators release the GIL: 1.5x-1.6x on two idle cores,
        benchmarks/montecarlo.md), else 1 (the numpy loop holds the GIL in its
        many small steps).
    processes : int, optional
        Processes running chunks at once (this one and ``processes - 1``
        workers sharing the chunks as they go); ``None`` (default): 1 on the
        compiled loop (threads instead), else :func:`auto_processes` (every idle
        CPU for runs of at least :data:`AUTO_PROCESSES_WORK` path-steps, else this
        process).  A script calling this with processes must guard its entry
        point with ``if __name__ == "__main__":``.
    mapper : callable, optional
        Run the chunks on this mapper (:mod:`models.base.executors`; e.g. a Dask
        mapper from :func:`design.distributed.dask_mapper`) instead;
        ``processes`` and ``workers`` then only size the chunks.
    memory_reserve : int, optional
        Bytes the caller needs besides the run (e.g. an analytic trajectory
        over the same steps), counted against the memory limit.
    markov : tuple of GilbertElliott, optional
        The point Gilbert-Elliott chains ``(before, after, eaves)`` of the losses
        (docs/theory.md §10.1); ``None``: i.i.d. losses.
    run : Run, optional
        The settings ``paths`` .. ``key`` above as one :class:`models.base.run.Run`
        (then none of them as keywords); ``paths``, ``steps`` and ``seed`` are
        needed one way or the other.
    execution : Execution, optional
        ``chunk_paths``, ``progress``, ``workers`` (its ``threads``), ``processes``,
        ``memory_reserve`` and ``loop`` as one :class:`models.base.run.Execution`.
    loop : {"auto", "compiled", "numpy"}, optional
        The step loop (``Execution.loop``): the numpy reference
        (:mod:`models.montecarlo.loop`) or the compiled kernels of
        :mod:`models.montecarlo.compiled` (numba, the same draws and the same bits).
        ``"auto"`` (default): compiled for runs of at least
        :data:`AUTO_COMPILED_WORK` path-steps (10^5 once the kernels are
        loaded in this process), weighted errors (``plant.W``) included, numpy
        below, where loading numba (about 0.7 CPU-s) would cost more than it
        saves.  The first compiled run on a machine compiles the kernels
        (10-30 s) into numba's cache.

    Returns
    -------
    SimulationResult
        The same bits for every ``chunk_paths``, ``workers``, ``processes``,
        ``mapper`` and ``loop``; it holds the run as it ran (``result.run``: ``form``
        resolved, ``burn_in`` set, the key left out) and the execution
        (``processes`` and ``threads`` resolved).

    Raises
    ------
    SpecError
        Bad input, or a run beyond the size limits of
        :func:`models.montecarlo.limits.check_run_size` (steps above 10^8,
        paths x steps above 10^12, or more than 4 GiB of memory).
    """
    if run is None and None in (paths, steps, seed):
        raise SpecTypeError("simulate needs paths, steps and seed (or run=Run(...))")
    run = settings(Run, run, "run", paths=paths, steps=steps, seed=seed,
                   attack_time=attack_time, detector=detector, h=h, kappa=kappa,
                   burn_in=burn_in, key=key, sensor=sensor, form=form, keep_paths=keep_paths)
    execution = settings(Execution, execution, "execution", chunk_paths=chunk_paths,
                         progress=progress, threads=workers, processes=processes,
                         memory_reserve=memory_reserve, loop=loop)
    checked = _check_run(run, gamma=gamma, gamma_bar=gamma_bar, gamma_e=gamma_e, mu=mu,
                         Sigma0=Sigma0, float32_ok=_fits_float32(ss))
    return _simulate(ss, checked, execution, Sigma0=Sigma0, mapper=mapper, markov=markov)


def _simulate(ss: SteadyState, checked: _Checked, execution: Execution, *,
              Sigma0: np.ndarray | None, mapper: Mapper | None,
              markov: tuple | None) -> SimulationResult:
    """The steps of :func:`simulate` after the checks: chunks, key, loop, summary."""
    run = checked.run
    prior = ss.P_open_loop if Sigma0 is None else check_covariance(
        np.asarray(Sigma0, dtype=float), "Sigma0")
    key_bytes, key_source = resolve_key(run.key, run.seed)
    indicator = KeyedIndicator(key_bytes, checked.mu)
    if markov is not None and run.detector == "shiryaev":  # the hidden-Markov alarm, §10.3
        from eavesguard.models.detection.hidden_markov import hmm_detector_model
        checked = replace(checked, detector_args={"model": hmm_detector_model(
            markov[0], markov[1], kappa=present(run.kappa, "kappa of the Shiryaev alarm"))})
    cfg = _loop_config(ss, replace(checked, run=replace(run, key=None)), prior, indicator,
                       markov)
    cfg = replace(cfg, compiled=_use_compiled(execution.loop, cfg))
    execution = replace(execution, loop="compiled" if cfg.compiled else "numpy")  # as it ran
    execution = _resolved(execution, run, compiled=cfg.compiled, mapper=mapper)
    processes = present(execution.processes, "processes")
    threads = execution.threads  # None: decided as the run starts (elastic_map)
    concurrent = max(threads or available_cpus(), processes, getattr(mapper, "workers", 1))
    chunks = _plan_chunks(run, ss, chunk_paths=execution.chunk_paths, concurrent=concurrent,
                          memory_reserve=execution.memory_reserve)
    progress = execution.progress if callable(execution.progress) else None
    parts, threads = _run_chunks(cfg, chunks, mapper=mapper, processes=processes,
                                 workers=threads, progress=progress)
    return _summarise(ss, checked, parts, indicator=indicator, key_source=key_source,
                      Sigma0=Sigma0, chunk_paths=len(chunks[0]) * BLOCK_PATHS,
                      execution=replace(execution, threads=threads))


def _resolved(execution: Execution, run: Run, *, compiled: bool,
              mapper: Mapper | None) -> Execution:
    """``execution`` with its processes and threads decided: the numpy loop starts
    processes (:func:`auto_processes`), the compiled loop threads
    (:func:`models.base.run.auto_threads`; its kernels release the GIL, and a worker
    process would load numba first), each only when neither is given; ``threads`` is
    left ``None`` when the run decides them as it starts (:func:`_run_chunks`)."""
    if mapper is not None:
        return replace(execution, processes=execution.processes or 1,
                       threads=execution.threads or 1)
    if compiled:
        processes = execution.processes or 1
    else:
        processes = execution.processes_for(run.paths, run.steps, AUTO_PROCESSES_WORK)
    threads = execution.threads_for(run.paths, run.steps, compiled=compiled)
    return replace(execution, processes=processes, threads=threads)


def _lossless(p: float) -> int:
    """Threshold for a dropout probability in ``[0, 1]`` (1 never receives)."""
    return (1 << 64) - 1 if p >= 1.0 else bernoulli_threshold(p)


def simulate_spec(spec: Spec, *, mu: float | None = None, paths: int | None = None,
                  steps: int | None = None, seed: int | None = None,
                  attack_time: int | None = None, detector: str | None = None,
                  burn_in: int | None = None, keep_paths: int | None = None,
                  progress: Callable[[int, int], None] | None = None,
                  key: str | bytes | None = None, h: float | None = None,
                  chunk_paths: int | None = None, form: str | None = None,
                  processes: int | None = None, mapper: Mapper | None = None,
                  memory_reserve: int | None = None, run: Run | None = None,
                  execution: Execution | None = None,
                  loop: str | None = None) -> SimulationResult:
    """:func:`simulate` with the defaults of a :class:`~models.system.spec.Spec`.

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
    keep_paths, progress, key, h, chunk_paths, form, processes, mapper : optional
        Passed to :func:`simulate` (``key`` and ``h`` default to the spec's; a
        key from the spec has ``key_source = "spec"``, no key at all is
        derived from the seed).
    memory_reserve, loop : optional
        Passed to :func:`simulate`.
    run : Run, optional
        Instead of the run keywords: the whole run, in place of ``[simulation]``;
        its ``key``, ``h`` and ``kappa`` left ``None`` take the spec's, its
        ``burn_in`` left ``None`` is 0.
    execution : Execution, optional
        Instead of ``chunk_paths``, ``progress``, ``processes``, ``memory_reserve`` and
        ``loop``.

    Returns
    -------
    SimulationResult
    """
    run = run_of_spec(spec, run, paths=paths, steps=steps, seed=seed, attack_time=attack_time,
                      detector=detector, burn_in=burn_in, keep_paths=keep_paths, key=key, h=h,
                      form=form)
    execution = settings(Execution, execution, "execution", chunk_paths=chunk_paths,
                         progress=progress, processes=processes, memory_reserve=memory_reserve,
                         loop=loop)
    mu = spec.encoding.mu if mu is None else mu
    if mu is None:
        raise SpecError("encoding.mu is not set in the spec; give mu (--mu) or design it first "
                        "('eavesguard design')")
    run, from_spec = _with_spec_detector_and_key(spec, run)
    plant = spec.plant
    # docs/theory.md §10.1: a Gilbert-Elliott run simulates the chains and reports the
    # channel by its mean losses; an i.i.d. one has no chains
    markov = spec.channel.nominal().loss_chains()
    channel = spec.channel.nominal().mean_losses()
    note = None
    if spec.channel.is_interval:
        note = ("channel has intervals " + ", ".join(
            f"{k} = {v}" for k, v in spec.channel.to_dict().items() if isinstance(v, list))
            + "; simulated at the nominal midpoint")
    ss = steady_state(plant, spec.encoding.noise)
    result = simulate(ss, gamma=channel.gamma, gamma_bar=channel.gamma_bar,
                      gamma_e=channel.gamma_e, mu=mu, Sigma0=plant.Sigma0, mapper=mapper,
                      markov=markov, run=run, execution=execution)
    if from_spec:
        result = replace(result, key_source=KeySource.SPEC)
    return result if note is None else replace(result, nominal_note=note)


def run_of_spec(spec: Spec, run: Run | None, **overrides: Any) -> Run:
    """``run``, or the :class:`Run` of a spec's ``[simulation]`` with the keyword
    ``overrides`` that are not ``None`` (the section's own fields checked by the
    section, with its names: ``simulation.steps``).

    Raises
    ------
    SpecError
        ``run`` and some overrides both given, or a bad override.
    """
    if run is not None:
        return settings(Run, run, "run", **overrides)
    own = ("paths", "steps", "seed", "attack_time", "detector", "burn_in")
    sim_over = {k: overrides.pop(k) for k in own if overrides.get(k) is not None}
    sim = replace(spec.simulation, **sim_over) if sim_over else spec.simulation
    return Run.from_simulation(sim, **{k: v for k, v in overrides.items() if v is not None})


def _with_spec_detector_and_key(spec: Spec, run: Run) -> tuple[Run, bool]:
    """``run`` with the spec's ``kappa``, ``h`` and ``key`` where it has none, and whether
    the key came from the spec."""
    fill: dict[str, Any] = {}
    if run.detector == DetectorKind.SHIRYAEV:
        if spec.detector is None:
            raise SpecError("simulation.detector 'shiryaev' needs a [detector] section with "
                            "kappa and h")
        fill["kappa"] = spec.detector.kappa if run.kappa is None else run.kappa
        fill["h"] = spec.detector.h if run.h is None else run.h
        if fill["h"] is None:
            raise SpecError("simulation.detector 'shiryaev' needs a threshold: set detector.h, "
                            "or design it from detector.pfa with 'eavesguard threshold'")
    from_spec = run.key is None and spec.encoding.key is not None
    if from_spec:
        fill["key"] = spec.encoding.key
    return (replace(run, **fill) if fill else run), from_spec
