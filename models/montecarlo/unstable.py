"""Monte Carlo for an unstable plant that does not overflow (docs/theory.md §13).

The state of an unstable plant grows like ``rho(A)^k`` and ``|x|^2`` leaves
float64 near ``k ~ 700 / ln rho(A)``; so nothing here simulates the state
from the plant's start.

* The **user** needs only errors: the sensor's error ``e_s = x - x_s`` obeys
  ``e_s+ = (I - K_f C)(A e_s + w) - K_f v`` and the user's error
  ``e = x - x_hat`` is ``e_s`` after a real estimate and ``A e + w`` after a
  loss or a noise packet (eq:estlegitimate).  Both stay bounded in
  expectation iff ``a rho(A)^2 < 1``, for any number of steps.
* The **eavesdroppers** (:mod:`models.eavesdroppers.unstable_table`) are
  simulated from the switch, relative to the public branch point, so their
  errors reach at most ``tr Pi_T``; a horizon beyond the float64 range is
  refused in one line naming the largest one that works
  (:func:`~eavesguard.models.expectations.unstable.check_horizon`).

The indicator ``u_k`` comes from the keyed PRF (docs/theory.md §6); losses
and plant noise from a generator built from ``seed``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from eavesguard.models.base.errors import SpecError
from eavesguard.models.base.validation import as_positive_int, as_probability, present
from eavesguard.models.expectations.steady import SteadyState, legit_error_trace
from eavesguard.models.linalg.factor import psd_factor
from eavesguard.models.montecarlo.stats import mean_ci
from eavesguard.models.system.indicator import KeyedIndicator, parse_key

__all__ = ["UserErrorResult", "simulate_user_error"]


@dataclass(frozen=True)
class UserErrorResult:
    """The user's steady error ``tr E[P]`` measured by the error recursion.

    Attributes
    ----------
    mean, se : float
        Mean over paths of each path's time average of ``|x - x_hat|^2`` over
        ``k >= burn_in``, and its standard error.
    ci : tuple of float
        95 % interval (Student t over paths).
    analytic : float or None
        Lemma 2's ``J`` (``None`` when ``a rho(A)^2 >= 1``: it diverges).
    heavy_tail : bool
        ``a rho(A)^4 >= 1``: ``|e|^2`` has no finite variance, so the interval
        is not reliable (the mean still converges).
    paths, steps, burn_in, seed : int
        How it was obtained.
    key_fingerprint : str
        Which key drew ``u_k``.
    """

    mean: float
    se: float
    ci: tuple[float, float]
    analytic: float | None
    heavy_tail: bool
    paths: int
    steps: int
    burn_in: int
    seed: int
    key_fingerprint: str


def simulate_user_error(ss: SteadyState, *, gamma_bar: float, mu: float, paths: int,
                        steps: int, burn_in: int, seed: int,
                        key: bytes | str) -> UserErrorResult:
    """The user's error under attack by its own recursion (no state is simulated).

    Parameters
    ----------
    ss : SteadyState
        The plant (stable or not) and its filter.
    gamma_bar : float
        User's loss probability under attack.
    mu : float
        Probability of sending noise.
    paths, steps, burn_in : int
        Paths, steps per path, steps dropped at the start (``burn_in < steps``).
    seed : int
        Seed of the losses and the plant noise.
    key : bytes or str
        Key of the indicator ``u_k``.

    Returns
    -------
    UserErrorResult
    """
    gb = as_probability(gamma_bar, "gamma_bar", low_open=False)
    m = as_probability(mu, "mu", low_open=False)
    paths = as_positive_int(paths, "paths", minimum=2)
    steps = as_positive_int(steps, "steps")
    burn_in = as_positive_int(burn_in, "burn_in", minimum=0)
    if burn_in >= steps:
        raise SpecError(f"burn_in must be shorter than steps; got burn_in = {burn_in}, "
                        f"steps = {steps}")
    rho = ss.plant.spectral_radius
    a = gb + (1.0 - gb) * m
    if not a * rho * rho < 1.0:
        raise SpecError(f"the user's error diverges at mu = {m:g} (a rho(A)^2 = "
                        f"{a * rho * rho:.6g} >= 1): nothing to simulate; use mu below "
                        f"mu_max = {((rho ** -2 - gb) / (1 - gb)):.6g}")
    keyed = KeyedIndicator(parse_key(key), m)
    rng = np.random.default_rng(seed)
    A, C = ss.plant.A, ss.plant.C
    K = ss.filter.K
    n = A.shape[0]
    LQ, LR = psd_factor(ss.plant.Q), np.linalg.cholesky(ss.plant.R)
    LP = psd_factor(ss.P_bar)
    IKC = np.eye(n) - K @ C
    e_s = rng.standard_normal((paths, n)) @ LP.T  # the sensor's error, steady: N(0, P_bar)
    e = e_s.copy()  # the user starts with the estimate
    noise = keyed.noise_mask(np.arange(paths), 0, steps)
    total = np.zeros(paths)
    for k in range(steps):
        w = rng.standard_normal((paths, n)) @ LQ.T
        v = rng.standard_normal((paths, C.shape[0])) @ LR.T
        e_s = (e_s @ A.T + w) @ IKC.T - v @ K.T  # e_s+ = (I - K C)(A e_s + w) - K v
        got = (rng.random(paths) >= gb) & ~noise[:, k]  # a real estimate reaches the user
        e = np.where(got[:, None], e_s, e @ A.T + w)  # else it predicts: e+ = A e + w
        if k >= burn_in:
            total += np.einsum("pi,pi->p", e, e)
    per_path = total / (steps - burn_in)
    mean, se, ci = mean_ci(per_path)
    # paths >= 2: the standard error and the interval exist
    return UserErrorResult(mean=mean, se=present(se, "se"), ci=present(ci, "ci"),
                           analytic=float(legit_error_trace(ss, gb, m)),
                           heavy_tail=bool(a * rho ** 4 >= 1.0), paths=paths, steps=steps,
                           burn_in=burn_in, seed=int(seed), key_fingerprint=keyed.fingerprint)
