"""TOML specification files: ``[plant]``/``[[plants]]``, ``[channel]``,
``[encoding]``, ``[design]``, ``[detector]``, ``[simulation]``.

A matrix is a list of rows, or a number meaning that multiple of the
identity.  A channel probability is a number or an interval ``[lo, hi]``.
Unknown keys and sections are errors that name the key and list the valid
ones.  The paper's example ships inside the package
(:func:`paper_example_path`), so the command line works after a plain
``pip install``.
"""

from __future__ import annotations

import math
import os
import select
import stat
import time
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from eavesguard.models.base.choices import (
    Against,
    Aggregate,
    DetectorKind,
    Objective,
    Sensor,
    ThresholdMethod,
)
from eavesguard.models.base.errors import SpecError, SpecTypeError
from eavesguard.models.base.validation import (
    as_choice,
    as_path,
    as_positive_int,
    as_probability,
    as_real,
    printable,
    shorten,
)
from eavesguard.models.system.channels import ChannelSpec
from eavesguard.models.system.encoding import EncodingSpec
from eavesguard.models.system.plant import PlantSpec

__all__ = [
    "Spec",
    "DesignSpec",
    "DetectorSpec",
    "SimulationSpec",
    "load_spec",
    "parse_spec",
    "paper_example_path",
]

_PLANT_KEYS = ("A", "Ac", "C", "Q", "Qc", "Qw", "G", "R", "dt", "states", "W", "Sigma0")
_SECTIONS = ("plant", "plants", "channel", "encoding", "design", "detector", "simulation")


def _number(value: Any, name: str, *, positive: bool = False, nonneg: bool = False) -> float:
    v = as_real(value, name, expected="a finite number")
    if not math.isfinite(v):
        raise SpecError(f"{name} must be a finite number; got {value!r}")
    if positive and not v > 0:
        raise SpecError(f"{name} must be > 0; got {value}")
    if nonneg and not v >= 0:
        raise SpecError(f"{name} must be >= 0; got {value}")
    return v



#: The objectives each eavesdropper of ``design.against`` can be designed with.
OBJECTIVES_OF = {
    Against.NAIVE: (Objective.DIFFERENCE, Objective.RELATIVE),
    Against.CERTIFIED: (Objective.DIFFERENCE, Objective.RATIO),
    Against.MMSE: (Objective.DIFFERENCE, Objective.RATIO),
}


