"""From a declared parameter to its control, and controls that know who set them.

:func:`control_for` is the one place a :class:`~lecture12.widgets.params.Param` becomes a widget; its
controls can tell a browser's message from a cell's assignment (:class:`BrowserAware`).

The live view (``widgets.live``) builds its controls here; the figure on the page (``widgets.figure``)
keys its frames by what :func:`control_kind` says each control is.
"""

from __future__ import annotations

import ipywidgets

from lecture12.widgets import controls
from lecture12.widgets.params import Param

__all__ = ["BrowserAware", "control_for", "control_kind"]


class BrowserAware:
    """A control that knows whether the value it is taking was sent by the browser.

    ipywidgets applies a message from the front end through ``set_state``; a value set in Python does not
    go through it. While it runs, ``from_browser`` is true, so the view can tell a slider drag (schedule,
    coalesce, render ahead) from a cell that sets a value (refresh now).
    """

    from_browser = False

    def set_state(self, sync_data):
        """Apply a state sent by the front end, with ``from_browser`` true meanwhile."""
        self.from_browser = True
        try:
            super().set_state(sync_data)
        finally:
            self.from_browser = False


# the course's labelled sliders: ipywidgets' own have no accessible name (WCAG 4.1.2)
class _FloatSlider(BrowserAware, controls.Slider):
    pass


class _IntSlider(BrowserAware, controls.IntSlider):
    pass


class _FloatLogSlider(BrowserAware, controls.LogSlider):
    pass


class _Checkbox(BrowserAware, ipywidgets.Checkbox):
    pass


class _ToggleButtons(BrowserAware, ipywidgets.ToggleButtons):
    pass


def control_for(param: Param) -> ipywidgets.ValueWidget:
    """Make the control for one declared parameter.

    Every control is reachable with Tab and operable from the keyboard (arrow keys on a slider, Space on
    a checkbox or a toggle button), with its label as its description.
    """
    if not isinstance(param, Param):
        raise TypeError(f"param: expected a lecture12.widgets.params.Param, got {type(param).__name__}")
    style = {"description_width": "initial"}
    common = {"value": param.default, "description": param.label, "style": style}
    if param.kind in ("float", "int", "log"):
        del common["style"]  # a labelled slider lays out its own label
        common.update(min=param.min, max=param.max, step=param.step)
        if param.readout:
            common["readout_format"] = param.readout
        if param.units:
            common["units"] = param.units
        if param.kind == "float":
            return _FloatSlider(**common)
        if param.kind == "int":
            return _IntSlider(**common)
        return _FloatLogSlider(base=param.base, **common)
    if param.kind == "bool":
        return _Checkbox(**common)
    if param.kind == "choice":
        width = max(len(label) for label, _ in param.options)
        style = {**style, "button_width": f"{8 * width + 24}px"}
        return _ToggleButtons(**{**common, "style": style}, options=list(param.options))
    raise ValueError(f"param.kind: expected one of the kinds in params.KINDS, got {param.kind!r}")


def control_kind(control) -> str:
    """Say what a control is, as the page's frame keys need it: ``"range"``, ``"bool"`` or ``"choice"``."""
    if isinstance(control, controls.Slider | controls.IntSlider | controls.LogSlider):
        return "range"
    if isinstance(control, ipywidgets.Checkbox):
        return "bool"
    if isinstance(control, ipywidgets.ToggleButtons | ipywidgets.Dropdown | ipywidgets.RadioButtons):
        return "choice"
    raise TypeError(f"control: expected a control made by control_for, got {type(control).__name__}")
