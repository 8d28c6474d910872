"""Named numerical tolerances, in one place (as cvxpy keeps ``settings.py``).

Change a value here, not at the call site.
"""

from __future__ import annotations

#: Relative two-sided asymmetry ``|M - M'| / max(|M|, tiny)`` accepted before a
#: matrix is symmetrised with ``0.5 (M + M')``.
SYMMETRY_RTOL = 1e-8

#: Relative margin below which the smallest eigenvalue of a covariance is
#: treated as not positive: ``lambda_min <= POSDEF_RTOL * lambda_max``.
POSDEF_RTOL = 1e-12

#: Spectral radius accepted as "stable" must satisfy ``rho < 1 - STABILITY_MARGIN``.
STABILITY_MARGIN = 1e-9

#: Relative residual ``|lhs - rhs|_F / max(|rhs|_F, tiny)`` accepted after a
#: Lyapunov or Riccati solve.
RESIDUAL_RTOL = 1e-9

#: Proven bound on the relative error of ``tr V`` of a refined Lyapunov solution
#: (models.linalg.lyapunov: residual in double-double, positivity of the Stein
#: operator) above which it is returned with an ``InaccurateSolutionWarning``.
LYAPUNOV_WARN_RTOL = 1e-8

#: Relative amount by which the Lyapunov traces of a plant move under the rounding
#: of ``P_OP`` to double (models.expectations.steady: the fixed-point identity
#: ``tr L(sqrt(g) A, g Q + (1 - g) P_OP) = tr P_OP`` evaluated on the double
#: ``P_OP``): above the first an ``InaccurateSolutionWarning``, above the second
#: the plant is refused (not two digits of ``J_e`` survive).
TRACE_SENSITIVITY_WARN = 1e-8
TRACE_SENSITIVITY_MAX = 1e-2

#: Condition number of the eigenvector matrix above which the eigen-based
#: fast Lyapunov trace evaluation is not trusted (defective or nearly
#: defective ``A``) and a batched Schur solve is used instead.  The eigen
#: formula's relative error grows like ``cond(V)^2 * eps``: 1e2 keeps it near
#: 1e-12.
EIGVEC_COND_MAX = 1e2

#: Smallest singular value (relative) of the observability/controllability
#: matrix below which the pair is reported as unobservable/uncontrollable.
RANK_RTOL = 1e-10

#: ``mu`` is kept in ``[0, 1 - MU_UPPER_MARGIN]``: the paper's strict
#: ``mu < 1`` with a margin (no strict inequalities in a solver).
MU_UPPER_MARGIN = 1e-9

#: Largest ``mu`` any design or interval uses.
MU_MAX = 1.0 - MU_UPPER_MARGIN

#: A tiny positive number guarding divisions by a norm.
TINY = 1e-300

#: Accepted range of the largest entry of ``Q`` and ``R``: the analysis is
#: scale-free, but squares of entries beyond it overflow or underflow.
COVARIANCE_SCALE_MIN = 1e-100
COVARIANCE_SCALE_MAX = 1e100

#: Popov-Belevitch-Hautus rank test: ``[lambda I - A, B]`` (``B`` scaled to the norm
#: of ``A``) is rank deficient when its ``n``-th singular value is at most
#: ``PBH_RTOL * max(|A|_2, 1)``.  Looser than ``RANK_RTOL`` because a computed
#: eigenvalue of a Jordan block of size ``k`` is off by about ``eps^(1/k)``
#: (1.5e-8 for ``k = 2``), which the test must not take for controllability.
PBH_RTOL = 1e-7
