"""How the checkers write numbers, arrays and calls into their messages: short, and never a wall of digits."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike


def short(value, limit: int = 60) -> str:
    """Return ``value`` as one line of at most ``limit`` characters (arrays rounded, long text cut)."""
    if isinstance(value, np.ndarray):
        text = np.array2string(value, precision=3, separator=", ", threshold=8).replace("\n", "")
    else:
        text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def described(name: str, args, kwargs) -> str:
    """Describe a call of the student's function as messages show it: ``name(arg, ..., key=value)``."""
    parts = [short(a) for a in args] + [f"{k}={short(v)}" for k, v in kwargs.items()]
    return f"{name}({', '.join(parts)})"


def close(a: ArrayLike, b: ArrayLike, *, rtol: float = 1e-6, atol: float = 1e-9) -> bool:
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    return a.shape == b.shape and bool(np.allclose(a, b, rtol=rtol, atol=atol))


def fmt(value: ArrayLike, precision: int = 4) -> str:
    """Render a number or array compactly, for messages."""
    array = np.asarray(value, dtype=float)
    if array.ndim == 0:
        return f"{float(array):.{precision}g}"
    return np.array2string(array, precision=precision, separator=", ", suppress_small=True).replace("\n", "")
