"""The plant of eq:lti: ``x+ = A x + w``, ``y = C x + v``.

A :class:`PlantSpec` is validated once when built: ``rho(A) < 1``, ``Q``,
``R`` (and ``Sigma0`` if given) symmetric positive definite, dimensions
consistent, entries finite.  ``(A, C)`` unobservable gives an
:class:`~models.base.errors.AssumptionWarning` (the paper assumes observability).
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from eavesguard.models.base.errors import AssumptionWarning, SpecError, SpecTypeError
from eavesguard.models.base.tolerances import COVARIANCE_SCALE_MAX, COVARIANCE_SCALE_MIN, RANK_RTOL
from eavesguard.models.base.validation import as_matrix, check_covariance, check_stable, shorten

__all__ = ["PlantSpec", "is_observable"]

#: Plant names: printable, safe in text tables, Markdown and HTML.
_NAME = re.compile(r"[\w .+\-()/,:]{1,64}")


def is_observable(A: np.ndarray, C: np.ndarray) -> bool:
    """Whether ``(A, C)`` is observable (rank test, relative tolerance)."""
    n = A.shape[0]
    blocks, M = [], C
    for _ in range(n):
        blocks.append(M)
        M = M @ A
    s = np.linalg.svd(np.vstack(blocks), compute_uv=False)
    return bool(s.size >= n and s[n - 1] > RANK_RTOL * max(s[0], 1.0))


def _check_transient_scale(A: np.ndarray, Q: np.ndarray, p: str) -> None:
    """Refuse an ``A`` whose entries make the covariances overflow, whatever ``rho(A)``.

    ``P_OP = Q + A P_OP A' >= Q + A Q A'`` (eq:openloop), so the ``i``-th
    diagonal entry of ``P_OP`` is at least ``lambda_min(Q) |a_i|^2`` with
    ``a_i`` the ``i``-th row of ``A``: a lower bound on the covariances'
    size computed from the data alone.  Beyond :data:`COVARIANCE_SCALE_MAX`
    their squares overflow double precision (``A = [[0.5, 1e150], [0, 0.5]]``
    is stable, ``rho = 0.5``, but ``P_OP`` is about 1e298).
    """
    lam = float(np.linalg.eigvalsh(Q)[0])
    row = float(np.max(np.sum((A / max(float(np.max(np.abs(A))), 1e-300)) ** 2, axis=1)))
    big = float(np.max(np.abs(A)))
    bound = lam * row * big * big if big < 1e154 else np.inf  # lambda_min(Q) max_i |a_i|^2
    if bound > COVARIANCE_SCALE_MAX:
        least = f"at least {bound:.3g}" if np.isfinite(bound) else "beyond 1.8e308"
        raise SpecError(
            f"{p}.A has entries up to {big:.3g}: the open-loop covariance P_OP >= Q + A Q A' "
            f"then has a diagonal entry of {least} (lambda_min(Q) x the largest squared row "
            f"of A), beyond the accepted scale {COVARIANCE_SCALE_MAX:g} (its "
            "squares overflow double precision) whatever the spectral radius; rescale the "
            "state so that A's entries are moderate")


@dataclass(frozen=True)
class PlantSpec:
    """A stable linear plant with Gaussian noise (eq:lti).

    Parameters
    ----------
    A : (n, n) array_like or float
        State matrix, Schur stable (``rho(A) < 1``); a number is a scalar plant.
    C : (m, n) array_like
        Output matrix.
    Q : (n, n) array_like or float
        Process noise covariance ``E[w w']``; a number means that multiple of
        ``I_n``.  Positive definite.
    R : (m, m) array_like or float
        Measurement noise covariance ``E[v v']``.  Positive definite.
    Sigma0 : (n, n) array_like or float, optional
        Initial state covariance ``E[x_0 x_0']``.  ``None`` (default) starts
        the state in its stationary distribution, ``Sigma0 = P_OP``, which is
        what the paper's steady-state analysis assumes.
    name : str, optional
        Label used in reports and multi-plant designs.

    Attributes
    ----------
    n, m : int
        State and output dimensions.
    spectral_radius : float
        ``rho(A)``.
    observable : bool
        Whether ``(A, C)`` is observable.
    """

    A: Any
    C: Any
    Q: Any
    R: Any
    Sigma0: Any = None
    name: str = "plant"
    n: int = field(init=False)
    m: int = field(init=False)
    spectral_radius: float = field(init=False)
    observable: bool = field(init=False)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise SpecTypeError(f"plant name must be a string; got {self.name!r}")
        if not _NAME.fullmatch(self.name):
            raise SpecError(f"plant name must be 1-64 letters, digits, spaces or . _ + - ( ) / , : "
                            f"(it appears in tables and reports); got "
                            f"{shorten(repr(self.name), 80)}")
        p = f"plant '{self.name}'" if self.name != "plant" else "plant"
        A = as_matrix(self.A, f"{p}.A", n=1, square=True)  # a number is a 1-state plant
        n = A.shape[0]
        C = as_matrix(self.C, f"{p}.C", n=n if np.ndim(self.C) == 0 else None, shape=(None, n))
        m = C.shape[0]
        Q = check_covariance(as_matrix(self.Q, f"{p}.Q", n=n, shape=(n, n)), f"{p}.Q")
        R = check_covariance(as_matrix(self.R, f"{p}.R", n=m, shape=(m, m)), f"{p}.R")
        Sigma0 = None
        if self.Sigma0 is not None:
            Sigma0 = check_covariance(as_matrix(self.Sigma0, f"{p}.Sigma0", n=n, shape=(n, n)),
                                      f"{p}.Sigma0")
        for key, M in (("Q", Q), ("R", R)):
            size = float(np.max(np.abs(M)))
            if not COVARIANCE_SCALE_MIN <= size <= COVARIANCE_SCALE_MAX:
                raise SpecError(f"{p}.{key} has entries of size {size:.3g}, outside "
                                f"[{COVARIANCE_SCALE_MIN:g}, {COVARIANCE_SCALE_MAX:g}]; rescale "
                                "the state and output units")
        _check_transient_scale(A, Q, p)
        rho = check_stable(A, f"{p}.A")
        observable = is_observable(A, C)
        if not observable:
            warnings.warn(f"{p}: (A, C) is not observable; the paper assumes an observable pair "
                          "(sec. 2), so P_bar may not be informative in every direction",
                          AssumptionWarning, stacklevel=3)
        for key, val in (("A", A), ("C", C), ("Q", Q), ("R", R), ("Sigma0", Sigma0),
                         ("n", n), ("m", m), ("spectral_radius", rho), ("observable", observable)):
            object.__setattr__(self, key, val)

    @classmethod
    def from_statespace(cls, sys: Any, Q: Any, R: Any, *, Sigma0: Any = None,
                        name: str = "plant") -> PlantSpec:
        """Build from a python-control discrete-time ``StateSpace`` and noise covariances.

        Only ``sys.A`` and ``sys.C`` are used (the plant of eq:lti has no
        input); ``sys`` must be discrete time (``sys.dt`` not 0 or None).
        """
        dt = getattr(sys, "dt", None)
        if dt is None or dt == 0 or dt is False:
            raise SpecError(f"plant '{name}' must be a discrete-time StateSpace (dt > 0 or True); "
                            f"got dt = {dt!r}; discretise it first, e.g. with control.c2d")
        return cls(A=np.asarray(sys.A), C=np.asarray(sys.C), Q=Q, R=R, Sigma0=Sigma0, name=name)

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python form (lists), for JSON reports."""
        out: dict[str, Any] = {"name": self.name}
        for key in ("A", "C", "Q", "R", "Sigma0"):
            val = getattr(self, key)
            out[key] = None if val is None else np.asarray(val).tolist()
        return out
