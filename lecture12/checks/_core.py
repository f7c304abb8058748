"""What every checker shares: the failure type, the result type, calling the student's code safely.

A checker calls the student's function only through :func:`call`, so that any exception of theirs (the
student edition's ``NotImplementedError`` stub included) becomes a :class:`CheckFailed` with a teaching
message, and reads what they returned only through the ``as_*`` helpers, which turn None, a wrong type,
a wrong shape or NaN into one as well.
"""

from __future__ import annotations

import contextlib
import copy
import functools
import html
import linecache
import numbers
import traceback
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from lecture12.checks import _progress
from lecture12.checks._format import close, described, fmt, short

__all__ = [
    "CHECKERS",
    "CheckFailed",
    "CheckResult",
    "Exercise",
    "HINTS",
    "exercise",
    "call",
    "as_array",
    "as_pair",
    "as_scalar",
    "close",
    "fmt",
]

#: the message prefix of an exercise the student has not written yet
NOT_IMPLEMENTED = "not implemented yet: "


class CheckFailed(AssertionError):
    """An exercise check failed; the message says, in control terms, what is wrong.

    IPython shows only the message (through ``_render_traceback_``), not a traceback into the checker.
    """

    def __init__(self, message: str, *, exercise: str | None = None):
        super().__init__(message)
        self.message = message
        self.exercise = exercise

    def __str__(self) -> str:
        return self.message

    def _render_traceback_(self) -> list[str]:
        lines = self.message.splitlines() or [""]
        where = f" (check_{self.exercise})" if self.exercise else ""
        return [f"\x1b[1;31mCheckFailed{where}\x1b[0m: {lines[0]}", *lines[1:]]


CheckFailed.__module__ = "lecture12.checks"  # how students see it: lecture12.checks.CheckFailed


@dataclass(frozen=True)
class CheckResult:
    """What a passing checker verified: shown as a short list in a notebook."""

    exercise: str
    verified: tuple[str, ...]
    details: tuple[str, ...] = ()

    @property
    def passed(self) -> bool:
        return True

    def __bool__(self) -> bool:
        return True

    def __repr__(self) -> str:
        lines = [f"check_{self.exercise}: passed"]
        lines += [f"  - {line}" for line in self.verified]
        lines += [f"  {line}" for line in self.details]
        return "\n".join(lines)

    def _repr_html_(self) -> str:
        items = "".join(f"<li>{html.escape(line)}</li>" for line in self.verified)
        details = "".join(
            f'<div style="white-space: pre-wrap">{html.escape(line)}</div>' for line in self.details
        )
        return (
            '<div style="border-left: 4px solid #2e7d32; padding: 4px 10px; margin: 4px 0; '
            'background: #f1f8e9">'
            f"<b>&#10003; check_{html.escape(self.exercise)} passed</b><ul style='margin: 4px 0'>{items}</ul>"
            f"{details}</div>"
        )


@dataclass(frozen=True)
class Exercise:
    """One registered exercise: the function the student writes, where it is taught, its hint and checker."""

    name: str
    chapter: int
    hint: str
    checker: Callable


#: exercise function name -> its registration, filled by :func:`exercise` as the checker modules load
_EXERCISES: dict[str, Exercise] = {}


class _RegistryView(Mapping):
    """A read-only, live view of the registered exercises, in the order of the chapters."""

    def __init__(self, field: str, description: str):
        self._field = field
        self._description = description

    def __getitem__(self, name: str):
        return getattr(_EXERCISES[name], self._field)

    def __iter__(self) -> Iterator[str]:
        # sorted() is stable: exercises of one chapter keep the order in which they were registered
        return iter(sorted(_EXERCISES, key=lambda name: _EXERCISES[name].chapter))

    def __len__(self) -> int:
        return len(_EXERCISES)

    def __repr__(self) -> str:
        return f"<{self._description}: {dict(self)!r}>"


#: exercise function name -> a short, specific hint; the student edition's stub raises it.
HINTS: Mapping[str, str] = _RegistryView("hint", "exercise name -> hint")

#: exercise function name -> its checker, in the order of the chapters
CHECKERS: Mapping[str, Callable] = _RegistryView("checker", "exercise name -> checker")


