"""The encoding scheme of eq:scheme: noise probability ``mu`` and the noise.

After detection the sensor sends its estimate when ``u_k = 1`` and a noise
packet ``n_k ~ N(0, Sigma_n)`` when ``u_k = 0``, with ``P(u_k = 0) = mu``
(eq:muchoice).  The paper takes ``Sigma_n = P_bar``, so a received noise
packet leaves the naive eavesdropper with error covariance
``P_n = P_OP + Sigma_n`` (eq:covuppereavesdropper).  The true estimate has
covariance ``P_OP - P_bar``, not ``P_bar``, so the paper's noise is not
statistically identical to the estimate; ``"matched"`` uses ``P_OP - P_bar``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Real
from typing import Any

import numpy as np

from eavesguard.models.base.choices import Noise
from eavesguard.models.base.errors import SpecError, SpecTypeError
from eavesguard.models.base.validation import as_matrix, as_probability, as_real, check_covariance

__all__ = ["EncodingSpec", "noise_covariance", "decoy_mu", "parse_decoys", "MAX_DECOYS"]

#: Most decoy tracks: ``K / (K + 1)`` stays below 1 in double precision with room to spare
#: (``1 - mu`` about 1e-15; at ``K = 2^53`` the share rounds to exactly 1).
MAX_DECOYS = 10**15
#: Largest |mu - K / (K + 1)| accepted with decoys (a spec may write the rounded share).
DECOY_MU_ATOL = 1e-9


def decoy_mu(decoys: int) -> float:
    """The share of non-real packets with ``K`` decoys, ``mu = K / (K + 1)``."""
    return decoys / (decoys + 1.0)


def parse_decoys(value: Any, name: str = "encoding.decoys") -> int:
    """Validate a number of decoy tracks: an integer ``K >= 1``.

    Raises
    ------
    SpecError
        Not an integer, or below 1.
    """
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        else:
            raise SpecError(f"{name} must be an integer number of decoy tracks >= 1; "
                            f"got {value!r}")
    if int(value) < 1:
        raise SpecError(f"{name} must be an integer number of decoy tracks >= 1; got {value}")
    if int(value) > MAX_DECOYS:
        digits = len(str(int(value)))
        got = str(int(value)) if digits <= 30 else f"an integer of {digits} digits"
        raise SpecError(f"{name} must be at most {MAX_DECOYS:,} decoy tracks (beyond it the "
                        f"share mu = K/(K+1) rounds to 1 in double precision, and the "
                        f"encoding would send no real packet); got {got}")
    return int(value)


def noise_covariance(noise: Any, P_bar: np.ndarray, P_open_loop: np.ndarray) -> np.ndarray:
    """The noise covariance ``Sigma_n`` for a noise choice.

    Parameters
    ----------
    noise : {"paper", "matched"}, float or (n, n) array_like
        ``"paper"``: ``Sigma_n = P_bar`` (the paper's choice, sec. 4.1);
        ``"matched"``: ``Sigma_n = P_OP - P_bar``, the covariance of the true
        estimate; ``"decoy"``: the same, the marginal law of a decoy track (for
        the naive eavesdropper, whose expected error depends on that law only);
        a matrix: that covariance (symmetric positive semidefinite);
        a number ``s``: ``s I``.
    P_bar, P_open_loop : (n, n) ndarray
        The sensor's a-posteriori and the open-loop covariance.

    Returns
    -------
    Sigma_n : (n, n) ndarray
    """
    if isinstance(noise, str):
        choice = _noise_choice(noise)
        if choice is Noise.PAPER:
            return P_bar
        S = P_open_loop - P_bar  # Noise.MATCHED, Noise.DECOY (the decoys' marginal law)
        return 0.5 * (S + S.T)
    n = P_bar.shape[0]
    M = as_matrix(noise, "encoding.noise", n=n, shape=(n, n))
    return check_covariance(M, "encoding.noise", definite=False)


def _noise_choice(noise: str) -> Noise:
    """The named noise ``noise``; the message also offers a matrix."""
    try:
        return Noise(noise)
    except ValueError:
        raise SpecError(f"encoding.noise must be one of {', '.join(Noise)} or a matrix; "
                        f"got {noise!r}") from None


@dataclass(frozen=True)
class EncodingSpec:
    """Parameters of the encoding scheme (eq:scheme, eq:muchoice).

    Parameters
    ----------
    mu : float, optional
        Probability ``P(u_k = 0)`` of sending noise once the attack is
        detected, in ``[0, 1)``.  ``None``: to be designed.
    noise : {"paper", "matched"}, float or (n, n) array_like, optional
        Noise covariance choice, see :func:`noise_covariance`.  Default ``"paper"``.
    key : str, optional
        Hex-encoded secret key of the indicator PRF shared by sensor and user
        (docs/theory.md §6).  ``None``: a simulation derives the key from its seed
        (:func:`models.system.indicator.key_from_seed`; a random one with ``--key random``).
    decoys : int, optional
        ``K >= 1`` decoy tracks, with ``noise = "decoy"`` (docs/theory.md §5);
        then ``mu = K / (K + 1)`` (set when omitted; any other ``mu`` is an error).
    """

    mu: float | None = None
    noise: Any = "paper"
    key: str | None = None
    decoys: int | None = None

    def __post_init__(self) -> None:
        if self.mu is not None:
            object.__setattr__(self, "mu", as_probability(self.mu, "encoding.mu",
                                                          low_open=False, high_open=True))
        if isinstance(self.noise, str):
            object.__setattr__(self, "noise", _noise_choice(self.noise))
        elif isinstance(self.noise, Real) and not isinstance(self.noise, bool):
            s = as_real(self.noise, "encoding.noise")  # a multiple of I, expanded per plant
            if not (math.isfinite(s) and s >= 0):
                raise SpecError(f"encoding.noise as a number (a multiple of I) must be finite "
                                f"and >= 0; got {self.noise}")
            object.__setattr__(self, "noise", s)
        else:
            M = as_matrix(self.noise, "encoding.noise", square=True)
            object.__setattr__(self, "noise", check_covariance(M, "encoding.noise",
                                                               definite=False))
        self._check_decoys()
        if self.key is not None:
            if not isinstance(self.key, str):
                raise SpecTypeError(f"encoding.key must be a hex string; got {self.key!r}")
            try:
                raw = bytes.fromhex(self.key)
            except ValueError:
                raise SpecError("encoding.key must be a hex string (0-9, a-f); got "
                                f"{self.key[:16]!r}...") from None
            if len(raw) < 16:
                raise SpecError(f"encoding.key must hold at least 16 bytes (32 hex digits); "
                                f"got {len(raw)} bytes")

    def _check_decoys(self) -> None:
        """``noise = "decoy"`` needs ``decoys = K`` and fixes ``mu = K / (K + 1)``."""
        if self.decoys is None:
            if self.noise_label == "decoy":
                raise SpecError('encoding.noise = "decoy" needs encoding.decoys = K (an '
                                "integer >= 1, the number of decoy tracks)")
            return
        K = parse_decoys(self.decoys, "encoding.decoys")
        if self.noise_label != "decoy":
            raise SpecError(f'encoding.decoys needs encoding.noise = "decoy"; got noise = '
                            f"{self.noise_label!r}")
        share = decoy_mu(K)
        if self.mu is not None and abs(self.mu - share) > DECOY_MU_ATOL:
            raise SpecError(f"encoding.mu = {self.mu:g} does not match decoys = {K}: with {K} "
                            f"decoy track(s) each step sends one of {K + 1} tracks uniformly, so "
                            f"mu = K/(K+1) = {share:.6g} (any other share lets an eavesdropper "
                            "find the real track by how often it is sent); drop mu or change "
                            "decoys")
        object.__setattr__(self, "decoys", K)
        object.__setattr__(self, "mu", share)

    @property
    def noise_label(self) -> str:
        """``"paper"``, ``"matched"``, ``"decoy"`` or ``"matrix"``."""
        return self.noise if isinstance(self.noise, str) else "matrix"
