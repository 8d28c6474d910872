"""The plant of eq:lti: ``x+ = A x + w``, ``y = C x + v``, as an engineer writes it.

A :class:`PlantSpec` holds the discrete model the paper analyses and is
validated once when built: dimensions consistent, entries finite, ``R``
positive definite, ``Q`` positive semidefinite (noise through a few inputs,
``Q = G Qw G'``, is the normal case).  The sensor's Kalman filter must exist:
``(A, C)`` detectable and ``(A, Q^(1/2))`` stabilisable (PBH tests,
docs/theory.md §11); a refusal says which test fails and at which mode.  The
paper's analysis needs more, and the refusals say so: a
sensor that measures something (``C != 0``) and process noise that reaches
every mode (``P_OP = L(A, Q)`` positive definite).  An unstable ``A``
(``rho(A) >= 1``) is accepted: then ``P_OP`` does not exist and the
analysis is that of docs/theory.md §13.  A partly unobservable
``(A, C)`` gives an :class:`~eavesguard.models.base.errors.AssumptionWarning`
(the paper assumes observability).

Besides the discrete form, :meth:`PlantSpec.from_continuous` samples a
continuous-time model exactly (Van Loan's method, as MATLAB's ``kalmd``),
:meth:`PlantSpec.from_noise_input` takes ``G`` and ``Qw``, and
:meth:`PlantSpec.from_statespace` a python-control ``StateSpace``.
"""

from __future__ import annotations

import math
import re
import warnings
from dataclasses import dataclass, field
from numbers import Real
from typing import Any

import numpy as np

from eavesguard.models.base.errors import AssumptionWarning, SpecError, SpecTypeError
from eavesguard.models.base.tolerances import (
    COVARIANCE_SCALE_MAX,
    COVARIANCE_SCALE_MIN,
    PBH_RTOL,
    POSDEF_RTOL,
    RANK_RTOL,
    STABILITY_MARGIN,
)
from eavesguard.models.base.validation import (
    as_matrix,
    check_covariance,
    readonly,
    shorten,
    spectral_radius,
)
from eavesguard.models.linalg.factor import psd_factor
from eavesguard.models.system.discretise import (
    noise_input_covariance,
    pbh_defects,
    sample_continuous,
)

__all__ = ["PlantSpec", "is_observable"]

#: Plant names: printable, safe in text tables, Markdown and HTML.
_NAME = re.compile(r"[\w .+\-()/,:]{1,64}")
#: State names: short labels for tables (``x1``, ``v_2``, ``angle (rad)``).
_STATE = re.compile(r"[\w .+\-()/,:]{1,32}")


def is_observable(A: np.ndarray, C: np.ndarray) -> bool:
    """Whether ``(A, C)`` is observable (rank test, relative tolerance)."""
    n = A.shape[0]
    blocks, M = [], C
    for _ in range(n):
        blocks.append(M)
        M = M @ A
    s = np.linalg.svd(np.vstack(blocks), compute_uv=False)
    return bool(s.size >= n and s[n - 1] > RANK_RTOL * max(s[0], 1.0))


def _modes(eigs: list[complex]) -> str:
    """Eigenvalues as ``0.5`` or ``0.9+0.1j``, ``, ``-separated."""
    def one(z: complex) -> str:
        return f"{z.real:.6g}" if abs(z.imag) <= 1e-12 * max(abs(z), 1.0) else f"{z:.6g}"
    return ", ".join(one(z) for z in eigs)