def exercise(name: str, hint: str, *, chapter: int) -> Callable:
    """Register a checker for the exercise function ``name``, taught in ``chapter``, and its hint.

    The wrapped checker refuses a non-callable argument with a teaching message and tags every
    :class:`CheckFailed` it raises with the exercise name. Registering the same checker again (its module
    reloaded, by ``importlib.reload`` or IPython's ``%autoreload``) replaces the entry; a second, different
    checker for the same exercise is an error.
    """

    def decorate(checker: Callable) -> Callable:
        @functools.wraps(checker)
        def wrapper(fn):
            try:
                if not callable(fn):
                    got = "None" if fn is None else f"{type(fn).__name__} {short(fn)}"
                    raise CheckFailed(
                        f"check_{name} needs your function itself, e.g. check_{name}({name}) "
                        f"(without calling it), got {got}"
                    )
                with _progress.watching(name, enabled=not (isinstance(fn, Remote) and fn.remote is True)):
                    return checker(fn)
            except CheckFailed as failure:
                if failure.exercise is None:
                    failure.exercise = name
                raise

        wrapper.exercise = name
        previous = _EXERCISES.get(name)
        if previous is not None and _origin(previous.checker) != _origin(wrapper):
            raise ValueError(
                f"exercise {name!r} is registered twice: by {_origin(previous.checker)} and by "
                f"{_origin(wrapper)}"
            )
        _EXERCISES[name] = Exercise(name, chapter, hint, wrapper)
        return wrapper

    return decorate


def _origin(checker: Callable) -> str:
    """Where a checker is defined, the same across reloads of its module: ``module.qualname``."""
    return f"{checker.__module__}.{checker.__qualname__}"


def not_implemented(name: str) -> str:
    return NOT_IMPLEMENTED + HINTS[name]


def call(fn: Callable, name: str, *args, shown: str | Callable[[], str] | None = None, **kwargs):
    """Call the student's ``fn`` on copies of the arguments; turn any exception into a CheckFailed.

    ``shown`` is how the call is described in a failure message (a string, or a function making one). A
    function that runs in another process (``fn.remote`` is True: the grader's stand-in for a function in
    its sandbox) gets the arguments themselves: they travel as copies, and nothing runs here to silence.
    """
    _progress.calling(name, shown if shown is not None else (lambda: described(name, args, kwargs)))
    try:
        if isinstance(fn, Remote) and fn.remote is True:
            return fn(*args, **kwargs)
        args_copy = [a.copy() if isinstance(a, np.ndarray) else copy.deepcopy(a) for a in args]
        kwargs_copy = copy.deepcopy(kwargs)
        with quiet():
            return fn(*args_copy, **kwargs_copy)
    except NotImplementedError:
        raise CheckFailed(not_implemented(name)) from None
    except CheckFailed:
        raise
    except Exception as error:  # the student's bug, reported rather than crashing the checker
        shown = described(name, args, kwargs) if shown is None else shown() if callable(shown) else shown
        message = f"your {shown} raised {type(error).__name__}: {error}{_student_line(error, fn)}"
        raise CheckFailed(message) from None


@contextlib.contextmanager
def quiet():
    """Silence numpy's floating-point warnings from student code; the checks report NaN and overflow."""
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)
        yield


def _student_line(error: BaseException, fn: Callable) -> str:
    code = getattr(fn, "__code__", None)
    if code is None:
        return ""
    frames = [f for f in traceback.extract_tb(error.__traceback__) if f.filename == code.co_filename]
    if not frames:
        return ""
    frame = frames[-1]
    text = (frame.line or linecache.getline(frame.filename, frame.lineno)).strip()
    return f"\n  at line {frame.lineno} of your code: {text}" if text else ""


def as_array(value: object, what: str, *, shape: tuple[int, ...] | None = None, hint: str = "") -> np.ndarray:
    """``value`` as a finite float array of the given shape, or a CheckFailed naming ``what``."""
    if value is None:
        raise CheckFailed(f"{what} is None: did you forget a return statement?")
    if isinstance(value, str):
        raise CheckFailed(f"{what} must be an array of numbers, got the string {value!r}")
    try:
        array = np.asarray(value)
        if np.iscomplexobj(array):
            raise CheckFailed(f"{what} has complex entries; it must be real")
        array = np.asarray(value, dtype=float)
    except CheckFailed:
        raise
    except (TypeError, ValueError) as error:
        raise CheckFailed(
            f"{what} must be an array of numbers, got {type(value).__name__} {short(value)} ({error})"
        ) from None
    if shape is not None and array.shape != tuple(shape):
        raise CheckFailed(f"wrong shape: expected {tuple(shape)} for {what}, got {array.shape}{hint}")
    if not np.all(np.isfinite(array)):
        raise CheckFailed(f"{what} has NaN or infinite entries: {short(array)}")
    return array


