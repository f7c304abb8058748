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

The PNG goes to the browser as a ``data:`` URL (``Image(format="url")``): Chromium shows a data URL
without the round trip through its blob registry that the default blob URL costs (about one frame per
update, measured). :attr:`Interactive.png` is the PNG currently shown.

Scheduling (what makes a slider feel instant; measured in ``benchmarks/slider_latency.py``):

- A change that comes from the browser (a slider message) does not render inside the message handler. It
  marks the widget dirty and schedules one refresh on the kernel's event loop, so a burst of queued
  changes renders once, with the latest values (latest value wins: a fast drag never builds a backlog).
- A change made in Python (``controls["k"].value = 2`` in a cell or a test) refreshes synchronously, exactly
  as before; :meth:`Interactive.flush` runs a scheduled refresh now.
- After a slider moved in the browser, the frames of its neighbouring steps are rendered ahead, one per
  event-loop turn while the kernel is idle, into a small cache of PNGs keyed by the control values. The next
  step of the hand is then a cache hit: only the transfer and the browser's decode remain. This relies on
  ``update`` being pure (the figure is a function of the control values); a subclass whose figure depends
  on anything else sets ``precompute = 0``. Nothing is rendered ahead without a browser (headless runs).
"""

from __future__ import annotations

import asyncio
import base64
import html
import math
import traceback
from collections import OrderedDict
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

    #: slider steps on each side of the value a browser slider moved to that are rendered ahead while the
    #: kernel is idle (0 turns rendering ahead off)
    precompute: ClassVar[int] = 6
    #: seconds the hand must rest before frames are rendered ahead (during a drag, live frames come first)
    precompute_delay: ClassVar[float] = 0.03
    #: how many rendered frames (PNG + status) a widget keeps
    cache_size: ClassVar[int] = 128

    #: the most recently built interactive (the slide builder asks it for a scrubber after a demo cell)
    latest: ClassVar[Interactive | None] = None

    def __init__(self):
        self.figure = plots.new_figure(*self.figsize, dpi=self.dpi)
        self._dynamic: list = []
        self._background = None
        self._cache: OrderedDict = OrderedDict()
        self._scheduled = False  # a browser change is not shown yet
        self._wakeup = None  # the event-loop callback that will show it
        self._ahead: list[dict] = []  # parameter sets to render ahead, nearest first
        self._ahead_handle = None
        self._figure_values = None  # the values the figure's artists were last updated for
        self.build(self.figure)
        self.controls: dict[str, ipywidgets.ValueWidget] = self.make_controls()
        self.status_text = ""
        self.image = ipywidgets.Image(format="url")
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

    @property
    def png(self) -> bytes:
        """The PNG the widget shows now."""
        return base64.b64decode(self.image.value[len(_DATA_URL) :])

    def refresh(self) -> str:
        """Run ``update`` with the controls' values and show the result; errors appear in the widget."""
        return self._refresh(use_cache=False)

    def flush(self) -> str:
        """Run a refresh that a browser change scheduled, now (a no-op if none is pending)."""
        if self._scheduled:
            self._refresh(use_cache=True)
        return self.status_text

    def _refresh(self, *, use_cache: bool) -> str:
        self._scheduled = False
        values = self.values
        key = _cache_key(values)
        try:
            hit = self._cache.get(key) if use_cache and key is not None else None
            if hit is None:
                url, status = self._render_frame(values, key)
            else:
                self._cache.move_to_end(key)
                url, status = hit
            self.status_text = status
            self.image.value = url
            self.status.value = f"<span class='lecture12-status'>{html.escape(self.status_text)}</span>"
        except Exception as error:  # shown to the student, not swallowed
            self.status_text = f"error: {type(error).__name__}: {error}"
            details = html.escape(traceback.format_exc())
            self.status.value = (
                f"<span style='color:#b00020'><b>{html.escape(self.status_text)}</b></span>"
                f"<details><summary>traceback</summary><pre>{details}</pre></details>"
            )
        return self.status_text

    def _render_frame(self, values: dict, key) -> tuple[bytes, str]:
        """``update`` + ``render`` for ``values`` as (data URL, status), cached under ``key`` unless None."""
        status = self.update(**values)
        self._figure_values = values
        url = _DATA_URL + base64.b64encode(self.render())
        if key is not None and self.cache_size > 0:
            self._cache[key] = (url, status)
            self._cache.move_to_end(key)
            while len(self._cache) > self.cache_size:
                self._cache.popitem(last=False)
        return url, status

    def _on_change(self, change) -> None:
        owner = change["owner"]
        loop = _running_loop()
        # a browser message sets the value inside ``_lock_property``; a change made in Python does not
        from_browser = change["name"] in getattr(owner, "_property_lock", {})
        if not from_browser or loop is None:
            self.refresh()
            return
        self._scheduled = True
        if self._wakeup is None:
            self._wakeup = loop.call_soon(self._refresh_scheduled, loop)
        if self._ahead_handle is not None:  # the hand moved again: postpone rendering ahead
            self._ahead_handle.cancel()
            self._ahead_handle = None
        self._plan_ahead(owner)

    def _refresh_scheduled(self, loop) -> None:
        self._wakeup = None
        if self._scheduled:
            self._refresh(use_cache=True)
        if self._ahead_handle is None and (self._ahead or self._figure_values != self.values):
            self._ahead_handle = loop.call_later(self.precompute_delay, self._render_ahead, loop)

    # --- rendering ahead ----------------------------------------------------------------------------

    def _plan_ahead(self, control) -> None:
        """Queue the neighbouring steps of the slider that moved, nearest first."""
        name = next((n for n, c in self.controls.items() if c is control), None)
        steps = _slider_neighbours(control, self.precompute)
        if name is None or not steps:
            self._ahead = []
            return
        base = self.values
        self._ahead = [{**base, name: value} for value in steps]

    def _render_ahead(self, loop) -> None:
        """Render one queued frame, then yield to the event loop (slider messages come first)."""
        self._ahead_handle = None
        if self._scheduled:  # a live refresh is due; it reschedules us
            return
        while self._ahead:
            values = self._ahead.pop(0)
            key = _cache_key(values)
            if key is None or key in self._cache:
                continue
            try:
                self._render_frame(values, key)
            except Exception:  # noqa: BLE001 - the live refresh shows the error when the hand gets there
                pass
            break
        if self._ahead:
            self._ahead_handle = loop.call_soon(self._render_ahead, loop)
        elif self._figure_values is not None and self._figure_values != self.values:
            # leave the artists as the controls say, for code that inspects the figure afterwards
            try:
                self.update(**self.values)
                self._figure_values = self.values
            except Exception:  # noqa: BLE001 - already shown by the live refresh
                pass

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
            self._figure_values = base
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


