"""Fast analytic ``J(mu)``, ``dJ/dmu`` and the affine ``J_e(mu)`` of one plant.

The design layer searches ``mu`` with the analytic traces and certifies the
result with LMIs (:mod:`design.lmi.problems`).  With ``a = gamma_bar + (1 - gamma_bar) mu``
(Lemma 2, as a fixed point, docs/theory.md §2)

    X(a)  = a A X A' + a Q + (1 - a) P_bar,        J = tr X,
    X'(a) = a A X' A' + (A X A' + Q - P_bar),       dJ/da = tr X',

so ``dJ/dmu = (1 - gamma_bar) tr X'``.  Both come from
:meth:`models.linalg.lyapunov.ScaledLyapunovTraces.affine_traces`: ``O(n^2)`` per
value of ``a`` after one eigendecomposition, or a batched Schur solve for a
defective or nearly defective ``A`` (a Jordan block, docs/numerics.md).

``J_e`` is affine in ``mu`` (Lemma 3, docs/theory.md §2 fact 1):
``J_e(mu) = J_e(0) + mu (J_e(1) - J_e(0))``, with the two ends from
:func:`models.expectations.steady.eaves_error_trace` (vectorised over ``gamma_e``).
"""

from __future__ import annotations

import numpy as np

from eavesguard.models.base.tolerances import MU_MAX
from eavesguard.models.expectations.steady import SteadyState, eaves_error_trace
from eavesguard.models.linalg.lyapunov import ScaledLyapunovTraces

__all__ = ["LegitCurve", "EavesLine", "PlantCurves", "MU_MAX"]


class LegitCurve:
    """``J(a) = tr E[P]`` and ``dJ/da`` for arrays of ``a`` (Lemma 2, eq:tracelegitimate).

    A thin view of :meth:`models.linalg.lyapunov.ScaledLyapunovTraces.affine_traces`
    with ``U0 = P_bar`` and ``U1 = Q``: ``X = L(sqrt(a) A, (1 - a) P_bar + a Q)``.

    Parameters
    ----------
    A : (n, n) ndarray
        Schur-stable plant matrix.
    Q : (n, n) ndarray
        Process noise covariance.
    P_bar : (n, n) ndarray
        Sensor's a-posteriori steady-state covariance (eq:pbar).
    traces : ScaledLyapunovTraces, optional
        A decomposition of ``A`` to reuse (``SteadyState.traces``).

    Attributes
    ----------
    method : {"eigen", "schur"}
        Evaluation in use (eigen unless ``A`` is nearly defective).
    a_max : float
        ``1 / rho(A)^2``.
    """

    def __init__(self, A: np.ndarray, Q: np.ndarray, P_bar: np.ndarray,
                 traces: ScaledLyapunovTraces | None = None):
        self._traces = traces if traces is not None else ScaledLyapunovTraces(A)
        self.Q = np.asarray(Q, dtype=float)
        self.P_bar = np.asarray(P_bar, dtype=float)
        self.n = self.Q.shape[0]
        self.method = self._traces.method
        self.a_max = self._traces.a_max

    def values(self, a: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(J(a), dJ/da)``, each shaped like ``a``."""
        return self._traces.affine_traces(a, self.P_bar, self.Q)


class EavesLine:
    """``J_e(mu) = c0 + slope * mu`` for an array of eavesdropper channels (Lemma 3).

    Parameters
    ----------
    ss : SteadyState
        Plant matrices.
    gamma_e : float or ndarray
        Eavesdropper's dropout probabilities.
    """

    def __init__(self, ss: SteadyState, gamma_e: float | np.ndarray):
        ge = np.asarray(gamma_e, dtype=float)
        self.c0 = np.asarray(eaves_error_trace(ss, ge, np.zeros_like(ge)), dtype=float)  # J_e(0)
        c1 = np.asarray(eaves_error_trace(ss, ge, np.ones_like(ge)), dtype=float)  # J_e(1)
        self.slope = c1 - self.c0  # affine in mu (docs/theory.md §2, fact 1)

    def value(self, mu: np.ndarray | float) -> np.ndarray:
        """``J_e(mu)``."""
        return self.c0 + self.slope * np.asarray(mu, dtype=float)

    def mu_at(self, level: np.ndarray | float) -> np.ndarray:
        """The ``mu`` with ``J_e(mu) = level`` (``mu_OP`` for ``level = tr P_OP``, Theorem 1)."""
        return (np.asarray(level, dtype=float) - self.c0) / self.slope


class PlantCurves:
    """Everything the analytic outer search needs for one plant.

    Parameters
    ----------
    ss : SteadyState
        The plant's steady state (its own matched Kalman filter).
    """

    def __init__(self, ss: SteadyState):
        self.ss = ss
        self.name = ss.plant.name
        self.trace_P_open_loop = ss.trace_P_open_loop
        self.legit_curve = LegitCurve(ss.plant.A, ss.plant.Q, ss.P_bar, traces=ss.traces)

    def J(self, gamma_bar: np.ndarray | float, mu: np.ndarray | float
          ) -> tuple[np.ndarray, np.ndarray]:
        """``(J(mu), dJ/dmu)`` at ``a = gamma_bar + (1 - gamma_bar) mu`` (Lemma 2)."""
        gb = np.asarray(gamma_bar, dtype=float)
        a = gb + (1.0 - gb) * np.asarray(mu, dtype=float)  # a = gamma_bar + (1-gamma_bar) mu
        J, dJda = self.legit_curve.values(np.minimum(a, 1.0))
        return J, (1.0 - gb) * dJda  # chain rule: da/dmu = 1 - gamma_bar
