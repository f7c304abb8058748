"""The kernel's side of the frames: what it rendered, and what it sent to the page.

:class:`FrameCache` keeps the frames the kernel rendered (live or ahead), most recently used last, so a
value the hand returns to is not simulated again. :class:`PageFrames` mirrors what the page keeps
(``web/figure.js`` drops the frame shown longest ago once its bytes pass the budget), so each frame is
sent once and a dropped one is sent again. Both are keyed by :func:`~lecture12.widgets.figure.frame_key`.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass
from typing import Any

__all__ = ["FrameCache", "PageFrames", "Rendered"]


@dataclass(frozen=True)
class Rendered:
    """One frame the kernel drew.

    Attributes
    ----------
    values : dict
        The controls' values it was drawn for (keyword arguments of the scene's ``update``).
    png : bytes
        The picture.
    status : str
        The status line ``update`` returned.
    alt : str
        The picture's text alternative (``Scene.describe``).
    """

    values: dict[str, Any]
    png: bytes
    status: str
    alt: str


class FrameCache:
    """At most ``size`` rendered frames by key, the least recently used dropped first (``size`` 0: none)."""

    def __init__(self, size: int):
        if not isinstance(size, int) or size < 0:
            raise ValueError(f"size: expected a whole number of frames, 0 or more, got {size!r}")
        self.size = size
        self._frames: OrderedDict[str, Rendered] = OrderedDict()

    def __contains__(self, key) -> bool:
        """Whether a frame is held under ``key``."""
        return key in self._frames

    def __len__(self) -> int:
        """How many frames are held."""
        return len(self._frames)

    def get(self, key: str) -> Rendered | None:
        """Return the frame under ``key`` (now the most recently used), or None."""
        frame = self._frames.get(key)
        if frame is not None:
            self._frames.move_to_end(key)
        return frame

    def put(self, key: str, frame: Rendered) -> None:
        """Keep ``frame`` under ``key``, dropping the least recently used beyond ``size``."""
        if self.size == 0:
            return
        self._frames[key] = frame
        self._frames.move_to_end(key)
        while len(self._frames) > self.size:
            self._frames.popitem(last=False)

    def frames(self) -> list[Rendered]:
        """Every frame held, least recently used first."""
        return list(self._frames.values())


class PageFrames:
    """What the page holds: the bytes of each frame sent, least recently shown first, within a budget.

    It drops frames the way the page does, so the kernel knows which it must send again. If the two ever
    disagree, the page asks for the frame it lacks, and :meth:`forget` makes the next send go through.
    """

    def __init__(self):
        self._bytes: OrderedDict[str, int] = OrderedDict()
        self._largest = 0  # the largest frame sent so far: what one more is expected to cost

    def held(self) -> dict[str, int]:
        """List the frames held, as far as the kernel knows: key -> PNG bytes, shown longest ago first."""
        return dict(self._bytes)

    def room(self, budget: int) -> bool:
        """Whether one more frame, as large as the largest sent so far, fits ``budget`` beside those held."""
        return self.bytes + self._largest <= budget

    def __contains__(self, key) -> bool:
        """Whether the page holds ``key``, as far as the kernel knows."""
        return key in self._bytes

    @property
    def bytes(self) -> int:
        """Bytes of PNG the page holds, as far as the kernel knows."""
        return sum(self._bytes.values())

    def shown(self, key: str) -> bool:
        """Mark ``key`` as just shown; say whether the page holds it (if not, it must be sent)."""
        if key in self._bytes:
            self._bytes.move_to_end(key)
            return True
        return False

    def sent(self, key: str, size: int, budget: int) -> None:
        """Record a frame of ``size`` bytes sent under ``key``, then drop what the page drops."""
        self._bytes[key] = size
        self._bytes.move_to_end(key)
        self._largest = max(self._largest, size)
        self.trim(budget)

    def forget(self, key: str) -> None:
        """Note that the page lacks ``key`` after all (it asked for it)."""
        self._bytes.pop(key, None)

    def trim(self, budget: int) -> None:
        """Drop the frames shown longest ago until the rest fit ``budget`` (never the newest)."""
        held = self.bytes
        while held > budget and len(self._bytes) > 1:
            _, size = self._bytes.popitem(last=False)
            held -= size