def _as_period(value: Any, where: str) -> float | None:
    """``dt`` in seconds: ``None`` (not given) or a finite number ``> 0``."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, Real):
        raise SpecTypeError(f"{where}.dt must be a number of seconds > 0; got "
                            f"{shorten(repr(value), 60)}")
    dt = float(value)
    if not (math.isfinite(dt) and dt > 0):
        raise SpecError(f"{where}.dt (the sampling period) must be a finite number of seconds "
                        f"> 0; got {value}")
    return dt


def _as_states(value: Any, n: int, where: str) -> tuple[str, ...] | None:
    """State names: ``None`` or ``n`` distinct short labels."""
    if value is None:
        return None
    if isinstance(value, str) or not isinstance(value, (list, tuple)):
        raise SpecTypeError(f"{where}.states must be a list of {n} state names; got "
                            f"{shorten(repr(value), 60)}")
    names = tuple(value)
    if len(names) != n:
        raise SpecError(f"{where}.states must name the {n} states of A; got {len(names)} "
                        f"name(s)")
    for s in names:
        if not isinstance(s, str) or not _STATE.fullmatch(s):
            raise SpecError(f"{where}.states entries must be 1-32 letters, digits, spaces or "
                            f". _ + - ( ) / , : ; got {shorten(repr(s), 60)}")
    if len(set(names)) != n:
        raise SpecError(f"{where}.states must be distinct; got {list(names)}")
    return names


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
    """A linear plant with Gaussian noise (eq:lti), stable or not.

    Parameters
    ----------
    A : (n, n) array_like or float
        State matrix; a number is a scalar plant.  The paper needs ``rho(A) <
        1``; an unstable ``A`` only needs the filter to exist (docs/theory.md §13).
    C : (m, n) array_like
        Output matrix, not zero.
    Q : (n, n) array_like or float
        Process noise covariance ``E[w w']``; a number means that multiple of
        ``I_n``.  Positive semidefinite, reaching every mode of ``A``
        (``(A, Q^(1/2))`` controllable, so ``P_OP`` is positive definite).
    R : (m, m) array_like or float
        Measurement noise covariance ``E[v v']``.  Positive definite.
    Sigma0 : (n, n) array_like or float, optional
        Initial state covariance ``E[x_0 x_0']``.  ``None`` (default) starts
        the state in its stationary distribution, ``Sigma0 = P_OP``, which is
        what the paper's steady-state analysis assumes.
    name : str, optional
        Label used in reports and multi-plant designs.
    dt : float, optional
        Sampling period in seconds (one step of eq:lti); when given, times are
        reported in seconds beside steps.
    states : sequence of str, optional
        Names of the ``n`` states, used in tables.
    W : (n, n) array_like, float or sequence of str, optional
        Weight of the errors: every ``J``, ``J_e``, ``tr P_OP``, certificate and
        design is ``tr(W P)`` (docs/theory.md §11.3).  A positive semidefinite
        matrix, a number (that multiple of ``I_n``) or the names of the states
        to keep (``W`` is then 1 on their diagonal, 0 elsewhere).  ``None``
        (default): ``W = I``, the paper's ``tr P``.
    form : str, optional
        How the plant was written (``"discrete"``, ``"discrete, noise input"``,
        ``"continuous"``); set by the constructors below.
    given : dict, optional
        The matrices as written when they are not ``A`` and ``Q`` (``Ac``,
        ``G``, ``Qc`` or ``G``, ``Qw``); set by the constructors below.

    Attributes
    ----------
    n, m : int
        State and output dimensions.
    spectral_radius : float
        ``rho(A)``.
    observable : bool
        Whether ``(A, C)`` is observable.

    References
    ----------
    .. [1] M. J. Crimson, J. M. Kennedy and D. E. Quevedo, "Remote State Estimation with
       Privacy Against Active Eavesdroppers", arXiv:2211.13411, 2022,
       doi:10.48550/arXiv.2211.13411.
    .. [2] docs/theory.md §2: the model.
    .. [3] docs/theory.md §11: plants as engineers write them.

    Examples
    --------
    >>> import eavesguard as eg
    >>> p = eg.Plant(A=[[0.5, 0.1], [0.4, 0.6]], C=1.0, Q=0.01, R=0.01, dt=0.1)
    >>> p.n, p.m, p.dt
    (2, 2, 0.1)
    """

    A: Any
    C: Any
    Q: Any
    R: Any
    Sigma0: Any = None
    name: str = "plant"
    dt: Any = None
    states: Any = None
    W: Any = None
    form: str = "discrete"
    given: Any = field(default=None, repr=False, compare=False)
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
        Q = check_covariance(as_matrix(self.Q, f"{p}.Q", n=n, shape=(n, n)), f"{p}.Q",
                             definite=False)
        R = check_covariance(as_matrix(self.R, f"{p}.R", n=m, shape=(m, m)), f"{p}.R")
        Sigma0 = None
        if self.Sigma0 is not None:
            Sigma0 = check_covariance(as_matrix(self.Sigma0, f"{p}.Sigma0", n=n, shape=(n, n)),
                                      f"{p}.Sigma0")
        dt = _as_period(self.dt, p)
        states = _as_states(self.states, n, p)
        W = _as_weight(self.W, n, states, p)
        _check_scales(Q, R, C, p)
        _check_transient_scale(A, Q, p)
        definite = _is_definite(Q)  # then (A, Q^(1/2)) is controllable: no PBH test needed
        _check_filter_exists(A, C, None if definite else Q, p)
        rho = spectral_radius(A)
        if not definite and rho < 1.0 - STABILITY_MARGIN:  # unstable: no P_OP to keep definite
            _check_noise_reaches_every_mode(A, Q, p)
        observable = is_observable(A, C)
        if not observable:
            warnings.warn(f"{p}: (A, C) is not observable; the paper assumes an observable pair "
                          "(sec. 2), so P_bar may not be informative in every direction",
                          AssumptionWarning, stacklevel=3)
        given = None if self.given is None else {k: readonly(v) for k, v in self.given.items()}
        for key, val in (("A", A), ("C", C), ("Q", Q), ("R", R), ("Sigma0", Sigma0),
                         ("dt", dt), ("states", states), ("W", W), ("given", given),
                         ("n", n), ("m", m), ("spectral_radius", rho), ("observable", observable)):
            object.__setattr__(self, key, val)

    @property
    def stable(self) -> bool:
        """Whether ``rho(A) < 1`` (the paper's plants); else docs/theory.md §13 applies."""
        return bool(self.spectral_radius < 1.0 - STABILITY_MARGIN)

    @property
    def weighted(self) -> bool:
        """Whether the errors are weighted (``W`` given and not the identity)."""
        return self.W is not None

    @property
    def state_names(self) -> tuple[str, ...]:
        """The state names, ``x1 .. xn`` when none were given."""
        return self.states if self.states is not None else tuple(f"x{i + 1}"
                                                                 for i in range(self.n))

    @classmethod
    def from_continuous(cls, Ac: Any, C: Any, Qc: Any, R: Any, dt: Any, *, G: Any = None,
                        Sigma0: Any = None, name: str = "plant", states: Any = None,
                        W: Any = None) -> PlantSpec:
        """Sample ``dx = Ac x dt + G dbeta``, ``y_k = C x(k dt) + v_k`` exactly every ``dt`` s.

        ``A = e^(Ac dt)`` and ``Q = int_0^dt e^(Ac s) G Qc G' e^(Ac' s) ds``
        (Van Loan's method, as MATLAB's ``kalmd``; docs/theory.md §11).

        Parameters
        ----------
        Ac : (n, n) array_like or float
            Continuous-time dynamics (Hurwitz for the sampled plant to be stable).
        C : (m, n) array_like
            Output matrix.
        Qc : (p, p) array_like or float
            Intensity (power spectral density) of the white process noise,
            positive semidefinite.
        R : (m, m) array_like or float
            Covariance of the sampled measurement noise ``v_k``, as for a
            discrete plant.
        dt : float
            Sampling period, seconds, ``> 0``.
        G : (n, p) array_like, optional
            Noise input (default: the identity, ``p = n``).
        Sigma0, name, states, W : optional
            As for :class:`PlantSpec`.

        Examples
        --------
        >>> import eavesguard as eg
        >>> p = eg.Plant.from_continuous(Ac=-1.0, C=1.0, Qc=1.0, R=0.1, dt=0.5)
        >>> round(float(p.A[0, 0]), 6), round(float(p.Q[0, 0]), 6)
        (0.606531, 0.31606)
        """
        pre = f"plant '{name}'" if name != "plant" else "plant"
        period = _as_period(dt, pre)
        if period is None:
            raise SpecError(f"{pre}.dt (the sampling period, seconds) is needed to sample the "
                            "continuous-time model Ac")
        Acm = as_matrix(Ac, f"{pre}.Ac", n=1, square=True)
        n = Acm.shape[0]
        Gm, Qcm = _noise_input(G, Qc, n, pre, "Qc")
        if float(np.max(np.abs(Acm))) * period > 700:
            raise SpecError(f"{pre}: |Ac| dt = {float(np.max(np.abs(Acm))) * period:.3g} is too "
                            "large to sample (e^(Ac dt) overflows); use a shorter dt or rescale "
                            "time")
        A, Q = sample_continuous(Acm, Gm, Qcm, period)
        return cls(A=A, C=C, Q=Q, R=R, Sigma0=Sigma0, name=name, dt=period, states=states, W=W,
                   form="continuous", given={"Ac": Acm, "G": Gm, "Qc": Qcm})

    @classmethod
    def from_noise_input(cls, A: Any, C: Any, G: Any, Qw: Any, R: Any, *, Sigma0: Any = None,
                         name: str = "plant", dt: Any = None, states: Any = None,
                         W: Any = None) -> PlantSpec:
        """A discrete plant whose noise enters through ``G``: ``x+ = A x + G w``, ``Q = G Qw G'``.

        Parameters
        ----------
        A, C, R : array_like
            As for :class:`PlantSpec`.
        G : (n, p) array_like or None
            Noise input (``None``: the identity).
        Qw : (p, p) array_like or float
            Covariance of ``w``, positive semidefinite.
        Sigma0, name, dt, states, W : optional
            As for :class:`PlantSpec`.

        Examples
        --------
        >>> import eavesguard as eg
        >>> p = eg.Plant.from_noise_input(A=[[0.5, 0.1], [0.0, 0.6]], C=[[1.0, 0.0]],
        ...                               G=[[0.0], [1.0]], Qw=0.01, R=0.01)
        >>> p.Q.tolist()
        [[0.0, 0.0], [0.0, 0.01]]
        """
        pre = f"plant '{name}'" if name != "plant" else "plant"
        Am = as_matrix(A, f"{pre}.A", n=1, square=True)
        Gm, Qwm = _noise_input(G, Qw, Am.shape[0], pre, "Qw")
        return cls(A=Am, C=C, Q=noise_input_covariance(Gm, Qwm), R=R, Sigma0=Sigma0,
                   name=name, dt=dt, states=states, W=W, form="discrete, noise input",
                   given={"G": Gm, "Qw": Qwm})

    @classmethod
    def from_statespace(cls, sys: Any, Q: Any = None, R: Any = None, *, Qc: Any = None,
                        Qw: Any = None, G: Any = None, noise_input: str | None = None,
                        dt: Any = None, Sigma0: Any = None, name: str = "plant",
                        states: Any = None, W: Any = None) -> PlantSpec:
        """Build from a python-control ``StateSpace``, continuous or discrete time.

        The plant of eq:lti has no control input: ``sys.A`` and ``sys.C`` are
        the dynamics and the output, and ``sys.B`` is used only as the noise
        input when ``noise_input="B"``.

        Parameters
        ----------
        sys : control.StateSpace
            Continuous time (``sys.dt == 0``): sampled exactly every ``dt``
            seconds (:meth:`from_continuous`), with the noise intensity ``Qc``.
            Discrete time: ``sys.dt`` (a number) is the sampling period; give
            ``Q``, or ``Qw`` with the noise input.
        Q : (n, n) array_like, optional
            Discrete process noise covariance (discrete ``sys``, no noise input).
        R : (m, m) array_like
            Covariance of the sampled measurement noise.
        Qc, Qw : array_like, optional
            Noise intensity (continuous ``sys``) or covariance of the noise
            input (discrete ``sys``).
        G : (n, p) array_like, optional
            Noise input; default the identity.
        noise_input : {"B"}, optional
            Use ``sys.B`` as ``G``.
        dt : float, optional
            Sampling period in seconds: required for a continuous ``sys``; for a
            discrete one it overrides ``sys.dt`` (needed when ``sys.dt`` is
            ``True``, "unspecified", and seconds are wanted).
        Sigma0, name, states, W : optional
            As for :class:`PlantSpec`; ``states`` defaults to ``sys``'s state
            labels when they were named.

        Examples
        --------
        >>> import control
        >>> import eavesguard as eg
        >>> sys = control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
        >>> p = eg.Plant.from_statespace(sys, Qc=1.0, R=0.1, dt=0.5, noise_input="B")
        >>> p.form, p.dt
        ('continuous', 0.5)
        """
        pre = f"plant '{name}'" if name != "plant" else "plant"
        for attr in ("A", "B", "C"):
            if not hasattr(sys, attr):
                raise SpecTypeError(f"{pre}: from_statespace needs a control.StateSpace "
                                    f"(with A, B, C); got {type(sys).__name__}")
        if R is None:
            raise SpecError(f"{pre}.R (the measurement noise covariance) is needed")
        if noise_input is not None:
            if noise_input != "B":
                raise SpecError(f"{pre}: noise_input must be 'B' (use sys.B as the noise "
                                f"input) or None; got {noise_input!r}")
            if G is not None:
                raise SpecError(f"{pre}: give G or noise_input='B', not both")
            G = np.asarray(sys.B, dtype=float)
        if states is None:
            labels = tuple(getattr(sys, "state_labels", ()) or ())
            if labels and all(isinstance(s, str) and _STATE.fullmatch(s) for s in labels):
                states = labels  # named by the user (python-control's default x[i] is not)
        sys_dt = getattr(sys, "dt", None)
        A, C = np.asarray(sys.A, dtype=float), np.asarray(sys.C, dtype=float)
        if sys_dt is not None and sys_dt is not True and sys_dt == 0:
            if Q is not None or Qw is not None:
                raise SpecError(f"{pre}: a continuous-time StateSpace takes the noise intensity "
                                "Qc, not a discrete covariance Q or Qw")
            if Qc is None:
                raise SpecError(f"{pre}.Qc (the continuous-time noise intensity) is needed for "
                                "a continuous-time StateSpace")
            return cls.from_continuous(A, C, Qc, R, dt, G=G, Sigma0=Sigma0, name=name,
                                       states=states, W=W)
        if Qc is not None:
            raise SpecError(f"{pre}: Qc is the intensity of a continuous-time model; this "
                            "StateSpace is discrete: give Q, or Qw with the noise input")
        if dt is None and sys_dt is not None and sys_dt is not True:
            dt = sys_dt
        if Qw is not None:
            if Q is not None:
                raise SpecError(f"{pre}: give Q, or Qw with the noise input G, not both")
            return cls.from_noise_input(A, C, G, Qw, R, Sigma0=Sigma0, name=name, dt=dt,
                                        states=states, W=W)
        if G is not None:
            raise SpecError(f"{pre}: the noise input G goes with its covariance Qw "
                            "(Q = G Qw G'); got G with Q")
        if Q is None:
            raise SpecError(f"{pre}.Q (the process noise covariance) is needed, or Qw with "
                            "the noise input")
        return cls(A=A, C=C, Q=Q, R=R, Sigma0=Sigma0, name=name, dt=dt, states=states, W=W)

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python form (lists), for JSON reports."""
        out: dict[str, Any] = {"name": self.name}
        for key in ("A", "C", "Q", "R", "Sigma0"):
            val = getattr(self, key)
            out[key] = None if val is None else np.asarray(val).tolist()
        out["dt"] = self.dt
        out["states"] = list(self.state_names)
        out["W"] = None if self.W is None else np.asarray(self.W).tolist()
        out["form"] = self.form
        if self.given:
            out["given"] = {k: np.asarray(v).tolist() for k, v in self.given.items()}
        return out


def _as_weight(value: Any, n: int, states: tuple[str, ...] | None,
               p: str) -> np.ndarray | None:
    """``W``: ``None`` (the identity), a PSD ``n x n`` matrix, or the names of states to keep."""
    if value is None:
        return None
    if isinstance(value, (list, tuple)) and value and all(isinstance(v, str) for v in value):
        names = states if states is not None else tuple(f"x{i + 1}" for i in range(n))
        unknown = [v for v in value if v not in names]
        if unknown:
            raise SpecError(f"{p}.W names unknown state(s) {', '.join(map(repr, unknown))}; "
                            f"the states are {', '.join(names)} (set them with states = [...])")
        W = np.diag([1.0 if name in value else 0.0 for name in names])
    else:
        W = check_covariance(as_matrix(value, f"{p}.W", n=n, shape=(n, n)), f"{p}.W",
                             definite=False)
        if not np.any(W):
            raise SpecError(f"{p}.W is zero: it weights no error; give a positive "
                            "semidefinite matrix or the states to keep")
    if np.array_equal(W, np.eye(n)):
        return None  # the identity: the paper's tr P, computed as before
    return readonly(W)


def _noise_input(G: Any, cov: Any, n: int, pre: str, key: str) -> tuple[np.ndarray, np.ndarray]:
    """``(G, cov)`` checked: ``G`` is ``(n, p)`` (default ``I_n``), ``cov`` ``(p, p)`` PSD."""
    Gm = readonly(np.eye(n)) if G is None else as_matrix(G, f"{pre}.G", n=n, shape=(n, None))
    p = Gm.shape[1]
    covm = check_covariance(as_matrix(cov, f"{pre}.{key}", n=p, shape=(p, p)), f"{pre}.{key}",
                            definite=False)
    return Gm, covm


def _check_scales(Q: np.ndarray, R: np.ndarray, C: np.ndarray, p: str) -> None:
    """Refuse a noiseless plant, a blind sensor, and covariances of unusable size."""
    if not np.any(Q):
        raise SpecError(f"{p}.Q is zero: the plant has no process noise, so its state is "
                        "known exactly in steady state (P_OP = 0) and there is nothing to keep "
                        "confidential; give the process noise covariance")
    if not np.any(C):
        raise SpecError(f"{p}.C is zero: the sensor measures nothing, so (A, C) is unobservable "
                        "in every mode and the filter is open loop (P_bar = P_OP); give the "
                        "output matrix")
    for key, M in (("Q", Q), ("R", R)):
        size = float(np.max(np.abs(M)))
        if not COVARIANCE_SCALE_MIN <= size <= COVARIANCE_SCALE_MAX:
            raise SpecError(f"{p}.{key} has entries of size {size:.3g}, outside "
                            f"[{COVARIANCE_SCALE_MIN:g}, {COVARIANCE_SCALE_MAX:g}]; rescale "
                            "the state and output units")


def _is_definite(Q: np.ndarray) -> bool:
    """``Q`` positive definite by the test every covariance passes (``POSDEF_RTOL``)."""
    eig = np.linalg.eigvalsh(Q)
    return bool(eig[-1] > 0 and eig[0] > POSDEF_RTOL * eig[-1])


def _check_filter_exists(A: np.ndarray, C: np.ndarray, Q: np.ndarray | None, p: str) -> None:
    """The steady-state Kalman filter exists: ``(A, C)`` detectable, ``(A, Q^(1/2))`` stabilisable.

    PBH tests on the modes with ``|lambda| >= 1 - STABILITY_MARGIN``
    (docs/theory.md §11); run before the stability check so that the refusal
    names the more basic cause.  ``Q = None``: positive definite, stabilisable.
    """
    radius = 1.0 - STABILITY_MARGIN
    bad = pbh_defects(A.T, C.T, rtol=PBH_RTOL, radius=radius)
    if bad:
        raise SpecError(f"{p}: (A, C) is not detectable: the mode(s) at eigenvalue "
                        f"{_modes(bad)} of A (|lambda| >= 1) are not seen by C, so no Kalman "
                        "filter exists; measure those states")
    bad = [] if Q is None else pbh_defects(A, psd_factor(Q), rtol=PBH_RTOL, radius=radius)
    if bad:
        raise SpecError(f"{p}: (A, Q^(1/2)) is not stabilisable: the mode(s) at eigenvalue "
                        f"{_modes(bad)} of A (|lambda| >= 1) get no process noise, so the "
                        "filter's Riccati equation has no stabilising solution; give those "
                        "states process noise")


def _check_noise_reaches_every_mode(A: np.ndarray, Q: np.ndarray, p: str) -> None:
    """``P_OP = L(A, Q)`` is positive definite: ``(A, Q^(1/2))`` controllable (PBH, all modes).

    A stable mode with no process noise has zero steady-state variance; the
    paper's ratios ``J / tr P_OP`` and the balanced LMIs (docs/theory.md §4)
    divide by ``P_OP`` in every direction.
    """
    bad = pbh_defects(A, psd_factor(Q), rtol=PBH_RTOL)
    if bad:
        raise SpecError(f"{p}: the process noise Q reaches no part of the mode(s) at eigenvalue "
                        f"{_modes(bad)} of A ((A, Q^(1/2)) is not controllable), so that part of "
                        "the state decays to exactly zero and P_OP = L(A, Q) is singular; give it "
                        "process noise or remove those states")
