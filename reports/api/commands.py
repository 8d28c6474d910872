"""The Python API: one function per command, each taking a :class:`~eavesguard.Spec`.

``import eavesguard as eg`` exports these lazily (``eg.analyse``, ``eg.design``,
``eg.threshold``, ``eg.simulate``, ``eg.report``, ``eg.study``, ``eg.reproduce``).
The command line calls exactly these functions and prints their result's
``to_dict()`` with ``--json``, so a script and the CLI give the same numbers.
Options are keyword-only; ``None`` means "the spec's value".  Heavy modules
(cvxpy, matplotlib, dask) are imported inside the functions that need them.

Examples are in ``docs/api.md`` (run as doctests).
"""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from eavesguard.models.base.choices import Against, DetectorKind, ThresholdMethod
from eavesguard.models.base.errors import SpecError, SpecTypeError
from eavesguard.models.base.run import Execution, Run, settings
from eavesguard.models.base.validation import as_positive_int, as_probability
from eavesguard.models.system.spec import DesignSpec, Spec
from eavesguard.reports.api.channel_models import channel_api
from eavesguard.reports.api.results import (
    AnalyseResult,
    DesignResult,
    ReproduceResult,
    SimulateResult,
    StudyRun,
    ThresholdResult,
    UnstableDesignResult,
    UnstableSimulateResult,
)

__all__ = ["analyse", "design", "threshold", "simulate", "study", "burst_study", "reproduce"]


def _spec(spec: Any) -> Spec:
    if not isinstance(spec, Spec):
        raise SpecTypeError(f"spec must be an eavesguard.Spec (eavesguard.Spec.from_toml(path) "
                            f"or eavesguard.Spec(plants=..., channel=...)); got "
                            f"{type(spec).__name__}")
    return spec


def _optional(value: Any, check: Callable[..., Any], name: str, **kw: Any) -> Any:
    return None if value is None else check(value, name, **kw)


def analyse(spec: Spec, *, mu: float | None = None) -> AnalyseResult:
    """Steady-state ``J``, ``J_e``, ``mu_OP`` and traces of every plant (Lemmas 2-3, Theorem 1).

    Parameters
    ----------
    spec : Spec
        The specification.
    mu : float, optional
        Noise probability in ``[0, 1)`` (default: ``encoding.mu``).

    Returns
    -------
    AnalyseResult

    References
    ----------
    .. [1] M. J. Crimson, J. M. Kennedy and D. E. Quevedo, "Remote State Estimation with
       Privacy Against Active Eavesdroppers", arXiv:2211.13411, 2022,
       doi:10.48550/arXiv.2211.13411.
    .. [2] docs/theory.md §2: the steady-state expectations, Lemmas 2 and 3.

    Examples
    --------
    >>> import eavesguard as eg
    >>> print(eg.analyse(eg.Spec.from_toml(None), mu=0.75))
    paper: J = 0.0320768, naive J_e = 0.0395676 at mu = 0.75 (tr P_OP = 0.0387511, mu_OP = 0.724408)
    """
    from eavesguard.models.expectations.analysis import analyse as analyse_plant

    spec = _spec(spec)
    channel_api(spec.channel).check_weight(spec)
    mu = spec.encoding.mu if mu is None else as_probability(mu, "mu", low_open=False)
    return AnalyseResult(plants=tuple(analyse_plant(p, spec.channel, mu=mu,
                                                    noise=spec.encoding.noise,
                                                    horizon=spec.design.horizon,
                                                    decoys=spec.encoding.decoys,
                                                    legit_max=spec.design.legit_max)
                                      for p in spec.plants), source=spec.source)


