"""What the live figure's page does with a slider drag, as a model (the class benchmark's client).

It follows the page's own code, step for step:

- ``lecture12/widgets/web/figure.js``: the frames the kernel sent, kept by key (:func:`key_of`, each
  control's place on its grid) within the widget's ``budget`` of PNG bytes, the frame shown longest ago
  dropped first (:class:`Frames`); a control moved to a held value is painted by the page at once.
- ``lecture12/widgets/web/slider.js``: a value painted by the page is held back during a drag, at most one
  message every :data:`HOLD` seconds, and the drag's end (the range input's ``change``) is sent at once; a
  value the page does not hold is sent at once.
- ipywidgets' throttle (``WidgetModel.sync``): at most one ``update`` of a model in flight until the
  kernel's ``status: idle`` for it; an update made meanwhile waits in a buffer, a later one replacing it.

:class:`Page` is that state machine for one figure and the control that is dragged, with the clock passed
in; ``benchmarks/class_load.py`` drives it with a real kernel. :func:`predict` drives it with a simulated
kernel (the live view's scheduling in ``widgets/live.py`` and ``widgets/ahead.py``: a refresh per update,
then the neighbours rendered ahead in idle time), so a drag script and the frames already on the page say
what messages go out and come in, with no hub and no browser.
"""

from __future__ import annotations

import heapq
import itertools
import json
import math
import struct
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field

#: seconds slider.js holds a served value's message back during a drag (its ``HOLD``, in ms there)
HOLD = 0.25
#: figure.js's budget per widget unless the kernel says otherwise (``FigureView.budget``)
BUDGET = 8 * 2**20


def key_of(controls: list[dict], kinds: list[str]) -> str | None:
    """The key of the controls' values, as figure.js's ``keyOf`` makes it (None: off a grid, only the kernel).

    ``controls`` are the controls' widget states (``value``, ``min``, ``max``, ``step``, ``base`` of a
    slider, ``value`` of a checkbox, ``index`` of a choice), ``kinds`` what each is.
    """
    if not controls or len(controls) != len(kinds):
        return None
    parts: list = []
    for control, kind in zip(controls, kinds, strict=True):
        if kind == "range":
            value, base, step = control["value"], control.get("base"), control["step"]
            position = math.log(value) / math.log(base) if base else value
            index = math.floor((position - control["min"]) / step + 0.5)  # JavaScript's Math.round
            if abs(position - (control["min"] + index * step)) <= 1e-6 * step:
                parts.append(index)
            elif abs(position - control["max"]) <= 1e-6 * step:
                parts.append("max")
            else:
                return None
        elif kind == "bool":
            parts.append(bool(control["value"]))
        elif kind == "choice":
            parts.append(control["index"])
        else:
            return None
    return json.dumps(parts, separators=(",", ":"))  # JSON.stringify's spelling


def decode_v1(frame: bytes) -> dict:
    """One message of the kernel websocket's ``v1.kernel.websocket.jupyter.org`` protocol (JupyterLab 4's).

    The frame is n (uint64 LE), n offsets (uint64 LE), then the channel, header, parent header, metadata,
    content and the buffers.
    """
    count = struct.unpack("<Q", frame[:8])[0]
    offsets = struct.unpack(f"<{count}Q", frame[8 : 8 * (count + 1)])
    parts = [frame[offsets[i] : offsets[i + 1]] for i in range(count - 1)]
    message = {"channel": parts[0].decode()}
    for key, part in zip(("header", "parent_header", "metadata", "content"), parts[1:5], strict=True):
        message[key] = json.loads(part)
    message["buffers"] = parts[5:]
    return message


