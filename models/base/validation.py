"""Input checks shared by every spec: matrices, covariances, probabilities.

Modelled on scikit-learn's ``sklearn/utils/validation.py``: each check either
returns a clean, read-only copy of its input or raises an
error whose message names the field: :class:`~eavesguard.models.base.errors.SpecTypeError`
(a ``TypeError``) for a value of the wrong type, :class:`~eavesguard.models.base.errors.SpecError`
for a wrong value or shape.
"""

from __future__ import annotations

import math
from enum import StrEnum
from numbers import Real
from typing import Any, TypeVar

import numpy as np

from eavesguard.models.base.errors import SpecError, SpecTypeError, UnstableSystemError
from eavesguard.models.base.tolerances import POSDEF_RTOL, STABILITY_MARGIN, SYMMETRY_RTOL, TINY

E = TypeVar("E", bound=StrEnum)

__all__ = [
    "as_matrix",
    "as_real",
    "require_finite",
    "as_probability",
    "as_positive_int",
    "MAX_INT",
    "as_choice",
    "check_covariance",
    "check_stable",
    "readonly",
    "shorten",
    "printable",
    "as_path",
    "MAX_ECHO",
    "spectral_radius",
    "present",
]


def readonly(M: np.ndarray) -> np.ndarray:
    """Return a float64 copy of ``M`` that cannot be written to."""
    out = np.array(M, dtype=float, copy=True)
    out.flags.writeable = False
    return out


#: Longest user text (a name, a path) echoed in an error line.
MAX_ECHO = 200


def shorten(text: str, limit: int = MAX_ECHO) -> str:
    """``text`` cut to ``limit`` characters with an ellipsis (for echoing user input)."""
    return text if len(text) <= limit else text[:limit - 3] + "..."


def as_path(value: object, name: str) -> str:
    """A file-system path as text: a ``str``, ``bytes`` or :class:`os.PathLike` (``Path``).

    Raises
    ------
    SpecTypeError
        Anything else (``open(3)`` would open file descriptor 3; ``Path(3)`` is a
        plain ``TypeError`` naming no argument).
    """
    import os

    if isinstance(value, (str, bytes, os.PathLike)) and not isinstance(value, bool):
        try:
            text = os.fsdecode(value)
        except TypeError:  # a PathLike whose __fspath__ returns neither str nor bytes
            text = None
        if text:
            return text
        if text == "":
            raise SpecError(f"{name} must be a path; got an empty string")
    raise SpecTypeError(f"{name} must be a path (a str or pathlib.Path); got "
                        f"{type(value).__name__} {_describe(value)}")


def printable(text: str) -> str:
    """``text`` with the undecodable bytes of a file name shown as ``\\xff`` escapes.

    A path that is not valid UTF-8 reaches Python with lone surrogates
    (``os.fsdecode``'s ``surrogateescape``), which no UTF-8 file, JSON or
    terminal can hold (``UnicodeEncodeError: surrogates not allowed``).  The
    original bytes are recovered and every byte that is not UTF-8 is shown
    as an escape, so the text can be written anywhere and still names the file.
    """
    try:
        text.encode("utf-8")
        return text
    except UnicodeEncodeError:
        pass
    try:
        raw = text.encode("utf-8", "surrogateescape")
    except UnicodeEncodeError:  # surrogates that are no escaped bytes
        return text.encode("utf-8", "backslashreplace").decode("utf-8")
    return raw.decode("utf-8", "backslashreplace")


def _describe(value: object) -> str:
    return shorten(repr(value), 60)


#: Largest magnitude a float field holds (double precision).
FLOAT_MAX = 1.7976931348623157e308


def as_real(value: object, name: str, *, expected: str = "a number") -> float:
    """A real number (a Python or numpy scalar, or a 0-d array) as a float.

    Refuses what ``float`` would take silently or fail on with a built-in
    error: ``True``/``False``, strings and bytes (``float(b'0.5')`` is 0.5),
    complex numbers, and integers beyond double precision (``OverflowError``).
    Does not check finiteness (callers do, with their own message).

    Raises
    ------
    SpecTypeError
        Not a real number.
    SpecError
        An integer too large for a double (above about 1.8e308).
    """
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, Real):
        raise SpecTypeError(f"{name} must be {expected}; got {_describe(value)}")
    try:
        return float(value)
    except OverflowError:
        whole = int(math.trunc(value))
        raise SpecError(f"{name} must be {expected}; got {_describe_int(whole)}, beyond "
                        f"double precision (at most {FLOAT_MAX:.2g})") from None


