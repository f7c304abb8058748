"""The live view of a scene in JupyterLab: the controls and the figure, kept in step with the kernel.

:class:`Interactive` wraps a :class:`~lecture12.widgets.scene.Scene`. Its controls come from the scene's
parameter declarations (``widgets.binding``), its picture is a :class:`~lecture12.widgets.figure.FigureView`
(the page keeps the frames the kernel sent), and what it rendered is kept in a
:class:`~lecture12.widgets.frames.FrameCache`. This module owns the scheduling:

- A change that comes from the browser (the control's ``set_state``) does not render inside the message
  handler. It marks the view dirty and schedules one refresh on the kernel's event loop, so a burst of
  queued changes renders once, with the latest values (latest value wins).
- A change made in Python (``controls["k"].value = 2`` in a cell or a test) refreshes synchronously;
  :meth:`Interactive.flush` runs a scheduled refresh now.
- When the page opens, the steps along every control are rendered ahead in idle time (``widgets.ahead``)
  and sent to the page, nearest first; after a slider moved in the browser, those along that slider. The
  page then paints the hand's next steps by itself. The nearest steps are always drawn, the rest of a range
  while the page's budget has room. Nothing is rendered ahead without a browser (headless runs).
- A frame served from the cache moves the picture, not the scene's artists. When the hand rests, the
  artists are brought back to the controls' values, once (and by :meth:`Interactive.render`).
- An error in the scene is shown under the figure, in words and with its traceback, and said in the
  status line; one met while rendering ahead says which values it was met at.

The slide decks take the same scene through :meth:`Interactive.scrubber_html` (``widgets.export``).
"""

from __future__ import annotations

import asyncio
import html
import traceback
from typing import Any, ClassVar

import ipywidgets

from lecture12.widgets import ahead, export
from lecture12.widgets.binding import control_for, control_kind
from lecture12.widgets.figure import FigureView, frame_key
from lecture12.widgets.frames import FrameCache, PageFrames, Rendered
from lecture12.widgets.scene import Frame, Scene

__all__ = ["Interactive"]


