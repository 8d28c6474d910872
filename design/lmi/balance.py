"""Balanced coordinates for the LMIs of :mod:`design.lmi.problems` (docs/numerics.md).

Every covariance of the problem lies below ``P_OP`` or ``P_n = P_OP + Sigma_n``,
and ``A P_OP A' + Q = P_OP``.  With the similarity ``x = L z``, ``L L' = P_OP``
(Cholesky),

    A~ = L^-1 A L,   Q~ = L^-1 Q L^-T,   P_OP~ = I,   A~ A~' = I - Q~,

so ``A~`` is a contraction and every matrix the solver sees (``X~ <= I``,
``Q~, P_bar~ <= I``) is of order one, whatever the units, the conditioning of
``P_OP`` or of the eigenvectors of ``A``.  The LMIs are congruences of the
original ones (``S~ = L^-1 S L^-T``: the same sign), so certificates are
unchanged; traces are taken in the ORIGINAL coordinates, ``tr X = <L' L, X~>``,
written ``tr P_OP <W, X~>`` with ``W = L' L / tr P_OP`` (``tr W = 1``).  The
numpy check of a certificate is done in these coordinates too, on the exact
congruences in double-double (:mod:`design.lmi.rigorous`): a slack with
``lambda_min(S~) >= -d`` gives ``S >= -d L L'`` and moves the bound by about
``d tr L(sqrt(a) A, P_OP)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from eavesguard.design.lmi.rigorous import ExactBalanced, exact_balanced
from eavesguard.models.base.errors import SolverFailure
from eavesguard.models.expectations.steady import SteadyState
from eavesguard.models.linalg.doubled import dd_add

__all__ = ["Balanced", "balanced"]


@dataclass(frozen=True)
class Balanced:
    """The plant's LMI data in balanced coordinates (module docstring).

    Attributes
    ----------
    scale : float
        ``tr P_OP``: balanced traces ``<W, X~>`` are in units of it.
    n : int
    L : (n, n) ndarray
        Lower-triangular, ``L L' = P_OP``.
    A, Q, P, D : (n, n) ndarray
        ``A~``, ``Q~``, ``P_bar~`` and ``(P_n - P_bar)~``.
    W : (n, n) ndarray
        Trace weights ``L' L / tr P_OP``.
    exact : ExactBalanced
        The same data in double-double with error bounds, for the checks
        (:mod:`design.lmi.rigorous`); ``A``, ``Q``, ``P``, ``D`` above are its
        rounding (accurate to ``eps``, not ``kappa(L) eps``).
    """

    scale: float
    n: int
    L: np.ndarray = field(repr=False)
    A: np.ndarray = field(repr=False)
    Q: np.ndarray = field(repr=False)
    P: np.ndarray = field(repr=False)
    D: np.ndarray = field(repr=False)
    W: np.ndarray = field(repr=False)
    exact: ExactBalanced = field(repr=False)

    def to_balanced(self, X: np.ndarray) -> np.ndarray:
        """``L^-1 X L^-T``."""
        Y = scipy.linalg.solve_triangular(self.L, X, lower=True)
        Z = scipy.linalg.solve_triangular(self.L, Y.T, lower=True)
        return 0.5 * (Z + Z.T)

    def to_original(self, Xb: np.ndarray) -> np.ndarray:
        """``L X~ L'``."""
        X = self.L @ Xb @ self.L.T
        return 0.5 * (X + X.T)

    def trace(self, Xb: np.ndarray) -> float:
        """``tr (L X~ L')`` in the original units."""
        return float(np.sum(self.W * Xb)) * self.scale


def balanced(ss: SteadyState) -> Balanced:
    """Balanced LMI data of a plant (module docstring), from :func:`exact_balanced`."""
    P_op = 0.5 * (ss.P_open_loop + ss.P_open_loop.T)
    try:
        L = np.linalg.cholesky(P_op)
    except np.linalg.LinAlgError:
        raise SolverFailure(
            f"P_OP = L(A, Q) of plant '{ss.plant.name}' is not positive definite in double "
            f"precision (tr P_OP = {ss.trace_P_open_loop:.3g}, condition above 1/eps): A's "
            "eigenvectors are so nearly parallel that the LMIs cannot be posed; rescale or "
            "balance the state") from None
    ex = exact_balanced(ss, L)
    scale = ss.trace_P_open_loop
    W = ss.plant.W  # tr(W X) = tr(L' W L X~): the trace weight in balanced coordinates (§11.3)
    weight = (L.T @ L) / scale if W is None else (L.T @ W @ L) / scale
    D = dd_add(ex.Pn, (-ex.P[0], -ex.P[1]))
    return Balanced(scale=scale, n=ss.plant.n, L=L, A=ex.A[0] + ex.A[1], Q=ex.Q[0] + ex.Q[1],
                    P=ex.P[0] + ex.P[1], D=D[0] + D[1], W=weight, exact=ex)
