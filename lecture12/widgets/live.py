"""The live view of a scene in JupyterLab: controls, scheduling, the frame cache, rendering ahead, errors.

:class:`Interactive` wraps a :class:`~lecture12.widgets.scene.Scene`. Its controls are made from the
scene's parameter declarations by :func:`control_for`, the one place that maps a declaration to a control.
The figure goes to the page as a PNG ``data:`` URL in :class:`FigureView` (an ``<img>`` whose ``alt`` is the
scene's text alternative for the values shown, and the status line as a polite ARIA live region): Chromium
paints a data URL a frame sooner than the blob URL of ``ipywidgets.Image`` (measured).

Scheduling (what makes a slider feel instant; measured in ``benchmarks/slider_latency.py``):

- A change that comes from the browser (the control's ``set_state``, see :class:`BrowserAware`) does not
  render inside the message handler. It marks the view dirty and schedules one refresh on the kernel's
  event loop, so a burst of queued changes renders once, with the latest values (latest value wins).
- A change made in Python (``controls["k"].value = 2`` in a cell or a test) refreshes synchronously;
  :meth:`Interactive.flush` runs a scheduled refresh now.
- After a slider moved in the browser, the frames of its neighbouring steps are rendered ahead, one per
  event-loop turn while the kernel is idle, into a small cache keyed by the values. The next step of the
  hand is then a cache hit. This relies on the scene being pure; a scene that is not sets ``pure = False``.
  Nothing is rendered ahead without a browser (headless runs).
- A frame from the cache moves the image, not the scene's artists. They are brought to the controls' values
  only when code reads the figure (``scene``, ``figure``, ``render``), not after every drag step: on a hub
  with a class dragging at once, that per-step ``update`` was a fifth of a kernel's work.
"""

from __future__ import annotations

import asyncio
import html
import traceback
from base64 import b64decode, b64encode
from collections import OrderedDict
from importlib.resources import files
from typing import Any, ClassVar

import anywidget
import ipywidgets
import traitlets

from lecture12.widgets import controls, export
from lecture12.widgets.params import Param, neighbours, quantize
from lecture12.widgets.scene import Frame, Scene

__all__ = ["BrowserAware", "FigureView", "Interactive", "control_for"]

DATA_URL = "data:image/png;base64,"
_WEB = files("lecture12.widgets") / "web"


class FigureView(anywidget.AnyWidget):
    """The figure (``value``: a PNG data URL, ``alt``: its text alternative) and the status line."""

    _esm = (_WEB / "figure.js").read_text(encoding="utf-8")
    _css = (_WEB / "figure.css").read_text(encoding="utf-8")
    value = traitlets.Unicode("").tag(sync=True)
    alt = traitlets.Unicode("").tag(sync=True)
    status = traitlets.Unicode("").tag(sync=True)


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


# the course's labelled sliders: ipywidgets' own have no accessible name (issue 12, WCAG 4.1.2)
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
    """Make the control for one declared parameter (the one place a declaration becomes a widget).

    Every control is reachable with Tab and operable from the keyboard (arrow keys on a slider, Space on
    a checkbox or a toggle button), with its label as its description.
    """
    style = {"description_width": "initial"}
    common = {"value": param.default, "description": param.label, "style": style}
    if param.kind in ("float", "int", "log"):
        del common["style"]  # a labelled slider lays out its own label
        common.update(min=param.min, max=param.max, step=param.step)
        if param.readout:
            common["readout_format"] = param.readout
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