class Interactive:
    """A scene with live controls; display it by leaving it last in a cell. See the module docstring."""

    #: slider steps on each side of a value the browser moved to that are rendered ahead in any case; the
    #: rest of the slider's range follows while the page has room (0: nothing is rendered ahead)
    precompute: ClassVar[int] = 6
    #: whether the rest of a slider's range is rendered ahead too, past its ``precompute`` nearest steps,
    #: while the page has room (False: the nearest steps only)
    sweep: ClassVar[bool] = True
    #: seconds the hand must rest before frames are rendered ahead (during a drag, live frames come first)
    precompute_delay: ClassVar[float] = 0.03
    #: seconds the hand must rest before the artists are brought back to the controls: longer than the
    #: page's hold of a drag's messages (``web/slider.js``, 0.25 s), so a drag does not simulate at each one
    rest_delay: ClassVar[float] = 0.4
    #: how many rendered frames (PNG, status, text alternative) the kernel keeps per view: as many as the
    #: page can hold (8 MiB of 22-46 kB frames), so a value the page paints by itself and then sends here
    #: finds its frame, not a second drawing of it
    cache_size: ClassVar[int] = 256

    def __init__(self, scene: Scene):
        if not isinstance(scene, Scene):
            raise TypeError(f"scene: expected a lecture12.widgets.scene.Scene, got {type(scene).__name__}")
        self._scene = scene
        if not scene.pure:
            self.precompute = 0
        self._rendered = FrameCache(self.cache_size)  # by frame_key: an impure scene has none, keeps none
        self._page = PageFrames()
        self._ahead = ahead.RenderAhead(
            self._render_ahead,
            on_error=self._ahead_failed,
            busy=lambda: self._scheduled,
            on_done=self._rest,
            room=lambda: self._page.room(self.image.budget),
        )
        self._scheduled = False  # a browser change is not shown yet
        self._wakeup = None  # the event-loop callback that will show it
        self._resting = None  # the event-loop callback that brings the artists back to the controls
        self._png = b""  # the frame shown
        self._off_grid = 0  # numbers the frames of values off the controls' grids (never found again)
        self.controls: dict[str, ipywidgets.ValueWidget] = {
            name: control_for(param) for name, param in scene.params.items()
        }
        self.status_text = ""
        self.image = FigureView(
            controls=list(self.controls.values()),
            kinds=[control_kind(control) for control in self.controls.values()] if scene.pure else [],
        )
        self.image.on_msg(self._on_page_message)
        self.image.observe(lambda _change: self._page.trim(self.image.budget), names="budget")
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

    # --- what the view shows ----------------------------------------------------------------------------

    @property
    def scene(self) -> Scene:
        """The scene. Its artists show the controls' values unless a drag is still under way."""
        return self._scene

    @property
    def figure(self):
        """The scene's matplotlib figure."""
        return self._scene.figure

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

    @property
    def pending(self) -> bool:
        """Whether the view still has work scheduled: a browser change, frames to render ahead, a rest."""
        return self._scheduled or self._wakeup is not None or self._ahead.pending or self._resting is not None

    def update(self, **values) -> str:
        """Run the scene's pure ``update`` for ``values`` (its artists follow) and return the status line.

        Each value must be one the control can take (a slider's value within its range): anything else is
        a ``ValueError`` naming the parameter. A parameter not given keeps its control's value.
        """
        params = self._scene.params
        unknown = sorted(set(values) - set(params))
        if unknown:
            raise ValueError(f"{unknown[0]}: not a parameter of this widget (it has {', '.join(params)})")
        checked = {name: params[name].check(value, name) for name, value in values.items()}
        return self._scene.draw({**self.values, **checked})  # a value not given is the control's

    def render(self) -> bytes:
        """Draw the scene for the controls' values and return the PNG."""
        self._bring_artists_to_controls()
        return self._scene.render()

    def held_frames(self) -> list[tuple[dict, bytes]]:
        """List the frames the kernel holds (rendered live or ahead) as ``(values, png)``, oldest first."""
        return [(frame.values, frame.png) for frame in self._rendered.frames()]

    @property
    def page_frames(self) -> dict[str, int]:
        """The frames the page holds, as far as the kernel knows: key -> PNG bytes, shown longest ago first.

        If the page dropped one the kernel thinks it holds, the page asks for it again when it needs it.
        """
        return self._page.held()

    def invalidate(self) -> None:
        """Redraw the scene's background on the next render."""
        self._scene.invalidate()

    # --- refreshing -------------------------------------------------------------------------------------

    def refresh(self) -> str:
        """Run ``update`` with the controls' values and show the result; errors appear in the widget."""
        return self._refresh(use_cache=False)

    def flush(self) -> str:
        """Show what a browser change scheduled, now (a no-op if none is pending)."""
        if self._scheduled:
            self._refresh(use_cache=True)
        return self.status_text

    def _refresh(self, *, use_cache: bool) -> str:
        self._scheduled = False
        values = self.values
        key = frame_key(self.controls) if self._scene.pure else None
        try:
            frame = self._rendered.get(key) if use_cache and key is not None else None
            if frame is None:
                frame = self._render(values, key)
            if key is None:  # a value off its grid: a frame of its own, never found again
                self._off_grid += 1
                key = f"off-grid {self._off_grid}"
            self._send(key, frame)
            self._png, self.status_text = frame.png, frame.status
            with self.image.hold_sync():
                self.image.value, self.image.alt, self.image.status = key, frame.alt, frame.status
            self.status.value = ""
        except Exception as error:  # shown to the student, not swallowed
            self._show_error(error)
        return self.status_text

    def _render(self, values: dict, key: str | None) -> Rendered:
        """Draw the frame for ``values`` and keep it under ``key``."""
        status = self.update(**values)
        frame = Rendered(dict(values), self._scene.render(), status, self._scene.describe(values, status))
        if key is not None:
            self._rendered.put(key, frame)
        return frame

    def _show_error(self, error: Exception, where: str = "") -> None:
        """Say what went wrong under the figure and in the status line, with the traceback to open."""
        self.status_text = f"error{where}: {type(error).__name__}: {error}"
        self.image.status = self.status_text
        details = html.escape("".join(traceback.format_exception(type(error), error, error.__traceback__)))
        self.status.value = (
            f"<span style='color:#b00020'><b>{html.escape(self.status_text)}</b></span>"
            f"<details><summary>traceback</summary><pre>{details}</pre></details>"
        )

    def _bring_artists_to_controls(self) -> None:
        """Set the artists for the controls' values if a frame from the cache left them elsewhere."""
        values = self.values
        if self._scene.drawn == values:
            return
        try:
            self.update(**values)
        except Exception as error:  # the live refresh met no error here, so the scene is not pure
            self._show_error(error)

    # --- the frames on the page -------------------------------------------------------------------------

    def _send(self, key: str, frame: Rendered) -> None:
        """Send a frame to the page, once: a custom message with the PNG as its binary buffer."""
        if self._page.shown(key):
            return
        self.image.send({"frame": key, "alt": frame.alt, "status": frame.status}, buffers=[frame.png])
        self._page.sent(key, len(frame.png), self.image.budget)

    def _on_page_message(self, _widget, content, _buffers) -> None:
        """Answer the page: a frame it lacks, or the frames around the controls' values once it opened."""
        if not isinstance(content, dict):
            return
        if content.get("opened"):
            self._queue_ahead(None)
            loop = _running_loop()
            if loop is not None:
                self._ahead.start(loop, self.precompute_delay)
            return
        key = content.get("want")
        if not isinstance(key, str):
            return
        frame = self._rendered.get(key)
        if frame is None and key == self.image.value:
            frame = Rendered(self.values, self._png, self.image.status, self.image.alt)
        if frame is not None:
            self._page.forget(key)
            self._send(key, frame)

    # --- scheduling -------------------------------------------------------------------------------------

    def _on_change(self, change) -> None:
        owner = change["owner"]
        loop = _running_loop()
        if not getattr(owner, "from_browser", False) or loop is None:
            self.refresh()
            return
        self._scheduled = True
        if self._wakeup is None:
            self._wakeup = loop.call_soon(self._refresh_scheduled, loop)
        if self._resting is not None:  # the hand moved again
            self._resting.cancel()
            self._resting = None
        self._queue_ahead(owner)

    def _refresh_scheduled(self, loop) -> None:
        self._wakeup = None
        if self._scheduled:
            self._refresh(use_cache=True)
        if self._ahead.pending:
            self._ahead.start(loop, self.precompute_delay)
        else:
            self._rest()

    def _queue_ahead(self, control) -> None:
        """Queue the steps around the controls' values along the control that moved (each: none moved).

        The ``precompute`` nearest on each side are drawn in any case, the rest of the range while the page
        has room.
        """
        if not self.precompute:
            return
        moved = next((name for name, c in self.controls.items() if c is control), None)
        planned, near = ahead.plan_near(
            self._scene.params, self.values, self.precompute, moved, whole=self.sweep
        )
        self._ahead.queue(planned, near=near)

    def _render_ahead(self, values: dict) -> bool:
        key = frame_key(self.controls, values)
        if key is None or key in self._page:  # the page paints it by itself: nothing to draw
            return False
        self._send(key, self._rendered.get(key) or self._render(values, key))
        return True

    def _ahead_failed(self, values: dict, error: Exception) -> None:
        self._show_error(error, f" while drawing ahead at {self._scene.values_text(values)}")
        self._rest()

    def _rest(self) -> None:
        """When the hand has rested ``rest_delay`` seconds, bring the artists back to the controls."""
        loop = _running_loop()
        if loop is None:
            self._bring_artists_to_controls()
            return
        if self._resting is not None:
            self._resting.cancel()
        self._resting = loop.call_later(self.rest_delay, self._rested)

    def _rested(self) -> None:
        self._resting = None
        if not self._scheduled and not self._ahead.pending:
            self._bring_artists_to_controls()

    def _repr_mimebundle_(self, **kwargs):
        return self.view._repr_mimebundle_(**kwargs)

    # --- precomputed sweeps (slide decks) ---------------------------------------------------------------

    def sweep_values(self, parameter: str | None = None) -> list:
        """List the values of a parameter a scrubber shows, the others at the controls' values."""
        return self._scene.sweep_values(parameter or self.main_parameter, self.values)

    def frames(self, parameter: str | None = None, values=None) -> list[Frame]:
        """``(value, png, status)`` for each value of one parameter, the others at the controls' values."""
        return self._scene.frames(self.values, parameter, values)

    def scrubber_html(self, parameter: str | None = None, values=None, *, dpi: float | None = None) -> str:
        """Render a self-contained HTML player over precomputed frames (see ``widgets.export``) at ``dpi``."""
        return export.scrubber_html(self._scene, self.values, parameter=parameter, sweep=values, dpi=dpi)


def _running_loop():
    try:
        return asyncio.get_running_loop()
    except RuntimeError:
        return None
