"""The figure on the page: the frames the kernel sent, the one shown, its text alternative, its status.

:class:`FigureView` is the anywidget whose front end is ``web/figure.js``. Each frame goes to the page
once, as a custom message whose binary buffer is the PNG (no base64 inside JSON), under its key
(:func:`frame_key`: each control's place on its grid). The page keeps the frames per widget, least
recently shown first out, within ``budget`` bytes of PNG. When a control moves to a value whose frame is
held, the page shows that frame, its ``alt`` and its status at once, without a kernel round trip. The
picture is a canvas with ``role="img"`` and the alt text as its accessible name; the page keeps the 15
frames nearest the one shown decoded as well (about 0.8 MiB each for a course figure), so a step to one of
them is drawn while the key press is handled.
"""

from __future__ import annotations

import json
import math
import secrets

import anywidget
import ipywidgets
import traitlets

from lecture12.widgets import controls
from lecture12.widgets.binding import control_kind

__all__ = ["FigureView", "frame_key"]


class FigureView(anywidget.AnyWidget):
    """The picture, its text alternative and its status line as an ARIA live region; see the module docstring.

    ``value`` is the key of the frame the kernel shows; ``alt`` and ``status`` come with it, so a screen
    reader hears the same whether the page or the kernel answered a control.
    """

    # the front end from its files, the way anywidget loads them (as the labelled sliders do)
    _esm = controls.WEB / "figure.js"
    _css = controls.WEB / "figure.css"
    #: the key of the frame shown (sent before, as a custom message)
    value = traitlets.Unicode("").tag(sync=True)
    alt = traitlets.Unicode("").tag(sync=True)
    status = traitlets.Unicode("").tag(sync=True)
    #: the controls whose values key the frames, and what each is ("range", "bool", "choice"); no kinds:
    #: the page keeps no frames for the controls (a scene that is not pure)
    controls = traitlets.List(traitlets.Instance(ipywidgets.Widget)).tag(
        sync=True, **ipywidgets.widget_serialization
    )
    kinds = traitlets.List(traitlets.Unicode()).tag(sync=True)
    #: bytes of PNG the page keeps for this widget (a course figure's frame is about 30 KiB)
    budget = traitlets.Int(8 * 2**20).tag(sync=True)
    #: names this widget's frames on the page (all views of one widget share them)
    uid = traitlets.Unicode().tag(sync=True)

    @traitlets.default("uid")
    def _new_uid(self):
        return secrets.token_hex(8)

    @traitlets.validate("budget")
    def _valid_budget(self, proposal):
        if proposal["value"] < 0:
            raise ValueError(f"budget: expected a number of bytes, 0 or more, got {proposal['value']!r}")
        return proposal["value"]


def frame_key(controls_by_name: dict, values: dict | None = None) -> str | None:
    """Return the key of a frame on the page: each control's place on its grid, as ``web/figure.js`` has it.

    A slider gives its step index (or ``"max"`` at a maximum that is not a whole number of steps), a
    checkbox ``true``/``false``, a choice its option's index; ``values`` (by name) replace the controls'
    own. A value off its slider's grid has no key (None): only the kernel can draw it.
    """
    parts: list = []
    for name, control in controls_by_name.items():
        value = control.value if values is None else values[name]
        kind = control_kind(control)
        if kind == "range":
            base = getattr(control, "base", None)
            position = math.log(value) / math.log(base) if base else value
            index = math.floor((position - control.min) / control.step + 0.5)
            if abs(position - (control.min + index * control.step)) <= 1e-6 * control.step:
                parts.append(index)
            elif abs(position - control.max) <= 1e-6 * control.step:
                parts.append("max")
            else:
                return None
        elif kind == "bool":
            parts.append(bool(value))
        else:
            options = [option for _, option in control.options] if values is not None else None
            parts.append(control.index if options is None else options.index(value))
    return json.dumps(parts, separators=(",", ":"))