def design(spec: Spec, *, objective: str | None = None, legit_budget: float | None = None,
           eaves_margin: float | None = None, aggregate: str | None = None,
           outer: str = "analytic", threshold: bool = True, against: str | None = None,
           eaves_share: float | None = None, paths: int | None = None,
           steps: int | None = None, progress: bool = False,
           compare: bool = True) -> DesignResult:
    """Design ``mu`` (and ``h`` when ``[detector]`` has a target) (docs/theory.md §4, §5.4).

    Parameters
    ----------
    spec : Spec
        The specification.
    objective, legit_budget, eaves_margin, aggregate, against, eaves_share : optional
        Override the ``[design]`` section.  ``against = "certified"`` designs
        the decoy count ``K`` on the labelled floor (every eavesdropper without
        the key), ``"mmse"`` measures the MMSE eavesdropper
        (:func:`eavesguard.reports.api.against.design_against`).
    outer : {"analytic", "lmi"}
        Outer search in ``mu`` (:func:`~eavesguard.design.mu.design.design_mu`).
    threshold : bool
        Also design the detector threshold when the spec asks for one.
    paths, steps : int, optional
        ``against = "mmse"``: Monte Carlo size.
    progress : bool
        ``against = "mmse"``: a progress bar on standard error.
    compare : bool
        Also put the naive, the measured MMSE and the certified eavesdropper
        side by side at the designed ``mu`` (``guarantees``; a short Monte
        Carlo, :func:`eavesguard.reports.api.guarantees.compare_guarantees`).

    Returns
    -------
    DesignResult
        ``design`` is a ``MuDesign`` (naive; a ``noise = "decoy"`` spec gets a
        whole decoy count, ``mu = K / (K + 1)``), a ``MarkovMuDesign``
        (Gilbert-Elliott channels) or an ``AgainstDesign``.

    References
    ----------
    .. [1] M. J. Crimson, J. M. Kennedy and D. E. Quevedo, "Remote State Estimation with
       Privacy Against Active Eavesdroppers", arXiv:2211.13411, 2022,
       doi:10.48550/arXiv.2211.13411.
    .. [2] docs/theory.md §2: the structural facts the design of mu uses.
    .. [3] docs/theory.md §5.4: designs against a scheme-aware eavesdropper.

    Examples
    --------
    >>> import eavesguard as eg
    >>> d = eg.design_scheme(eg.Spec.from_toml(None), against="certified").design
    >>> d.decoys, d.certificate, round(d.J / d.trace_P_open_loop, 3)
    (2, 'labelled', 0.781)
    """
    from eavesguard.design.mu.design import design_mu

    from .against import design_against
    from .guarantees import compare_guarantees

    spec = _spec(spec)
    channel_api(spec.channel).check_weight(spec)
    if any(not p.stable for p in spec.plants):  # no P_OP: docs/theory.md §13
        return design_unstable_spec(spec, legit_budget=legit_budget, eaves_margin=eaves_margin,
                                    objective=objective)
    overrides = {k: v for k, v in (("objective", objective), ("legit_budget", legit_budget),
                                   ("eaves_margin", eaves_margin), ("aggregate", aggregate),
                                   ("against", against), ("eaves_share", eaves_share))
                 if v is not None}
    settings = DesignSpec(**{**spec.design.__dict__, **overrides})
    if settings.against != Against.NAIVE:  # a scheme-aware eavesdropper, docs/theory.md §5.4
        d = design_against(spec, settings, paths=paths, steps=steps, progress=progress)
    else:
        d = design_mu(spec.plants, spec.channel, settings, noise=spec.encoding.noise,
                      detector=spec.detector if threshold else None, outer=outer)
    spec_used = dataclasses.replace(spec, design=settings)
    return DesignResult(design=d, source=spec.source,
                        guarantees=compare_guarantees(spec_used, d) if compare else None)


def design_unstable_spec(spec: Spec, *, against: str | None = None,
                         objective: str | None = None, legit_budget: float | None = None,
                         eaves_margin: float | None = None) -> UnstableDesignResult:
    """Design ``mu`` or ``K`` for a spec with an unstable plant (docs/theory.md §13).

    ``legit_budget`` and ``eaves_margin`` are relative to ``tr P_OP``, undefined
    here: giving either is refused in one line.
    """
    from dataclasses import replace

    from eavesguard.design.mu.unstable import design_unstable

    spec = _spec(spec)
    relative = [k for k, v in (("legit_budget", legit_budget), ("eaves_margin", eaves_margin))
                if v is not None]
    p = next(p for p in spec.plants if not p.stable)
    if relative:
        raise SpecError(f"{relative[0]} is relative to tr P_OP, which is undefined for the "
                        f"unstable plant '{p.name}' (rho(A) = {p.spectral_radius:.6g}); give "
                        "design.legit_max and design.horizon instead")
    if spec.multi_plant:
        raise SpecError(f"plant '{p.name}' is unstable: the design of an unstable plant takes "
                        "one [plant], not [[plants]]")
    settings = replace(spec.design, **{k: v for k, v in (("against", against),
                                                         ("objective", objective))
                                       if v is not None})
    d = design_unstable(spec.plant, spec.channel, settings, noise=spec.encoding.noise)
    return UnstableDesignResult(design=d, source=spec.source)