_DATA_URL = b"data:image/png;base64,"


def _running_loop():
    try:
        return asyncio.get_running_loop()
    except RuntimeError:
        return None


def _quantize(value):
    if isinstance(value, float) and math.isfinite(value):
        return float(f"{value:.12g}")  # a slider's float arithmetic must not defeat the cache
    return value


def _cache_key(values: dict):
    key = tuple((name, _quantize(value)) for name, value in values.items())
    try:
        hash(key)
    except TypeError:
        return None
    return key


def _slider_neighbours(control, count: int) -> list:
    """Up to ``count`` slider steps on each side of the control's value, nearest first, within its range."""
    if count <= 0 or not isinstance(
        control, ipywidgets.FloatSlider | ipywidgets.IntSlider | ipywidgets.FloatLogSlider
    ):
        return []
    step = control.step
    if not step or step <= 0:
        return []
    if isinstance(control, ipywidgets.FloatLogSlider):
        exponent = math.log(control.value, control.base)
        candidates = [(exponent + sign * i * step) for i in range(1, count + 1) for sign in (1, -1)]
        return [
            _quantize(float(control.base**e))
            for e in candidates
            if control.min - 1e-9 <= e <= control.max + 1e-9
        ]
    candidates = [control.value + sign * i * step for i in range(1, count + 1) for sign in (1, -1)]
    inside = [v for v in candidates if control.min - 1e-9 * abs(step) <= v <= control.max + 1e-9 * abs(step)]
    if isinstance(control, ipywidgets.IntSlider):
        return [int(v) for v in inside]
    return [_quantize(float(v)) for v in inside]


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
