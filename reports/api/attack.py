"""``eavesguard.attack(spec, ...)``: the attack table of a spec (docs/theory.md §5).

The Python face of ``eavesguard attack``, in the pattern of :mod:`reports.api.commands`
(a :class:`~eavesguard.Spec` in, a result whose ``to_dict()`` is built from its
fields and is exactly the command's ``--json``): reads the defaults from the
spec (``[simulation]`` sizes and seed, ``[encoding]`` mu, decoys and key,
``[channel]`` gamma_e and gamma_bar) and runs
:func:`eavesguard.models.eavesdroppers.table.simulate_attack`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

from eavesguard.models.base.records import record_dict
from eavesguard.models.base.run import Execution, Run, settings
from eavesguard.models.eavesdroppers.table import AttackTable
from eavesguard.models.system.spec import Spec
from eavesguard.reports.api import tables as _tables
from eavesguard.reports.api.commands import _mapper, _spec
from eavesguard.reports.api.display import Display
from eavesguard.reports.api.tables import Table

__all__ = ["AttackResult", "UnstableAttackResult", "attack", "default_noises",
           "unstable_attack"]

#: Said with every table: which guarantee each number carries.
GUARANTEES = (
    "naive: the paper's eavesdropper, which trusts every packet (the J_e of the other "
    "commands)",
    "mmse and the other rows: eavesdroppers who know the scheme but not the key, measured "
    "by Monte Carlo on the same paths",
    "L_lab (decoy columns): the certified floor, the exact error of the labelled "
    "eavesdropper (the 'tracks' row: told each received packet's track and the branch point, "
    "not which track is real), below every eavesdropper without the key (proved: the tracks "
    "are exchangeable); the measured averages are compared with L_lab averaged over the same "
    "steps after the switch",
    "L_K (decoy columns): the weaker full-information floor (an eavesdropper seeing every "
    "track at every step, labelled); also proved, much looser",
)
_DECOY_MMSE_NOTE = ("decoy columns: the mmse row keeps the heaviest sets of track "
                    "assignments (hypotheses kept, above); dropping sets only raises its error, "
                    "so the exact MMSE error lies in the bracket [L_lab, mmse]")
#: Said when the plant has an error weight (docs/theory.md §11.3, §5.3).
WEIGHT_NOTE = ("error weight W: every error, J, oracle, tr P_OP and floor of the table is "
               "tr(W E[e e']) (each path's |F e|^2 with F'F = W); the eavesdroppers' estimates "
               "do not depend on W, and L_lab stays their floor")
_GATE_NOTE = ("gated, lr-gated: the threshold with the least error on the pilot (the first "
              "block of paths, shorter), then measured on all the paths")


@dataclass(frozen=True, repr=False)
class AttackResult(Display):
    """The attack table of one spec, with where its inputs came from.

    Attributes
    ----------
    table : AttackTable
        Cells, ``J``, oracle, certificates (:mod:`eavesguard.models.eavesdroppers.table`).
    source : str
        The spec's origin.
    plant : str
        Plant name.
    key_source : str
        ``"given"``, ``"spec"`` (``encoding.key``), ``"derived from seed"`` or
        ``"random"`` (then ``key_hex`` repeats the table).
    key_hex : str or None
        The key of a ``"random"`` run (a study key, not a deployed one).
    notes : tuple of str
        The guarantees and the limits of the rows.

    References
    ----------
    .. [1] M. J. Crimson, J. M. Kennedy and D. E. Quevedo, "Remote State Estimation with
       Privacy Against Active Eavesdroppers", arXiv:2211.13411, 2022,
       doi:10.48550/arXiv.2211.13411.
    .. [2] docs/theory.md §5: eavesdroppers who know the scheme.

    Examples
    --------
    >>> import eavesguard as eg
    >>> r = eg.attack(eg.Spec.from_toml(None), noises=["paper"], eavesdroppers=["naive"],
    ...               paths=64, steps=40, burn_in=10, seed=1)
    >>> isinstance(r, eg.AttackResult), r.plant, r.key_source
    (True, 'paper', 'derived from seed')
    """

    table: AttackTable = field(metadata={"flatten": True})
    source: str
    plant: str
    key_source: str
    key_hex: str | None
    notes: tuple[str, ...]

    def tables(self) -> list[Table]:
        """``eavesguard attack``'s tables, one per noise."""
        return _tables.attack_tables(self)

    def __str__(self) -> str:
        return f"AttackResult({self.plant}: {self.table})"

    def to_dict(self) -> dict[str, Any]:
        """The table's fields (``trace_P_open_loop``, ``J``, ``cells``, ...) and the others."""
        return record_dict(self)