def _as_float_array(value: object, name: str) -> np.ndarray:
    """A nested list or array of real numbers as a float array (no strings, bytes, complex)."""
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError):
        raw = None
    if raw is None or raw.dtype.kind in "SUVc" or (raw.dtype.kind == "O" and not all(
            isinstance(v, Real) and not isinstance(v, (bool, np.bool_)) for v in raw.flat)):
        kind = "complex numbers are not accepted; " if raw is not None and \
            raw.dtype.kind == "c" else ""
        raise SpecTypeError(f"{name} must be a matrix of numbers (a list of rows of reals); "
                            f"{kind}got {_describe(value)}")
    if raw.dtype.kind == "O":  # Python integers beyond int64
        try:
            return np.array([float(v) for v in raw.flat], dtype=float).reshape(raw.shape)
        except OverflowError:
            raise SpecError(f"{name} must have entries within double precision (at most "
                            f"{FLOAT_MAX:.2g} in size); got an integer beyond it") from None
    return np.array(raw, dtype=float)


def _holds_bool(value: object) -> bool:
    """Whether a nested list (or array) holds a boolean, which numpy would read as 0 or 1."""
    if isinstance(value, (bool, np.bool_)):
        return True
    if isinstance(value, np.ndarray):
        return value.dtype == bool
    if isinstance(value, (list, tuple)):
        return any(_holds_bool(v) for v in value)
    return False


def as_matrix(value: object, name: str, *, n: int | None = None, square: bool = False,
              shape: tuple[int | None, int | None] | None = None) -> np.ndarray:
    """Turn a matrix, a nested list or a number into a finite float matrix.

    Parameters
    ----------
    value : array_like or float
        The matrix.  A plain number ``s`` means ``s * I_n`` and needs ``n``.
    name : str
        Field name used in error messages (``"plant.Q"``).
    n : int, optional
        Dimension used to expand a scalar into a multiple of the identity.
    square : bool, optional
        Require a square matrix.
    shape : tuple, optional
        Required shape; ``None`` entries are free.

    Returns
    -------
    M : (p, q) ndarray
        A read-only float64 copy.
    """
    if isinstance(value, bool) or isinstance(value, (str, bytes)):
        raise SpecTypeError(f"{name} must be a matrix or a number; got {_describe(value)}")
    if isinstance(value, Real) and not isinstance(value, np.ndarray):
        if n is None:
            raise SpecError(f"{name} is a number, which needs a known dimension; give a matrix")
        s = as_real(value, name, expected="a matrix or a number")
        if not math.isfinite(s):
            raise SpecError(f"{name} must be finite; got {value}")
        return readonly(s * np.eye(n))
    if _holds_bool(value):
        raise SpecError(f"{name} must be a matrix of numbers; true/false are not numbers; got "
                        f"{_describe(value)}")
    M = _as_float_array(value, name)
    if M.ndim == 0:
        return as_matrix(float(M), name, n=n, square=square, shape=shape)
    if M.ndim == 1 and n is not None and M.size == n * n:
        M = M.reshape(n, n)
    if M.ndim != 2:
        raise SpecError(f"{name} must be a 2-D matrix (a list of rows); got an array of "
                        f"{M.ndim} dimension(s) with shape {M.shape}")
    if M.size == 0:
        raise SpecError(f"{name} must not be empty")
    if not np.all(np.isfinite(M)):
        raise SpecError(f"{name} must have finite entries; got NaN or inf in "
                        f"{_describe(M.tolist())}")
    if square and M.shape[0] != M.shape[1]:
        raise SpecError(f"{name} must be square; got shape {M.shape}")
    if shape is not None:
        for axis, want in enumerate(shape):
            if want is not None and M.shape[axis] != want:
                raise SpecError(f"{name} must have shape "
                                f"({shape[0] if shape[0] is not None else '*'}, "
                                f"{shape[1] if shape[1] is not None else '*'}); got {M.shape}")
    return readonly(M)


def check_covariance(M: np.ndarray, name: str, *, definite: bool = True) -> np.ndarray:
    """Check that ``M`` is symmetric and positive (semi)definite; symmetrise it.

    Symmetry is checked scaled and two-sided, as scikit-learn's
    ``check_symmetric``: ``|M - M'| <= SYMMETRY_RTOL * max|M|``.

    Parameters
    ----------
    M : (n, n) ndarray
        Candidate covariance.
    name : str
        Field name for messages.
    definite : bool, optional
        Require positive definiteness (default) rather than semidefiniteness.

    Returns
    -------
    M : (n, n) ndarray
        ``0.5 (M + M')``, read-only.
    """
    scale = max(float(np.max(np.abs(M))), TINY)
    rel = float(np.max(np.abs(M / scale - M.T / scale)))  # scaled: no overflow near 1e308
    if rel > SYMMETRY_RTOL:
        raise SpecError(f"{name} must be symmetric; largest |M - M'| entry is "
                        f"{rel * scale:.3g} (relative {rel:.3g})")
    S = 0.5 * M + 0.5 * M.T  # the same bits as 0.5 (M + M'), without overflow
    eig = np.linalg.eigvalsh(S)
    lo, hi = float(eig[0]), float(eig[-1])
    if definite and (hi <= 0 or lo <= POSDEF_RTOL * hi):
        raise SpecError(f"{name} must be positive definite; its smallest eigenvalue is {lo:.3g}")
    if not definite and lo < -POSDEF_RTOL * max(hi, TINY):
        raise SpecError(f"{name} must be positive semidefinite; its smallest eigenvalue "
                        f"is {lo:.3g}")
    return readonly(S)