class Frames:
    """figure.js's frames: bytes by key, the frame shown longest ago first, dropped beyond ``budget``."""

    def __init__(self, budget: int = BUDGET, held: dict[str, int] | None = None):
        if not isinstance(budget, int) or budget < 0:
            raise ValueError(f"budget: expected a number of bytes, 0 or more, got {budget!r}")
        self.budget = budget
        self._bytes: OrderedDict[str, int] = OrderedDict(held or {})
        self.bytes = sum(self._bytes.values())

    def __contains__(self, key) -> bool:
        return key in self._bytes

    def __len__(self) -> int:
        return len(self._bytes)

    def keys(self) -> list[str]:
        """The keys held, the one shown longest ago first."""
        return list(self._bytes)

    def store(self, key: str, size: int, keep=()) -> None:
        """A frame arrived (figure.js ``store``): it is the newest; ``keep`` (the frames on show) stay too."""
        if key in self._bytes:
            self.bytes -= self._bytes.pop(key)
        self._bytes[key] = size
        self.bytes += size
        self.evict({key, *keep})

    def show(self, key: str) -> None:
        """The page painted ``key``: it is dropped last."""
        self._bytes.move_to_end(key)

    def evict(self, keep=()) -> None:
        """Drop the frames shown longest ago until the rest fit the budget, never one in ``keep``."""
        for oldest in list(self._bytes):
            if self.bytes <= self.budget:
                break
            if oldest in keep:
                continue
            self.bytes -= self._bytes.pop(oldest)


class Page:
    """One live figure on the page and the slider the hand drags (figure.js, slider.js, ipywidgets).

    Parameters
    ----------
    controls, kinds : list
        The figure's controls' states and kinds (``FigureView.controls`` and ``.kinds``), in its order.
    dragged : int
        Which of them the hand drags.
    send : callable
        ``send(value) -> msg_id``: put the slider's ``update`` with ``value`` on the wire now.
    ask : callable, optional
        ``ask(key)``: the figure's custom message asking for a frame the page lacks (``{"want": key}``).
    frames : Frames, optional
        What the page holds already.
    shown : str, optional
        The key of the kernel's frame on show (``FigureView.value``).
    """

    def __init__(
        self,
        controls: list[dict],
        kinds: list[str],
        dragged: int,
        send: Callable[[float], str],
        *,
        ask: Callable[[str], None] | None = None,
        frames: Frames | None = None,
        shown: str = "",
    ):
        if not 0 <= dragged < len(controls):
            raise ValueError(f"dragged: expected an index of the {len(controls)} controls, got {dragged!r}")
        self.controls = [dict(control) for control in controls]
        self.kinds = list(kinds)
        self.dragged = dragged
        self.frames = frames if frames is not None else Frames()
        self.shown = shown
        self._send, self._ask = send, ask
        self._asked: set[str] = set()
        # slider.js
        self._pending = False
        self.deadline: float | None = None  # when the held message goes (its setTimeout)
        self._last = -math.inf  # when the last message went (performance.now() at its save)
        # ipywidgets' throttle
        self._in_flight = 0
        self._ours: set[str] = set()
        self._buffer: float | None = None
        self.updates = 0  # slider updates put on the wire
        self.painted = 0  # steps the page painted by itself

    @property
    def value(self) -> float:
        """The slider's value on the page."""
        return self.controls[self.dragged]["value"]

    def want(self) -> str | None:
        """The key of the controls' values on the page (figure.js ``figure.want()``)."""
        return key_of(self.controls, self.kinds)

    # --- the hand ---------------------------------------------------------------------------------------

    def move(self, now: float, value: float, *, final: bool = False) -> bool:
        """The hand moved the slider to ``value``: an ``input`` (``final``: a ``change``, the end).

        Returns whether the page painted the frame itself (held). slider.js ``send(final)``.
        """
        served = False
        if value != self.value:
            self.controls[self.dragged]["value"] = value
            key = self.want()
            served = key is not None and key in self.frames
            if served:  # figure.js onControl -> held(): painted, and now the frame shown last
                self.frames.show(key)
                self.painted += 1
            self._pending = True
            if not served:
                final = True
        if not self._pending:
            return served
        if final:
            self._save(now)
        elif self.deadline is None:
            self.deadline = now + max(0.0, HOLD - (now - self._last))
        return served

    def tick(self, now: float) -> None:
        """The clock reached ``now``: the held message goes if its time has come."""
        if self.deadline is not None and now >= self.deadline - 1e-9:
            self._save(now)

    def _save(self, now: float) -> None:  # slider.js save(): model.save_changes()
        self.deadline = None
        self._pending = False
        self._last = now
        if self._in_flight >= 1:
            self._buffer = self.value
        else:
            self._put(self.value)

    def _put(self, value: float) -> None:
        self._in_flight += 1
        self.updates += 1
        self._ours.add(self._send(value))

    # --- the kernel -------------------------------------------------------------------------------------

    def idle(self, msg_id: str) -> None:
        """The kernel's ``status: idle`` for ``msg_id`` arrived (ipywidgets ``_handle_status``)."""
        if msg_id not in self._ours:
            return
        self._ours.discard(msg_id)
        self._in_flight = max(0, self._in_flight - 1)
        if self._buffer is not None and self._in_flight < 1:
            value, self._buffer = self._buffer, None
            self._put(value)

    def frame(self, key: str, size: int) -> bool:
        """A frame arrived (figure.js ``onMessage``); returns whether it is the one the controls want now."""
        self.frames.store(key, size, keep=(self.shown, self.want()))
        self._asked.discard(key)
        want = self.want()
        if want == key:
            self.frames.show(key)
            return True
        return False

    def kernel_shows(self, key: str) -> None:
        """The kernel's frame changed (``FigureView.value``), figure.js ``kernel()``: ask for one not held."""
        self.shown = key
        want = self.want()
        if want is not None and want in self.frames:
            self.frames.show(want)
        elif key and key not in self.frames and key not in self._asked:
            self._asked.add(key)
            if self._ask is not None:
                self._ask(key)


