"""lecture12: Model-Based Control Basics (CMU 16-831, Lecture 12) as an interactive course.

The public API, re-exported from the modules that define it.
"""

from lecture12.controllers import PID, StateFeedback, TimeVaryingFeedback
from lecture12.laws import (
    dlqr,
    is_stabilizable,
    lqr,
    pid_step,
    riccati_recursion,
    tracking_law,
)
from lecture12.linearize import linearize
from lecture12.models import (
    PlanarQuadrotor,
    discretize,
    double_integrator,
    quadrotor_dynamics,
    single_integrator,
)
from lecture12.signals import constant, pulse, setpoint, sine
from lecture12.simulate import Trajectory, simulate
from lecture12.stability import (
    classify,
    closed_loop,
    iss_offset,
    lyapunov_certificate,
    lyapunov_decay_rate,
    lyapunov_rate,
)

__all__ = [
    "PID",
    "PlanarQuadrotor",
    "StateFeedback",
    "TimeVaryingFeedback",
    "Trajectory",
    "classify",
    "closed_loop",
    "constant",
    "discretize",
    "dlqr",
    "double_integrator",
    "is_stabilizable",
    "iss_offset",
    "linearize",
    "lqr",
    "lyapunov_certificate",
    "lyapunov_decay_rate",
    "lyapunov_rate",
    "pid_step",
    "pulse",
    "quadrotor_dynamics",
    "riccati_recursion",
    "setpoint",
    "simulate",
    "sine",
    "single_integrator",
    "tracking_law",
]
