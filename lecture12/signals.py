"""Exogenous signals for :func:`~lecture12.simulate.simulate`: disturbances and references.

A signal is a function of time. ``simulate`` calls its ``sample(t)``, which evaluates it at every sample
time at once, where it has one; any other function of ``t`` works too, evaluated sample by sample.
A reference returns ``(x_d, xdot_d, xddot_d)``: the target position, velocity and acceleration.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lecture12 import _validate

__all__ = ["constant", "pulse", "setpoint", "sine"]


@dataclass(frozen=True)
class constant:  # noqa: N801 - reads as a function at the call site
    """A constant signal, for a steady wind: ``disturbance=constant(0.4)``.

    Parameters
    ----------
    value : float or array_like
        The value at every time.

    Examples
    --------
    >>> constant(0.4).sample(np.array([0.0, 1.0, 2.0])).tolist()
    [0.4, 0.4, 0.4]
    """

    value: float | np.ndarray

    def __call__(self, t: float) -> float | np.ndarray:
        """Return the value (at any time t)."""
        return self.value

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Return the value at each of the times ``t``, stacked along the first axis."""
        return np.broadcast_to(np.asarray(self.value, dtype=float), (t.size, *np.shape(self.value)))


@dataclass(frozen=True)
class pulse:  # noqa: N801
    """``value`` for ``start <= t < stop`` and 0 otherwise: a brief shove or an input pulse.

    Parameters
    ----------
    value : float or array_like
        The value during the pulse.
    start, stop : float
        When the pulse begins and ends, s; ``stop > start``.

    Examples
    --------
    >>> pulse(1.0, start=0.5, stop=1.0).sample(np.array([0.0, 0.5, 0.9, 1.0])).tolist()
    [0.0, 1.0, 1.0, 0.0]
    """

    value: float | np.ndarray
    start: float
    stop: float

    def __post_init__(self):
        """Check that the pulse ends after it starts."""
        start = _validate.scalar(self.start, "start")
        stop = _validate.scalar(self.stop, "stop")
        if stop <= start:
            raise ValueError(f"stop must be after start, got start={start}, stop={stop}")

    def __call__(self, t: float) -> np.ndarray:
        """Return the value at the time t."""
        return np.asarray(self.value, dtype=float) * float(self.start <= t < self.stop)

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Return the value at each of the times ``t``, stacked along the first axis."""
        on = ((t >= self.start) & (t < self.stop)).astype(float)
        value = np.asarray(self.value, dtype=float)
        return on.reshape(-1, *([1] * value.ndim)) * value


@dataclass(frozen=True)
class setpoint:  # noqa: N801
    """A fixed target: ``x_d = value``, ``xdot_d = xddot_d = 0``.

    Parameters
    ----------
    value : float
        The target position.

    Examples
    --------
    >>> setpoint(1.0)(3.0)
    (1.0, 0.0, 0.0)
    """

    value: float

    def __call__(self, t: float) -> tuple[float, float, float]:
        """Return ``(x_d, xdot_d, xddot_d)`` at the time t."""
        return (float(self.value), 0.0, 0.0)

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Return ``(x_d, xdot_d, xddot_d)`` at each of the times ``t``, one row per time."""
        still = np.zeros(t.size)
        return np.column_stack([np.full(t.size, float(self.value)), still, still])


@dataclass(frozen=True)
class sine:  # noqa: N801
    """A moving target ``x_d(t) = amplitude sin(omega t)`` with its two derivatives (Chapter 6).

    Parameters
    ----------
    amplitude : float
        The peak position.
    omega : float
        The angular frequency, rad/s.

    Examples
    --------
    >>> [round(float(v), 6) for v in sine(amplitude=2.0, omega=0.5)(0.0)]
    [0.0, 1.0, -0.0]
    """

    amplitude: float = 1.0
    omega: float = 1.0

    def __call__(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return ``(x_d, xdot_d, xddot_d)`` at the time (or times) t."""
        a, w = self.amplitude, self.omega
        return (a * np.sin(w * t), a * w * np.cos(w * t), -a * w * w * np.sin(w * t))

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Return ``(x_d, xdot_d, xddot_d)`` at each of the times ``t``, one row per time."""
        return np.column_stack(self(t))
