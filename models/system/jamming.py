"""The eavesdropper's own loss rate as a function of how hard it jams (docs/theory.md §12.2).

The jammer picks the user's loss rate ``g`` under attack (``channel.gamma``
is the user's loss without jamming, ``channel.gamma_bar`` the one the detector
is designed for).  Jamming is what "increases the packet arrival rate at the
eavesdropper" (the paper's introduction), so the eavesdropper's loss
``gamma_e(g)`` depends on ``g``:

* by default it is linear in ``g`` through ``(gamma, gamma_e_passive)`` and
  ``(gamma_bar, gamma_e)``, clipped to ``[0, 1]``, where ``gamma_e_passive``
  is the eavesdropper's loss when it only listens (``[channel]
  gamma_e_passive``; default ``gamma_e``: jamming harder then buys the
  eavesdropper nothing on its own link and only risks detection);
* with ``[channel] gamma_e_table = [[g_1, e_1], [g_2, e_2], ...]`` it is the
  piecewise-linear interpolation of the table (rates ``g_i`` distinct, sorted
  on reading; the table must cover every ``g`` it is asked for).

For an interval ``gamma_bar = [lo, hi]`` the default's second point is
``(hi, gamma_e)``: the spec's ``gamma_e`` is the eavesdropper's loss at the
hardest jamming the design considers.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from eavesguard.models.base.errors import SpecError, SpecTypeError

__all__ = ["EavesLossCurve", "check_gamma_e_table", "check_gamma_e_passive"]


def check_gamma_e_passive(value: Any) -> float | None:
    """``[channel] gamma_e_passive``: ``None`` or a probability in ``[0, 1]``."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SpecTypeError(f"channel.gamma_e_passive must be a number in [0, 1]; got "
                            f"{value!r}")
    v = float(value)
    if not 0.0 <= v <= 1.0:
        raise SpecError(f"channel.gamma_e_passive must be in [0, 1]; got {v:g}")
    return v


def check_gamma_e_table(value: Any) -> tuple[tuple[float, float], ...] | None:
    """``[channel] gamma_e_table``: rows ``[g, gamma_e]``, a function of ``g`` (sorted copy).

    Raises
    ------
    SpecError
        A row that is not two numbers, a rate outside ``(0, 1)`` or a loss outside
        ``[0, 1]``, fewer than two rows, or one ``g`` given twice (not a function).
    """
    if value is None:
        return None
    if isinstance(value, tuple) and all(isinstance(r, tuple) for r in value):
        value = [list(r) for r in value]
    if not isinstance(value, list) or len(value) < 2:
        raise SpecError("channel.gamma_e_table must be a list of at least two [g, gamma_e] "
                        f"rows; got {str(value)[:100]}")
    rows = []
    for i, row in enumerate(value):
        if (not isinstance(row, (list, tuple)) or len(row) != 2
                or any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in row)):
            raise SpecError(f"channel.gamma_e_table row {i + 1} must be two numbers [g, "
                            f"gamma_e]; got {str(row)[:100]}")
        g, e = float(row[0]), float(row[1])
        if not 0.0 < g < 1.0:
            raise SpecError(f"channel.gamma_e_table row {i + 1}: the user's loss rate g must "
                            f"be in (0, 1); got {g:g}")
        if not 0.0 <= e <= 1.0:
            raise SpecError(f"channel.gamma_e_table row {i + 1}: gamma_e must be in [0, 1]; "
                            f"got {e:g}")
        rows.append((g, e))
    rows.sort()
    for (g1, e1), (g2, e2) in zip(rows, rows[1:], strict=False):
        if g1 == g2:
            raise SpecError(f"channel.gamma_e_table is not a function of g: g = {g1:g} is "
                            f"given twice (gamma_e = {e1:g} and {e2:g}); give each g once")
    return tuple(rows)


@dataclass(frozen=True)
class EavesLossCurve:
    """``gamma_e(g)``, the eavesdropper's loss rate when the user's loss rate is ``g``.

    Parameters
    ----------
    gamma : float
        The user's loss rate without jamming.
    gamma_bar : float
        The user's loss rate at which the eavesdropper's loss is ``gamma_e``.
    gamma_e : float
        The eavesdropper's loss at ``g = gamma_bar``.
    passive : float or None
        Its loss at ``g = gamma`` (default ``gamma_e``).
    table : tuple of (g, gamma_e) or None
        Overrides the line (module docstring).

    Examples
    --------
    >>> c = EavesLossCurve(0.2, 0.5, 0.3, passive=0.6)
    >>> [round(float(x), 6) for x in c([0.2, 0.35, 0.5])]
    [0.6, 0.45, 0.3]
    """

    gamma: float
    gamma_bar: float
    gamma_e: float
    passive: float | None = None
    table: tuple[tuple[float, float], ...] | None = None

    @property
    def source(self) -> str:
        """How the curve is defined, for reports."""
        if self.table is not None:
            return f"channel.gamma_e_table ({len(self.table)} rows, linear between)"
        p = self.gamma_e if self.passive is None else self.passive
        return (f"linear through (gamma, gamma_e_passive) = ({self.gamma:g}, {p:g}) and "
                f"(gamma_bar, gamma_e) = ({self.gamma_bar:g}, {self.gamma_e:g})")

    def __call__(self, g: float | np.ndarray) -> np.ndarray:
        """``gamma_e(g)``.

        Raises
        ------
        SpecError
            A ``g`` outside the table's range.
        """
        x = np.asarray(g, dtype=float)
        if self.table is not None:
            gs = np.array([r[0] for r in self.table])
            es = np.array([r[1] for r in self.table])
            out = x[(x < gs[0] - 1e-12) | (x > gs[-1] + 1e-12)]
            if out.size:
                raise SpecError(f"channel.gamma_e_table covers g in [{gs[0]:g}, {gs[-1]:g}]; "
                                f"asked for g = {float(out.ravel()[0]):g}; add rows or narrow "
                                "the attack loss range")
            return np.interp(x, gs, es)
        p = self.gamma_e if self.passive is None else self.passive
        slope = (self.gamma_e - p) / (self.gamma_bar - self.gamma)
        return np.clip(p + slope * (x - self.gamma), 0.0, 1.0)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return {"gamma": self.gamma, "gamma_bar": self.gamma_bar, "gamma_e": self.gamma_e,
                "passive": self.passive,
                "table": None if self.table is None else [list(r) for r in self.table],
                "source": self.source}
