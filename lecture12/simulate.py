"""Closed-loop simulation: ``simulate(system, x0, t_final, *, policy, ...) -> Trajectory``.

How each case is integrated:

- a continuous linear plant (``control.StateSpace``) with a linear controller (a gain matrix, or any
  :class:`~lecture12.controllers.LinearPolicy` such as :class:`~lecture12.controllers.StateFeedback` or
  :class:`~lecture12.controllers.PID`, which hands over its
  :class:`~lecture12.controllers.ControllerMatrices`): the whole closed loop, the controller's own state
  included, is one linear system, discretized exactly with ``expm``. Disturbance and reference
  are interpolated linearly between samples (first-order hold, like python-control's ``forced_response``),
  so the result is exact for constant or piecewise-linear signals;
- a continuous linear plant with any other policy ``u = policy(t, x)``: the policy is sampled every ``dt``
  and held (a digital controller); the plant between samples is integrated exactly;
- a discrete-time plant: iterated exactly, with the controller state (the PID integral) updated as in
  :func:`~lecture12.laws.pid_step`;
- a nonlinear plant with ``f(x, u)`` (the planar quadrotor): classic RK4 with step ``dt``, the policy
  evaluated at every stage.

A run whose state leaves ``|x| <= bound`` (or stops being finite) is cut there and flagged ``diverged``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import KW_ONLY, dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from lecture12 import _validate
from lecture12._stepping import Plant, Samples, run_linear_law, run_policy
from lecture12.controllers import REFERENCE_SIZE, ControllerMatrices, LinearPolicy, StateFeedback
from lecture12.signals import constant, pulse, setpoint, sine

# the signals are defined in lecture12.signals and re-exported here, where the simulator's users look
__all__ = ["Trajectory", "simulate", "constant", "pulse", "setpoint", "sine"]


@dataclass(frozen=True)
class Trajectory:
    """A simulated run. Unpacks as ``t, x, u = trajectory``.

    Attributes
    ----------
    t : (N,) ndarray
        Sample times, s.
    x : (N, n) ndarray
        Plant state at each time (time runs down the rows).
    u : (N, m) ndarray
        The control input applied from each sample time on.
    controller_state : (N, k) ndarray
        The controller's own state (the PID integral), empty for static feedback.
    diverged : bool
        True if the run was cut short because the state left the bound or overflowed.
    message : str
        A one-line description, for example ``"unstable: diverged at t = 3.20 s"``.

    Examples
    --------
    >>> from lecture12.models import double_integrator
    >>> t, x, u = simulate(double_integrator(), [0.0, 1e-3], 10.0)
    >>> x.shape, round(float(x[-1, 0]), 6)
    ((1001, 2), 0.01)
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    _: KW_ONLY
    controller_state: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    diverged: bool = False
    message: str = "completed"

    def __post_init__(self):
        """Store every array as a read-only float array."""
        for name in ("t", "x", "u", "controller_state"):
            array = np.array(getattr(self, name), dtype=float)
            array.setflags(write=False)
            object.__setattr__(self, name, array)

    def __iter__(self):
        """Unpack as ``t, x, u``."""
        yield self.t
        yield self.x
        yield self.u

    @property
    def position(self) -> np.ndarray:
        """The first state over time."""
        return self.x[:, 0]


def simulate(
    system,
    x0: ArrayLike,
    t_final: float,
    *,
    policy: ArrayLike | LinearPolicy | Callable | None = None,
    disturbance: ArrayLike | Callable | None = None,
    reference: float | Callable | None = None,
    dt: float | None = None,
    bound: float = 1e6,
) -> Trajectory:
    """Simulate a closed loop from ``x0`` for ``t_final`` seconds.

    Parameters
    ----------
    system : control.StateSpace or PlanarQuadrotor
        A continuous or discrete linear plant, or a nonlinear plant with ``f(x, u)``.
    x0 : array_like, shape (n,)
        Initial state.
    t_final : float
        Length of the run, s (rounded to a whole number of steps).
    policy : None, (m, n) array_like, LinearPolicy or callable
        ``None`` applies ``u = 0``; a matrix K applies ``u = -K x``; a
        :class:`~lecture12.controllers.LinearPolicy` (:class:`~lecture12.controllers.StateFeedback`,
        :class:`~lecture12.controllers.PID`) is simulated exactly from its matrices; any other callable is
        ``u = policy(t, x)``.
    disturbance : None, number, array_like or callable
        An additive term ``d(t)`` in ``xdot = f(x, u) + d``: a vector of length n, or, for a
        single-input linear plant, a number read as a force on the input channel (``B d``).
        Use :class:`constant` or :class:`pulse`, or any function of t.
    reference : None, number or callable
        What a :class:`~lecture12.controllers.PID` tracks: a setpoint, or ``r(t) -> (x_d, xdot_d, xddot_d)``
        such as :class:`sine`.
    dt : float, optional
        Step, s. Default 0.01, or the sample period of a discrete system.
    bound : float
        The run stops, flagged ``diverged``, once any ``|x_i|`` exceeds this.

    Returns
    -------
    Trajectory

    Notes
    -----
    See the module docstring for how each case is integrated.

    Examples
    --------
    The P controller on the single integrator decays as ``x(t) = e^{-kt} x(0)`` (Chapter 2):

    >>> from lecture12.models import single_integrator
    >>> t, x, u = simulate(single_integrator(), [1.0], 2.0, policy=[[0.8]])
    >>> bool(np.allclose(x[:, 0], np.exp(-0.8 * t)))
    True
    """
    plant = Plant.of(system)
    x0 = _validate.vector(x0, "x0", size=plant.n)
    t_final = _validate.scalar(t_final, "t_final", positive=True)
    bound = _validate.scalar(bound, "bound", positive=True)
    dt = plant.step(dt)
    steps = max(1, int(round(t_final / dt)))
    t = dt * np.arange(steps + 1)

    d = _sample_disturbance(disturbance, t, plant)
    r = _sample_reference(reference, t)
    law = _linear_law(policy, plant)
    if reference is not None and not (law is not None and law.reads_reference):
        raise ValueError("reference is only used by a PID policy; pass policy=PID(...) to track it")

    if law is None:
        return _trajectory(run_policy(plant, x0, t, d, policy, bound), bound)
    return _trajectory(run_linear_law(plant, x0, t, d, r, law, bound), bound)


