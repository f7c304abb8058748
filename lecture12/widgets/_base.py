"""The machinery every interactive shares: controls -> pure ``update(**params)`` -> pixels.

A widget subclass provides three things:

- ``build(figure)``: create the axes and artists once. Register the artists that change with
  :meth:`Interactive.dynamic`; everything else is drawn once and cached as a background.
- ``make_controls()``: a dict ``name -> ipywidgets control``. Names are the keyword arguments of ``update``.
- ``update(**params) -> str``: set the dynamic artists' data for those parameter values (``set_data``,
  never a new artist) and return the status line. Call :meth:`invalidate` if something static changed.

Rendering: the figure lives on an Agg canvas (no pyplot, so it is never shown twice). The static
background is drawn once; each update restores it, draws only the dynamic artists (blitting), and sends a
PNG to an :class:`ipywidgets.Image`.
"""

from __future__ import annotations

import base64
import html
import traceback
from typing import Any, ClassVar

import ipywidgets
import numpy as np

from lecture12 import plots

__all__ = ["Interactive"]


class Interactive:
    """Base class of the course's interactive figures. See the module docstring."""

    #: the control a slide deck's scrubber sweeps
    main_parameter: ClassVar[str] = ""
    #: figure size in inches
    figsize: ClassVar[tuple[float, float]] = (7.2, 3.0)
    dpi: ClassVar[int] = 100
    #: how many frames a scrubber precomputes over a slider's range
    sweep_frames: ClassVar[int] = 21

    #: the most recently built interactive (the slide builder asks it for a scrubber after a demo cell)
    latest: ClassVar[Interactive | None] = None

    def __init__(self):
        self.figure = plots.new_figure(*self.figsize, dpi=self.dpi)
        self._dynamic: list = []
        self._background = None
        self.build(self.figure)
        self.controls: dict[str, ipywidgets.ValueWidget] = self.make_controls()
        self.status_text = ""
        self.image = ipywidgets.Image(format="png")
        self.status = ipywidgets.HTML()
        for control in self.controls.values():
            control.observe(self._on_change, names="value")
        self.view = ipywidgets.VBox(
            [
                ipywidgets.HBox(list(self.controls.values()), layout={"flex_flow": "row wrap"}),
                self.image,
                self.status,
            ],
            layout={"width": f"{int(self.figsize[0] * self.dpi) + 20}px"},
        )
        self.refresh()
        Interactive.latest = self

    # --- to be provided by subclasses ------------------------------------------------------------

    def build(self, figure) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def make_controls(self) -> dict[str, ipywidgets.ValueWidget]:  # pragma: no cover - abstract
        raise NotImplementedError

    def update(self, **params) -> str:  # pragma: no cover - abstract
        raise NotImplementedError

    # --- helpers for subclasses -------------------------------------------------------------------

    def dynamic(self, *artists):
        """Mark artists as the ones ``update`` changes; returns the first for convenience."""
        for artist in artists:
            artist.set_animated(True)
            self._dynamic.append(artist)
        return artists[0] if artists else None

    def invalidate(self) -> None:
        """Something static (limits, labels) changed: redraw the background on the next render."""
        self._background = None

    # --- the wiring -------------------------------------------------------------------------------

    @property
    def values(self) -> dict[str, Any]:
        """The current control values, as keyword arguments of ``update``."""
        return {name: control.value for name, control in self.controls.items()}

    def render(self) -> bytes:
        """Draw the figure (blitting the dynamic artists on the cached background) and return a PNG."""
        canvas = self.figure.canvas
        if self._background is None:
            canvas.draw()
            self._background = canvas.copy_from_bbox(self.figure.bbox)
        else:
            canvas.restore_region(self._background)
        for artist in self._dynamic:
            if artist.get_visible():
                self.figure.draw_artist(artist)
        return plots.png_bytes(self.figure)

    def refresh(self) -> str:
        """Run ``update`` with the controls' values and show the result; errors appear in the widget."""
        try:
            self.status_text = self.update(**self.values)
            self.image.value = self.render()
            self.status.value = f"<span class='lecture12-status'>{html.escape(self.status_text)}</span>"
        except Exception as error:  # shown to the student, not swallowed
            self.status_text = f"error: {type(error).__name__}: {error}"
            details = html.escape(traceback.format_exc())
            self.status.value = (
                f"<span style='color:#b00020'><b>{html.escape(self.status_text)}</b></span>"
                f"<details><summary>traceback</summary><pre>{details}</pre></details>"
            )
        return self.status_text

    def _on_change(self, change) -> None:
        self.refresh()

    def _repr_mimebundle_(self, **kwargs):
        return self.view._repr_mimebundle_(**kwargs)

    # --- precomputed sweeps, for slide decks ------------------------------------------------------

    def sweep_values(self, parameter: str | None = None) -> list:
        """Values of a control to precompute: its options, both states of a checkbox, or a grid."""
        control = self.controls[parameter or self.main_parameter]
        if isinstance(control, ipywidgets.Checkbox | ipywidgets.ToggleButton):
            return [False, True]
        if hasattr(control, "options"):
            return [option[1] if isinstance(option, tuple) else option for option in control.options]
        if isinstance(control, ipywidgets.FloatLogSlider):
            exponents = np.linspace(control.min, control.max, self.sweep_frames)
            return [float(control.base**e) for e in exponents]
        if isinstance(control, ipywidgets.IntSlider):
            step = max(1, (control.max - control.min) // (self.sweep_frames - 1))
            return list(range(control.min, control.max + 1, step))
        return [float(v) for v in np.linspace(control.min, control.max, self.sweep_frames)]

    def frames(self, parameter: str | None = None, values=None) -> list[tuple[Any, bytes, str]]:
        """``(value, png, status)`` for each value of one control, the others at their current values."""
        parameter = parameter or self.main_parameter
        values = self.sweep_values(parameter) if values is None else list(values)
        base = self.values
        out = []
        try:
            for value in values:
                status = self.update(**{**base, parameter: value})
                out.append((value, self.render(), status))
        finally:
            self.update(**base)
        return out

    def scrubber_html(self, parameter: str | None = None, values=None) -> str:
        """A self-contained HTML player: a range input scrubbing through precomputed frames.

        It needs no kernel and no network: the frames are inline PNGs and the script is inline.
        """
        parameter = parameter or self.main_parameter
        frames = self.frames(parameter, values)
        label = getattr(self.controls[parameter], "description", parameter) or parameter
        sources = [f"data:image/png;base64,{base64.b64encode(png).decode()}" for _, png, _ in frames]
        captions = [f"{label} = {_format(value)} — {status}" for value, _, status in frames]
        start = min(range(len(frames)), key=lambda i: _distance(frames[i][0], self.values[parameter]))
        uid = f"scrub{id(self):x}{len(frames)}"
        data = {"src": sources, "caption": captions}
        import json

        return (
            f"<div class='lecture12-scrubber' id='{uid}'>"
            f"<img src='{sources[start]}' style='max-width:100%'/>"
            f"<div><input type='range' min='0' max='{len(frames) - 1}' value='{start}' step='1' "
            f"style='width:60%' aria-label='{html.escape(label)}'/> "
            f"<span class='caption'>{html.escape(captions[start])}</span></div>"
            f"<script type='application/json'>{json.dumps(data)}</script>"
            "<script>(function(){var root=document.getElementById('" + uid + "');"
            "var data=JSON.parse(root.querySelector('script[type=\"application/json\"]').textContent);"
            "var img=root.querySelector('img'),cap=root.querySelector('.caption'),"
            "input=root.querySelector('input');"
            "input.addEventListener('input',function(){var i=+input.value;img.src=data.src[i];"
            "cap.textContent=data.caption[i];});"
            "input.addEventListener('keydown',function(e){e.stopPropagation();});})();</script>"
            "</div>"
        )


def _format(value) -> str:
    if isinstance(value, bool | np.bool_):
        return "on" if value else "off"
    if isinstance(value, float):
        return f"{value:.3g}"
    return str(value)


def _distance(a, b) -> float:
    try:
        return abs(float(a) - float(b))
    except (TypeError, ValueError):
        return 0.0 if a == b else 1.0