# --- a drag against a simulated kernel ----------------------------------------------------------------------


@dataclass(frozen=True)
class Step:
    """One event of the hand: at ``t`` s the slider shows ``value``; ``final``: the input's ``change``."""

    t: float
    value: float
    final: bool = False


@dataclass(frozen=True)
class Kernel:
    """How the simulated kernel takes its time (seconds), after ``widgets/live.py``'s scheduling.

    ``latency`` one way between page and kernel; ``handle`` per slider update (to its idle); ``render``
    to draw a frame it has not drawn; ``precompute`` steps rendered ahead on each side of the dragged
    value (``Interactive.precompute``; 0: none), after the kernel has been idle ``delay`` seconds, then the
    rest of the slider's range while the page has room for a frame of ``frame_bytes`` (``sweep``,
    ``Interactive.sweep``; False: the nearest steps only).
    """

    latency: float = 0.002
    handle: float = 0.004
    render: float = 0.030
    precompute: int = 6
    delay: float = 0.03
    frame_bytes: int = 30_000
    sweep: bool = True


@dataclass
class Prediction:
    """What goes over the wire in a drag: ``updates`` sent, ``frames`` received (PNG custom messages)."""

    updates: int
    frames: int
    painted: int
    steps: int
    sent: list = field(default_factory=list)  # (time, value) of each update
    received: list = field(default_factory=list)  # (time, key) of each frame


def _grid(control: dict) -> list:
    """The key parts of a slider's grid, in order (``widgets.params.value_grid``'s places)."""
    steps = math.floor((control["max"] - control["min"]) / control["step"] + 1e-9)
    parts: list = list(range(steps + 1))
    if control["max"] - (control["min"] + steps * control["step"]) > 1e-9 * control["step"]:
        parts.append("max")
    return parts


def _ahead(parts: list, grids: list, moved: int, count: int | None) -> list[str]:
    """``widgets.ahead.plan`` over keys: ``count`` neighbours along ``moved`` (None: all), nearest first."""
    grid = grids[moved]
    if grid is None or parts[moved] not in grid:
        return []
    where, keys = grid.index(parts[moved]), []
    for distance in range(1, (len(grid) if count is None else count) + 1):
        for j in (where + distance, where - distance):
            if 0 <= j < len(grid):
                keys.append(json.dumps([*parts[:moved], grid[j], *parts[moved + 1 :]], separators=(",", ":")))
    return keys


