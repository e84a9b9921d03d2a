"""Argument checks at the library's boundary: arrays of the right shape, finite numbers.

They turn what a caller passes into float arrays (so an ``int`` gain works) and raise
:class:`~robots.errors.InvalidParameter` naming the argument, the value and what is valid, instead
of letting a NaN or a shape error surface deep inside numpy or Pinocchio.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from robots.errors import InvalidParameter

__all__ = ["as_scalar", "as_vector"]

_SMALL = 32  # up to this many entries, a Python loop checks finiteness faster than numpy


def _as_float_array(name: str, value: Any, valid: str) -> np.ndarray:
    if isinstance(value, (str, bytes)) or value is None:
        raise InvalidParameter(name, value, valid)
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidParameter(name, value, valid) from None
    return array


def as_vector(name: str, value: Any, size: int | tuple[int, ...]) -> np.ndarray:
    """Return ``value`` as a finite float vector of one of the given sizes.

    Args:
        name: The argument's name, for the error message.
        value: Anything ``numpy.asarray`` turns into a 1-D array of numbers.
        size: The accepted length, or a tuple of accepted lengths.

    Returns:
        A new float array of shape (n,) (a copy: the caller's array is never aliased).

    Raises:
        InvalidParameter: wrong type, wrong shape, or a NaN or infinite entry.
    """
    if type(value) is np.ndarray and value.dtype == np.float64 and value.ndim == 1:
        # the common case, a float vector, checked in a microsecond: a control loop calls this
        # every tick; anything else, and every error, takes the general path below
        n = value.shape[0]
        if ((n == size) if type(size) is int else (n in size)) and n <= _SMALL:
            isfinite = math.isfinite
            if all(isfinite(x) for x in value.tolist()):
                return value.copy()
    sizes = (size,) if isinstance(size, int) else tuple(size)
    shapes = " or ".join(f"({n},)" for n in sizes)
    valid = f"a finite float vector of shape {shapes}"
    array = _as_float_array(name, value, valid)
    if array.ndim != 1 or array.shape[0] not in sizes:
        raise InvalidParameter(name, value, f"{valid}, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise InvalidParameter(name, value, f"{valid}, got a NaN or infinite entry")
    return array.copy()


def as_scalar(
    name: str,
    value: Any,
    *,
    low: float = -np.inf,
    high: float = np.inf,
    low_open: bool = False,
) -> float:
    """Return ``value`` as a finite float in ``[low, high]`` (``(low, high]`` if ``low_open``).

    Raises:
        InvalidParameter: not a real number, not finite, or out of range.
    """
    if (
        isinstance(value, float)
        and math.isfinite(value)
        and value <= high
        and (value > low if low_open else value >= low)
    ):  # the common case, checked without numpy; anything else takes the general path
        return float(value)
    lo = "(" if low_open else "["
    valid = f"a finite real number in {lo}{low:g}, {high:g}]"
    array = _as_float_array(name, value, valid)
    if array.ndim != 0 or not np.isfinite(array):
        raise InvalidParameter(name, value, valid)
    x = float(array)
    if x < low or x > high or (low_open and x == low):
        raise InvalidParameter(name, value, valid)
    return x
