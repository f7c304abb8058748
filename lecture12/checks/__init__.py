"""Exercise checkers with control-aware feedback: ``checks.check_<name>(your_function)``.

Each checker tests the function a student wrote against the package's own functions, scipy or a closed
form, on several cases (some the prompt does not show). It returns a :class:`CheckResult` that lists what
it verified, or raises :class:`CheckFailed`, an ``AssertionError`` whose message says in control terms what
is wrong ("A - BK has an eigenvalue at +0.31", "P is in the wrong time order"). A student's exception, a
None, a wrong type or shape and NaN are all reported, never crash the checker. Checkers never read
notebook globals.

Each topic module (``_intro``, ``_pid``, ...) registers its checkers with the ``@exercise`` decorator as
it loads, and this package loads every one of them: ``CHECKERS`` and ``HINTS`` are read-only views of that
registry, in the order of the chapters, and ``check_<name>`` is looked up in it. ``CHECKERS[name]`` is the
checker of the exercise function ``name``, ``HINTS[name]`` its short hint, which the student edition's stub
raises. Reloading a topic module (``importlib.reload``, ``%autoreload``) replaces its checkers.

Examples
--------
>>> from lecture12.checks import check_closed_loop_matrix
>>> check_closed_loop_matrix(lambda A, B, K: A - B @ K)  # doctest: +ELLIPSIS
check_closed_loop_matrix: passed
  - A_cl = A - BK on 4 systems: ...
>>> check_closed_loop_matrix(lambda A, B, K: A + B @ K)  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
lecture12.checks.CheckFailed: sign error: you returned A + BK ...
"""

import importlib
import pkgutil

from lecture12.checks._core import CHECKERS, HINTS, CheckFailed, CheckResult, Sampled

_PREFIX = "check_"

#: seconds a check runs before it says which case it is on (see ``lecture12.checks._progress``)
PROGRESS_AFTER = 2.0

for _topic in pkgutil.iter_modules(__path__):
    importlib.import_module(f"{__name__}.{_topic.name}")  # registers the module's checkers


def __getattr__(name: str):
    """``check_<exercise>``: the checker registered for that exercise (the latest, after a reload)."""
    if name.startswith(_PREFIX) and name[len(_PREFIX) :] in CHECKERS:
        return CHECKERS[name[len(_PREFIX) :]]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})


__all__ = [
    "CHECKERS",
    "CheckFailed",
    "CheckResult",
    "HINTS",
    "PROGRESS_AFTER",
    "Sampled",
    *(_PREFIX + name for name in CHECKERS),
]
