"""Say what a slow check is doing, so that a student waiting on a correct but slow solution sees progress.

A check that has run for ``lecture12.checks.PROGRESS_AFTER`` seconds prints one line naming what it is
on: the case (a checker marks its cases with :func:`cases`), or else the call of the student's function
it is waiting for; then a line at each later case, and how long the whole check took. A check that ends
sooner prints nothing. The grader's checks, whose student function runs in its sandbox, print nothing.
"""

from __future__ import annotations

import contextlib
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator


class _Watch:
    """The check in progress: its name, when it started, and what it is on now."""

    def __init__(self, name: str):
        self.name = name
        self.start = time.monotonic()
        self.case: tuple[int, int, str] | None = None
        self.call: tuple[str, object] | None = None
        self.spoken = False
        self.lock = threading.Lock()

    def say(self) -> None:
        elapsed = time.monotonic() - self.start
        if self.case is not None:
            index, total, what = self.case
            doing = f"case {index} of {total}: {what}"
        elif self.call is not None:
            name, shown = self.call
            doing = f"waiting for your {_shown(name, shown)}"
        else:
            doing = "checking"
        print(f"check_{self.name} ({elapsed:.0f} s so far) {doing} ...", file=sys.stdout, flush=True)


_active: _Watch | None = None


def _after() -> float:
    checks = sys.modules.get("lecture12.checks")
    return float(getattr(checks, "PROGRESS_AFTER", 2.0))


@contextlib.contextmanager
def watching(name: str, *, enabled: bool = True) -> Iterator[None]:
    """Run a check, saying what it is on once it has taken :data:`PROGRESS_AFTER` seconds."""
    global _active
    if not enabled or _active is not None:  # a check inside a check (a helper checker) says nothing more
        yield
        return
    watch = _active = _Watch(name)
    timer = threading.Timer(_after(), _speak, (watch,))
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        timer.cancel()
        with watch.lock:
            _active = None
            if watch.spoken:
                took = time.monotonic() - watch.start
                print(f"check_{name}: checked in {took:.0f} s", file=sys.stdout, flush=True)


def _speak(watch: _Watch) -> None:
    with watch.lock:
        if _active is watch:
            watch.spoken = True
            watch.say()


def cases(items: Iterable, describe: Callable[[object], str] = str) -> Iterator:
    """Yield ``items``, marking each as the case the check is on (``describe(item)`` names it)."""
    items = list(items)
    for index, item in enumerate(items, 1):
        watch = _active
        if watch is not None:
            with watch.lock:
                watch.case = (index, len(items), describe(item))
                if watch.spoken:
                    watch.say()
        yield item


def calling(name: str, shown) -> None:
    """Note the call of the student's function the check now waits for (cheap: ``shown`` is kept lazy)."""
    watch = _active
    if watch is not None:
        watch.call = (name, shown)


def _shown(name: str, shown) -> str:
    if callable(shown):
        try:
            return str(shown())
        except Exception:  # a description is never worth a crash
            return f"{name}(...)"
    return str(shown) if shown is not None else f"{name}(...)"
