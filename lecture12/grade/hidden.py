"""Hidden cases: inputs the notebook never shows, drawn from the run's seed, plus edge cases.

Each exercise that maps inputs to one right answer gets cases here: random ones drawn from the grading
run's seed (random per run unless ``--seed`` is given; the student never sees it) and edge cases
(another shape, another horizon, a marginal system). Which exercises have them is the table's
(:data:`lecture12.grade.exercises.EXERCISES`, the :data:`~lecture12.grade.exercises.HIDDEN` group),
which also gives them their share of the exercise's points. The student's answer is compared with the
instructor's reference solution, run in this trusted process. A table of the notebook's visible inputs
therefore earns only the notebook's group. Exercises whose right answer is not unique (a controller
design, a fixed pair of matrices) have none.
"""

from __future__ import annotations

import zlib
from collections.abc import Callable

import numpy as np

from lecture12.grade.exercises import EXERCISES, HIDDEN

__all__ = ["draw", "make"]


def _same(mine, theirs) -> bool:
    """Whether two answers agree: the same structure, numbers within tolerance, booleans equal."""
    if isinstance(theirs, bool | np.bool_):
        return isinstance(mine, bool | np.bool_) and bool(mine) == bool(theirs)
    if isinstance(theirs, tuple | list):
        return (
            isinstance(mine, tuple | list)
            and len(mine) == len(theirs)
            and all(_same(a, b) for a, b in zip(mine, theirs, strict=True))
        )
    try:
        a = np.asarray(mine, dtype=float)
        b = np.asarray(theirs, dtype=float)
    except (TypeError, ValueError, OverflowError):
        return False
    if a.shape != b.shape and a.size == b.size and a.size > 0:
        a = a.reshape(b.shape)  # (n,) against (n, 1) and the like: the checkers accept both
    return a.shape == b.shape and bool(np.allclose(a, b, rtol=1e-6, atol=1e-8, equal_nan=False))


def _stable(rng, n: int) -> np.ndarray:
    return rng.normal(size=(n, n)) * 0.4 - np.eye(n) * rng.uniform(0.5, 2.0)


#: exercise function -> its draw of hidden cases (``rng -> [arguments, ...]``), filled by :func:`_draws`
_DRAWS: dict[str, Callable] = {}


def _draws(function: str) -> Callable[[Callable], Callable]:
    """Register the decorated ``draw(rng)`` as the hidden cases of exercise ``function``."""

    def register(draw: Callable) -> Callable:
        _DRAWS[function] = draw
        return draw

    return register


@_draws("p_closed_loop")
def _p_closed_loop(rng) -> list[tuple]:
    u = rng.uniform
    return [
        (float(u(0.2, 3)), float(u(-2, 2)), np.linspace(0, float(u(1, 5)), int(rng.integers(5, 40)))),
        (0.0, 1.5, np.linspace(0, 2, 7)),  # k = 0: the state stays put
    ]


@_draws("pid_loop")
def _pid_loop(rng) -> list[tuple]:
    u = rng.uniform
    return [
        (*(float(v) for v in u(-1, 1, 2)), *(float(v) for v in u(0.2, 3, 3)), float(u(-0.5, 0.5)), 0.03, 37),
        (0.3, -0.2, 1.0, 0.5, 0.2, 0.1, 0.05, 0),  # no steps at all
    ]


@_draws("lyapunov_rate")
def _lyapunov_rate(rng) -> list[tuple]:
    cases = []
    for n in (int(rng.integers(2, 5)), 1):
        K = rng.normal(size=(n, n))
        cases.append((K, rng.normal(size=n)))
    return cases


@_draws("closed_loop_matrix")
def _closed_loop_matrix(rng) -> list[tuple]:
    cases = []
    for n, m in ((int(rng.integers(2, 5)), int(rng.integers(1, 3))), (3, 2)):
        cases.append((rng.normal(size=(n, n)), rng.normal(size=(n, m)), rng.normal(size=(m, n))))
    return cases