@dataclass(frozen=True)
class DesignSpec:
    """Constraints and objective of the design of ``mu`` (docs/theory.md §2, fact 3).

    Parameters
    ----------
    legit_budget : float
        User budget: ``J(mu) <= legit_budget * tr P_OP``, in ``(0, 1]``;
        ``1.0`` is the paper's ``J < tr P_OP`` (Lemma 4: never active).
    eaves_margin : float
        Confidentiality: ``J_e(mu) >= (1 + eaves_margin) tr P_OP``, ``>= 0``.
    objective : {"difference", "relative", "ratio"}
        Against the naive eavesdropper: maximise ``J_e - J`` or ``(J_e - J) / J``
        (fig:relperformance).  Against ``"certified"`` or ``"mmse"``: the
        eavesdropper's error minus ``J`` (``"difference"``) or over ``J``
        (``"ratio"``), docs/theory.md §5.4.
    aggregate : {"min", "sum"}
        Over several plants: the worst plant, or the sum.
    window : int
        Steps from the attack over which the transient metrics are averaged
        (docs/theory.md §9), ``>= 1``.
    against : {"naive", "mmse", "certified"}
        The eavesdropper designed against (docs/theory.md §5): the paper's
        naive one; the exact MMSE one, measured by Monte Carlo; or any
        eavesdropper without the key, through the labelled floor ``L_lab`` of
        decoy tracks (docs/theory.md §5.3-5.4).
    eaves_epsilon : float
        With ``against = "mmse"``: target ``J_e* >= (1 - eaves_epsilon) tr P_OP``,
        in ``[0, 1)``.
    eaves_share : float, optional
        With ``against = "certified"``: a bound on the eavesdropper's share of
        the user's gain over open loop, ``(tr P_OP - L_lab) / (tr P_OP - J) <=
        eaves_share``, in ``(0, 1]`` (docs/theory.md §5.4).
    legit_max : float, optional
        Absolute user budget ``tr E[P] <= legit_max`` (``> 0``; it must exceed
        ``tr P_bar``, checked against each plant).  Allowed for stable plants;
        an unstable plant's budget must be given this way (docs/theory.md §13).
    horizon : int, optional
        ``T >= 1``: the step after the switch at which an eavesdropper's error
        is judged when it grows without bound (unstable plants, §13).
    """

    legit_budget: float = 0.9
    eaves_margin: float = 0.0
    objective: Objective = Objective.DIFFERENCE
    aggregate: Aggregate = Aggregate.MIN
    window: int = 300
    against: Against = Against.NAIVE
    eaves_epsilon: float = 0.05
    eaves_share: float | None = None
    legit_max: float | None = None
    horizon: int | None = None

    def __post_init__(self) -> None:
        if self.legit_max is not None:
            object.__setattr__(self, "legit_max",
                               _number(self.legit_max, "design.legit_max", positive=True))
        if self.horizon is not None:
            object.__setattr__(self, "horizon", as_positive_int(self.horizon, "design.horizon"))
        b = _number(self.legit_budget, "design.legit_budget", positive=True)
        if b > 1:
            raise SpecError(f"design.legit_budget must be in (0, 1] (a fraction of tr P_OP); "
                            f"got {self.legit_budget}")
        object.__setattr__(self, "legit_budget", b)
        object.__setattr__(self, "eaves_margin",
                           _number(self.eaves_margin, "design.eaves_margin", nonneg=True))
        object.__setattr__(self, "objective",
                           as_choice(self.objective, "design.objective", Objective))
        object.__setattr__(self, "aggregate",
                           as_choice(self.aggregate, "design.aggregate", Aggregate))
        object.__setattr__(self, "window", as_positive_int(self.window, "design.window"))
        object.__setattr__(self, "against", as_choice(self.against, "design.against", Against))
        eps = _number(self.eaves_epsilon, "design.eaves_epsilon", nonneg=True)
        if eps >= 1:
            raise SpecError(f"design.eaves_epsilon must be in [0, 1) (the target is J_e* >= "
                            f"(1 - eaves_epsilon) tr P_OP); got {self.eaves_epsilon}")
        object.__setattr__(self, "eaves_epsilon", eps)
        self._check_objective()
        if self.eaves_share is not None:
            share = _number(self.eaves_share, "design.eaves_share")
            if not 0.0 < share <= 1.0:
                raise SpecError(f"design.eaves_share must be in (0, 1] (a bound on the "
                                f"eavesdropper's share of the user's gain over open loop); got "
                                f"{self.eaves_share}")
            object.__setattr__(self, "eaves_share", share)

    def _check_objective(self) -> None:
        """Each eavesdropper has its objectives (docs/theory.md §4, §5.4)."""
        valid = OBJECTIVES_OF[self.against]
        if self.objective not in valid:
            names = " or ".join(repr(o.value) for o in valid)
            raise SpecError(f"design.objective {self.objective.value!r} is not an objective of "
                            f"against = {self.against.value!r}: expected {names}")