def as_scalar(value: object, what: str) -> float:
    """``value`` as one finite float (a size-1 array is fine), or a CheckFailed naming ``what``."""
    if value is None:
        raise CheckFailed(f"{what} is None: did you forget a return statement?")
    if isinstance(value, bool | np.bool_):
        raise CheckFailed(f"{what} must be a number, got the boolean {value!r}")
    if not isinstance(value, numbers.Real):
        array = as_array(value, what)
        if array.size != 1:
            raise CheckFailed(
                f"wrong shape: {what} must be a single number, got an array with shape {array.shape}"
            )
        value = array.reshape(())
    number = float(value)
    if not np.isfinite(number):
        raise CheckFailed(f"{what} is {number}: it must be a finite number")
    return number


def as_pair(value: object, what: str, names: Sequence[str]) -> tuple:
    """``value`` as a tuple of ``len(names)`` items (a tuple or a list)."""
    wanted = ", ".join(names)
    if value is None:
        raise CheckFailed(
            f"{what} returned None: it must return ({wanted}); did you forget `return {wanted}`?"
        )
    if not isinstance(value, tuple | list) or len(value) != len(names):
        got = (
            f"{type(value).__name__} of length {len(value)}"
            if isinstance(value, tuple | list)
            else (f"{type(value).__name__} {short(value)}")
        )
        raise CheckFailed(f"{what} must return {len(names)} things, ({wanted}); got a {got}")
    return tuple(value)


def simulate_policy(system, x0: ArrayLike, t_final: float, policy: Callable, **options):
    """``simulate`` with a student policy: what the policy raised surfaces as its CheckFailed."""
    from lecture12.simulate import simulate

    try:
        return simulate(system, x0, t_final, policy=policy, **options)
    except RuntimeError as error:  # simulate wraps what the policy raised
        if isinstance(error.__cause__, CheckFailed):
            raise error.__cause__ from None
        raise


@dataclass(frozen=True)
class Sampled:
    """One argument of a closed loop's call of the student's function, read off the sample.

    ``part`` is ``"time"`` (the sample time ``t``), ``"state"`` (a copy of the state ``x``), ``"entry"``
    (``x[index]``) or ``"signal"`` (``of_time(t)``, a function of the time alone, such as a reference).
    """

    part: str
    index: int = 0
    of_time: Callable | None = None


SAMPLE_TIME = Sampled("time")
SAMPLE_STATE = Sampled("state")


def state_entry(index: int) -> Sampled:
    """Return the argument ``x[index]`` of a closed loop's call."""
    return Sampled("entry", index)


def of_time(function: Callable) -> Sampled:
    """Return the argument ``function(t)`` of a closed loop's call (a function of the sample time only)."""
    return Sampled("signal", of_time=function)


@runtime_checkable
class Remote(Protocol):
    """The grader's stand-in for a student's function that runs in another process (see :func:`ahead`)."""

    remote: bool

    def run_loop_ahead(self, loop, arguments: tuple) -> None:
        """Run the closed ``loop`` there, calling the function with ``arguments`` at every sample."""


class _Ahead:
    """A closed-loop policy that lets a remote student function run its whole loop in one go."""

    def __init__(self, policy: Callable, remote: Callable, arguments: tuple):
        self.policy, self.remote, self.arguments = policy, remote, arguments

    def __call__(self, t, x):
        return self.policy(t, x)

    def run_ahead(self, loop) -> None:
        self.remote(loop, self.arguments)


def ahead(fn: Callable, *arguments) -> Callable[[Callable], Callable]:
    """Declare how the decorated ``policy(t, x)`` calls the student's ``fn`` once per sample.

    Each of ``arguments`` is a :class:`Sampled` (``SAMPLE_TIME``, ``SAMPLE_STATE``, ``state_entry(i)``,
    ``of_time(f)``) or a constant; the policy must call ``fn(*arguments)`` exactly once per call, and
    turn an answer that is one finite number (a float, an int, a numpy float64 or a float64 array of one
    entry) into ``float(answer)``. In a notebook this returns the policy unchanged. In the grader,
    where ``fn`` stands in for a function that runs in a sandbox, the whole loop then runs there in one
    go (the plant's step is plain data) and the policy's calls are answered from that run wherever
    their arguments agree bit for bit; instead of one round trip to the sandbox per sample.
    """

    def decorate(policy: Callable) -> Callable:
        return _Ahead(policy, fn.run_loop_ahead, arguments) if isinstance(fn, Remote) else policy

    return decorate