@_draws("is_exponentially_stable")
def _is_exponentially_stable(rng) -> list[tuple]:
    stable, unstable = _stable(rng, 3), _stable(rng, 3) + 3 * np.eye(3)
    marginal = np.array([[0.0, 1.0], [-1.0, 0.0]])  # eigenvalues +-i: not exponentially stable
    return [
        (stable, False),
        (unstable, False),
        (marginal, False),
        (np.eye(2) * float(rng.uniform(0.1, 0.9)), True),
        (np.eye(2), True),  # magnitude exactly 1: marginal in discrete time
    ]


@_draws("tracking_control")
def _tracking_control(rng) -> list[tuple]:
    u = rng.uniform
    return [tuple(float(v) for v in u(-2, 2, 5)) + tuple(float(v) for v in u(0.5, 5, 2))]


@_draws("riccati_recursion")
def _riccati_recursion(rng) -> list[tuple]:
    u, cases = rng.uniform, []
    for n, m, N in ((3, 2, int(rng.integers(3, 12))), (2, 1, 1)):
        A = np.eye(n) + 0.1 * rng.normal(size=(n, n))
        B = rng.normal(size=(n, m))
        Q, R = np.diag(u(0.5, 2, n)), np.diag(u(0.5, 2, m))
        cases.append((A, B, Q, R, np.diag(u(0.5, 5, n)), N))
    return cases


@_draws("linearize_drone")
def _linearize_drone(rng) -> list[tuple]:
    return [tuple(float(v) for v in (rng.uniform(0.2, 3), rng.uniform(0.01, 0.5), rng.uniform(1, 20)))]


def draw(seed: int) -> dict[str, list[tuple]]:
    """Return the hidden cases of this run's ``seed``: ``{function: [arguments, ...]}``.

    Exactly the exercises whose entry in :data:`lecture12.grade.exercises.EXERCISES` has the
    :data:`~lecture12.grade.exercises.HIDDEN` group get cases; each exercise draws from a generator of
    its own (the seed and its name), so one exercise's cases do not depend on another's.

    Raises
    ------
    LookupError
        If an exercise with a hidden group has no draw here, or a draw has no such exercise.
    """
    wanted = [function for function, entry in EXERCISES.items() if HIDDEN in entry.groups]
    stray = set(_DRAWS) - set(wanted)
    lacking = [function for function in wanted if function not in _DRAWS]
    if stray or lacking:
        raise LookupError(f"hidden cases drawn for {sorted(stray)} (no hidden group), none for {lacking}")
    return {
        function: _DRAWS[function](np.random.default_rng([int(seed), zlib.crc32(function.encode())]))
        for function in wanted
    }


def _show(function: str, args: tuple) -> str:
    parts = []
    for arg in args:
        if isinstance(arg, np.ndarray):
            parts.append(f"<{'x'.join(map(str, arg.shape))} array>")
        else:
            parts.append(f"{arg:.4g}" if isinstance(arg, float) else repr(arg))
    return f"{function}({', '.join(parts)})"


def make(seed: int) -> dict[str, Callable]:
    """Return ``function -> hidden(subject, reference)`` for this run's ``seed``.

    ``hidden`` calls the student's function (``subject``) and the reference on each case and returns
    the problem found, or None when every case agrees.
    """
    checks: dict[str, Callable] = {}
    for function, inputs in draw(seed).items():

        def hidden(subject, reference, function=function, inputs=inputs):
            for args in inputs:
                expected = reference(*_copy(args))
                try:
                    mine = subject(*_copy(args))
                except Exception as error:  # noqa: BLE001 - the student's function raised
                    return (
                        f"your {_show(function, args)} raised {type(error).__name__}: {error} (a hidden case)"
                    )
                if not _same(mine, expected):
                    return (
                        f"your {_show(function, args)} differs from the right answer on a hidden case "
                        "(hidden cases change every grading run)"
                    )
            return None

        checks[function] = hidden
    return checks


def _copy(args: tuple) -> tuple:
    return tuple(a.copy() if isinstance(a, np.ndarray) else a for a in args)
