"""Argument checks shared by the public functions.

Every check names the argument, says what was expected and what arrived, and raises ``ValueError``
(wrong value or shape) or ``TypeError`` (wrong kind of object).
"""

from __future__ import annotations

import numbers
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

SYMMETRY_TOL = 1e-9
DEFINITENESS_TOL = 1e-10


def _float_array(value: ArrayLike, name: str, kind: str, numeric_kind: str) -> np.ndarray:
    """``np.array(value, dtype=float)``, with a TypeError naming the argument for None or non-numbers."""
    if value is None:
        raise TypeError(f"{name} must be {kind}, got None")
    try:
        return np.array(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise TypeError(f"{name} must be {numeric_kind}, got {type(value).__name__}: {error}") from None


def matrix(value: ArrayLike, name: str, *, shape: tuple[int | None, int | None] | None = None) -> np.ndarray:
    """Return ``value`` as a finite 2-D float array, promoting scalars to 1x1 and vectors to a row."""
    array = _float_array(value, name, "a matrix (a number, list or numpy array)", "a matrix of numbers")
    if array.ndim == 0:
        array = array.reshape(1, 1)
    elif array.ndim == 1:
        array = array.reshape(1, -1)
    elif array.ndim > 2:
        raise ValueError(f"{name} must be a 2-D matrix, got an array with shape {array.shape}")
    if array.size == 0:
        raise ValueError(f"{name} must not be empty, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} has NaN or infinite entries: {array.tolist()}")
    if shape is not None:
        rows, cols = shape
        if (rows is not None and array.shape[0] != rows) or (cols is not None and array.shape[1] != cols):
            want = f"({'any' if rows is None else rows}, {'any' if cols is None else cols})"
            raise ValueError(f"{name} must have shape {want}, got {array.shape}")
    return array


def square(
    value: ArrayLike, name: str, *, size: int | None = None, to_match: str | None = None
) -> np.ndarray:
    """Return ``value`` as a finite square matrix, ``size`` x ``size`` if given.

    ``to_match`` says where the size comes from, for the error message: ``"A"``, ``"the 2 columns of B"``.
    """
    array = matrix(value, name)
    if array.shape[0] != array.shape[1]:
        raise ValueError(f"{name} must be square, got shape {array.shape}")
    if size is not None and array.shape[0] != size:
        reason = f" to match {to_match}" if to_match else ""
        raise ValueError(f"{name} must be {size}x{size}{reason}, got shape {array.shape}")
    return array


def vector(value: ArrayLike, name: str, *, size: int | None = None) -> np.ndarray:
    """Return ``value`` as a finite 1-D float array (a scalar becomes length 1)."""
    array = _float_array(value, name, "a vector of numbers", "a vector of numbers")
    if array.ndim == 0:
        array = array.reshape(1)
    elif array.ndim == 2 and 1 in array.shape:
        array = array.reshape(-1)
    elif array.ndim != 1:
        raise ValueError(f"{name} must be a vector, got an array with shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} has NaN or infinite entries: {array.tolist()}")
    if size is not None and array.size != size:
        raise ValueError(f"{name} must have {size} entries, got {array.size}")
    return array


def scalar(
    value: float | np.ndarray, name: str, *, positive: bool = False, nonnegative: bool = False
) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real | np.ndarray):
        raise TypeError(f"{name} must be a real number, got {type(value).__name__}")
    array = np.asarray(value, dtype=float)
    if array.size != 1:
        raise ValueError(f"{name} must be a single number, got an array with shape {array.shape}")
    number = float(array.reshape(()))
    if not np.isfinite(number):
        raise ValueError(f"{name} must be finite, got {number}")
    if positive and number <= 0:
        raise ValueError(f"{name} must be > 0, got {number}")
    if nonnegative and number < 0:
        raise ValueError(f"{name} must be >= 0, got {number}")
    return number


def integer(value: int, name: str, *, minimum: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an integer, got {type(value).__name__} {value!r}")
    number = int(value)
    if minimum is not None and number < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {number}")
    return number


def symmetric_psd(value: ArrayLike, name: str, *, size: int, to_match: str) -> np.ndarray:
    """Return ``value`` as a symmetric positive semidefinite ``size`` x ``size`` matrix, as :func:`square`."""
    return _definite(value, name, size=size, to_match=to_match, strict=False)


def symmetric_pd(value: ArrayLike, name: str, *, size: int, to_match: str) -> np.ndarray:
    """Return ``value`` as a symmetric positive definite ``size`` x ``size`` matrix, as :func:`square`."""
    return _definite(value, name, size=size, to_match=to_match, strict=True)


def input_columns(B: np.ndarray) -> str:
    """Describe where an input weight's size comes from: ``"the 1 column of B (one per input)"``."""
    m = B.shape[1]
    return f"the {m} column{'' if m == 1 else 's'} of B (one per input)"


def _definite(value: ArrayLike, name: str, *, size: int, to_match: str, strict: bool) -> np.ndarray:
    array = square(value, name, size=size, to_match=to_match)
    _symmetric(array, name)
    smallest = float(np.linalg.eigvalsh(array).min())
    margin = DEFINITENESS_TOL * max(1.0, float(np.abs(array).max()))
    if strict and smallest <= margin:
        raise ValueError(f"{name} must be positive definite, but its smallest eigenvalue is {smallest:.3g}")
    if not strict and smallest < -margin:
        raise ValueError(f"{name} must be positive semidefinite, but it has an eigenvalue {smallest:.3g} < 0")
    return array


def _symmetric(array: np.ndarray, name: str) -> None:
    gap = float(np.abs(array - array.T).max())
    if gap > SYMMETRY_TOL * max(1.0, float(np.abs(array).max())):
        raise ValueError(f"{name} must be symmetric, but {name} - {name}.T has an entry of size {gap:.3g}")


def state_space(A: ArrayLike, B: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Check an (A, B) pair: A square n x n, B with n rows."""
    A = square(A, "A")
    one_dimensional = np.ndim(B) == 1
    B = matrix(B, "B")
    n = A.shape[0]
    if one_dimensional and B.shape[1] == n:
        B = B.T  # a flat list is read as the single input column
    if B.shape[0] != n:
        raise ValueError(f"B must have {n} rows to match A ({n}x{n}), got shape {B.shape}")
    return A, B


def callable_(value: object, name: str) -> Callable:
    if not callable(value):
        raise TypeError(f"{name} must be callable, got {type(value).__name__}")
    return value
