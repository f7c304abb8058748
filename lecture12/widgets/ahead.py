"""Rendering ahead: the frames the hand is likely to reach next, drawn while the kernel is idle.

When the page opens, :func:`plan` lists the steps along each control; after a slider moved in the browser,
those along that slider only, nearest first: the hand goes on along the control it holds, and the page's
budget goes to the frames it can reach. :class:`RenderAhead` draws them one per event-loop turn, after the
hand has rested ``delay`` seconds, so a slider message always comes before a frame that is only a guess:
the nearest steps always, the rest of each range only while the page has room for it. So a student who
opened a figure soon holds every value of its sliders, and drags them without waiting for the kernel. This
relies on the scene being pure: a scene that is not renders nothing ahead.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from lecture12.widgets.params import Param, grid_index, value_grid

__all__ = ["RenderAhead", "plan", "plan_near"]


def plan(
    params: dict[str, Param], values: dict[str, Any], count: int | None, moved: str | None = None
) -> list[dict]:
    """List the values to render ahead around ``values``, in the order to render them.

    ``count`` steps on each side along ``moved``, nearest first; with no control moved, ``count`` along each,
    every control's nearer steps before the farther ones. ``count=None``: the whole range. A plan for fewer
    steps is the start of the plan for more.

    Examples
    --------
    >>> from lecture12.widgets.params import slider
    >>> [v["k"] for v in plan({"k": slider("k", 1.0, 0.0, 2.0, 0.5)}, {"k": 1.0}, 2)]
    [1.5, 0.5, 2.0, 0.0]
    """
    along = _along(params, values, count, moved)
    reach = max((len(grid) for grid, _ in along.values()), default=0) if count is None else count
    return _ordered(along, values, reach)


def plan_near(
    params: dict[str, Param],
    values: dict[str, Any],
    near: int,
    moved: str | None = None,
    *,
    whole: bool = True,
) -> tuple[list[dict], int]:
    """Plan what to queue, and count how many of its first values lie within ``near`` steps (grids read once).

    That is ``plan(params, values, None if whole else near, moved)`` and the length of ``plan(params,
    values, near, moved)``, its start: what :class:`RenderAhead` draws whether or not the page has room.
    """
    along = _along(params, values, near, moved)
    reach = max((len(grid) for grid, _ in along.values()), default=0) if whole else near
    within = sum(min(near, index) + min(near, len(grid) - 1 - index) for grid, index in along.values())
    return _ordered(along, values, reach), within


def _along(params: dict[str, Param], values: dict[str, Any], count, moved: str | None) -> dict:
    """Check the arguments; map each control with steps (``moved`` only, if given) to (grid, index)."""
    if moved is not None and moved not in params:
        raise ValueError(f"moved: expected one of {sorted(params)}, got {moved!r}")
    if count is not None and (isinstance(count, bool) or not isinstance(count, int) or count < 0):
        raise ValueError(f"count: expected a number of steps, 0 or more, or None, got {count!r}")
    along = {}
    for name in params if moved is None else [moved]:
        if params[name].kind in ("float", "int", "log"):
            grid = value_grid(params[name])
            along[name] = (grid, grid_index(params[name], values[name], grid))
    return along


def _ordered(along: dict, values: dict[str, Any], reach: int) -> list[dict]:
    """List the values up to ``reach`` steps along each control of ``along``, every control's nearer first."""
    ahead: list[dict] = []
    for distance in range(1, reach + 1):
        for name, (grid, index) in along.items():
            ahead += [
                {**values, name: grid[i]} for i in (index + distance, index - distance) if 0 <= i < len(grid)
            ]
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
    room : callable
        ``room() -> bool``: whether the page has room for one more frame; the queue's entries past its
        first ``near`` (see :meth:`queue`) are drawn only while it says so.
    """

    def __init__(
        self,
        render: Callable[[dict], bool],
        *,
        on_error: Callable[[dict, Exception], None],
        busy: Callable[[], bool],
        on_done: Callable[[], None],
        room: Callable[[], bool] = lambda: True,
    ):
        self._render, self._on_error, self._busy, self._on_done = render, on_error, busy, on_done
        self._room = room
        self._queue: list[dict] = []
        self._near = 0  # how many of the queue's first entries are drawn whether or not the page has room
        self._handle = None

    @property
    def pending(self) -> bool:
        """Whether frames are queued or a turn is scheduled."""
        return bool(self._queue) or self._handle is not None

    def queue(self, values: list[dict], near: int | None = None) -> None:
        """Replace the queue (the hand moved: the old guesses are stale). Drawing waits for :meth:`start`.

        The first ``near`` values are drawn in any case (default: all); the rest while the page has room.
        """
        self.cancel()
        self._queue = list(values)
        self._near = len(self._queue) if near is None else near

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
            if self._near <= 0 and not self._room():  # the page is full: the rest are not worth its room
                self._queue = []
                break
            values = self._queue.pop(0)
            self._near -= 1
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
