"""The string choices of eavesguard, one :class:`~enum.StrEnum` each, defined only here.

A member equals its string (``Objective.RELATIVE == "relative"``) and prints as
it, so specs, JSON and the command line keep using plain strings; code that
validates or compares a choice uses the members, and the command line takes
its ``choices=`` from these classes.  :func:`models.base.validation.as_choice`
turns a string into a member with a message that lists the valid values.
"""

from __future__ import annotations

from enum import StrEnum

__all__ = ["Objective", "Aggregate", "DetectorKind", "ThresholdMethod", "Noise", "Against",
           "Sensor", "Binding", "Outer", "Form", "ChannelModel", "KeySource", "values"]


class Objective(StrEnum):
    """What the design maximises (docs/theory.md §4, §5.4): ``J_e - J``, ``(J_e - J) / J``
    (against the naive eavesdropper) or ``J_e / J`` (against ``certified`` and ``mmse``)."""

    DIFFERENCE = "difference"
    RELATIVE = "relative"
    RATIO = "ratio"


class Aggregate(StrEnum):
    """How the objectives of several plants combine: the worst plant or the sum."""

    MIN = "min"
    SUM = "sum"


class DetectorKind(StrEnum):
    """Alarm of a simulation: known at the attack time, or the Shiryaev detector (eq:stop)."""

    KNOWN = "known"
    SHIRYAEV = "shiryaev"


class ThresholdMethod(StrEnum):
    """Threshold design: sampled pre-change paths, or exact grid propagation."""

    SAMPLED = "sampled"
    EXACT = "exact"


class Noise(StrEnum):
    """Named noise covariances of the encoding (eq:scheme): ``P_bar``, or ``P_OP - P_bar``.

    ``DECOY``: decoy tracks (docs/theory.md §5), whose marginal law is ``P_OP - P_bar``.
    """

    PAPER = "paper"
    MATCHED = "matched"
    DECOY = "decoy"


class Against(StrEnum):
    """The eavesdropper a design is against (docs/theory.md §5)."""

    NAIVE = "naive"
    MMSE = "mmse"
    CERTIFIED = "certified"


class Sensor(StrEnum):
    """The sensor's filter: steady-state gain, or the time-varying Kalman filter."""

    STEADY = "steady"
    TIME_VARYING = "time-varying"


class Binding(StrEnum):
    """Which constraint of the design holds with equality at the designed ``mu``."""

    BUDGET = "budget"
    CONFIDENTIALITY = "confidentiality"
    NONE = "none"
    INFEASIBLE = "infeasible"


class Outer(StrEnum):
    """The outer search in ``mu``: analytic traces, or LMI re-solves."""

    ANALYTIC = "analytic"
    LMI = "lmi"


class Form(StrEnum):
    """Monte Carlo of the user's error: direct, innovation form (docs/theory.md §2), or auto."""

    AUTO = "auto"
    DIRECT = "direct"
    INNOVATION = "innovation"


class ChannelModel(StrEnum):
    """Packet losses: i.i.d. Bernoulli, or a Gilbert-Elliott chain (docs/theory.md §10)."""

    GILBERT_ELLIOTT = "gilbert-elliott"
    IID = "iid"


class KeySource(StrEnum):
    """How the indicator key of a simulation was made (docs/theory.md §6)."""

    GIVEN = "given"
    SPEC = "spec"
    DERIVED = "derived from seed"
    RANDOM = "random"


def values(choice: type[StrEnum]) -> tuple[str, ...]:
    """The strings of a choice, in definition order (for argparse ``choices=``)."""
    return tuple(m.value for m in choice)
