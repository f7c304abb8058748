"""Exercise checkers with control-aware feedback: ``checks.check_<name>(your_function)``.

Each checker tests the function a student wrote against the package's own functions, scipy or a closed
form, on several cases (some the prompt does not show). It returns a :class:`CheckResult` that lists what
it verified, or raises :class:`CheckFailed`, an ``AssertionError`` whose message says in control terms what
is wrong ("A - BK has an eigenvalue at +0.31", "P is in the wrong time order"). A student's exception, a
None, a wrong type or shape and NaN are all reported, never crash the checker. Checkers never read
notebook globals.

``HINTS[name]`` is the short hint of the exercise ``name``; the student edition's stub raises it.

Examples
--------
>>> import numpy as np
>>> check_closed_loop_matrix(lambda A, B, K: A - B @ K)  # doctest: +ELLIPSIS
check_closed_loop_matrix: passed
  - A_cl = A - BK on 4 systems: ...
>>> check_closed_loop_matrix(lambda A, B, K: A + B @ K)  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
lecture12.checks.CheckFailed: sign error: you returned A + BK ...
"""

from lecture12.checks._core import HINTS, CheckFailed, CheckResult
from lecture12.checks._intro import check_double_integrator_matrices, check_hold_target, check_p_closed_loop
from lecture12.checks._linearization import check_linearize_drone
from lecture12.checks._lqr import check_effort_limited_lqr, check_riccati_recursion
from lecture12.checks._pid import check_pid_loop
from lecture12.checks._stability import (
    check_closed_loop_matrix,
    check_is_exponentially_stable,
    check_lyapunov_rate,
)
from lecture12.checks._tracking import check_tracking_control

#: exercise function name -> its checker, in the order of the chapters
CHECKERS = {
    "hold_target": check_hold_target,
    "double_integrator_matrices": check_double_integrator_matrices,
    "p_closed_loop": check_p_closed_loop,
    "pid_loop": check_pid_loop,
    "lyapunov_rate": check_lyapunov_rate,
    "closed_loop_matrix": check_closed_loop_matrix,
    "is_exponentially_stable": check_is_exponentially_stable,
    "tracking_control": check_tracking_control,
    "effort_limited_lqr": check_effort_limited_lqr,
    "riccati_recursion": check_riccati_recursion,
    "linearize_drone": check_linearize_drone,
}

__all__ = ["CHECKERS", "CheckFailed", "CheckResult", "HINTS", *(f"check_{name}" for name in CHECKERS)]