@dataclass(frozen=True)
class DetectorSpec:
    """The quickest-change detector of sec:Eavesdropper Detection and its design.

    Parameters
    ----------
    kappa : float
        Geometric prior ``P(Lambda = k) = (1 - kappa)^(k-1) kappa``, in ``(0, 1)``.
    attack_time : int
        Attack time ``Lambda`` used in simulations (the paper: 700).
    horizon : int
        Simulated horizon (the paper: 2000), ``> attack_time``.
    pfa : float, optional
        Target false-alarm probability before ``attack_time``, in ``(0, 1)``.
    confidence : float
        Confidence of the one-sided Clopper-Pearson bound, in ``(0, 1)``.
    h : float, optional
        A fixed threshold on the no-change posterior, in ``(0, 1)``.  Give
        ``pfa`` or ``h``, not both.
    window : int
        Window of the moving-average baseline test (fig:movav; the paper: 100).
    paths : int
        Pre-change paths for the sampled threshold design.
    seed : int
        Seed of those paths.
    method : {"sampled", "exact"}
        Threshold design method.
    """

    kappa: float = 5e-6
    attack_time: int = 700
    horizon: int = 2000
    pfa: float | None = None
    confidence: float = 0.95
    h: float | None = None
    window: int = 100
    paths: int = 20_000
    seed: int = 0
    method: ThresholdMethod = ThresholdMethod.SAMPLED

    def __post_init__(self) -> None:
        object.__setattr__(self, "kappa", as_probability(self.kappa, "detector.kappa"))
        at = as_positive_int(self.attack_time, "detector.attack_time", minimum=1)
        hz = as_positive_int(self.horizon, "detector.horizon", minimum=2)
        if at >= hz:
            raise SpecError(f"detector.attack_time must be before detector.horizon; got "
                            f"attack_time = {at}, horizon = {hz}")
        object.__setattr__(self, "attack_time", at)
        object.__setattr__(self, "horizon", hz)
        if self.pfa is not None and self.h is not None:
            raise SpecError("detector: give pfa (a false-alarm target) or h (a fixed threshold), "
                            "not both")
        if self.pfa is not None:
            object.__setattr__(self, "pfa", as_probability(self.pfa, "detector.pfa"))
        if self.h is not None:
            object.__setattr__(self, "h", as_probability(self.h, "detector.h"))
        object.__setattr__(self, "confidence",
                           as_probability(self.confidence, "detector.confidence"))
        object.__setattr__(self, "window", as_positive_int(self.window, "detector.window"))
        object.__setattr__(self, "paths", as_positive_int(self.paths, "detector.paths"))
        object.__setattr__(self, "seed", as_positive_int(self.seed, "detector.seed", minimum=0))
        object.__setattr__(self, "method",
                           as_choice(self.method, "detector.method", ThresholdMethod))


@dataclass(frozen=True)
class SimulationSpec:
    """Defaults of the Monte Carlo engine (overridden on the command line).

    Parameters
    ----------
    paths, steps : int
        Independent paths and steps per path.
    seed : int
        Root seed of the ``SeedSequence``.
    burn_in : int
        Steps discarded before steady-state averages, ``< steps``.
    attack_time : int
        First attacked step (default 0: attacked throughout).
    detector : {"known", "shiryaev"}
        Alarm known at the attack time, or raised by the Shiryaev detector.
    sensor : {"steady", "time-varying"}
        Sensor filter.
    """

    paths: int = 10_000
    steps: int = 1_000
    seed: int = 0
    burn_in: int = 100
    attack_time: int = 0
    detector: DetectorKind = DetectorKind.KNOWN
    sensor: Sensor = Sensor.STEADY

    def __post_init__(self) -> None:
        p = as_positive_int(self.paths, "simulation.paths")
        s = as_positive_int(self.steps, "simulation.steps")
        b = as_positive_int(self.burn_in, "simulation.burn_in", minimum=0)
        if b >= s:
            raise SpecError(f"simulation.burn_in must be shorter than simulation.steps; got "
                            f"burn_in = {b}, steps = {s}")
        at = as_positive_int(self.attack_time, "simulation.attack_time", minimum=0)
        for key, val in (("paths", p), ("steps", s), ("burn_in", b), ("attack_time", at),
                         ("seed", as_positive_int(self.seed, "simulation.seed", minimum=0))):
            object.__setattr__(self, key, val)
        object.__setattr__(self, "detector",
                           as_choice(self.detector, "simulation.detector", DetectorKind))
        object.__setattr__(self, "sensor", as_choice(self.sensor, "simulation.sensor", Sensor))