def predict(
    script: list[Step],
    controls: list[dict],
    kinds: list[str],
    dragged: int,
    *,
    held: dict[str, int] | None = None,
    budget: int = BUDGET,
    kernel: Kernel | None = None,
    until: float | None = None,
) -> Prediction:
    """Play ``script`` on a :class:`Page` that holds ``held`` (key -> PNG bytes) against a simulated kernel.

    The kernel has drawn what the page holds. Each update it handles (``kernel.handle``) refreshes the
    figure: a frame it has not drawn costs ``kernel.render`` and goes to the page unless the page holds
    it; then, idle for ``kernel.delay``, it renders ahead the dragged value's neighbours the page lacks,
    then the rest of the range while the page has room, one at a time, an update that arrives meanwhile
    coming first (``widgets/ahead.py``). Time runs to
    ``until`` (default: 2 s after the last step), so the last frames rendered ahead arrive.
    """
    if not script:
        raise ValueError("script: expected at least one step of the hand, got none")
    kernel = kernel or Kernel()
    grids = [_grid(c) if k == "range" else None for c, k in zip(controls, kinds, strict=True)]
    events: list = []  # (time, order, what, payload)
    order = itertools.count()
    ids = itertools.count()

    def at(t: float, what: str, payload=None) -> None:
        heapq.heappush(events, (t, next(order), what, payload))

    now = 0.0
    sent: list = []
    received: list = []

    def send(value: float) -> str:
        msg_id = f"m{next(ids)}"
        sent.append((now, value))
        at(now + kernel.latency, "arrive", (msg_id, value))
        return msg_id

    page = Page(
        controls, kinds, dragged, send, frames=Frames(budget, held), shown=key_of(controls, kinds) or ""
    )
    drawn = set(held or {})  # the kernel's FrameCache
    mirror = Frames(budget, held)  # the kernel's PageFrames
    busy_until = 0.0
    inbox: list = []  # updates arrived, not handled yet
    ahead: list[str] = []
    near = 0  # how many of ahead's first keys are drawn whether or not the page has room
    ahead_at: float | None = None
    kernel_state = [dict(c) for c in controls]

    def deliver(t: float, key: str) -> None:
        mirror.store(key, kernel.frame_bytes)
        at(t + kernel.latency, "frame", key)

    def work(t: float) -> float:
        """The kernel's event loop from ``t``: handle what arrived, else render ahead; return when free."""
        nonlocal ahead, ahead_at, near
        if inbox:
            msg_id, value = inbox.pop(0)
            t += kernel.handle
            at(t + kernel.latency, "idle", msg_id)
            kernel_state[dragged]["value"] = value
            key = key_of(kernel_state, kinds)
            if key is not None and key not in drawn:
                drawn.add(key)
                t += kernel.render
            if key is not None and key not in mirror:
                deliver(t, key)
            elif key is not None:
                mirror.show(key)
            at(t + kernel.latency, "shows", key)
            if kernel.precompute and key is not None:
                ahead = _ahead(json.loads(key), grids, dragged, None if kernel.sweep else kernel.precompute)
                near = len(_ahead(json.loads(key), grids, dragged, kernel.precompute))
                ahead_at = t + kernel.delay
            return t
        if ahead and ahead_at is not None and t >= ahead_at - 1e-12:
            while ahead:
                if near <= 0 and mirror.bytes + kernel.frame_bytes > mirror.budget:  # no room: the rest go
                    ahead = []
                    break
                key = ahead.pop(0)
                near -= 1
                if key in mirror:  # the page paints it by itself
                    continue
                if key not in drawn:
                    drawn.add(key)
                    t += kernel.render
                deliver(t, key)
                break
            return t
        return t

    for step in script:
        at(step.t, "hand", step)
    end = until if until is not None else script[-1].t + 2.0
    timer = None
    while events:
        t, _, what, payload = heapq.heappop(events)
        if t > end:
            break
        now = t
        page.tick(now)
        if what == "hand":
            page.move(now, payload.value, final=payload.final)
        elif what == "arrive":
            inbox.append(payload)
        elif what == "idle":
            page.idle(payload)
        elif what == "frame":
            received.append((now, payload))
            page.frame(payload, kernel.frame_bytes)
        elif what == "shows":
            page.kernel_shows(payload)
        if page.deadline is not None and page.deadline != timer:
            timer = page.deadline
            at(timer, "timer")
        # the kernel, whenever it is free
        if busy_until <= now:
            free = work(now)
            if free > now:
                busy_until = free
                at(free, "free")
            elif ahead and ahead_at is not None and ahead_at > now:
                at(ahead_at, "free")
    return Prediction(
        updates=page.updates,
        frames=len(received),
        painted=page.painted,
        steps=len(script),
        sent=sent,
        received=received,
    )
