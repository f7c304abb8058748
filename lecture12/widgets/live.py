"""The live view of a scene in JupyterLab: controls, scheduling, frames on the page, rendering ahead, errors.

:class:`Interactive` wraps a :class:`~lecture12.widgets.scene.Scene`. Its controls are made from the
scene's parameter declarations by :func:`control_for`, the one place that maps a declaration to a control.

The kernel draws; the page keeps what was drawn. Every frame the kernel renders goes to the page once, as
a binary PNG under its key, the controls' places on their grids (:func:`frame_key`), with its text
alternative and status line (:class:`FigureView`). When a slider moves to a value whose frame the page
holds, the page shows it at once, with no kernel round trip; the value still reaches Python (held back
during a drag to one message every 250 ms, exact when the drag ends), so ``widget.controls["k"].value``
is the truth. The page keeps at most ``FigureView.budget`` bytes of frames per widget (8 MiB).

Scheduling in the kernel:

- A change that comes from the browser (the control's ``set_state``, see :class:`BrowserAware`) does not
  render inside the message handler. It marks the view dirty and schedules one refresh on the kernel's
  event loop, so a burst of queued changes renders once, with the latest values (latest value wins).
- A change made in Python (``controls["k"].value = 2`` in a cell or a test) refreshes synchronously;
  :meth:`Interactive.flush` runs a scheduled refresh now.
- After a slider moved in the browser, the frames of its neighbouring steps are rendered ahead, one per
  event-loop turn while the kernel is idle, and sent to the page. The next step of the hand is then
  painted by the page. This relies on the scene being pure; a scene that is not sets ``pure = False``
  (and the page keeps no frames for it). Nothing is rendered ahead without a browser (headless runs).
- A frame from the cache moves the image, not the scene's artists. They are brought to the controls' values
  only when code reads the figure (``scene``, ``figure``, ``render``), not after every drag step.
"""

from __future__ import annotations

import asyncio
import html
import json
import math
import secrets
import traceback
from collections import OrderedDict
from typing import Any, ClassVar

import anywidget
import ipywidgets
import traitlets

from lecture12.widgets import controls, export
from lecture12.widgets.params import Param, neighbours
from lecture12.widgets.scene import Frame, Scene

__all__ = ["BrowserAware", "FigureView", "Interactive", "control_for", "frame_key"]