@dataclass(frozen=True)
class Spec:
    """A whole specification: plants, channel, encoding, design, detector, simulation.

    Validated on construction with the messages of the TOML parser, so a spec
    built in Python fails as clearly as a file: a field of the wrong type
    raises :class:`~eavesguard.models.base.errors.SpecTypeError` (a ``TypeError``)
    naming it, a wrong value or shape a :class:`SpecError` naming it.  Read a
    file with :meth:`from_toml`, a parsed document with :meth:`from_dict`.

    Attributes
    ----------
    plants : tuple of PlantSpec
        One plant (``[plant]``) or several (``[[plants]]``) with unique names; a
        single :class:`PlantSpec` is accepted and stored as a 1-tuple.
    channel : ChannelSpec
    encoding : EncodingSpec
    design : DesignSpec
    detector : DetectorSpec or None
        ``None`` when the file has no ``[detector]`` section.
    simulation : SimulationSpec
    source : str
        Where the spec came from.
    raw : dict
        The parsed TOML, for reports.

    References
    ----------
    .. [1] M. J. Crimson, J. M. Kennedy and D. E. Quevedo, "Remote State Estimation with
       Privacy Against Active Eavesdroppers", arXiv:2211.13411, 2022,
       doi:10.48550/arXiv.2211.13411.
    .. [2] docs/spec.md: the TOML format.

    Examples
    --------
    >>> import eavesguard as eg
    >>> spec = eg.Spec.from_toml(None)   # the built-in example, the paper's
    >>> spec.plants[0].name, spec.channel.gamma_bar, spec.encoding.mu, spec.source
    ('paper', 0.5, 0.8, 'built-in paper example')
    >>> eg.Spec.from_dict({**spec.raw, "encoding": {"mu": 0.9}}).encoding.mu
    0.9
    """

    plants: tuple[PlantSpec, ...] = None  # type: ignore[assignment]  # checked below
    channel: ChannelSpec = None  # type: ignore[assignment]
    encoding: EncodingSpec = field(default_factory=EncodingSpec)
    design: DesignSpec = field(default_factory=DesignSpec)
    detector: DetectorSpec | None = None
    simulation: SimulationSpec = field(default_factory=SimulationSpec)
    source: str = "<python>"
    raw: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "plants", _as_plants(self.plants))
        if self.channel is None:
            raise SpecError(_MISSING_CHANNEL)
        for name, cls, optional in (("channel", ChannelSpec, False),
                                    ("encoding", EncodingSpec, False),
                                    ("design", DesignSpec, False),
                                    ("detector", DetectorSpec, True),
                                    ("simulation", SimulationSpec, False)):
            value = getattr(self, name)
            if not (isinstance(value, cls) or (optional and value is None)):
                raise SpecTypeError(f"Spec.{name} must be a {cls.__name__} (the [{name}] "
                                    f"section); got {type(value).__name__}; Spec.from_dict "
                                    "builds one from plain tables")
        if not isinstance(self.source, str):
            raise SpecTypeError(f"Spec.source must be a string; got {self.source!r}")
        object.__setattr__(self, "source", printable(self.source))  # a non-UTF-8 file name
        self._check_unstable()
        noise = self.encoding.noise
        if isinstance(noise, np.ndarray):
            for p in self.plants:
                if noise.shape != (p.n, p.n):
                    raise SpecError(f"encoding.noise must be {p.n} x {p.n} like plant "
                                    f"'{p.name}'.A; got shape {noise.shape}")

    def _check_unstable(self) -> None:
        """An unstable plant has no ``tr P_OP``: no budget relative to it (docs/theory.md §13)."""
        unstable = [p for p in self.plants if not p.stable]
        if not unstable:
            return
        given = self.raw.get("design", {}) if isinstance(self.raw, dict) else {}
        relative = [k for k in ("legit_budget", "eaves_margin") if k in given]
        if relative:
            p = unstable[0]
            raise SpecError(f"design.{relative[0]} is relative to tr P_OP, which is undefined "
                            f"for the unstable plant '{p.name}' (rho(A) = "
                            f"{p.spectral_radius:.6g}); give design.legit_max (tr E[P] <= "
                            "legit_max) and design.horizon (the step at which an eavesdropper "
                            "is judged) instead")

    @classmethod
    def from_toml(cls, path: str | Path | None = None) -> Spec:
        """Read and validate a TOML spec file (:func:`load_spec`); ``None``: the paper example."""
        return load_spec(path)

    @classmethod
    def from_dict(cls, doc: dict, *, source: str = "<dict>") -> Spec:
        """Build from a dict shaped like the TOML file (:func:`parse_spec`)."""
        return parse_spec(doc, source=source)

    @property
    def plant(self) -> PlantSpec:
        """The plant of a single-plant spec."""
        if len(self.plants) != 1:
            raise SpecError(f"this spec has {len(self.plants)} plants ([[plants]]); this command "
                            "needs one [plant]")
        return self.plants[0]

    @property
    def dt(self) -> float | None:
        """The sampling period in seconds shared by every plant (``None``: not given, or the
        plants differ), for times reported in seconds beside steps (docs/theory.md §11)."""
        periods = {p.dt for p in self.plants}
        return periods.pop() if len(periods) == 1 else None

    @property
    def multi_plant(self) -> bool:
        """Whether the spec has several plants."""
        return len(self.plants) > 1


