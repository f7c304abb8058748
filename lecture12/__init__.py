"""lecture12: Model-Based Control Basics (CMU 16-831, Lecture 12) as an interactive course.

The public API, re-exported from the modules that define it. The re-exports are lazy (PEP 562): ``import
lecture12`` loads none of them, and ``lecture12.lqr`` (or ``from lecture12 import lqr``) imports the module
that defines it on first use. So a program that needs only a corner of the package (a student's Jupyter
server loading :mod:`lecture12.wire`, ``lecture12 hub``, ``lecture12 --help``) does not pay for numpy,
scipy and python-control.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
import types
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # what the names are, for type checkers and the import graph; loaded by __getattr__
    from lecture12.controllers import PID, StateFeedback, TimeVaryingFeedback
    from lecture12.laws import dlqr, is_stabilizable, lqr, pid_step, riccati_recursion, tracking_law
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

#: each public name -> the module (under ``lecture12``) that defines it
_SOURCES = {
    **dict.fromkeys(("PID", "StateFeedback", "TimeVaryingFeedback"), "controllers"),
    **dict.fromkeys(
        ("dlqr", "is_stabilizable", "lqr", "pid_step", "riccati_recursion", "tracking_law"), "laws"
    ),
    "linearize": "linearize",
    **dict.fromkeys(
        ("PlanarQuadrotor", "discretize", "double_integrator", "quadrotor_dynamics", "single_integrator"),
        "models",
    ),
    **dict.fromkeys(("constant", "pulse", "setpoint", "sine"), "signals"),
    **dict.fromkeys(("Trajectory", "simulate"), "simulate"),
    **dict.fromkeys(
        (
            "classify",
            "closed_loop",
            "iss_offset",
            "lyapunov_certificate",
            "lyapunov_decay_rate",
            "lyapunov_rate",
        ),
        "stability",
    ),
}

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


def __getattr__(name: str):
    """Import the module that defines public ``name`` on first use, and keep the name (PEP 562).

    A submodule's name (``lecture12.laws``, ``lecture12.stability``) imports that submodule, as the eager
    package did for the modules its re-exports came from.
    """
    source = _SOURCES.get(name)
    if source is not None:
        value = getattr(importlib.import_module(f"lecture12.{source}"), name)
        globals()[name] = value
        return value
    if name.isidentifier() and not name.startswith("__") and importlib.util.find_spec(f"lecture12.{name}"):
        return importlib.import_module(f"lecture12.{name}")
    raise AttributeError(f"module 'lecture12' has no attribute {name!r}")


def __dir__() -> list[str]:
    """List the module's names and every public one, loaded or not."""
    return sorted(set(globals()) | set(__all__))


class _Package(types.ModuleType):
    """The package module, whose public ``simulate`` and ``linearize`` stay functions.

    Importing the submodule ``lecture12.simulate`` sets the package's attribute ``simulate`` to that module
    (the import system does it). Here the attribute becomes the function of that name instead, as it was
    when this file imported every re-export at once.
    """

    def __setattr__(self, name, value):
        if (
            isinstance(value, types.ModuleType)
            and _SOURCES.get(name) == name
            and value.__name__ == f"{__name__}.{name}"
        ):
            value = getattr(value, name)
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package
