"""A widget's parameters, declared as data, and the one grid of values each of them can take.

A scene declares what it can be set to (:class:`Param`: kind, range, step, default, label). The live view
turns each declaration into a control (``lecture12.widgets.binding.control_for``), the scrubber export sweeps
it, and the tests drive it: all three ask :func:`value_grid` which values exist, so a deck never shows a
value the live slider cannot take, and the frame cache finds the frames it rendered ahead.

This module imports no ipywidgets.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "KINDS",
    "Param",
    "checkbox",
    "choice",
    "grid_index",
    "int_slider",
    "log_slider",
    "neighbours",
    "quantize",
    "slider",
    "value_grid",
]

#: what a parameter can be: a float slider, an integer slider, a float slider over powers of ``base``
#: (``min``, ``max`` and ``step`` are exponents), an on/off switch, or one of a few named options
KINDS = ("float", "int", "log", "bool", "choice")


@dataclass(frozen=True)
class Param:
    """One parameter of a scene: a keyword argument of its ``update``.

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`.
    default : object
        The value the widget opens with.
    label : str
        What the control says next to it, and the name the figure's text alternative gives the value.
    min, max, step : float, optional
        The range and its step, for the slider kinds (exponents of ``base`` for ``"log"``).
    options : tuple of (str, object), optional
        ``(label, value)`` pairs for ``"choice"``.
    base : float
        The base of a ``"log"`` slider.
    readout : str, optional
        A format spec for the slider's readout, such as ``".2f"``; by default as many decimals as the
        step has (a step of 0.05 reads "0.40", of 0.1 "2.0", of 5 "20"). Captions, the figure's text
        alternative and the status print the value the same way, so the page never shows "0.4" beside
        "0.40".
    units : str, optional
        The value's units, read after it ("N/m", "s"): beside the readout, by a screen reader, in captions.
    """

    kind: str
    default: Any
    label: str
    min: float | None = None
    max: float | None = None
    step: float | None = None
    options: tuple[tuple[str, Any], ...] = ()
    base: float = 10.0
    readout: str | None = None
    units: str = ""

    def __post_init__(self):
        """Check the declaration; a bad one raises ``ValueError`` naming the field."""
        if (
            self.kind == "float"
            and self.readout is None
            and isinstance(self.step, int | float)
            and self.step > 0
        ):
            object.__setattr__(self, "readout", f".{_decimals(self.step)}f")
        if self.kind not in KINDS:
            raise ValueError(f"kind: expected one of {KINDS}, got {self.kind!r}")
        if not isinstance(self.label, str) or not self.label:
            raise ValueError(f"label: expected a non-empty string, got {self.label!r}")
        if self.kind in ("float", "int", "log"):
            if self.min is None or self.max is None or self.step is None:
                raise ValueError(f"{self.label}: a {self.kind} slider needs min, max and step")
            if not self.min < self.max:
                raise ValueError(f"{self.label}: min must be below max, got {self.min} and {self.max}")
            if not self.step > 0:
                raise ValueError(f"{self.label}: step must be positive, got {self.step}")
            if not self.min - 1e-9 <= self.position(self.default) <= self.max + 1e-9:
                raise ValueError(f"{self.label}: default {self.default} is outside [{self.min}, {self.max}]")
        elif self.kind == "bool" and not isinstance(self.default, bool):
            raise ValueError(f"{self.label}: a bool parameter needs a bool default, got {self.default!r}")
        elif self.kind == "choice":
            values = [value for _, value in self.options]
            if not values:
                raise ValueError(f"{self.label}: a choice needs options")
            if self.default not in values:
                raise ValueError(f"{self.label}: default {self.default!r} is not one of {values}")

    def position(self, value) -> float:
        """Return where ``value`` sits on the track: the value itself, or its exponent on a log slider."""
        return math.log(value, self.base) if self.kind == "log" else float(value)

    def format(self, value) -> str:
        """Format the value as the captions and text alternatives print it."""
        if self.kind == "bool":
            return "on" if value else "off"
        if self.kind == "choice":
            return next((label.strip() for label, option in self.options if option == value), str(value))
        if isinstance(value, float):
            text = format(value, self.readout) if self.readout else f"{value:.3g}"
        else:
            text = str(value)
        return f"{text} {self.units}" if self.units else text

    def check(self, value, name: str):
        """Return ``value`` if this parameter can take it; else a ``ValueError`` naming ``name``.

        A slider's value lies in its range: the figure, the status and the stability verdicts are made
        for what the slider can reach (outside it, a fixed-step simulation can blow up where the roots
        say "stable", and the page could never show that frame).
        """
        if self.kind in ("float", "int", "log"):
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ValueError(f"{name}: expected a number, got {type(value).__name__} {value!r}")
            low, high = (
                (self.base**self.min, self.base**self.max) if self.kind == "log" else (self.min, self.max)
            )
            if not (math.isfinite(value) and low - 1e-9 * abs(low) <= value <= high + 1e-9 * abs(high)):
                raise ValueError(f"{name}: {value!r} is outside the slider's range [{low:g}, {high:g}]")
        elif self.kind == "bool" and not isinstance(value, bool):
            raise ValueError(f"{name}: expected True or False, got {value!r}")
        elif self.kind == "choice" and value not in [option for _, option in self.options]:
            raise ValueError(
                f"{name}: expected one of {[option for _, option in self.options]}, got {value!r}"
            )
        return value


def _decimals(step: float) -> int:
    """How many decimals a step needs: 0.05 -> 2, 0.1 -> 1, 0.25 -> 2, 5 -> 0."""
    for decimals in range(7):
        if abs(round(step, decimals) - step) <= 1e-9 * max(1.0, abs(step)):
            return decimals
    return 6


def slider(label: str, default: float, min: float, max: float, step: float, **kwargs) -> Param:
    """Declare a float slider."""
    return Param("float", float(default), label, min=min, max=max, step=step, **kwargs)


def int_slider(label: str, default: int, min: int, max: int, step: int = 1) -> Param:
    """Declare an integer slider."""
    return Param("int", int(default), label, min=min, max=max, step=step)


def log_slider(label: str, default: float, min: float, max: float, step: float, base: float = 10.0) -> Param:
    """Declare a slider over ``base ** exponent``; ``min``, ``max`` and ``step`` are exponents."""
    return Param("log", float(default), label, min=min, max=max, step=step, base=base)


def checkbox(label: str, default: bool) -> Param:
    """Declare an on/off switch."""
    return Param("bool", bool(default), label)


def choice(label: str, options, default) -> Param:
    """Declare a choice of one of a few options, given as ``(label, value)`` pairs."""
    return Param("choice", default, label, options=tuple((str(text), value) for text, value in options))


def quantize(value):
    """Round a float to 12 decimals and 12 significant digits.

    A slider's float arithmetic (``0.1 + 0.2``, ``-0.5 + 10 * 0.05``) must not make two values of one step
    differ.
    """
    if isinstance(value, float) and math.isfinite(value):
        return float(f"{round(value, 12):.12g}") + 0.0  # + 0.0: no -0.0
    return value


def value_grid(param: Param, count: int | None = None) -> list:
    """List the values a parameter can take, in order: every slider step, or ``count`` of them spread out.

    Both ends of a slider are always included and every value lies on its step grid, so it is a value the
    live slider can show. An on/off switch gives ``[False, True]``, a choice its options' values.

    Examples
    --------
    >>> value_grid(slider("k", 0.3, 0.1, 0.5, 0.1))
    [0.1, 0.2, 0.3, 0.4, 0.5]
    >>> value_grid(slider("k", 0.8, 0.1, 5.0, 0.1), count=3)
    [0.1, 2.5, 5.0]
    >>> value_grid(log_slider("ratio", 1.0, -1.0, 1.0, 0.5), count=3)
    [0.1, 1.0, 10.0]
    >>> value_grid(checkbox("on", True))
    [False, True]
    """
    if count is not None and count < 2:
        raise ValueError(f"count: expected at least 2 values (both ends), got {count}")
    if param.kind == "bool":
        return [False, True]
    if param.kind == "choice":
        return [value for _, value in param.options]
    steps = int(math.floor((param.max - param.min) / param.step + 1e-9))
    positions = [param.min + i * param.step for i in range(steps + 1)]
    if param.max - positions[-1] > 1e-9 * param.step:
        positions.append(param.max)  # a range that is not a whole number of steps still ends at max
    if count is not None and count < len(positions):
        chosen = np.unique(np.round(np.linspace(0, len(positions) - 1, count)).astype(int))
        positions = [positions[i] for i in chosen]
    return [_value_at(param, position) for position in positions]


def grid_index(param: Param, value, grid: list | None = None) -> int:
    """Find the index of the grid value nearest ``value`` (``grid``: its :func:`value_grid`, if at hand)."""
    grid = value_grid(param) if grid is None else grid
    where = param.position(value)
    return min(range(len(grid)), key=lambda i: abs(param.position(grid[i]) - where))


def neighbours(param: Param, value, count: int) -> list:
    """List up to ``count`` grid values on each side of ``value``, nearest first (for rendering ahead)."""
    if count <= 0 or param.kind not in ("float", "int", "log"):
        return []
    grid = value_grid(param)
    index = grid_index(param, value, grid)
    out = []
    for distance in range(1, count + 1):
        for i in (index + distance, index - distance):
            if 0 <= i < len(grid):
                out.append(grid[i])
    return out


def _value_at(param: Param, position: float):
    if param.kind == "int":
        return int(round(position))
    if param.kind == "log":
        return quantize(float(param.base ** quantize(position)))
    return quantize(float(position))