def spectral_radius(A: np.ndarray) -> float:
    """Largest eigenvalue modulus ``rho(A)``."""
    return float(np.max(np.abs(np.linalg.eigvals(A))))


def check_stable(A: np.ndarray, name: str = "plant.A") -> float:
    """Raise :class:`UnstableSystemError` unless ``rho(A) < 1``; return ``rho(A)``."""
    rho = spectral_radius(A)
    if not rho < 1.0 - STABILITY_MARGIN:
        raise UnstableSystemError(
            f"{name} must be Schur stable (spectral radius below 1 by at least "
            f"{STABILITY_MARGIN:g}, the paper's rho(A) < 1); got spectral radius {rho:.12g}"
        )
    return rho


def as_probability(value: object, name: str, *, low_open: bool = True,
                   high_open: bool = True) -> float:
    """Check a probability lies in ``(0, 1)`` (ends optionally closed).

    Parameters
    ----------
    value : float
        Candidate.
    name : str
        Field name for messages.
    low_open, high_open : bool, optional
        Whether 0 and 1 are excluded (default: both excluded).
    """
    lo_b, hi_b = ("(" if low_open else "["), (")" if high_open else "]")
    p = as_real(value, name, expected=f"a number in {lo_b}0, 1{hi_b}")
    ok = math.isfinite(p) and (p > 0 if low_open else p >= 0) and (p < 1 if high_open else p <= 1)
    if not ok:
        raise SpecError(f"{name} must be in {lo_b}0, 1{hi_b}; got {value}")
    return p


#: Largest count or seed accepted anywhere (a signed 64-bit integer, what numpy holds).
MAX_INT = 2**63 - 1


def _describe_int(value: int | np.integer) -> str:
    text = str(value)
    return text if len(text) <= 30 else f"an integer of {len(text)} digits"


def as_positive_int(value: object, name: str, *, minimum: int = 1,
                    maximum: int = MAX_INT) -> int:
    """Check an integer count lies in ``[minimum, maximum]`` (default: below 2^63)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        else:
            raise SpecTypeError(f"{name} must be an integer >= {minimum}; got "
                                f"{_describe(value)}")
    if int(value) < minimum:
        raise SpecError(f"{name} must be an integer >= {minimum}; got {_describe_int(value)}")
    if int(value) > maximum:
        raise SpecError(f"{name} must be an integer from {minimum:,} to {maximum:,}; got "
                        f"{_describe_int(value)}")
    return int(value)


def as_choice(value: object, name: str, choices: type[E]) -> E:
    """The member of the choice ``choices`` (:mod:`models.base.choices`) named by ``value``.

    Raises :class:`SpecTypeError` for a value that is not a string and
    :class:`SpecError` for an unknown one; both messages list the valid values.
    """
    valid = ", ".join(repr(c.value) for c in choices)
    if not isinstance(value, str):
        raise SpecTypeError(f"{name} must be a string, one of {valid}; got {_describe(value)}")
    try:
        return choices(value)
    except ValueError:
        raise SpecError(f"{name} must be one of {valid}; got {value!r}") from None


def require_finite(value: Any, what: str, fix: str) -> Any:
    """Return ``value`` (an array, or a list of arrays) if every entry is finite, else
    refuse the overflow in one line.

    A computed quantity that overflows double precision (``inf``, or the
    ``nan`` of ``inf - inf``) must never reach the user as a number or a
    verdict; the message says what overflowed and how to avoid it.

    Raises
    ------
    SpecError
        ``"overflow in {what} (beyond double precision, 1.8e308); {fix}"``.
    """
    parts = value if isinstance(value, (list, tuple)) else [value]
    if not all(np.all(np.isfinite(np.asarray(v, dtype=float))) for v in parts):
        raise SpecError(f"overflow in {what} (beyond double precision, 1.8e308); {fix}")
    return value


T = TypeVar("T")


def present(value: T | None, what: str) -> T:
    """Return an optional field that the caller's branch guarantees is set.

    For the type checker: a field that is ``None`` only in another form, channel
    model or detector (``w`` of the innovation form, ``markov`` of i.i.d. losses)
    is narrowed here instead of by an unchecked cast.

    Raises
    ------
    AssertionError
        ``value`` is ``None``: a bug of the toolkit, never of the input.
    """
    if value is None:
        raise AssertionError(f"{what} is unset here (an internal invariant of eavesguard)")
    return value
