"""The settings of one run, as two objects every layer accepts: :class:`Run` and :class:`Execution`.

A Monte Carlo run (:func:`eavesguard.simulate`, :func:`models.montecarlo.engine.simulate`)
and an attack table (:func:`eavesguard.attack`,
:func:`models.eavesdroppers.table.simulate_attack`) are described by *what* is computed,
a :class:`Run` (paths, steps, seed, burn-in, attack time, detector, key, ...), and by *where
and how* it is computed, an :class:`Execution` (processes, threads, a Dask cluster, chunk
size, memory reserve, progress).  The numbers depend on the :class:`Run` only: the same
run gives the same bits on every :class:`Execution` (docs/theory.md §6).

Both are frozen dataclasses validated once, when they are built, with the one-line
messages of :mod:`models.base.validation`; the layers below take them as they are.  The
keyword arguments of the public functions build them, so ``eg.simulate(spec, paths=100)``
and ``eg.simulate(spec, run=eg.Run(paths=100, ...))`` are the same call.

The default number of worker processes lives here, in one function,
:func:`default_processes`, used by every command through :meth:`Execution.processes_for`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, fields
from typing import Any

from eavesguard.models.base.choices import DetectorKind, Form, Sensor
from eavesguard.models.base.errors import SpecError, SpecTypeError
from eavesguard.models.base.executors import available_cpus, check_cluster_args, idle_cpus
from eavesguard.models.base.validation import as_choice, as_positive_int, as_probability, present

__all__ = ["Run", "Execution", "RunView", "LOOPS", "default_processes", "auto_processes",
           "auto_threads", "AUTO_PROCESSES_WORK", "AUTO_THREADS_WORK", "settings"]

#: Runs of at least this many path-steps use every CPU when ``processes`` is not given
#: (about 1.5 s in one process of the numpy loops; starting the workers costs about 0.5 s).
AUTO_PROCESSES_WORK = 2 * 10**7
#: Runs of the compiled step loop of ``simulate`` of at least this many path-steps use a
#: thread per idle CPU when neither ``processes`` nor ``threads`` is given: its kernels and
#: numpy's generators release the GIL, threads start at once (a worker process loads numba,
#: about 0.7 CPU-s), and measuring the idle CPUs takes 50 ms (benchmarks/montecarlo.md).
AUTO_THREADS_WORK = 10**7
#: The step loops of ``simulate`` (:attr:`Execution.loop`).
LOOPS = ("auto", "compiled", "numpy")


def default_processes(paths: int, steps: int, work: int = AUTO_PROCESSES_WORK) -> int:
    """Worker processes of a run when none are given: every CPU for a long run, else 1.

    The one rule of every command (``simulate`` and ``attack``): a run of at least
    ``work`` path-steps (:data:`AUTO_PROCESSES_WORK`) uses
    :func:`models.base.executors.available_cpus` processes (starting them costs about
    half a second, benchmarks/montecarlo.md); a shorter one stays in this process.

    Examples
    --------
    >>> default_processes(10_000, 1_000)
    1
    """
    return available_cpus() if paths * steps >= work else 1


def auto_processes(paths: int, steps: int, work: int = AUTO_PROCESSES_WORK) -> int:
    """The processes of a run when ``processes`` is not given: the one rule of every
    command (``simulate`` and ``attack``, :meth:`Execution.processes_for`).

    :func:`default_processes`, but at most the CPUs found idle over 50 ms
    (:func:`models.base.executors.idle_cpus`, rounded; at least 1): with another job
    on one of two cores the run stays in this process, which is then faster than two
    (benchmarks/montecarlo.md).  The processes share the chunks as they go
    (:func:`models.base.executors.shared_map`), so a worker that starts late takes
    fewer of them.

    Examples
    --------
    >>> auto_processes(10_000, 1_000)
    1
    """
    most = default_processes(paths, steps, work)
    return most if most == 1 else max(1, min(most, int(idle_cpus() + 0.5)))


def auto_threads(paths: int, steps: int, work: int = AUTO_THREADS_WORK) -> int:
    """The threads of a compiled-loop run when neither ``processes`` nor ``threads`` is
    given: one per CPU found idle over 50 ms (at least 1; a CPU counts from 0.7 idle, as a
    thread sharing a busy core slows the run) for a run of at least
    ``work`` path-steps (:data:`AUTO_THREADS_WORK`), else 1.

    The run measures this while its first thread already works (its own CPU time counts
    as idle, :func:`models.base.executors.idle_cpus`).  With another job on one of two
    cores the run keeps one thread, which is then as fast as two
    (benchmarks/montecarlo.md).

    Examples
    --------
    >>> auto_threads(1_000, 1_000)
    1
    """
    if paths * steps < work:
        return 1
    return max(1, min(available_cpus(), int(idle_cpus() + 0.3)))


def _optional(value: Any, check: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
    return None if value is None else check(value, *args, **kwargs)


@dataclass(frozen=True)
class Run:
    """What one run computes: its size, seed, time line, detector and key.

    Validated when built (each bad value raises one
    :class:`~models.base.errors.SpecError` or :class:`~models.base.errors.SpecTypeError`
    naming the field); the choices are stored as their enum members.

    Parameters
    ----------
    paths, steps : int
        Independent paths (``>= 1``) and steps per path ``k = 0 .. steps-1``.
    seed : int
        Root of the ``SeedSequence`` of the random numbers (and of the key when
        ``key`` is ``None``).
    burn_in : int or None
        Steps left out of the steady-state averages, ``< steps``.  ``None``: the
        command's default (0 for :func:`models.montecarlo.engine.simulate`, the
        settling time of the labelled floor for an attack table with decoys).
    attack_time : int
        First attacked step ``Lambda`` (the attack table switches at step 0).
    detector : {"known", "shiryaev"}
        Alarm at ``attack_time``, or raised by the Shiryaev detector (eq:stop) with
        threshold ``h`` and prior rate ``kappa`` (docs/theory.md §3).
    h, kappa : float or None
        The Shiryaev detector's threshold and prior rate, in ``(0, 1)``; ``None``:
        the spec's (``[detector]``).
    sensor : {"steady", "time-varying"}
        The sensor's filter.
    form : {"auto", "direct", "innovation"}
        Plant side of the Monte Carlo (docs/theory.md §2, fact 6); a result holds the
        form that ran.
    keep_paths : int
        Trajectories of the first ``keep_paths`` paths kept (``<= paths``).
    key : str or bytes or None
        Indicator key (hex or bytes), ``"random"`` for a fresh one, ``None``: the
        spec's, else derived from ``seed``.  Never printed (``repr``) nor written to
        JSON.

    References
    ----------
    .. [1] M. J. Crimson, J. M. Kennedy and D. E. Quevedo, "Remote State Estimation with
       Privacy Against Active Eavesdroppers", arXiv:2211.13411, 2022,
       doi:10.48550/arXiv.2211.13411.
    .. [2] docs/theory.md §6: randomness, streams and seeds of the Monte Carlo.

    Examples
    --------
    >>> Run(paths=100, steps=50, burn_in=10).steps
    50
    >>> Run(paths=0)
    Traceback (most recent call last):
    ...
    eavesguard.models.base.errors.SpecError: paths must be an integer >= 1; got 0
    """

    paths: int = 10_000
    steps: int = 1_000
    seed: int = 0
    burn_in: int | None = None
    attack_time: int = 0
    detector: str = DetectorKind.KNOWN
    h: float | None = None
    kappa: float | None = None
    sensor: str = Sensor.STEADY
    form: str = Form.AUTO
    keep_paths: int = 0
    key: str | bytes | None = field(default=None, repr=False, metadata={"json": False})

    def __post_init__(self) -> None:
        checked = {
            "paths": as_positive_int(self.paths, "paths"),
            "steps": as_positive_int(self.steps, "steps"),
            "seed": as_positive_int(self.seed, "seed", minimum=0),
            "burn_in": _optional(self.burn_in, as_positive_int, "burn_in", minimum=0),
            "attack_time": as_positive_int(self.attack_time, "attack_time", minimum=0),
            "detector": as_choice(self.detector, "detector", DetectorKind),
            "h": _optional(self.h, as_probability, "h"),
            "kappa": _optional(self.kappa, as_probability, "kappa"),
            "sensor": as_choice(self.sensor, "sensor", Sensor),
            "form": as_choice(self.form, "form", Form),
            "keep_paths": as_positive_int(self.keep_paths, "keep_paths", minimum=0),
        }
        if checked["burn_in"] is not None and checked["burn_in"] >= checked["steps"]:
            raise SpecError(f"burn_in must be shorter than the run: got burn_in = "
                            f"{checked['burn_in']}, steps = {checked['steps']}; lower burn_in "
                            "or run more steps")
        if checked["keep_paths"] > checked["paths"]:
            raise SpecError(f"keep_paths must be at most paths = {checked['paths']}; got "
                            f"{checked['keep_paths']}")
        if self.key is not None and (isinstance(self.key, bool)
                                     or not isinstance(self.key, (str, bytes))):
            raise SpecTypeError(f"key must be a hex string, bytes or 'random'; got "
                                f"{type(self.key).__name__}")
        for name, value in checked.items():
            object.__setattr__(self, name, value)

    @classmethod
    def from_simulation(cls, simulation: Any, **settings: Any) -> Run:
        """The run of a spec's ``[simulation]`` section (a
        :class:`~models.system.spec.SimulationSpec`), with ``settings`` for the other
        fields (``key``, ``h``, ``kappa``, ``form``, ``keep_paths``)."""
        own = {f: getattr(simulation, f) for f in ("paths", "steps", "seed", "burn_in",
                                                   "attack_time", "detector", "sensor")}
        return cls(**{**own, **settings})

    def to_dict(self) -> dict[str, Any]:
        """The fields as plain values, without the key."""
        return {f.name: getattr(self, f.name) for f in fields(self)
                if f.metadata.get("json", True)}


@dataclass(frozen=True)
class Execution:
    """Where and how a run is computed; the numbers never depend on it.

    Parameters
    ----------
    processes : int or None
        Worker processes on this machine; ``None``: :func:`default_processes`
        (see :meth:`processes_for`).  A script using processes must guard its entry
        point with ``if __name__ == "__main__":``.
    threads : int or None
        Threads of this process running chunks at once (the Monte Carlo engine's
        ``workers``); ``None``: 1, except on the compiled loop of ``simulate`` with
        ``processes`` not given, where :func:`auto_threads` (see :meth:`threads_for`).
    workers : int or None
        A local Dask cluster of this many worker processes (the API's ``workers``).
    scheduler : str or None
        The address of a running Dask scheduler instead (not with ``workers``).
    timeout : float
        Seconds to wait for the Dask cluster, in ``(0, 86400]``.
    chunk_paths : int or None
        Paths per chunk of the Monte Carlo (rounded up to whole blocks); memory
        grows with it; ``None``: the engine's default.
    memory_reserve : int
        Bytes the caller needs besides the run, counted against the memory limit.
    progress : bool or callable
        A progress bar on standard error (``True``, the API), or a callback
        ``progress(done, total)`` (the models layer).
    loop : {"auto", "compiled", "numpy"}
        The step loop of ``simulate``: the numpy reference, the compiled kernels
        (numba; the same draws and bits, weighted errors ``W`` included), or ``"auto"``
        (default): compiled for runs long enough to repay loading numba.

    References
    ----------
    .. [1] M. J. Crimson, J. M. Kennedy and D. E. Quevedo, "Remote State Estimation with
       Privacy Against Active Eavesdroppers", arXiv:2211.13411, 2022,
       doi:10.48550/arXiv.2211.13411.
    .. [2] docs/theory.md §6: randomness, streams and seeds (where the chunks run does
       not change a result).

    Examples
    --------
    >>> Execution(processes=2).processes_for(paths=10, steps=10)
    2
    >>> Execution(timeout=0)
    Traceback (most recent call last):
    ...
    eavesguard.models.base.errors.SpecError: the Dask timeout must be a finite number of \
seconds above 0; got 0 (e.g. --timeout 30)
    """

    processes: int | None = None
    threads: int | None = None
    workers: int | None = None
    scheduler: str | None = None
    timeout: float = 10.0
    chunk_paths: int | None = None
    memory_reserve: int = 0
    progress: bool | Callable[[int, int], None] = False
    loop: str = "auto"

    def __post_init__(self) -> None:
        checked = {
            "processes": _optional(self.processes, as_positive_int, "processes"),
            "threads": _optional(self.threads, as_positive_int, "threads"),
            "chunk_paths": _optional(self.chunk_paths, as_positive_int, "chunk_paths"),
            "memory_reserve": as_positive_int(self.memory_reserve, "memory_reserve",
                                              minimum=0),
        }
        if self.scheduler is not None and not isinstance(self.scheduler, str):
            raise SpecTypeError(f"scheduler must be an address (a string); got "
                                f"{type(self.scheduler).__name__}")
        checked["timeout"] = check_cluster_args(workers=self.workers, scheduler=self.scheduler,
                                                timeout=self.timeout)
        if not isinstance(self.loop, str) or self.loop not in LOOPS:
            raise SpecError(f"loop must be one of {', '.join(LOOPS)}; got {self.loop!r}")
        if not (isinstance(self.progress, bool) or callable(self.progress)):
            raise SpecTypeError(f"progress must be True, False or a callable "
                                f"progress(done, total); got {type(self.progress).__name__}")
        for name, value in checked.items():
            object.__setattr__(self, name, value)

    def processes_for(self, paths: int, steps: int, work: int = AUTO_PROCESSES_WORK) -> int:
        """The worker processes of a run of ``paths x steps``: the given ``processes``,
        else :func:`auto_processes` (every idle CPU from ``work`` path-steps)."""
        if self.processes is not None:
            return self.processes
        return auto_processes(paths, steps, work)

    def threads_for(self, paths: int, steps: int, *, compiled: bool) -> int | None:
        """The threads of a run of ``paths x steps``: the given ``threads``; else, on the
        compiled loop with ``processes`` not given, ``None`` for a run of at least
        :data:`AUTO_THREADS_WORK` path-steps (:func:`auto_threads` decides while the
        run starts, :func:`models.base.executors.elastic_map`); else 1."""
        if self.threads is not None:
            return self.threads
        if compiled and self.processes is None and paths * steps >= AUTO_THREADS_WORK:
            return None
        return 1

    def to_dict(self) -> dict[str, Any]:
        """The fields as plain values (a progress callback as ``True``)."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["progress"] = bool(out["progress"])
        return out


class RunView:
    """The fields of a :class:`Run` held as ``run``, as read-only attributes.

    A base of the objects that held these fields themselves before they held a
    ``Run`` (:class:`models.montecarlo.loop.LoopConfig`,
    :class:`models.montecarlo.result.SimulationResult`,
    :class:`models.eavesdroppers.table.AttackTable`), so that ``result.paths`` still
    reads ``result.run.paths``.
    """

    run: Run

    @property
    def paths(self) -> int:
        """``run.paths``."""
        return self.run.paths

    @property
    def steps(self) -> int:
        """``run.steps``."""
        return self.run.steps

    @property
    def seed(self) -> int:
        """``run.seed``."""
        return self.run.seed

    @property
    def burn_in(self) -> int:
        """``run.burn_in``, set once the run is prepared."""
        return present(self.run.burn_in, "burn_in of a prepared run")

    @property
    def attack_time(self) -> int:
        """``run.attack_time``."""
        return self.run.attack_time

    @property
    def detector(self) -> str:
        """``run.detector``."""
        return self.run.detector

    @property
    def h(self) -> float | None:
        """``run.h``."""
        return self.run.h

    @property
    def kappa(self) -> float | None:
        """``run.kappa``."""
        return self.run.kappa

    @property
    def sensor(self) -> str:
        """``run.sensor``."""
        return self.run.sensor

    @property
    def form(self) -> str:
        """``run.form`` (``"direct"`` or ``"innovation"`` once the run is prepared)."""
        return self.run.form

    @property
    def keep_paths(self) -> int:
        """``run.keep_paths``."""
        return self.run.keep_paths


def settings(cls: type, given: Any, what: str, **keywords: Any) -> Any:
    """``given`` (a :class:`Run` or :class:`Execution`), or one built from ``keywords``.

    The public functions take either the object (``run=``, ``execution=``) or its
    fields as keywords; a keyword left ``None`` takes the field's default.

    Raises
    ------
    SpecTypeError
        ``given`` is not a ``cls``.
    SpecError
        Both the object and some of its keywords were given.
    """
    if given is None:
        return cls(**{k: v for k, v in keywords.items() if v is not None})
    if not isinstance(given, cls):
        raise SpecTypeError(f"{what} must be an eavesguard.{cls.__name__}; got "
                            f"{type(given).__name__}")
    both = sorted(k for k, v in keywords.items() if v is not None)
    if both:
        raise SpecError(f"give {what}= or the keyword(s) {', '.join(both)}, not both (the "
                        f"{cls.__name__} holds them)")
    return given
