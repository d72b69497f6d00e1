"""Checks of user-facing arguments, shared by every package of the project.

Every constructor and ``solve`` validates its arguments with these helpers, so a wrong value
fails early with a :class:`~robots.errors.ConfigurationError` or
:class:`~robots.errors.ShapeError` that names the argument, instead of a numpy, cvxpy or
CasADi error from deep inside a computation.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from robots.errors import ConfigurationError, ShapeError


def real(value: object, name: str, *, low: float = -math.inf, low_open: bool = False,
         high: float = math.inf) -> float:
    """Return ``value`` as a finite float in the given range.

    Parameters
    ----------
    value : object
        The argument (a real number; bools are rejected).
    name : str
        Its name, for the message.
    low : float
        Lower bound (inclusive unless ``low_open``).
    low_open : bool
        Whether the lower bound is excluded.
    high : float
        Upper bound (inclusive).

    Returns
    -------
    float

    Raises
    ------
    ConfigurationError
        If ``value`` is not a finite real number in the range.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ConfigurationError(f"{name} must be a real number, got {value!r}")
    v = float(value)
    below = v <= low if low_open else v < low
    if not math.isfinite(v) or below or v > high:
        bound = "(" if low_open else "["
        raise ConfigurationError(
            f"{name} must be finite and lie in {bound}{low}, {high}], got {value!r}")
    return v


def integer(value: object, name: str, *, low: int) -> int:
    """Return ``value`` as an int ``>= low`` (bools and floats are rejected).

    Raises
    ------
    ConfigurationError
        If ``value`` is not an integer ``>= low``.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < low:
        raise ConfigurationError(f"{name} must be an integer >= {low}, got {value!r}")
    return int(value)


def finite_array(value: object, shape: tuple[int, ...], name: str) -> np.ndarray:
    """Return ``value`` as a finite float array of the given shape.

    Parameters
    ----------
    value : object
        Array-like argument.
    shape : tuple of int
        Expected shape (a 1-d shape also accepts any array with that many elements, e.g. a
        column vector).
    name : str
        Its name, for the message.

    Returns
    -------
    numpy.ndarray

    Raises
    ------
    ShapeError
        If ``value`` is not numeric, has another shape, or holds a NaN or an infinity.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ShapeError(f"{name} must be numeric with shape {shape}, got {value!r}"
                             ) from None
    given = arr.shape                                    # np.shape(value)
    if len(shape) == 1:
        arr = arr.reshape(-1)
    if arr.shape != shape:
        raise ShapeError(f"{name} must have shape {shape}, got {given}")
    if not np.all(np.isfinite(arr)):
        raise ShapeError(f"{name} must be finite, got {arr}")
    return arr


def probability(value: object, name: str) -> float:
    """Return ``value`` as a float in the open interval (0, 1).

    For confidence and false-alarm parameters (beta, delta, a test level), where both ends
    are meaningless: 0 asks for certainty, 1 for nothing.

    Raises
    ------
    ConfigurationError
        If ``value`` is not a real number (bools are rejected) strictly between 0 and 1.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ConfigurationError(f"{name} must be a real number in (0, 1), got {value!r}")
    v = float(value)
    if not 0.0 < v < 1.0:          # also rejects NaN
        raise ConfigurationError(f"{name} must lie in (0, 1), got {value!r}")
    return v


def real_array(value: object, shape: tuple[int, ...], name: str) -> np.ndarray:
    """Return ``value`` as a float array of the given shape, without checking finiteness.

    Unlike :func:`finite_array`, only real numbers are accepted: an array or sequence of
    complex numbers, strings, bools or other objects is rejected (``numpy.asarray(...,
    dtype=float)`` would convert ``"1.5"`` and drop an imaginary part). Finiteness is left to
    the caller, for callers that treat a NaN differently from a malformed argument.

    Parameters
    ----------
    value : object
        Array-like argument.
    shape : tuple of int
        Expected shape (a 1-d shape also accepts any array with that many elements).
    name : str
        Its name, for the message.

    Returns
    -------
    numpy.ndarray
        A float64 array (a new one unless ``value`` already is a float64 array of that shape).

    Raises
    ------
    ShapeError
        If ``value`` does not hold real numbers or has another shape.
    """
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError):            # e.g. ragged nested sequences
        raise ShapeError(f"{name} must be real numbers with shape {shape}, got {value!r}"
                         ) from None
    if arr.dtype.kind not in "iuf":
        raise ShapeError(f"{name} must be real numbers with shape {shape}, got an array of "
                         f"dtype {arr.dtype} ({value!r})")
    arr = arr.astype(float, copy=False)
    given = arr.shape                                    # np.shape(value)
    if len(shape) == 1:
        arr = arr.reshape(-1)
    if arr.shape != shape:
        raise ShapeError(f"{name} must have shape {shape}, got {given}")
    return arr


def point_array(value: object, name: str, min_rows: int = 1) -> np.ndarray:
    """Return ``value`` as a finite float array of planar points, shape ``(W, 2)``, W >= min_rows.

    Parameters
    ----------
    value : object
        Array-like of points (m).
    name : str
        Its name, for the message.
    min_rows : int
        Fewest points accepted (1 for a path, 3 for a polygon).

    Returns
    -------
    numpy.ndarray
        A float64 array of shape ``(W, 2)``.

    Raises
    ------
    ShapeError
        Naming ``name`` if the value is not numeric, has another shape or is not finite.
    """
    form = f"(W >= {min_rows}, 2)"
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ShapeError(f"{name} must be numeric with shape {form}, got {value!r}") from None
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < min_rows:
        raise ShapeError(f"{name} must have shape {form}, got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ShapeError(f"{name} must be finite")
    return arr
