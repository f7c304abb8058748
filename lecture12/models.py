"""Plants: the two integrators, their zero-order-hold discretization, the planar quadrotor (Chapters 1, 9)."""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import ArrayLike

from lecture12 import _validate

__all__ = [
    "single_integrator",
    "double_integrator",
    "discretize",
    "PlanarQuadrotor",
    "quadrotor_dynamics",
]


def single_integrator() -> control.StateSpace:
    """Build the single integrator ``xdot = u``: the input is the velocity.

    Notes
    -----
    Chapter 1: the state is the position only, ``A = [[0]]``, ``B = [[1]]``.

    Examples
    --------
    >>> sys = single_integrator()
    >>> sys.A.tolist(), sys.B.tolist()
    ([[0.0]], [[1.0]])
    """
    return control.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]], inputs=["u"], outputs=["x"], states=["x"])


def double_integrator() -> control.StateSpace:
    """Build the double integrator ``xddot = u``: Newton's law for a unit mass, state [position, velocity].

    Notes
    -----
    Chapter 1: ``A = [[0, 1], [0, 0]]`` moves position by velocity, ``B = [[0], [1]]`` injects ``u`` into
    the velocity. The output is the position.

    Examples
    --------
    >>> sys = double_integrator()
    >>> sys.A.tolist(), sys.B.tolist()
    ([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]])
    """
    return control.ss(
        [[0.0, 1.0], [0.0, 0.0]],
        [[0.0], [1.0]],
        [[1.0, 0.0]],
        [[0.0]],
        inputs=["u"],
        outputs=["position"],
        states=["position", "velocity"],
    )


def discretize(system: control.StateSpace, dt: float) -> control.StateSpace:
    """Discretize a continuous model exactly with a zero-order hold: ``x[t+1] = Ad x[t] + Bd u[t]``.

    Parameters
    ----------
    system : control.StateSpace
        A continuous-time linear model.
    dt : float
        The sample period in seconds, > 0.

    Notes
    -----
    Chapter 1: with ``u`` held constant over each period, ``Ad = expm(A dt)`` and
    ``Bd = (integral_0^dt expm(A s) ds) B``. This calls python-control's ``sample_system``.

    Examples
    --------
    >>> sysd = discretize(double_integrator(), 0.1)
    >>> np.round(sysd.A, 6).tolist(), np.round(sysd.B, 6).tolist()
    ([[1.0, 0.1], [0.0, 1.0]], [[0.005], [0.1]])
    """
    if not isinstance(system, control.StateSpace):
        raise TypeError(f"system must be a control.StateSpace, got {type(system).__name__}")
    if not system.isctime(strict=True):
        raise ValueError(f"system must be a continuous-time model, got one with dt={system.dt}")
    dt = _validate.scalar(dt, "dt", positive=True)
    return control.sample_system(system, dt, method="zoh")


@dataclass(frozen=True)
class PlanarQuadrotor:
    """The 2-D drone of Chapter 9: state ``[x, z, theta, xdot, zdot, thetadot]``, input ``[thrust, torque]``.

    Parameters
    ----------
    mass : float
        Mass in kg.
    inertia : float
        Moment of inertia about the out-of-plane axis, kg m^2.
    gravity : float
        Gravitational acceleration, m/s^2.

    Notes
    -----
    Chapter 9. The total thrust ``T`` acts along the body's up axis, tilted by ``theta``::

        xddot = -T sin(theta) / m,   zddot = T cos(theta) / m - g,   thetaddot = tau / I

    At hover (level, at rest) the thrust balances gravity: ``T = m g``, ``tau = 0``.

    Examples
    --------
    >>> drone = PlanarQuadrotor()
    >>> x_e, u_e = drone.hover
    >>> u_e.tolist()
    [4.905, 0.0]
    >>> float(np.abs(drone.f(x_e, u_e)).max())
    0.0
    """

    mass: float = 0.5
    inertia: float = 0.01
    gravity: float = 9.81

    n_states = 6
    n_inputs = 2
    state_names = ("x", "z", "theta", "xdot", "zdot", "thetadot")
    input_names = ("thrust", "torque")

    def __post_init__(self):
        """Check that the parameters are positive numbers."""
        for name in ("mass", "inertia", "gravity"):
            _validate.scalar(getattr(self, name), name, positive=True)

    @property
    def hover_thrust(self) -> float:
        """The thrust ``m g`` that holds the drone level and still."""
        return self.mass * self.gravity

    @property
    def hover(self) -> tuple[np.ndarray, np.ndarray]:
        """The hover equilibrium ``(x_e, u_e)`` at the origin."""
        return np.zeros(self.n_states), np.array([self.hover_thrust, 0.0])

    def f(self, x: ArrayLike, u: ArrayLike) -> np.ndarray:
        """Return the state derivative ``xdot = f(x, u)``, validating x and u."""
        x = _validate.vector(x, "x", size=self.n_states)
        u = _validate.vector(u, "u", size=self.n_inputs)
        return quadrotor_dynamics(x, u, self)


def quadrotor_dynamics(x: np.ndarray, u: np.ndarray, p: PlanarQuadrotor) -> np.ndarray:
    """Evaluate the planar quadrotor's nonlinear dynamics, a pure function of arrays and parameters.

    Unlike :meth:`PlanarQuadrotor.f` this does not validate, so integrators can call it in a hot loop.

    Examples
    --------
    Level, with twice the hover thrust, the drone accelerates upward at g:

    >>> drone = PlanarQuadrotor()
    >>> float(quadrotor_dynamics(np.zeros(6), np.array([2 * drone.hover_thrust, 0.0]), drone)[4])
    9.81
    """
    theta = x[2]
    thrust, torque = u[0], u[1]
    return np.array(
        [
            x[3],
            x[4],
            x[5],
            -thrust * np.sin(theta) / p.mass,
            thrust * np.cos(theta) / p.mass - p.gravity,
            torque / p.inertia,
        ]
    )
