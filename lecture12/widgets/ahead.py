"""Rendering ahead: the frames the hand is likely to reach next, drawn while the kernel is idle.

When the page opens, :func:`plan` lists the neighbouring steps along each control; after a slider moved in
the browser, those along that slider only, nearest first: the hand goes on along the control it holds, and
the page's budget goes to the frames it can reach. :class:`RenderAhead` draws them one per event-loop turn,
after the hand has rested ``delay`` seconds, so a slider message always comes before a frame that is only
a guess. This relies on the scene being pure: a scene that is not renders nothing ahead.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from lecture12.widgets.params import Param, neighbours

__all__ = ["RenderAhead", "plan"]


def plan(
    params: dict[str, Param], values: dict[str, Any], count: int, moved: str | None = None
) -> list[dict]:
    """List the values to render ahead around ``values``, in the order to render them.

    ``count`` steps on each side along ``moved``, nearest first; with no control moved, ``count`` along each.

    Examples
    --------
    >>> from lecture12.widgets.params import slider
    >>> [v["k"] for v in plan({"k": slider("k", 1.0, 0.0, 2.0, 0.5)}, {"k": 1.0}, 2)]
    [1.5, 0.5, 2.0, 0.0]
    """
    if moved is not None and moved not in params:
        raise ValueError(f"moved: expected one of {sorted(params)}, got {moved!r}")
    ahead: list[dict] = []
    for name in params if moved is None else [moved]:
        ahead += [{**values, name: value} for value in neighbours(params[name], values[name], count)]
    return ahead


class RenderAhead:
    """Draw queued values one per event-loop turn, while nothing more urgent is due.

    Parameters
    ----------
    render : callable
        ``render(values) -> bool``: draw and send the frame for ``values``; False if there was nothing to
        do (the frame is already on the page), so the next one is drawn in the same turn.
    on_error : callable
        ``on_error(values, error)``: the scene raised for ``values``; the queue is dropped.
    busy : callable
        ``busy() -> bool``: a live refresh is due; rendering ahead waits for the next :meth:`start`.
    on_done : callable
        Called when the queue has been drawn to its end.
    """

    def __init__(
        self,
        render: Callable[[dict], bool],
        *,
        on_error: Callable[[dict, Exception], None],
        busy: Callable[[], bool],
        on_done: Callable[[], None],
    ):
        self._render, self._on_error, self._busy, self._on_done = render, on_error, busy, on_done
        self._queue: list[dict] = []
        self._handle = None

    @property
    def pending(self) -> bool:
        """Whether frames are queued or a turn is scheduled."""
        return bool(self._queue) or self._handle is not None

    def queue(self, values: list[dict]) -> None:
        """Replace the queue (the hand moved: the old guesses are stale). Drawing waits for :meth:`start`."""
        self.cancel()
        self._queue = list(values)

    def start(self, loop, delay: float) -> None:
        """Begin drawing the queue ``delay`` seconds from now on ``loop`` (again, if already scheduled)."""
        if self._handle is not None:
            self._handle.cancel()
            self._handle = None
        if self._queue:
            self._handle = loop.call_later(delay, self._turn, loop)

    def cancel(self) -> None:
        """Stop the scheduled turn; the queue stays until replaced."""
        if self._handle is not None:
            self._handle.cancel()
            self._handle = None

    def _turn(self, loop) -> None:
        self._handle = None
        if self._busy():  # a live refresh comes first; it starts us again
            return
        while self._queue:
            values = self._queue.pop(0)
            try:
                drawn = self._render(values)
            except Exception as error:  # shown by the view; the rest of the guesses are dropped
                self._queue = []
                self._on_error(values, error)
                return
            if drawn:
                break
        if self._queue:
            self._handle = loop.call_soon(self._turn, loop)
        else:
            self._on_done()