def _linear_law(policy, plant: Plant) -> ControllerMatrices | None:
    """Return the policy's matrices if it is linear (None, a gain, a LinearPolicy), else None."""
    if policy is None:
        return ControllerMatrices(D_x=np.zeros((plant.m, plant.n)))
    if callable(getattr(policy, "matrices", None)):  # a LinearPolicy (isinstance on a Protocol is slow)
        return policy.matrices(plant.n, plant.m)
    if callable(policy):
        return None
    try:
        K = _validate.matrix(policy, "policy")
    except TypeError:
        raise TypeError(
            "policy must be None, a gain matrix, a StateFeedback, a PID or a callable, "
            f"got {type(policy).__name__}"
        ) from None
    if K.shape != (plant.m, plant.n):
        raise ValueError(
            f"policy gain K must have shape ({plant.m}, {plant.n}) (inputs x states), got {K.shape}"
        )
    return StateFeedback(K).matrices(plant.n, plant.m)


def _sample_disturbance(disturbance, t: np.ndarray, plant: Plant) -> np.ndarray:
    if disturbance is None:
        return np.zeros((t.size, plant.n))
    if callable(disturbance):
        if hasattr(disturbance, "sample"):
            values = np.asarray(disturbance.sample(t), dtype=float)
        else:
            values = np.array([np.asarray(disturbance(float(ti)), dtype=float) for ti in t])
    else:
        values = np.broadcast_to(np.asarray(disturbance, dtype=float), (t.size, *np.shape(disturbance)))
    values = values.reshape(t.size, -1)
    if not np.all(np.isfinite(values)):
        raise ValueError("disturbance produced NaN or infinite values")
    if values.shape[1] == plant.n:
        return values
    if values.shape[1] == 1 and plant.B is not None and plant.m == 1:
        return values @ plant.B.T
    want = f"a vector of length {plant.n}" + (" or a number" if plant.B is not None and plant.m == 1 else "")
    raise ValueError(f"disturbance must give {want} at each time, got {values.shape[1]} entries")


def _sample_reference(reference, t: np.ndarray) -> np.ndarray:
    if reference is None:
        return np.zeros((t.size, REFERENCE_SIZE))
    if not callable(reference):
        return setpoint(_validate.scalar(reference, "reference")).sample(t)
    if hasattr(reference, "sample"):
        values = np.asarray(reference.sample(t), dtype=float)
    else:
        values = np.array([np.atleast_1d(np.asarray(reference(float(ti)), dtype=float)) for ti in t])
    if values.ndim == 1:
        values = values[:, None]
    if values.shape[1] == 1:  # a bare x_d: the target's velocity and acceleration are 0
        values = np.hstack([values, np.zeros((t.size, REFERENCE_SIZE - 1))])
    if values.shape[1] != REFERENCE_SIZE:
        raise ValueError(
            f"reference must return x_d or (x_d, xdot_d, xddot_d) at each time, got {values.shape[1]} values"
        )
    if not np.all(np.isfinite(values)):
        raise ValueError("reference produced NaN or infinite values")
    return values


def _trajectory(samples: Samples, bound: float) -> Trajectory:
    """Wrap the run as a Trajectory, cut before the first state that left the bound (or was not finite)."""
    t, x, u, z = samples
    magnitude = np.abs(x).max(axis=1)
    bad = ~(magnitude <= bound)  # also catches NaN
    if not bad.any():
        return Trajectory(t, x, u, controller_state=z)
    k = int(np.argmax(bad))
    keep = max(k, 1)
    return Trajectory(
        t[:keep],
        x[:keep],
        u[:keep],
        controller_state=z[:keep],
        diverged=True,
        message=f"unstable: diverged at t = {t[k]:.2f} s (|x| passed {bound:g})",
    )