_MISSING_PLANT = "the spec is missing the section [plant] (or [[plants]])"
_MISSING_CHANNEL = "the spec is missing the section [channel] (gamma, gamma_bar, gamma_e)"


def _as_plants(plants: Any) -> tuple[PlantSpec, ...]:
    """``Spec.plants`` as a non-empty tuple of plants with unique names."""
    if plants is None:
        raise SpecError(_MISSING_PLANT)
    if isinstance(plants, PlantSpec):
        return (plants,)
    if not isinstance(plants, (list, tuple)):
        raise SpecTypeError(f"Spec.plants must be a PlantSpec or a list of them; got "
                            f"{type(plants).__name__}")
    if not plants:
        raise SpecError("[[plants]] must hold at least one plant (a [[plants]] table with a "
                        "name, A, C, Q and R)")
    for i, p in enumerate(plants):
        if not isinstance(p, PlantSpec):
            raise SpecTypeError(f"Spec.plants entry {i + 1} must be a PlantSpec; got "
                                f"{type(p).__name__}")
    names = [p.name for p in plants]
    if len(set(names)) != len(names):
        raise SpecError(f"[[plants]] names must be unique; got {names}")
    return tuple(plants)


def _check_keys(table: Any, section: str, valid: tuple[str, ...]) -> dict:
    if not isinstance(table, dict):
        raise SpecError(f"[{section}] must be a table; got {table!r}")
    for key in table:
        if key not in valid:
            raise SpecError(f"unknown key '{key}' in [{section}]; valid keys: {', '.join(valid)}")
    return table


def _plant(table: Any, section: str, name: str) -> PlantSpec:
    """One ``[plant]`` table: discrete (``A, Q`` or ``A, G, Qw``) or continuous (``Ac, G, Qc, dt``).

    docs/theory.md §11 gives the sampling; a key that belongs to the other form
    is refused with the form it belongs to.
    """
    table = _check_keys(table, section, _PLANT_KEYS + ("name",))
    nm = table.get("name", name)
    if not isinstance(nm, str) or not nm:
        raise SpecError(f"[{section}].name must be a non-empty string; got {nm!r}")
    for key in ("C", "R"):
        if key not in table:
            raise SpecError(f"[{section}] is missing the key '{key}' (needed: A, C, Q, R; or "
                            "Ac, C, Qc, R, dt for a continuous-time plant)")
    common = {"Sigma0": table.get("Sigma0"), "name": nm, "states": table.get("states"),
              "W": table.get("W")}
    if "Ac" in table:
        if "A" in table:
            raise SpecError(f"[{section}] gives both A (discrete time) and Ac (continuous "
                            "time); give one")
        for key, why in (("Q", "a discrete covariance"), ("Qw", "a discrete covariance")):
            if key in table:
                raise SpecError(f"[{section}].{key} is {why}; a continuous-time plant (Ac) "
                                "takes the noise intensity Qc")
        for key in ("Qc", "dt"):
            if key not in table:
                raise SpecError(f"[{section}] is missing the key '{key}' (a continuous-time "
                                "plant needs Ac, C, Qc, R and dt; G defaults to the identity)")
        return PlantSpec.from_continuous(table["Ac"], table["C"], table["Qc"], table["R"],
                                         table["dt"], G=table.get("G"), **common)
    if "A" not in table:
        raise SpecError(f"[{section}] is missing the key 'A' (needed: A, C, Q, R; or Ac, C, Qc, "
                        "R, dt for a continuous-time plant)")
    if "Qc" in table:
        raise SpecError(f"[{section}].Qc is a continuous-time noise intensity; with a discrete "
                        "A give Q (or G and Qw), or write the plant as Ac with dt")
    if "Qw" in table:
        if "Q" in table:
            raise SpecError(f"[{section}] gives both Q and Qw; give Q, or Qw with its noise "
                            "input G (Q = G Qw G')")
        return PlantSpec.from_noise_input(table["A"], table["C"], table.get("G"), table["Qw"],
                                          table["R"], dt=table.get("dt"), **common)
    if "G" in table:
        raise SpecError(f"[{section}].G is the noise input of Qw (Q = G Qw G'); with Q give no "
                        "G, or replace Q by Qw")
    if "Q" not in table:
        raise SpecError(f"[{section}] is missing the key 'Q' (the process noise covariance; or "
                        "G and Qw)")
    return PlantSpec(A=table["A"], C=table["C"], Q=table["Q"], R=table["R"],
                     dt=table.get("dt"), **common)


