"""Plants as engineers write them: sampling a continuous-time model, noise inputs, PBH tests.

A continuous-time plant ``dx = Ac x dt + G dbeta``, ``E[dbeta dbeta'] = Qc dt``
sampled every ``dt`` seconds is exactly the discrete plant of eq:lti with
(docs/theory.md §11)

.. math::

    A = e^{A_c \\Delta t}, \\qquad
    Q = \\int_0^{\\Delta t} e^{A_c s} G Q_c G' e^{A_c' s} \\, ds,

computed with Van Loan's matrix exponential, as MATLAB's ``kalmd`` does.  A
discrete plant with a noise input ``G`` and noise covariance ``Qw`` has
``Q = G Qw G'``, positive semidefinite and often singular.  The
Popov-Belevitch-Hautus (PBH) tests say whether the sensor's Kalman filter
exists for such a ``Q`` (``(A, C)`` detectable, ``(A, Q^(1/2))`` stabilisable)
and which mode fails.

References
----------
.. [1] C. F. Van Loan, "Computing integrals involving the matrix exponential",
   IEEE Trans. Automatic Control 23(3), 395-404, 1978.
.. [2] B. D. O. Anderson, J. B. Moore, *Optimal Filtering*, Prentice-Hall 1979,
   sec. 4.4 (existence of the steady-state filter).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

__all__ = ["sample_continuous", "noise_input_covariance", "pbh_defects"]


def sample_continuous(Ac: np.ndarray, G: np.ndarray, Qc: np.ndarray,
                      dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact sampling of ``dx = Ac x dt + G dbeta`` with period ``dt`` (Van Loan's method).

    With ``M = [[-Ac, G Qc G'], [0, Ac']] dt`` and ``e^M = [[F11, F12], [0, F22]]``,
    ``A = F22'`` and ``Q = A F12`` ([1]_, Theorem 1; docs/theory.md §11).

    Parameters
    ----------
    Ac : (n, n) ndarray
        Continuous-time dynamics.
    G : (n, p) ndarray
        Noise input.
    Qc : (p, p) ndarray
        Intensity of the white noise ``dbeta / dt`` (its power spectral density).
    dt : float
        Sampling period, ``> 0`` (seconds).

    Returns
    -------
    A : (n, n) ndarray
        ``e^(Ac dt)``.
    Q : (n, n) ndarray
        Covariance of the noise accumulated over one period, symmetric PSD.

    Examples
    --------
    A scalar plant ``dx = a x dt + dbeta`` has ``Q = q (e^(2 a dt) - 1) / (2 a)``:

    >>> import numpy as np
    >>> A, Q = sample_continuous(np.array([[-1.0]]), np.eye(1), np.eye(1), 0.5)
    >>> round(float(A[0, 0]), 6), round(float(Q[0, 0]), 6)
    (0.606531, 0.31606)
    """
    n = Ac.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = -Ac
    M[:n, n:] = G @ Qc @ G.T
    M[n:, n:] = Ac.T
    F = scipy.linalg.expm(M * dt)
    A = F[n:, n:].T  # e^(Ac dt)
    Q = A @ F[:n, n:]  # int_0^dt e^(Ac s) G Qc G' e^(Ac' s) ds
    return A, 0.5 * (Q + Q.T)


def noise_input_covariance(G: np.ndarray, Qw: np.ndarray) -> np.ndarray:
    """``Q = G Qw G'``: the covariance of ``w = G w'`` when ``E[w' w'] = Qw``."""
    Q = G @ Qw @ G.T
    return 0.5 * (Q + Q.T)


def pbh_defects(A: np.ndarray, B: np.ndarray, *, rtol: float,
                radius: float | None = None) -> list[complex]:
    """Eigenvalues ``lambda`` of ``A`` at which ``[lambda I - A, B]`` loses rank (PBH test).

    A mode of ``A`` is uncontrollable from ``B`` exactly when
    ``rank [lambda I - A, B] < n`` [2]_; ``(A, C)`` is unobservable at ``lambda``
    when ``(A', C')`` is uncontrollable there.  Rank is decided by the smallest
    singular value against ``rtol`` times the scale ``max(|A|, 1)``, with ``B``
    scaled to the norm of ``A`` (the rank does not depend on that scale).

    Parameters
    ----------
    A : (n, n) ndarray
    B : (n, p) ndarray
    rtol : float
        Relative rank tolerance (``PBH_RTOL`` of models/base/tolerances.py).
    radius : float, optional
        Test only the modes with ``|lambda| >= radius`` (stabilisability:
        ``radius = 1``); ``None`` tests them all (controllability).

    Returns
    -------
    list of complex
        The failing eigenvalues, largest modulus first (empty: the test passes).
    """
    n = A.shape[0]
    scale = max(float(np.linalg.norm(A, 2)), 1.0)
    nb = float(np.linalg.norm(B, 2)) if B.size else 0.0
    Bs = B * (scale / nb) if nb > 0 else np.zeros((n, max(B.shape[1], 1)))
    bad: list[complex] = []
    for lam in sorted(np.linalg.eigvals(A), key=lambda z: -abs(z)):
        if radius is not None and abs(lam) < radius:
            continue
        if any(abs(lam - b) <= 1e3 * rtol * scale for b in bad):
            continue  # a repeated eigenvalue already found
        H = np.hstack([lam * np.eye(n) - A, Bs])
        s = np.linalg.svd(H, compute_uv=False)
        if s[n - 1] <= rtol * scale:
            bad.append(complex(lam))
    return bad