class FigureView(anywidget.AnyWidget):
    """The figure on the page: the frames the kernel sent, the one shown, its text alternative, its status.

    Each frame goes to the page once, as a custom message whose binary buffer is the PNG (no base64 inside
    JSON), under its key (:func:`frame_key`). The page keeps them per widget, least recently shown first
    out, within ``budget`` bytes of PNG (8 MiB by default: about 250 frames of a course figure). When a
    control moves to a value whose frame is held, the page shows that frame, its ``alt`` and its status at
    once, without a kernel round trip (``web/figure.js``). ``value`` is the key of the frame the kernel
    shows; ``alt`` and ``status`` come with it, so a screen reader hears the same either way.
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
    #: bytes of PNG the page keeps for this widget
    budget = traitlets.Int(8 * 2**20).tag(sync=True)
    #: names this widget's frames on the page (all views of one widget share them)
    uid = traitlets.Unicode().tag(sync=True)

    @traitlets.default("uid")
    def _new_uid(self):
        return secrets.token_hex(8)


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
    #: how many rendered frames (PNG, status, text alternative) the kernel keeps per view
    cache_size: ClassVar[int] = 128

    def __init__(self, scene: Scene):
        if not isinstance(scene, Scene):
            raise TypeError(f"scene: expected a lecture12.widgets.scene.Scene, got {type(scene).__name__}")
        self._scene = scene
        #: the scene's pure ``update(**values) -> status``
        self.update = scene.update
        if not scene.pure:
            self.precompute = 0
        self._cache: OrderedDict = OrderedDict()  # key -> (png, status, alt)
        self._held: dict = {}  # key -> (values, png), for held_frames
        self._scheduled = False  # a browser change is not shown yet
        self._wakeup = None  # the event-loop callback that will show it
        self._ahead: list[dict] = []  # values to render ahead, nearest first
        self._ahead_handle = None
        self._figure_values = None  # the values the scene's artists were last updated for
        self._png = b""  # the frame shown
        self._on_page: OrderedDict = OrderedDict()  # key -> bytes of the frames sent to the page
        self._off_grid = 0  # numbers the frames of values off the controls' grids (never found again)
        self.controls: dict[str, ipywidgets.ValueWidget] = {
            name: control_for(param) for name, param in scene.params.items()
        }
        self.status_text = ""
        self.image = FigureView(
            controls=list(self.controls.values()),
            kinds=[_kind(control) for control in self.controls.values()] if scene.pure else [],
        )
        self.image.on_msg(self._on_page_message)
        self.image.observe(self._trim_page, names="budget")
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
        return self._png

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

    def held_frames(self) -> list[tuple[dict, bytes]]:
        """List the frames the kernel holds (rendered live or ahead) as ``(values, png)``, oldest first."""
        return [(values, png) for values, png in self._held.values()]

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
        key = self._key()
        try:
            hit = self._cache.get(key) if use_cache and key is not None else None
            if hit is None:
                png, status, alt = self._render_frame(values, key)
            else:
                self._cache.move_to_end(key)
                png, status, alt = hit
            if key is None:  # a value off its grid: a frame of its own, never found again
                self._off_grid += 1
                key = f"off-grid {self._off_grid}"
            self._send_frame(key, png, status, alt)
            self._png, self.status_text = png, status
            with self.image.hold_sync():
                self.image.value, self.image.alt, self.image.status = key, alt, status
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

    def _key(self, values: dict | None = None) -> str | None:
        """Return the page's key of the frame for ``values`` (default: the controls'), or None if none."""
        if not self._scene.pure:
            return None
        return frame_key(self.controls, values)

    def _render_frame(self, values: dict, key) -> tuple[bytes, str, str]:
        """``update`` + ``render`` for ``values`` as (PNG, status, alt), cached under ``key``."""
        status = self.update(**values)
        self._figure_values = values
        entry = (self._scene.render(), status, self._scene.describe(values, status))
        if key is not None and self.cache_size > 0:
            self._cache[key] = entry
            self._held[key] = (values, entry[0])
            self._cache.move_to_end(key)
            while len(self._cache) > self.cache_size:
                dropped, _ = self._cache.popitem(last=False)
                self._held.pop(dropped, None)
        return entry

    # --- the frames on the page -------------------------------------------------------------------------

    def _send_frame(self, key: str, png: bytes, status: str, alt: str) -> None:
        """Send a frame to the page, once: a custom message with the PNG as its binary buffer.

        The kernel keeps the page's budget the way the page does (least recently shown out), so it resends
        what the page has dropped; if the two ever disagree, the page asks (``want``).
        """
        if key in self._on_page:
            self._on_page.move_to_end(key)
            return
        self.image.send({"frame": key, "alt": alt, "status": status}, buffers=[png])
        self._on_page[key] = len(png)
        self._trim_page()

    def _trim_page(self, _change=None) -> None:
        held = sum(self._on_page.values())
        while held > self.image.budget and len(self._on_page) > 1:
            _, size = self._on_page.popitem(last=False)
            held -= size

    def _on_page_message(self, _widget, content, _buffers) -> None:
        """Answer the page: a frame it asks for, or the frames around the controls' values once it opened.

        The page asks for a frame it dropped, or one sent before it opened.
        """
        if isinstance(content, dict) and content.get("opened"):
            self._ahead_when_idle()
            return
        key = content.get("want") if isinstance(content, dict) else None
        if not isinstance(key, str):
            return
        entry = self._cache.get(key)
        if entry is None and key == self.image.value:
            entry = (self._png, self.image.status, self.image.alt)
        if entry is not None:
            self._on_page.pop(key, None)
            self._send_frame(key, *entry)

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

    def _plan_ahead(self, control=None) -> None:
        """Queue the neighbouring steps along each slider, those of the control that moved first.

        ``precompute`` steps on each side along the control that moved (nearest first), then
        ``precompute // 3`` along each of the others; without a control, ``precompute`` along each.
        """
        base = self.values
        moved = next((n for n, c in self.controls.items() if c is control), None)
        self._ahead = []
        for name in sorted(self.controls, key=lambda n: n != moved):
            count = self.precompute if moved in (None, name) else self.precompute // 3
            steps = neighbours(self._scene.params[name], base[name], count)
            self._ahead += [{**base, name: value} for value in steps]

    def _ahead_when_idle(self) -> None:
        """Render ahead around the controls' values once the kernel is idle (a page opened the figure)."""
        loop = _running_loop()
        if loop is None or not self.precompute:
            return
        self._plan_ahead()
        if self._ahead_handle is not None:
            self._ahead_handle.cancel()
        self._ahead_handle = loop.call_later(self.precompute_delay, self._render_ahead, loop)

    def _render_ahead(self, loop) -> None:
        """Render one queued frame, then yield to the event loop (slider messages come first)."""
        self._ahead_handle = None
        if self._scheduled:  # a live refresh is due; it reschedules us
            return
        while self._ahead:
            values = self._ahead.pop(0)
            key = self._key(values)
            if key is None or (key in self._cache and key in self._on_page):
                continue
            try:
                self._send_frame(key, *(self._cache.get(key) or self._render_frame(values, key)))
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


def _kind(control) -> str:
    if isinstance(control, controls._Range):
        return "range"
    if isinstance(control, ipywidgets.Checkbox):
        return "bool"
    return "choice"


def frame_key(controls_by_name: dict, values: dict | None = None) -> str | None:
    """Return the key of a frame on the page: each control's place on its grid, as ``web/figure.js`` has it.

    A slider gives its step index (or ``"max"`` at a maximum that is not a whole number of steps), a
    checkbox ``true``/``false``, a choice its option's index; ``values`` (by name) replace the controls'
    own. A value off its slider's grid has no key (None): only the kernel can draw it.
    """
    parts: list = []
    for name, control in controls_by_name.items():
        value = control.value if values is None else values[name]
        kind = _kind(control)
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