T = TypeVar("T")


def _section(doc: dict, name: str, cls: Callable[..., T], keys: tuple[str, ...]) -> T:
    table = _check_keys(doc.get(name, {}), name, keys)
    return cls(**table)


def parse_spec(doc: dict, *, source: str = "<dict>") -> Spec:
    """Build a :class:`Spec` from a parsed TOML document (a dict).

    Parameters
    ----------
    doc : dict
        The parsed TOML.
    source : str, optional
        Where it came from (for messages and reports).

    Returns
    -------
    Spec

    Raises
    ------
    SpecError
        Unknown keys or sections, missing sections, or any invalid field.
    """
    _check_keys(doc, "top level", _SECTIONS)
    if "plant" in doc and "plants" in doc:
        raise SpecError("give either [plant] or [[plants]], not both")
    if "plant" in doc:
        plants: tuple[PlantSpec, ...] = (_plant(doc["plant"], "plant", "plant"),)
    elif "plants" in doc:
        tables = doc["plants"]
        if not isinstance(tables, list):
            raise SpecError("[[plants]] must be an array of tables, each with a name")
        plist = []
        for i, t in enumerate(tables):
            if not isinstance(t, dict) or "name" not in t:
                raise SpecError(f"[[plants]] entry {i + 1} needs a 'name'")
            plist.append(_plant(t, f"plants.{t['name']}", t["name"]))
        plants = tuple(plist)
    else:
        raise SpecError(_MISSING_PLANT)
    if "channel" not in doc:
        raise SpecError(_MISSING_CHANNEL)
    ch = _check_keys(doc["channel"], "channel", ("gamma", "gamma_bar", "gamma_e",
                                                 "gamma_e_passive", "gamma_e_table"))
    for key in ("gamma", "gamma_bar", "gamma_e"):
        if key not in ch:
            raise SpecError(f"[channel] is missing the key '{key}'")
    channel = ChannelSpec(**ch)
    encoding = _section(doc, "encoding", EncodingSpec, ("mu", "noise", "key", "decoys"))
    design = _section(doc, "design", DesignSpec,
                      ("legit_budget", "eaves_margin", "objective", "aggregate", "window",
                       "against", "eaves_epsilon", "eaves_share", "legit_max", "horizon"))
    detector = None
    if "detector" in doc:
        detector = _section(doc, "detector", DetectorSpec,
                            ("kappa", "attack_time", "horizon", "pfa", "confidence", "h",
                             "window", "paths", "seed", "method"))
    simulation = _section(doc, "simulation", SimulationSpec,
                          ("paths", "steps", "seed", "burn_in", "attack_time", "detector",
                           "sensor"))
    return Spec(plants=plants, channel=channel, encoding=encoding, design=design,
                detector=detector, simulation=simulation, source=source, raw=doc)


