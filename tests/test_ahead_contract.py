"""A student's function that runs in another process is handed each closed loop whole, once.

The grader's stand-in for a sandboxed function declares ``remote = True`` and ``run_loop_ahead``; a
checker's closed loop then gives it the loop's plain data first (so the sandbox can run it in one go),
then asks the same samples, which the stand-in answers. A plain function gets nothing of this.
"""

from __future__ import annotations

import numpy as np

from lecture12 import checks


class Elsewhere:
    """Stands in for a function that runs in another process, as the grader's stand-in does."""

    remote = True

    def __init__(self, function):
        self.function, self.loops, self.calls = function, [], 0

    def __call__(self, *args, **kwargs):
        self.calls += 1
        return self.function(*args, **kwargs)

    def run_loop_ahead(self, loop, arguments: tuple) -> None:
        self.loops.append((loop, arguments))


def test_each_closed_loop_is_handed_over_once_before_its_samples():
    remote = Elsewhere(lambda t, x: -10.0 * (x[0] - 1.0) - 6.0 * x[1])
    assert checks.check_hold_target(remote).passed
    assert len(remote.loops) == 5  # the checker's five runs: two steady pushes, two shoves, no push
    for loop, arguments in remote.loops:
        assert np.all(np.diff(loop.t) > 0) and loop.x0.shape == (2,)
        assert len(arguments) == 2  # the sample's time and state
    assert remote.calls > 5 * 100  # then every sample is still asked (the stand-in answers it)


def test_a_plain_function_is_just_called():
    calls = []

    def hold_target(t, x):
        calls.append(t)
        return -10.0 * (x[0] - 1.0) - 6.0 * x[1]

    assert checks.check_hold_target(hold_target).passed
    assert len(calls) > 5 * 100