def simulate_unstable_spec(spec: Spec, *, mu: float | None = None, paths: int | None = None,
                           steps: int | None = None, seed: int | None = None,
                           burn_in: int | None = None,
                           key: str | None = None) -> UnstableSimulateResult:
    """Monte Carlo of an unstable plant without overflow (docs/theory.md §13).

    The user's steady error by its error recursion (``steps`` per path after
    ``burn_in``), beside Lemma 2; the naive eavesdropper, the oracle and the
    prior from the switch to ``[design] horizon``, beside their closed forms.
    """
    from eavesguard.models.eavesdroppers.unstable_table import simulate_unstable_attack
    from eavesguard.models.expectations.steady import steady_state
    from eavesguard.models.expectations.unstable import check_horizon
    from eavesguard.models.montecarlo.unstable import simulate_user_error
    from eavesguard.models.system.indicator import resolve_key

    spec = _spec(spec)
    spec.channel.require_iid("eavesguard simulate of an unstable plant")
    sim, enc = spec.simulation, spec.encoding
    mu = enc.mu if mu is None else as_probability(mu, "mu", low_open=False)
    if mu is None:
        raise SpecError("simulate needs a noise share: set encoding.mu or pass --mu")
    seed = sim.seed if seed is None else seed
    raw, key_source = (resolve_key(enc.key, seed)[0], "spec") if key is None and \
        enc.key is not None else resolve_key(key, seed)
    ch = spec.channel.nominal()
    ss = steady_state(spec.plant, "paper" if enc.decoys else enc.noise)
    T = check_horizon(ss, spec.design.horizon)
    n = sim.paths if paths is None else paths
    user = simulate_user_error(ss, gamma_bar=ch.gamma_bar, mu=mu, paths=n,
                               steps=sim.steps if steps is None else steps,
                               burn_in=sim.burn_in if burn_in is None else burn_in, seed=seed,
                               key=raw)
    eaves = simulate_unstable_attack(ss, gamma_e=ch.gamma_e, mu=mu, horizon=T, paths=n,
                                     seed=seed, key=raw, mmse=False)
    return UnstableSimulateResult(user=user, eaves=eaves, source=spec.source,
                                  key_source=str(key_source))


#: How the messages of :func:`threshold` name its arguments: by their own names here;
#: ``eavesguard threshold`` passes its flags (``--pfa``) to :func:`threshold_named`.
THRESHOLD_ARGUMENTS = {name: name for name in ("pfa", "h", "confidence", "paths", "seed")}


def threshold(spec: Spec, *, pfa: float | None = None, h: float | None = None,
              confidence: float | None = None, paths: int | None = None,
              seed: int | None = None, method: str | None = None,
              progress: bool = False, attack_loss: Any = None) -> ThresholdResult:
    """Design the Shiryaev threshold ``h`` for a false-alarm target, or evaluate one (eq:stop).

    Parameters
    ----------
    spec : Spec
        A spec with a ``[detector]`` section.
    pfa, h : float, optional
        False-alarm target or fixed threshold (default: the detector's; not both).
    confidence : float, optional
        Confidence of the one-sided Clopper-Pearson bound (sampled method).
    paths, seed : int, optional
        Sampled method: pre-change paths and root seed.
    method : {"sampled", "exact"}, optional
        Default: ``detector.method``.
    progress : bool
        A progress bar on standard error while paths are sampled.
    attack_loss : str or float or sequence, optional
        The attack's true loss rates ``g`` (``"LO:HI:N"``, one rate, or rates, each in
        ``(gamma, 1)``): adds the exact delays of the designed detector at each ``g``
        and its critical rate (``attack_loss`` of the result; docs/theory.md §12.1).

    Returns
    -------
    ThresholdResult

    References
    ----------
    .. [1] M. J. Crimson, J. M. Kennedy and D. E. Quevedo, "Remote State Estimation with
       Privacy Against Active Eavesdroppers", arXiv:2211.13411, 2022,
       doi:10.48550/arXiv.2211.13411.
    .. [2] docs/theory.md §3: detection.
    .. [3] A. N. Shiryaev, "On optimum methods in quickest detection problems", Theory of
       Probability and its Applications 8(1), 1963.

    Examples
    --------
    >>> import eavesguard as eg
    >>> detection = eg.Spec.from_toml("examples/paper_detection.toml")
    >>> t = eg.threshold(detection, h=0.003, method="exact")
    >>> print(t)
    h = 0.003 (exact), false-alarm probability 3.231e-06, delay mean 458.829
    """
    return threshold_named(spec, THRESHOLD_ARGUMENTS, pfa=pfa, h=h, confidence=confidence,
                           paths=paths, seed=seed, method=method, progress=progress,
                           attack_loss=attack_loss)


