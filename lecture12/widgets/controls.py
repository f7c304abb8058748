"""Labelled sliders: the course's own slider controls, accessible by name and keyboard (WCAG 2.1 AA).

ipywidgets 8 draws its sliders with noUiSlider: a ``<div role="slider">`` handle with no accessible name,
so a screen reader announces "slider 2.5" without saying which gain (WCAG 4.1.2; axe-core's
``aria-input-field-name``). These controls render a native ``<input type="range">`` with a visible
``<label>`` (its accessible name), an ``aria-valuetext`` with the value as the readout shows it (and the
units, if given), the keyboard of any range input (arrows, PageUp/PageDown, Home/End) and a visible
focus ring. They are anywidget widgets (the front end ships in the ``anywidget`` wheel; nothing is
fetched) with the traits of ipywidgets' sliders that the course uses: ``value, min, max, step,
description, readout, readout_format, disabled, continuous_update`` and ``observe(..., 'value')``.

ipywidgets' checkboxes, toggle buttons, dropdowns and radio buttons already carry their text as the
accessible name (the axe-core run over every chapter finds nothing there), so they stay as they are.
"""

from __future__ import annotations

import math
from pathlib import Path

import anywidget
import traitlets

__all__ = ["Slider", "IntSlider", "LogSlider"]

#: the widgets' front-end files (``web/``), loaded by anywidget from these paths
WEB = Path(__file__).resolve().parent / "web"


class _Range(anywidget.AnyWidget):
    """What every slider shares: the label, the readout, the front end.

    The kernel does not echo a value the browser sent (ipywidgets' ``echo_update``, off for ``value``):
    during a drag the page holds newer values back (``web/slider.js``), and ipywidgets' front end applies
    the echo of the last message it sent, which would take the slider and the picture back to that value.
    """

    _esm = WEB / "slider.js"
    _css = WEB / "slider.css"

    description = traitlets.Unicode("", help="the visible label, which is also the accessible name").tag(
        sync=True
    )
    units = traitlets.Unicode("", help="units read after the value, e.g. 's' or 'deg'").tag(sync=True)
    readout = traitlets.Bool(True, help="show the value beside the slider").tag(sync=True)
    disabled = traitlets.Bool(False).tag(sync=True)
    continuous_update = traitlets.Bool(True, help="send values while the slider moves").tag(sync=True)
    labels = traitlets.List(
        traitlets.Unicode(),
        help="the text of each step from min (shown and spoken instead of the value): a deck's scrubber",
    ).tag(sync=True)

    @traitlets.validate("step")
    def _valid_step(self, proposal):
        step = proposal["value"]
        if not (math.isfinite(step) and step > 0):
            raise ValueError(f"step: expected a positive number, got {step!r}")
        return step

    @traitlets.validate("min")
    def _valid_min(self, proposal):
        if proposal["value"] > self.max:
            raise ValueError(f"min: expected at most max = {self.max!r}, got {proposal['value']!r}")
        return proposal["value"]

    @traitlets.validate("max")
    def _valid_max(self, proposal):
        if proposal["value"] < self.min:
            raise ValueError(f"max: expected at least min = {self.min!r}, got {proposal['value']!r}")
        return proposal["value"]

    @traitlets.validate("value")
    def _valid_value(self, proposal):
        value = proposal["value"]
        if not math.isfinite(value):
            raise ValueError(f"value: expected a finite number, got {value!r}")
        return self._clamp(value)

    @traitlets.observe("min", "max")
    def _keep_value_inside(self, change):
        self.value = self._clamp(self.value)

    def _clamp(self, value):
        return min(max(value, self.min), self.max)


class Slider(_Range):
    """A labelled slider over floats, in place of :class:`ipywidgets.FloatSlider`.

    Parameters
    ----------
    value, min, max, step : float
        As for ipywidgets: the value is clamped into ``[min, max]``; the browser snaps to ``step``.
    description : str
        The visible label and the accessible name, e.g. ``"Kd (damping)"``.
    units : str, optional
        Read after the value by a screen reader and shown in the readout, e.g. ``"s"``.
    readout_format : str
        A Python format spec for the readout and ``aria-valuetext``: ``".2f"`` (default), ``".3g"``.

    Examples
    --------
    >>> gain = Slider(value=2.5, min=0.0, max=4.0, step=0.1, description="Kd (damping)")
    >>> gain.value = 9.0  # clamped, as ipywidgets does
    >>> gain.value
    4.0
    """

    value = traitlets.Float(0.0).tag(sync=True, echo_update=False)
    min = traitlets.Float(0.0).tag(sync=True)
    max = traitlets.Float(100.0).tag(sync=True)
    step = traitlets.Float(0.1).tag(sync=True)
    readout_format = traitlets.Unicode(".2f").tag(sync=True)


class IntSlider(_Range):
    """A labelled slider over integers, in place of :class:`ipywidgets.IntSlider`.

    Parameters
    ----------
    value, min, max, step : int
        As for ipywidgets; ``step`` defaults to 1.
    description : str
        The visible label and the accessible name, e.g. ``"horizon N"``.
    units : str, optional
        Read after the value, e.g. ``"steps"``.

    Examples
    --------
    >>> horizon = IntSlider(value=10, min=1, max=60, description="horizon N")
    >>> horizon.value, horizon.step
    (10, 1)
    """

    value = traitlets.Int(0).tag(sync=True, echo_update=False)
    min = traitlets.Int(0).tag(sync=True)
    max = traitlets.Int(100).tag(sync=True)
    step = traitlets.Int(1).tag(sync=True)
    readout_format = traitlets.Unicode("d").tag(sync=True)


class LogSlider(_Range):
    """A labelled slider on a log scale, in place of :class:`ipywidgets.FloatLogSlider`.

    As in ipywidgets, ``min``, ``max`` and ``step`` are exponents of ``base`` and ``value`` is the value
    itself; the readout and ``aria-valuetext`` say the value, not the exponent.

    Parameters
    ----------
    value : float
        Clamped into ``[base**min, base**max]``.
    base : float
        Greater than 1 (default 10).
    min, max, step : float
        The exponents' range and step.
    description : str
        The visible label and the accessible name, e.g. ``"Q/R ratio"``.

    Examples
    --------
    >>> ratio = LogSlider(value=2.0, base=10, min=-2, max=3, step=0.05, description="Q/R ratio")
    >>> ratio.value = 1e6
    >>> ratio.value
    1000.0
    """

    value = traitlets.Float(1.0).tag(sync=True, echo_update=False)
    base = traitlets.Float(10.0).tag(sync=True)
    min = traitlets.Float(0.0).tag(sync=True)
    max = traitlets.Float(4.0).tag(sync=True)
    step = traitlets.Float(0.1).tag(sync=True)
    readout_format = traitlets.Unicode(".3g").tag(sync=True)

    @traitlets.validate("base")
    def _valid_base(self, proposal):
        base = proposal["value"]
        if not (math.isfinite(base) and base > 1):
            raise ValueError(f"base: expected a number greater than 1, got {base!r}")
        return base

    @traitlets.observe("base")
    def _rebase(self, change):
        self.value = self._clamp(self.value)

    def _clamp(self, value):
        if value <= 0:
            raise ValueError(f"value: expected a positive number on a log slider, got {value!r}")
        low, high = self.base**self.min, self.base**self.max
        # the same rounding as the front end, so that a value sent back and forth stays one float
        return float(f"{min(max(value, low), high):.12g}")