def paper_example_path(name: str = "paper.toml") -> Path:
    """Path of a spec shipped with the package (``paper.toml``, ``paper_detection.toml``).

    Parameters
    ----------
    name : str, optional
        File name inside ``models/examples``.

    Returns
    -------
    pathlib.Path

    References
    ----------
    .. [1] M. J. Crimson, J. M. Kennedy and D. E. Quevedo, "Remote State Estimation with
       Privacy Against Active Eavesdroppers", arXiv:2211.13411, 2022,
       doi:10.48550/arXiv.2211.13411.
    .. [2] docs/spec.md: the TOML format.

    Examples
    --------
    >>> import eavesguard as eg
    >>> eg.example_path().name, eg.example_path("paper_detection.toml").exists()
    ('paper.toml', True)
    """
    if not isinstance(name, str):
        raise SpecTypeError(f"the example name must be a string (e.g. 'paper.toml'); got "
                            f"{type(name).__name__}")
    path = Path(str(resources.files("eavesguard.models.system").joinpath("examples", name)))
    if not path.is_file():
        raise SpecError(f"no built-in example named '{name}'")
    return path


#: Seconds to wait for a whole spec when it is a named pipe (FIFO): the writer must
#: send it and close the pipe within this time.
FIFO_WAIT_SECONDS = 10.0
#: Most bytes read from a named pipe.
MAX_PIPE_BYTES = 16 * 2**20


def _read_text(p: Path) -> str:
    """Read a spec file as UTF-8 (a byte-order mark is dropped).

    A FIFO (``<(cat spec)``) is read without blocking forever: the whole spec
    must arrive, and the writer close the pipe, within :data:`FIFO_WAIT_SECONDS`.
    """
    mode = os.stat(p).st_mode
    if stat.S_ISDIR(mode):
        raise IsADirectoryError(str(p))
    if not stat.S_ISFIFO(mode):
        return p.read_text(encoding="utf-8-sig")
    return _read_fifo(p, FIFO_WAIT_SECONDS).decode("utf-8-sig")


def _read_fifo(p: Path, wait: float) -> bytes:
    """The bytes of a named pipe up to its end of file, within ``wait`` seconds."""
    deadline = time.monotonic() + wait
    fd = os.open(p, os.O_RDONLY | os.O_NONBLOCK)  # opening a FIFO does not wait for a writer
    chunks: list[bytes] = []
    got = 0
    try:
        while True:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([fd], [], [], left)[0]:
                what = ("nothing wrote to it" if not got else
                        f"its writer sent {got} bytes but did not close it")
                raise SpecError(f"spec file '{shorten(str(p))}' is a named pipe and {what} "
                                f"within {wait:g} s; write the whole spec and close the pipe")
            try:
                chunk = os.read(fd, 65536)
            except BlockingIOError:  # woken without data
                continue
            if not chunk:  # the writer closed the pipe
                return b"".join(chunks)
            chunks.append(chunk)
            got += len(chunk)
            if got > MAX_PIPE_BYTES:
                raise SpecError(f"spec file '{shorten(str(p))}' is a named pipe that sent more "
                                f"than {MAX_PIPE_BYTES // 2**20} MiB; a spec is a small TOML "
                                "file")
    finally:
        os.close(fd)


def load_spec(path: str | Path | None = None) -> Spec:
    """Read and validate a TOML spec file; ``None`` loads the paper example.

    Parameters
    ----------
    path : str or pathlib.Path, optional
        A TOML file (a named pipe works too); ``None``: the built-in paper example.

    Returns
    -------
    Spec

    Raises
    ------
    SpecError
        Missing or unreadable file, TOML syntax error (with its line), or any
        invalid field.
    """
    p = paper_example_path() if path is None else Path(as_path(path, "spec path"))
    shown = shorten(str(p))  # a path in an error line is capped at MAX_ECHO characters
    try:
        text = _read_text(p)
    except FileNotFoundError:
        raise SpecError(f"spec file '{shown}' not found") from None
    except IsADirectoryError:
        raise SpecError(f"spec file '{shown}' is a directory, not a TOML file") from None
    except (OSError, UnicodeDecodeError) as exc:
        why = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise SpecError(f"cannot read spec file '{shown}': {shorten(why)}") from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"spec file '{shown}' is not valid TOML: {shorten(str(exc))}") from None
    source = "built-in paper example" if path is None else str(p)
    return parse_spec(doc, source=source)