def threshold_named(spec: Spec, names: dict[str, str], *, pfa: float | None = None,
                    h: float | None = None, confidence: float | None = None,
                    paths: int | None = None, seed: int | None = None,
                    method: str | None = None, progress: bool = False,
                    attack_loss: Any = None) -> ThresholdResult:
    """:func:`threshold`, the one validator of its arguments, with its messages naming
    them by ``names`` (:data:`THRESHOLD_ARGUMENTS`, or the command line's flags)."""
    if pfa is not None and h is not None:
        raise SpecError(f"give {names['pfa']} (a false-alarm target) or {names['h']} (a fixed "
                        "threshold), not both")
    pfa, h = _optional(pfa, as_probability, names["pfa"]), _optional(h, as_probability,
                                                                      names["h"])
    paths = _optional(paths, as_positive_int, names["paths"])
    seed = _optional(seed, as_positive_int, names["seed"], minimum=0)
    confidence = _optional(confidence, as_probability, names["confidence"])
    spec = _spec(spec)
    if spec.detector is None:
        raise SpecError(f"spec '{spec.source}' has no [detector] section; add one with kappa, "
                        "attack_time, horizon and pfa (or h)")
    det = spec.detector
    if confidence is not None:
        det = dataclasses.replace(det, confidence=confidence)
    if paths is not None and (method or det.method) == ThresholdMethod.SAMPLED:
        from eavesguard.design.threshold.design import check_work  # the limit, naming paths

        check_work(steps=det.horizon - 1, steps_name="detector.horizon", value=det.horizon,
                   paths=paths, paths_name=names["paths"])
    if pfa is None and h is None and det.pfa is None and det.h is None:
        raise SpecError(f"no threshold: give {names['pfa']} or {names['h']}, or pfa or h in "
                        f"the [detector] section of '{spec.source}'")
    api = channel_api(spec.channel)
    if attack_loss is not None:  # refused before any work where the model has no sweep
        api.check_attack_loss(spec)
    result = api.threshold(spec, det, pfa=pfa, h=h, method=method, paths=paths, seed=seed,
                           progress=progress)
    if attack_loss is None:
        return result
    return dataclasses.replace(result, attack_loss=api.attack_loss_sweep(
        spec, det, result.threshold.h, attack_loss))


def _designed_h(spec: Spec, detector: str) -> float | None:
    """``h`` for the Shiryaev detector designed from ``detector.pfa`` (``None``: not needed)."""
    det = spec.detector
    if detector != DetectorKind.SHIRYAEV or det is None or det.h is not None or det.pfa is None:
        return None
    return channel_api(spec.channel).designed_h(spec, det)


def _mapper(workers: int | None, scheduler: str | None, timeout: float) -> Any:
    """A Dask mapper for ``workers`` / ``scheduler``, else no mapper (``None``)."""
    if workers is None and scheduler is None:
        return contextlib.nullcontext(None)
    from eavesguard.design.distributed import dask_mapper

    return dask_mapper(workers=workers, scheduler=scheduler, timeout=timeout)