def default_noises(spec: Any) -> tuple[str, ...]:
    """``paper``, ``matched`` and ``decoy:K`` with ``K`` the spec's decoys or ``mu / (1 - mu)``."""
    enc = spec.encoding
    K = enc.decoys if enc.decoys else max(1, round(enc.mu / (1.0 - enc.mu)))
    return ("paper", "matched", f"decoy:{K}")


def attack(spec: Spec, *, noises: Any = None, eavesdroppers: Any = None,
           paths: int | None = None, steps: int | None = None, seed: int | None = None,
           burn_in: int | None = None, mu: float | None = None, key: str | None = None,
           window: int | None = None, hypotheses: int | None = None,
           processes: int | None = None, workers: int | None = None,
           progress: bool | None = None, scheduler: str | None = None,
           timeout: float | None = None, run: Run | None = None,
           execution: Execution | None = None) -> AttackResult:
    """Every eavesdropper against every encoding, for the spec's plant (docs/theory.md §5).

    Parameters
    ----------
    spec : Spec
        A single-plant spec.
    noises, eavesdroppers : sequence of str, optional
        Columns (default :func:`default_noises`) and rows (default all).
    paths, steps, seed : int, optional
        Monte Carlo size (default ``[simulation]``).
    burn_in : int, optional
        Steps after the switch left out of the averages.  Default: with decoy
        columns the settling time of the labelled floor
        (:func:`eavesguard.models.eavesdroppers.labelled.settling_steps`; a shorter
        one given is said in the notes), else ``simulation.burn_in`` (at most half
        the steps).
    mu : float, optional
        Noise share of the i.i.d. columns (default ``encoding.mu``).
    key : str, optional
        Indicator / track-choice key, hex, or ``"random"`` (default ``encoding.key``,
        else derived from the seed, :func:`eavesguard.models.system.indicator.resolve_key`).
    window : int, optional
        The mmse window (default: chosen on a pilot; for decoys with the sets,
        :func:`eavesguard.models.eavesdroppers.table.choose_decoy_sizes`).
    hypotheses : int, optional
        Sets kept by the decoy mmse filter (default: chosen on a pilot with the window).
    progress : bool
        A progress bar on standard error: the pilots, then the paths, weighted by
        their expected cost (the total is known from the start).
    processes : int, optional
        Worker processes on this machine (default: every CPU for long runs, the rule of
        ``simulate``, :func:`eavesguard.models.base.run.default_processes`); the same
        table.
    workers, scheduler, timeout : optional
        Run the tasks on a local Dask cluster of ``workers`` processes, or on the
        scheduler at ``scheduler`` (waiting ``timeout`` seconds, default 10); the same
        table.
    run : Run, optional
        Instead of ``paths``, ``steps``, ``seed``, ``burn_in`` and ``key``: an
        :class:`eavesguard.Run` (its fields other than these are not used); ``None``
        fields (``key``, ``burn_in``) take the spec's key and the default burn-in.
    execution : Execution, optional
        Instead of ``processes``, ``workers``, ``scheduler``, ``timeout`` and
        ``progress``: an :class:`eavesguard.Execution`.

    Returns
    -------
    AttackResult

    References
    ----------
    .. [1] M. J. Crimson, J. M. Kennedy and D. E. Quevedo, "Remote State Estimation with
       Privacy Against Active Eavesdroppers", arXiv:2211.13411, 2022,
       doi:10.48550/arXiv.2211.13411.
    .. [2] docs/theory.md §5: eavesdroppers who know the scheme.
    .. [3] docs/theory.md §5.3: the labelled floor.

    Examples
    --------
    >>> import eavesguard as eg
    >>> r = eg.attack(eg.Spec.from_toml(), noises=["paper"], eavesdroppers=["naive", "oracle"],
    ...               paths=64, steps=40, burn_in=10, key="ab" * 16)
    >>> round(r.table.cell("paper", "naive").ratio, 1) > 0
    True
    """
    from eavesguard.models.base.errors import SpecError
    from eavesguard.models.eavesdroppers.table import (
        as_names,
        check_attack_request,
        simulate_attack,
    )
    from eavesguard.models.expectations.steady import steady_state
    from eavesguard.models.system.indicator import resolve_key

    spec = _spec(spec)
    if spec.multi_plant:
        raise SpecError(f"attack simulates one plant; this spec has {len(spec.plants)} plants "
                        "([[plants]]): write a spec with the one [plant] to attack")
    execution = settings(Execution, execution, "execution", processes=processes,
                         workers=workers, scheduler=scheduler, timeout=timeout,
                         progress=progress)
    run = _attack_run(spec, run, paths=paths, steps=steps, seed=seed, burn_in=burn_in,
                      key=key)
    if not spec.plant.stable:  # no P_OP: errors against s up to the horizon (§13)
        spec.channel.require_iid("eavesguard attack on an unstable plant")
        return unstable_attack(spec, paths=run.paths, seed=run.seed, mu=mu, key=run.key)
    sim, enc = spec.simulation, spec.encoding
    mu = enc.mu if mu is None else mu
    names = as_names(noises, "noises") if noises is not None else None
    if mu is None and not (names and all(n.startswith("decoy:") for n in names)):
        what = ("the channel is given as intervals, so mu is designed ('eavesguard design' "
                "prints it)" if spec.channel.is_interval else "the spec gives no encoding.mu")
        raise SpecError("attack needs the noise share mu of the paper and matched columns, and "
                        f"{what}: set encoding.mu in the spec, pass mu (--mu), or ask only for "
                        "decoy:K columns (--noise decoy:K)")
    if run.key is None and enc.key is not None:
        raw, key_source = resolve_key(enc.key, run.seed)[0], "spec"
    else:
        raw, key_source = resolve_key(run.key, run.seed)
    names = names or default_noises(spec if enc.mu is not None else _with_mu(spec, mu))
    if run.burn_in is None and not any(n.startswith("decoy") for n in names):
        run = replace(run, burn_in=min(sim.burn_in, run.steps // 2))  # decoys: the settling
    run = replace(run, key=raw)
    ch = spec.channel.nominal()
    chains = ch.loss_chains()  # Gilbert-Elliott: (user before, user under attack, eaves)
    gamma_bar = ch.gamma_bar if chains is None else chains[1]
    ss = steady_state(spec.plant)
    check_attack_request(ss, gamma_e=ch.gamma_e, gamma_bar=gamma_bar, mu=mu, noises=names,
                         eavesdroppers=eavesdroppers, window=window, hypotheses=hypotheses,
                         concurrent=execution.workers or 1, run=run,
                         execution=execution)  # refused before a cluster starts
    from eavesguard.reports.progress import progress_bar

    with _mapper(execution.workers, execution.scheduler, execution.timeout) as mapper, \
            progress_bar("eavesguard attack", enabled=bool(execution.progress),
                         counts=False) as bar:
        table = simulate_attack(ss, gamma_e=ch.gamma_e, gamma_bar=gamma_bar, mu=mu,
                                noises=names, eavesdroppers=eavesdroppers, window=window,
                                hypotheses=hypotheses, mapper=mapper, run=run,
                                execution=replace(execution, progress=bar))
    notes = GUARANTEES + ((_DECOY_MMSE_NOTE,) if any(
        n.startswith("decoy") for n in table.noises)
        and "mmse" in table.eavesdroppers else ())
    if {"gated", "lr-gated"} & set(table.eavesdroppers):
        notes += (_GATE_NOTE,)
    if table.settling_burn_in is not None and table.burn_in < table.settling_burn_in:
        notes += (f"burn-in {table.burn_in} is shorter than the settling time of the labelled "
                  f"floor ({table.settling_burn_in} steps after the switch, where L_lab(s) is "
                  "within 1 % of its limit): the averages include the transient, and are "
                  "compared with L_lab averaged over the same steps, not with its steady value",)
    if spec.channel.is_interval:
        notes += ("the channel is given as intervals: the table uses their nominal values",)
    if spec.plant.W is not None:
        notes += (WEIGHT_NOTE,)
    return AttackResult(table=table, source=spec.source, plant=spec.plant.name,
                        key_source=str(key_source),
                        key_hex=raw.hex() if key_source == "random" else None, notes=notes)


def _with_mu(spec, mu):
    return replace(spec, encoding=replace(spec.encoding, mu=mu))


def _attack_run(spec: Spec, run: Run | None, **keywords: Any) -> Run:
    """The :class:`Run` of an attack: ``run``, or the keywords over ``[simulation]``
    (``burn_in`` and ``key`` stay ``None`` unless given: chosen later)."""
    if run is not None:
        return settings(Run, run, "run", **keywords)
    sim = spec.simulation
    own = {k: getattr(sim, k) if keywords[k] is None else keywords[k]
           for k in ("paths", "steps", "seed")}
    return Run(**own, burn_in=keywords["burn_in"], key=keywords["key"])


#: Said with every table of an unstable plant (docs/theory.md §13).
UNSTABLE_GUARANTEES = (
    "naive: trusts every packet; its error grows like the state whatever the packets, so its "
    "'confidentiality' is meaningless",
    "mmse (i.i.d. noise): knows the scheme, not the key; measured, and it approaches the "
    "oracle (told u_k) as the state grows: i.i.d. noise gives no lasting privacy when the "
    "oracle stays bounded",
    "L_lab(s) (decoy column): a floor for every eavesdropper without the key, proved; it grows "
    "like rho(A)^(2s)",
)


@dataclass(frozen=True)
class UnstableAttackResult:
    """The attack table of a spec with an unstable plant (docs/theory.md §13).

    Attributes
    ----------
    table : UnstableAttackTable
        Rows against ``s = 1 .. T`` (:mod:`eavesguard.models.eavesdroppers.unstable_table`).
    source, plant, key_source : str
        As for :class:`AttackResult`.
    J : float or None
        The user's steady error at the i.i.d. column's ``mu`` (``None``: it diverges).
    notes : tuple of str
    """

    table: Any
    source: str
    plant: str
    key_source: str
    J: float | None
    notes: tuple[str, ...]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (the table's fields at the top level)."""
        return {**self.table.to_dict(), "source": self.source, "key_source": self.key_source,
                "J": self.J, "notes": list(self.notes)}


def unstable_attack(spec: Spec, *, paths: int | None = None, seed: int | None = None,
                    mu: float | None = None, key: str | None = None) -> UnstableAttackResult:
    """The attack table of an unstable plant up to ``[design] horizon`` (docs/theory.md §13).

    Columns: i.i.d. noise (the spec's noise, ``"paper"`` for a decoy spec) at
    ``mu`` (default ``encoding.mu``), and ``decoy:K`` when the spec has decoys;
    rows naive, mmse, oracle, prior / naive, labelled, prior, on the same paths.
    """
    from eavesguard.models.base.errors import SpecError
    from eavesguard.models.eavesdroppers.unstable_table import (
        mmse_has_density,
        simulate_unstable_attack,
    )
    from eavesguard.models.expectations.steady import legit_error_trace, steady_state
    from eavesguard.models.expectations.unstable import check_horizon
    from eavesguard.models.system.indicator import resolve_key

    spec = _spec(spec)
    sim, enc = spec.simulation, spec.encoding
    mu = enc.mu if mu is None else mu
    if mu is None:
        raise SpecError("attack needs a noise share: set encoding.mu in the spec or pass mu")
    seed = sim.seed if seed is None else seed
    if key is None and enc.key is not None:
        raw, key_source = resolve_key(enc.key, seed)[0], "spec"
    else:
        raw, key_source = resolve_key(key, seed)
    ch = spec.channel.nominal()
    noise = "paper" if enc.decoys else enc.noise
    ss = steady_state(spec.plant, noise)
    T = check_horizon(ss, spec.design.horizon)
    notes = UNSTABLE_GUARANTEES
    mmse = mmse_has_density(ss)
    if not mmse:
        notes += ("no mmse row: K_f S K_f' is singular (fewer outputs than states), so a real "
                  "packet has no density given the last one; the oracle row is its floor",)
    table = simulate_unstable_attack(ss, gamma_e=ch.gamma_e, mu=mu, horizon=T,
                                     paths=sim.paths if paths is None else paths, seed=seed,
                                     key=raw, decoys=enc.decoys, mmse=mmse)
    rho = spec.plant.spectral_radius
    q = 1 - (1 - mu) * (1 - ch.gamma_e)
    if q * rho ** 4 >= 1:
        notes += (f"heavy tails: q rho(A)^4 = {q * rho ** 4:.3g} >= 1, so the oracle's and the "
                  "mmse eavesdropper's squared errors have no finite variance in steady state: "
                  "their sample means fall below the closed form on most runs and their "
                  "intervals understate (compare rows on the same paths instead)",)
    a = ch.gamma_bar + (1 - ch.gamma_bar) * mu
    J = float(legit_error_trace(ss, ch.gamma_bar, mu)) if a * rho * rho < 1 else None
    return UnstableAttackResult(table=table, source=spec.source, plant=spec.plant.name,
                                key_source=str(key_source), J=J, notes=notes)
