"""Square factors of positive semidefinite matrices, for sampling ``N(0, M)`` as ``F z``."""

from __future__ import annotations

import numpy as np

__all__ = ["psd_factor"]


def psd_factor(M: np.ndarray) -> np.ndarray:
    """A square factor ``F F' = M`` of a positive semidefinite matrix.

    The Cholesky factor when ``M`` is positive definite (the same bits as
    ``numpy.linalg.cholesky``), otherwise ``V diag(sqrt(max(w, 0)))`` from the
    eigen-decomposition ``M = V diag(w) V'``, so a singular covariance (a
    noise entering through a few inputs, docs/theory.md §11.2) can be sampled
    as ``F z``.

    Parameters
    ----------
    M : (n, n) ndarray
        Symmetric positive semidefinite matrix.

    Returns
    -------
    F : (n, n) ndarray

    Examples
    --------
    >>> import numpy as np
    >>> F = psd_factor(np.diag([4.0, 0.0]))
    >>> np.allclose(F @ F.T, np.diag([4.0, 0.0]))
    True
    """
    S = 0.5 * (M + M.T)
    try:
        return np.linalg.cholesky(S)
    except np.linalg.LinAlgError:
        w, V = np.linalg.eigh(S)
        return V * np.sqrt(np.maximum(w, 0.0))