def simulate(spec: Spec, *, mu: float | None = None, paths: int | None = None,
             steps: int | None = None, seed: int | None = None, attack_time: int | None = None,
             detector: str | None = None, burn_in: int | None = None, key: str | None = None,
             form: str | None = None, processes: int | None = None,
             workers: int | None = None, scheduler: str | None = None,
             timeout: float | None = None, keep_paths: int | None = None,
             progress: bool | None = None, run: Run | None = None,
             execution: Execution | None = None, loop: str | None = None) -> SimulateResult:
    """Monte Carlo of the closed loop beside the analytic ``J`` and ``J_e`` (docs/theory.md §2).

    Parameters
    ----------
    spec : Spec
        A single-plant spec.
    mu, paths, steps, seed, attack_time, detector, burn_in, key : optional
        Override ``encoding.mu``, the ``[simulation]`` section and ``encoding.key``
        (``key="random"`` draws a fresh key and records it in the result).
    form : {"auto", "direct", "innovation"}
        Plant-side estimator of the user's error (docs/theory.md §2, fact 6).
    processes : int, optional
        Processes on this machine (default: one, with a thread per idle CPU on the
        compiled loop; the numpy loop takes the idle CPUs as processes for long runs);
        the numbers do not depend on it.
    workers, scheduler, timeout : optional
        Run the chunks on a local Dask cluster of ``workers`` processes, or on the
        scheduler at ``scheduler`` (waiting ``timeout`` seconds); same numbers.
    keep_paths : int
        Trajectories of this many paths kept in ``simulation.samples``.
    progress : bool
        A progress bar on standard error.
    run : Run, optional
        Instead of ``paths`` .. ``key``, ``form`` and ``keep_paths``: an
        :class:`eavesguard.Run`, in place of the spec's ``[simulation]`` (its ``key``,
        ``h`` and ``kappa`` left ``None`` take the spec's; ``burn_in`` left ``None``
        is 0).  ``simulation.run`` of the result is the run as it ran.
    execution : Execution, optional
        Instead of ``processes``, ``workers``, ``scheduler``, ``timeout``,
        ``progress`` and ``loop``: an :class:`eavesguard.Execution`.
    loop : {"auto", "compiled", "numpy"}, optional
        The step loop (``Execution.loop``): ``"numpy"`` is the reference, ``"compiled"``
        the numba kernels (the same bits, a weight ``W`` included); ``"auto"`` (default)
        compiled for long runs.

    Returns
    -------
    SimulateResult

    References
    ----------
    .. [1] M. J. Crimson, J. M. Kennedy and D. E. Quevedo, "Remote State Estimation with
       Privacy Against Active Eavesdroppers", arXiv:2211.13411, 2022,
       doi:10.48550/arXiv.2211.13411.
    .. [2] docs/theory.md §6: randomness, streams and seeds of the Monte Carlo.

    Examples
    --------
    >>> import eavesguard as eg
    >>> s = eg.simulate(eg.Spec.from_toml(None), paths=1000, steps=300, burn_in=100, seed=1)
    >>> s.J_inside_ci, s.J_e_inside_ci
    (True, True)
    """
    from eavesguard.models.expectations.steady import steady_state
    from eavesguard.models.montecarlo.engine import run_of_spec, simulate_spec
    from eavesguard.reports.progress import progress_bar

    spec = _spec(spec)
    channel_api(spec.channel).check_weight(spec)
    stable = spec.plant.stable  # a multi-plant spec is refused here, before its run
    execution = settings(Execution, execution, "execution", processes=processes,
                         workers=workers, scheduler=scheduler, timeout=timeout,
                         progress=progress, loop=loop)
    run = run_of_spec(spec, run, paths=paths, steps=steps, seed=seed,
                      attack_time=attack_time, detector=detector, burn_in=burn_in, key=key,
                      form=form, keep_paths=keep_paths)
    if not stable:  # errors by their recursions, from the switch (§13)
        if execution.loop != "auto":
            raise SpecError(f"loop {execution.loop!r} (--loop) chooses the step loop of a "
                            "stable plant's Monte Carlo; an unstable plant is simulated by "
                            "its error recursions, which have no other loop: leave it at auto")
        return simulate_unstable_spec(spec, mu=mu, paths=run.paths, steps=run.steps,
                                      seed=run.seed, burn_in=run.burn_in, key=run.key)
    h = run.h if run.h is not None else _designed_h(spec, run.detector)
    n = spec.plant.n
    reserve = 4 * 8 * n * n * run.steps if run.detector == DetectorKind.KNOWN else 0  # trajectory
    with _mapper(execution.workers, execution.scheduler, execution.timeout) as mapper, \
            progress_bar("eavesguard simulate", enabled=bool(execution.progress)) as bar:
        r = simulate_spec(spec, mu=mu, run=dataclasses.replace(run, h=h), mapper=mapper,
                          execution=dataclasses.replace(
                              execution, progress=bar,
                              memory_reserve=execution.memory_reserve + reserve))
    ss = steady_state(spec.plant, spec.encoding.noise)
    return channel_api(spec.channel).simulation_references(spec, r, ss, h)


