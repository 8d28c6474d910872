"""The plant of eq:lti: ``x+ = A x + w``, ``y = C x + v``.

A :class:`PlantSpec` is validated once when built: ``Q``, ``R`` (and
``Sigma0`` if given) symmetric positive definite, dimensions consistent,
entries finite.  ``(A, C)`` unobservable gives an
:class:`~models.base.errors.AssumptionWarning` (the paper assumes observability).
An unstable ``A`` (``rho(A) >= 1``) is accepted when the sensor's Kalman
filter exists (``(A, C)`` detectable; ``Q`` positive definite makes
``(A, Q^(1/2))`` stabilisable): docs/theory.md §13.
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from eavesguard.models.base.errors import (
    AssumptionWarning,
    SpecError,
    SpecTypeError,
    UnstableSystemError,
)
from eavesguard.models.base.tolerances import (
    COVARIANCE_SCALE_MAX,
    COVARIANCE_SCALE_MIN,
    RANK_RTOL,
    STABILITY_MARGIN,
)
from eavesguard.models.base.validation import (
    as_matrix,
    check_covariance,
    shorten,
    spectral_radius,
)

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


def _check_detectable(A: np.ndarray, C: np.ndarray, where: str) -> None:
    """Refuse an unstable plant whose Kalman filter does not exist (PBH test, §13).

    ``(A, C)`` is detectable iff ``[lambda I - A; C]`` has full column rank for
    every eigenvalue ``|lambda| >= 1``; ``Q`` positive definite already makes
    ``(A, Q^(1/2))`` stabilisable.
    """
    n = A.shape[0]
    scale = max(float(np.linalg.norm(A, 2)), float(np.linalg.norm(C, 2)), 1.0)
    for lam in np.linalg.eigvals(A):
        if abs(lam) < 1.0 - STABILITY_MARGIN:
            continue
        s = np.linalg.svd(np.vstack([lam * np.eye(n) - A, C]), compute_uv=False)
        if s[n - 1] <= 1e-7 * scale:
            raise UnstableSystemError(
                f"{where}: (A, C) is not detectable: the unstable mode lambda = {lam:.6g} of A "
                "is not seen by C, so the sensor's Kalman filter does not exist (its error "
                "grows without bound); measure that mode")


@dataclass(frozen=True)
class PlantSpec:
    """A linear plant with Gaussian noise (eq:lti).

    Parameters
    ----------
    A : (n, n) array_like or float
        State matrix; a number is a scalar plant.  The paper needs ``rho(A) <
        1``; an unstable ``A`` needs ``(A, C)`` detectable (docs/theory.md §13).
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
        rho = spectral_radius(A)
        if not rho < 1.0 - STABILITY_MARGIN:  # unstable: the filter must still exist (§13)
            _check_detectable(A, C, p)
        observable = is_observable(A, C)
        if not observable:
            warnings.warn(f"{p}: (A, C) is not observable; the paper assumes an observable pair "
                          "(sec. 2), so P_bar may not be informative in every direction",
                          AssumptionWarning, stacklevel=3)
        for key, val in (("A", A), ("C", C), ("Q", Q), ("R", R), ("Sigma0", Sigma0),
                         ("n", n), ("m", m), ("spectral_radius", rho), ("observable", observable)):
            object.__setattr__(self, key, val)

    @property
    def stable(self) -> bool:
        """Whether ``rho(A) < 1`` (the paper's plants); else docs/theory.md §13 applies."""
        return bool(self.spectral_radius < 1.0 - STABILITY_MARGIN)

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
