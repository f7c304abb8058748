"""Linearization: Jacobians of ``xdot = f(x, u)`` at an operating point (Chapter 9)."""

from __future__ import annotations

import inspect
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from lecture12 import _validate

__all__ = ["linearize"]


def linearize(
    f: Callable[[np.ndarray, np.ndarray], ArrayLike], x_e: ArrayLike, u_e: ArrayLike, *, eps: float = 1e-6
) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(A, B)``, the Jacobians of ``f`` with respect to ``x`` and ``u`` at ``(x_e, u_e)``.

    Parameters
    ----------
    f : callable
        ``f(x, u) -> xdot`` with ``x`` of length n and ``u`` of length m.
    x_e, u_e : array_like
        The operating point, usually an equilibrium with ``f(x_e, u_e) = 0``.
    eps : float, optional
        Relative step of the central differences.

    Notes
    -----
    Chapter 9: ``A = df/dx``, ``B = df/du`` at ``(x_e, u_e)``, so that near it
    ``xdot ~ A (x - x_e) + B (u - u_e)`` (plus ``f(x_e, u_e)``, which is zero at an equilibrium).
    Central differences are accurate to ``O(eps^2)``.

    Examples
    --------
    >>> from lecture12.models import PlanarQuadrotor
    >>> drone = PlanarQuadrotor(mass=0.5, inertia=0.01, gravity=9.81)
    >>> A, B = linearize(drone.f, *drone.hover)
    >>> [round(float(v), 6) for v in (A[3, 2], B[4, 0], B[5, 1])]
    [-9.81, 2.0, 100.0]
    """
    _validate.callable_(f, "f")
    x_e = _validate.vector(x_e, "x_e")
    u_e = _validate.vector(u_e, "u_e")
    eps = _validate.scalar(eps, "eps", positive=True)
    n, m = x_e.size, u_e.size
    _check_signature(f)
    f0 = _evaluate(f, x_e, u_e)
    if f0.size != n:
        raise ValueError(f"f(x_e, u_e) must have {n} entries (one per state), got {f0.size}")
    A = np.empty((n, n))
    B = np.empty((n, m))
    for j in range(n):
        step = eps * max(1.0, abs(x_e[j]))
        dx = np.zeros(n)
        dx[j] = step
        A[:, j] = (_evaluate(f, x_e + dx, u_e) - _evaluate(f, x_e - dx, u_e)) / (2 * step)
    for j in range(m):
        step = eps * max(1.0, abs(u_e[j]))
        du = np.zeros(m)
        du[j] = step
        B[:, j] = (_evaluate(f, x_e, u_e + du) - _evaluate(f, x_e, u_e - du)) / (2 * step)
    return A, B


def _check_signature(f) -> None:
    """Refuse a function that cannot be called as ``f(x, u)``, naming the argument."""
    try:
        signature = inspect.signature(f)
    except (TypeError, ValueError):  # a builtin or a C extension: nothing to read, the call will tell
        return
    try:
        signature.bind(np.zeros(1), np.zeros(1))
    except TypeError:
        raise ValueError(
            f"f: expected a function f(x, u) of the state and the input, got one with signature "
            f"{getattr(f, '__name__', 'f')}{signature}"
        ) from None


def _evaluate(f, x, u) -> np.ndarray:
    try:
        returned = f(x, u)
    except (TypeError, IndexError, ValueError) as error:  # f was written for other shapes than x's and u's
        raise ValueError(
            f"f: calling f(x, u) with x of {x.size} entries (x_e) and u of {u.size} (u_e) failed with "
            f"{type(error).__name__}: {error}; f must take the state and the input as 1-D arrays and "
            f"return xdot with one entry per state"
        ) from error
    try:
        value = np.asarray(returned, dtype=float).reshape(-1)
    except (TypeError, ValueError) as error:
        raise ValueError(
            f"f: must return xdot as one 1-D array of numbers, got {type(returned).__name__} that is not "
            f"one ({error})"
        ) from None
    if not np.all(np.isfinite(value)):
        raise ValueError(f"f returned NaN or inf at x={x.tolist()}, u={u.tolist()}")
    return value