def study(spec: Spec, *, gamma_bar: Any = None, gamma_e: Any = None, out: str | Path | None = None,
          workers: int | None = None, scheduler: str | None = None, timeout: float = 10.0,
          progress: bool = False) -> StudyRun:
    """Design ``mu`` over a ``(gamma_bar, gamma_e)`` grid, in-process or on Dask.

    Parameters
    ----------
    spec : Spec
        A single-plant spec.
    gamma_bar, gamma_e : array_like or str, optional
        Grid axes (arrays, or ``"LO:HI:N"``); default: 21 points over the spec's
        interval (required when the spec gives a single value).
    out : path, optional
        Also write heatmaps, ``report.md``, ``report.html`` and ``data.json`` there.
    workers : int, optional
        Run on a local Dask cluster of this many worker processes.
    scheduler : str, optional
        Run on the Dask scheduler at this address.
    timeout : float
        Seconds to wait for the scheduler.
    progress : bool
        A progress bar on standard error.

    Returns
    -------
    StudyRun

    References
    ----------
    .. [1] M. J. Crimson, J. M. Kennedy and D. E. Quevedo, "Remote State Estimation with
       Privacy Against Active Eavesdroppers", arXiv:2211.13411, 2022,
       doi:10.48550/arXiv.2211.13411.
    .. [2] docs/theory.md §2: the model, its design problem and channel intervals.

    Examples
    --------
    >>> import eavesguard as eg
    >>> st = eg.study(eg.Spec.from_toml(None), gamma_bar="0.3:0.9:3", gamma_e="0.1:0.9:3")
    >>> print(st)
    study of plant paper: 3 x 3 grid, feasible cells 66.7%, on in-process
    >>> st.study.mu.shape
    (3, 3)
    """
    from eavesguard.design.studies.channel_grid import max_workers, run_study
    from eavesguard.reports.document.studies import channel_box, write_study
    from eavesguard.reports.progress import progress_bar
    from eavesguard.reports.render.folder import check_out

    spec = _spec(spec)
    channel_api(spec.channel).check_weight(spec)
    spec.channel.require_iid("eavesguard study without --burst")
    axes = [_axis(v, spec, name) for v, name in ((gamma_bar, "gamma_bar"), (gamma_e, "gamma_e"))]
    if workers is not None and not 1 <= as_positive_int(workers, "workers") <= max_workers():
        raise SpecError(f"workers must be at most {max_workers()} (4 x the CPUs, at most 64); "
                        f"got {workers}: use fewer workers, or a scheduler for a larger cluster")
    if not timeout > 0:
        raise SpecError(f"timeout must be positive; got {timeout}")
    if out is not None:
        check_out(out)  # fail before the computation, not after (a path, a free folder)
    with progress_bar("eavesguard study", enabled=progress) as bar:
        result = run_study(spec.plant, gamma_bar=axes[0], gamma_e=axes[1],
                           gamma=spec.channel.interval("gamma").hi, design=spec.design,
                           noise=spec.encoding.noise, workers=workers, scheduler=scheduler,
                           timeout=timeout, progress=bar)
    if out is not None:
        write_study(out, result, spec)
    return StudyRun(study=result, source=spec.source, out=None if out is None else Path(out),
                    channel_box=channel_box(spec.channel))