class Interactive:
    """A scene with live controls; display it by leaving it last in a cell. See the module docstring."""

    #: slider steps on each side of a value the browser moved to that are rendered ahead (0: none)
    precompute: ClassVar[int] = 6
    #: seconds the hand must rest before frames are rendered ahead (during a drag, live frames come first)
    precompute_delay: ClassVar[float] = 0.03
    #: how many rendered frames (data URL, status, text alternative) a view keeps
    cache_size: ClassVar[int] = 128

    def __init__(self, scene: Scene):
        if not isinstance(scene, Scene):
            raise TypeError(f"scene: expected a lecture12.widgets.scene.Scene, got {type(scene).__name__}")
        self._scene = scene
        #: the scene's pure ``update(**values) -> status``
        self.update = scene.update
        if not scene.pure:
            self.precompute = 0
        self._cache: OrderedDict = OrderedDict()
        self._scheduled = False  # a browser change is not shown yet
        self._wakeup = None  # the event-loop callback that will show it
        self._ahead: list[dict] = []  # values to render ahead, nearest first
        self._ahead_handle = None
        self._figure_values = None  # the values the scene's artists were last updated for
        self.controls: dict[str, ipywidgets.ValueWidget] = {
            name: control_for(param) for name, param in scene.params.items()
        }
        self.status_text = ""
        self.image = FigureView()
        self.status = ipywidgets.HTML()  # an error and its traceback, shown under the figure
        for control in self.controls.values():
            control.observe(self._on_change, names="value")
        self.view = ipywidgets.VBox(
            [
                ipywidgets.HBox(list(self.controls.values()), layout={"flex_flow": "row wrap"}),
                self.image,
                self.status,
            ],
            layout={"width": f"{int(scene.figsize[0] * scene.dpi) + 20}px"},
        )
        self.view.add_class("lecture12-interactive")
        self.refresh()

    # --- the scene, seen through the view ---------------------------------------------------------------

    @property
    def scene(self) -> Scene:
        """The scene, its artists as the controls say (brought up to date here, not after every drag step)."""
        self._sync_artists()
        return self._scene

    @property
    def figure(self):
        """The scene's matplotlib figure, its artists as the controls say."""
        return self.scene.figure

    @property
    def main_parameter(self) -> str:
        """The parameter a slide deck's scrubber sweeps."""
        return self._scene.main_parameter

    @property
    def values(self) -> dict[str, Any]:
        """The current control values, as keyword arguments of ``update``."""
        return {name: control.value for name, control in self.controls.items()}

    @property
    def png(self) -> bytes:
        """The PNG the widget shows now."""
        return b64decode(self.image.value[len(DATA_URL) :])

    @property
    def alt_text(self) -> str:
        """The text alternative of the figure shown now."""
        return self.image.alt

    def render(self) -> bytes:
        """Draw the scene for the controls' values and return the PNG."""
        return self.scene.render()

    def _sync_artists(self) -> None:
        """Bring the artists to the controls' values if a drag left them elsewhere.

        A frame cache hit or a frame rendered ahead moves the image, not the artists, so no ``update`` runs
        on each drag step; code that reads the figure (``scene``, ``figure``, ``render``) gets it here.
        """
        if self._figure_values is None or self._scheduled:
            return
        values = self.values
        if self._figure_values != values:
            try:
                self.update(**values)
                self._figure_values = values
            except Exception:  # noqa: BLE001 - the live refresh shows the error
                pass

    def invalidate(self) -> None:
        """Redraw the scene's background on the next render."""
        self._scene.invalidate()

    # --- refreshing -------------------------------------------------------------------------------------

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
                url, status, alt = self._render_frame(values, key)
            else:
                self._cache.move_to_end(key)
                url, status, alt = hit
            self.status_text = status
            with self.image.hold_sync():
                self.image.value, self.image.alt, self.image.status = url, alt, status
            self.status.value = ""
        except Exception as error:  # shown to the student, not swallowed
            self.status_text = f"error: {type(error).__name__}: {error}"
            self.image.status = self.status_text
            details = html.escape(traceback.format_exc())
            self.status.value = (
                f"<span style='color:#b00020'><b>{html.escape(self.status_text)}</b></span>"
                f"<details><summary>traceback</summary><pre>{details}</pre></details>"
            )
        return self.status_text

    def _render_frame(self, values: dict, key) -> tuple[str, str, str]:
        """``update`` + ``render`` for ``values`` as (data URL, status, alt), cached under ``key``."""
        status = self.update(**values)
        self._figure_values = values
        url = DATA_URL + b64encode(self._scene.render()).decode()
        entry = (url, status, self._scene.describe(values, status))
        if key is not None and self.cache_size > 0:
            self._cache[key] = entry
            self._cache.move_to_end(key)
            while len(self._cache) > self.cache_size:
                self._cache.popitem(last=False)
        return entry

    def _on_change(self, change) -> None:
        owner = change["owner"]
        loop = _running_loop()
        if not getattr(owner, "from_browser", False) or loop is None:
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
        if self._ahead_handle is None and self._ahead:
            self._ahead_handle = loop.call_later(self.precompute_delay, self._render_ahead, loop)

    # --- rendering ahead --------------------------------------------------------------------------------

    def _plan_ahead(self, control) -> None:
        """Queue the neighbouring steps of the control that moved, nearest first."""
        name = next((n for n, c in self.controls.items() if c is control), None)
        steps = neighbours(self._scene.params[name], control.value, self.precompute) if name else []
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

    def _repr_mimebundle_(self, **kwargs):
        return self.view._repr_mimebundle_(**kwargs)

    # --- precomputed sweeps (slide decks) ---------------------------------------------------------------

    def sweep_values(self, parameter: str | None = None) -> list:
        """List the values of a parameter a scrubber shows, the others at the controls' values."""
        return self._scene.sweep_values(parameter or self.main_parameter, self.values)

    def frames(self, parameter: str | None = None, values=None) -> list[Frame]:
        """``(value, png, status)`` for each value of one parameter, the others at the controls' values."""
        frames = self._scene.frames(self.values, parameter, values)
        self._figure_values = self.values
        return frames

    def scrubber_html(self, parameter: str | None = None, values=None, *, dpi: float | None = None) -> str:
        """Render a self-contained HTML player over precomputed frames (see ``widgets.export``) at ``dpi``."""
        page = export.scrubber_html(self._scene, self.values, parameter=parameter, sweep=values, dpi=dpi)
        self._figure_values = self.values
        return page


def _running_loop():
    try:
        return asyncio.get_running_loop()
    except RuntimeError:
        return None


def _cache_key(values: dict):
    key = tuple((name, quantize(value)) for name, value in values.items())
    try:
        hash(key)
    except TypeError:
        return None
    return key