def burst_study(spec: Spec, *, bursts: Any, out: str | Path | None = None) -> Any:
    """Design ``mu`` over mean burst lengths of the user's channel at a fixed average loss
    (docs/theory.md §10.6); ``eavesguard study SPEC --burst LO:HI:N [--out DIR]``.

    Parameters
    ----------
    spec : Spec
        A single-plant spec whose ``channel.gamma_bar`` is a Gilbert-Elliott chain.
    bursts : array_like or str
        Mean burst lengths in steps, or ``"LO:HI:N"``.
    out : path, optional
        Also write the folder of the sweep (``report.html``, ``report.md``, ``data.json``,
        ``figures/bursts.png``), atomically, as :func:`study` does.

    Returns
    -------
    eavesguard.design.studies.burst_sweep.BurstSweep

    References
    ----------
    .. [1] M. J. Crimson, J. M. Kennedy and D. E. Quevedo, "Remote State Estimation with
       Privacy Against Active Eavesdroppers", arXiv:2211.13411, 2022,
       doi:10.48550/arXiv.2211.13411.
    .. [2] docs/theory.md §10.6: the burst sweep.

    Examples
    --------
    >>> import eavesguard as eg
    >>> sweep = eg.burst_study(eg.Spec.from_toml("examples/bursty.toml"), bursts="1:6:3")
    >>> [round(p.burst, 1) for p in sweep.points]
    [1.0, 3.5, 6.0]
    """
    from eavesguard.design.studies.burst_sweep import burst_sweep
    from eavesguard.reports.render.folder import check_out

    spec = _spec(spec)
    if out is not None:
        check_out(out)  # before the computation
    channel_api(spec.channel).check_weight(spec)
    if isinstance(bursts, str):
        parts = bursts.split(":")
        try:
            lo, hi, num = float(parts[0]), float(parts[1]), int(parts[2])
        except (ValueError, IndexError):
            raise SpecError(f"burst lengths must be LO:HI:N (steps, N >= 2); got {bursts!r}"
                            ) from None
        if len(parts) != 3 or not (1.0 <= lo < hi and num >= 2):
            raise SpecError(f"burst lengths must be LO:HI:N with 1 <= LO < HI and N >= 2; got "
                            f"{bursts!r}")
        bursts = np.linspace(lo, hi, num)
    sweep = burst_sweep(spec.plant, spec.channel, spec.design, bursts=np.asarray(bursts, float),
                        noise=spec.encoding.noise)
    if out is not None:
        from eavesguard.reports.document.studies import write_burst_study

        write_burst_study(out, sweep, spec)
    return sweep


def _axis(value: Any, spec: Spec, name: str) -> np.ndarray:
    """A grid axis: ``"LO:HI:N"``, an array, or 21 points over the spec's interval."""
    from eavesguard.design.studies.channel_grid import parse_grid
    from eavesguard.models.system.channels import Interval

    if isinstance(value, str):
        return parse_grid(value, name)
    if value is not None:
        return np.asarray(value, dtype=float)
    spec_value = getattr(spec.channel, name)
    if isinstance(spec_value, Interval):
        return spec_value.grid(21)
    raise SpecError(f"{name} LO:HI:N is required: the spec's channel.{name} is a single value "
                    f"({spec_value:g}), not an interval")


def reproduce(out: str | Path, *, paths: int = 2000, seed: int = 779,
              progress: bool = False) -> ReproduceResult:
    """Reproduce every number the paper prints (paper vs computed) into the folder ``out``.

    Parameters
    ----------
    out : path
        Output folder: ``report.html``, ``report.md``, ``data.json``, ``figures/``.
    paths : int
        Sampled paths of the detection rows (at least 10).
    seed : int
        Root seed.
    progress : bool
        A progress bar on standard error, one step per computation.

    Returns
    -------
    ReproduceResult

    References
    ----------
    .. [1] M. J. Crimson, J. M. Kennedy and D. E. Quevedo, "Remote State Estimation with
       Privacy Against Active Eavesdroppers", arXiv:2211.13411, 2022,
       doi:10.48550/arXiv.2211.13411.
    .. [2] docs/theory.md §4: the numbers printed in the paper, and where they differ.

    Examples
    --------
    >>> import eavesguard as eg, tempfile  # doctest: +SKIP
    >>> rep = eg.reproduce(tempfile.mkdtemp() + "/paper", paths=100)  # doctest: +SKIP
    >>> rep.reproduction.row("trace_P_open_loop").agrees  # doctest: +SKIP
    True

    (Skipped here: it takes half a minute; the same example runs in docs/api.md's doctests.)
    """
    from eavesguard.design.threshold.design import MAX_PATHS as _MAX_PATHS
    from eavesguard.reports.paper.reproduce import (
        ReproduceOptions,
        reproduce_values,
        write_reproduction,
    )
    from eavesguard.reports.progress import progress_bar
    from eavesguard.reports.render.folder import check_out

    check_out(out)  # before the computation: a path, and a folder it may write
    options = ReproduceOptions(paths=as_positive_int(paths, "paths", minimum=10,
                                                     maximum=_MAX_PATHS),
                               seed=as_positive_int(seed, "seed", minimum=0))
    with progress_bar("eavesguard reproduce", enabled=progress) as bar:
        rep = reproduce_values(options, progress=bar)
        write_reproduction(out, rep)
    return ReproduceResult(reproduction=rep, out=Path(out))
