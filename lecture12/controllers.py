"""Controller objects for :func:`~lecture12.simulate.simulate`, and the matrices of a linear controller.

Chapters 3, 6, 7, 8 and 9. The controller objects (:class:`StateFeedback`, :class:`TimeVaryingFeedback`,
:class:`PID`) carry no mutable state: any state a controller integrates, such as the PID integral, is part
of the simulated state.

A controller that is linear in the plant state, its own state and the reference follows the
:class:`LinearPolicy` protocol: its ``matrices(n_states, n_inputs)`` returns a :class:`ControllerMatrices`,
from which ``simulate`` closes the loop exactly. Any other ``policy(t, x)`` is sampled and held.
"""

from __future__ import annotations

from dataclasses import KW_ONLY, dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from lecture12 import _validate

__all__ = [
    "REFERENCE_SIZE",
    "ControllerMatrices",
    "LinearPolicy",
    "PID",
    "StateFeedback",
    "TimeVaryingFeedback",
]

#: The length of the reference ``r = (x_d, xdot_d, xddot_d)``: target position, velocity, acceleration.
REFERENCE_SIZE = 3


@dataclass(frozen=True, kw_only=True)
class ControllerMatrices:
    """A linear controller as matrices: the form in which ``simulate`` closes the loop exactly.

    With the plant state x (n entries), the controller's own state z (k entries, the PID integral for
    example) and the reference ``r = (x_d, xdot_d, xddot_d)``, the controller is::

        u    = D_x x + D_z z + D_r r + u_0
        zdot = C_x x + C_z z + C_r r

    On a discrete-time plant the controller state advances by the rectangle rule,
    ``z[t+1] = z[t] + dt zdot[t]``, as in :func:`~lecture12.laws.pid_step`.

    Parameters
    ----------
    D_x : (m, n) array_like
        How the plant state drives the input (``-K`` for state feedback).
    u_0 : (m,) array_like, optional
        A constant input (the operating point's share of state feedback). Default 0.
    D_z : (m, k) array_like, optional
        How the controller state drives the input.
    D_r : (m, 3) array_like, optional
        How the reference drives the input (setpoint gains and the feedforward).
    C_x : (k, n) array_like, optional
        How the plant state drives the controller state.
    C_z : (k, k) array_like, optional
        The controller state's own dynamics.
    C_r : (k, 3) array_like, optional
        How the reference drives the controller state.
    z_0 : (k,) array_like, optional
        The controller state at t = 0. Leave it out, with the other ``C_*`` and ``D_z``, for a controller
        without a state of its own (k = 0); every matrix left out is zero.

    Notes
    -----
    Chapters 3 and 6: with ``z = integral of (x - x_d)`` the PID law ``u = -kp (x - x_d) - kd (xdot - xdot_d)
    - ki z`` has ``D_x = [-kp, -kd]``, ``D_z = [-ki]``, ``D_r = [kp, kd, 0]``, ``C_x = [1, 0]`` and
    ``C_r = [-1, 0, 0]``.

    Examples
    --------
    >>> law = ControllerMatrices(D_x=[[-1.0, -2.0]])
    >>> law.n_states, law.n_inputs, law.n_controller_states
    (2, 1, 0)
    >>> law.control(np.array([0.5, -0.3]), np.zeros(0), np.zeros(REFERENCE_SIZE)).round(12).tolist()
    [0.1]
    """

    D_x: np.ndarray
    u_0: np.ndarray | None = None
    D_z: np.ndarray | None = None
    D_r: np.ndarray | None = None
    C_x: np.ndarray | None = None
    C_z: np.ndarray | None = None
    C_r: np.ndarray | None = None
    z_0: np.ndarray | None = None

    def __post_init__(self):
        """Fill in the zero matrices, check every shape and make the arrays read-only."""
        # simulate builds one of these per call, widgets call simulate per slider step: keep this lean
        D_x = np.array(self.D_x, dtype=float)
        if D_x.ndim != 2:
            raise ValueError(f"D_x must be a 2-D (inputs x states) matrix, got shape {D_x.shape}")
        m, n = D_x.shape
        k = 0 if self.z_0 is None else np.size(self.z_0)
        shapes = {
            "D_x": (m, n),
            "u_0": (m,),
            "D_z": (m, k),
            "D_r": (m, REFERENCE_SIZE),
            "C_x": (k, n),
            "C_z": (k, k),
            "C_r": (k, REFERENCE_SIZE),
            "z_0": (k,),
        }
        arrays = {"D_x": D_x}
        for name, shape in shapes.items():
            value = getattr(self, name)
            if name not in arrays:
                arrays[name] = np.zeros(shape) if value is None else np.array(value, dtype=float)
            array = arrays[name]
            if array.shape != shape:
                raise ValueError(
                    f"{name} must have shape {shape} for {n} plant states, {m} inputs and {k} "
                    f"controller states, got {array.shape}"
                )
        if not np.isfinite(np.concatenate([array.ravel() for array in arrays.values()])).all():
            name = next(name for name, array in arrays.items() if not np.isfinite(array).all())
            raise ValueError(f"{name} has NaN or infinite entries: {arrays[name].tolist()}")
        for name, array in arrays.items():
            array.setflags(write=False)
            object.__setattr__(self, name, array)

    @property
    def n_states(self) -> int:
        """The number n of plant states."""
        return self.D_x.shape[1]

    @property
    def n_inputs(self) -> int:
        """The number m of inputs."""
        return self.D_x.shape[0]

    @property
    def n_controller_states(self) -> int:
        """The number k of the controller's own states."""
        return self.z_0.size

    @property
    def reads_reference(self) -> bool:
        """Whether the reference enters the input or the controller state."""
        return bool(np.any(self.D_r) or np.any(self.C_r))

    def control(self, x: np.ndarray, z: np.ndarray, r: np.ndarray) -> np.ndarray:
        """Return the input ``u = D_x x + D_z z + D_r r + u_0``."""
        return self.D_x @ x + self.D_z @ z + self.D_r @ r + self.u_0

    def rate(self, x: np.ndarray, z: np.ndarray, r: np.ndarray) -> np.ndarray:
        """Return the controller state's rate ``zdot = C_x x + C_z z + C_r r``."""
        return self.C_x @ x + self.C_z @ z + self.C_r @ r


@runtime_checkable
class LinearPolicy(Protocol):
    """What ``simulate`` asks of a linear controller: its matrices for a plant of a given size.

    Examples
    --------
    >>> isinstance(PID(kp=1.0), LinearPolicy), isinstance(lambda t, x: -x, LinearPolicy)
    (True, False)
    """

    def matrices(self, n_states: int, n_inputs: int) -> ControllerMatrices:
        """Return the controller as matrices for a plant with ``n_states`` states and ``n_inputs`` inputs.

        Raises ``ValueError`` if the controller does not fit a plant of that size.
        """
        ...


@dataclass(frozen=True)
class StateFeedback:
    """Linear state feedback about an operating point: ``u = u_e - K (x - x_e)``.

    Parameters
    ----------
    K : (m, n) array_like
        The gain.
    x_e : (n,) array_like, optional
        The operating point's state. Default 0.
    u_e : (m,) array_like, optional
        The operating point's input. Default 0.

    Examples
    --------
    >>> policy = StateFeedback([[1.0, 2.0]])
    >>> policy(0.0, np.array([0.5, -0.3])).tolist()
    [0.09999999999999998]
    """

    K: np.ndarray
    x_e: np.ndarray | None = None
    u_e: np.ndarray | None = None

    def __post_init__(self):
        """Validate the gain and the operating point, filling in zeros."""
        K = _validate.matrix(self.K, "K")
        m, n = K.shape
        x_e = np.zeros(n) if self.x_e is None else _validate.vector(self.x_e, "x_e", size=n)
        u_e = np.zeros(m) if self.u_e is None else _validate.vector(self.u_e, "u_e", size=m)
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "x_e", x_e)
        object.__setattr__(self, "u_e", u_e)

    def __call__(self, t: float, x: ArrayLike) -> np.ndarray:
        """Return the input ``u_e - K (x - x_e)`` at the state x."""
        return self.u_e - self.K @ (np.asarray(x, dtype=float) - self.x_e)

    def matrices(self, n_states: int, n_inputs: int) -> ControllerMatrices:
        """Return ``D_x = -K`` and ``u_0 = u_e + K x_e``, with no controller state."""
        if self.K.shape != (n_inputs, n_states):
            raise ValueError(
                f"K must have shape ({n_inputs}, {n_states}) for a plant with {n_states} states and "
                f"{n_inputs} inputs, got {self.K.shape}"
            )
        return ControllerMatrices(D_x=-self.K, u_0=self.u_e + self.K @ self.x_e)


@dataclass(frozen=True)
class TimeVaryingFeedback:
    """``u_t = -K[t] x_t`` for a sequence of gains, as :func:`~lecture12.laws.riccati_recursion` returns them.

    Step ``t`` covers the time ``[t dt, (t+1) dt)``; after the last gain the last one is held.

    Parameters
    ----------
    K : (N, m, n) array_like
        The gains, ``K[t]`` at step t.
    dt : float
        The length of a step, s.

    Examples
    --------
    >>> from lecture12.laws import riccati_recursion
    >>> K, _ = riccati_recursion(1, 1, 1, 1, 1, N=2)
    >>> policy = TimeVaryingFeedback(K, dt=1.0)
    >>> policy(0.0, [1.0]).tolist(), policy(1.0, [1.0]).tolist(), policy(5.0, [1.0]).tolist()
    ([-0.6], [-0.5], [-0.5])
    """

    K: np.ndarray
    dt: float

    def __post_init__(self):
        """Check that K is a finite (N, m, n) sequence and dt positive."""
        K = np.asarray(self.K, dtype=float)
        if K.ndim != 3 or K.shape[0] < 1:
            raise ValueError(f"K must be a sequence of gains with shape (N, m, n), got shape {K.shape}")
        if not np.all(np.isfinite(K)):
            raise ValueError("K has NaN or infinite entries")
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "dt", _validate.scalar(self.dt, "dt", positive=True))

    def __call__(self, t: float, x: ArrayLike) -> np.ndarray:
        """Return the input ``-K[step] x`` of the step that contains the time t."""
        step = min(int(np.floor(t / self.dt + 1e-9)), self.K.shape[0] - 1)
        return -self.K[step] @ np.asarray(x, dtype=float)


@dataclass(frozen=True)
class PID:
    """PID on the position (state 0) of a 1-D plant, tracking a reference, with optional feedforward.

    ``u = -kp (x - x_d) - kd (xdot - xdot_d) - ki I + [feedforward] xddot_d``, with ``dI/dt = x - x_d``.

    The integral ``I`` is part of the simulated state, so rerunning a simulation starts it from
    ``integral0`` every time. On a one-state plant (the single integrator) there is no velocity state,
    so ``kd`` must be 0.

    Parameters
    ----------
    kp, kd, ki : float
        The proportional, derivative and integral gains.
    feedforward : bool, optional
        Add the reference's acceleration ``xddot_d`` to the input. Default False.
    integral0 : float, optional
        The integral at t = 0. Default 0.

    Notes
    -----
    Chapters 3 and 6. With ``ki = 0`` and ``feedforward=True`` this is the tracking controller of Chapter 6.
    On a discrete-time plant the integral is updated exactly as in :func:`~lecture12.laws.pid_step`.

    Examples
    --------
    >>> PID(kp=1.0, kd=2.0, ki=0.1)
    PID(kp=1.0, kd=2.0, ki=0.1, feedforward=False, integral0=0.0)
    """

    kp: float
    kd: float = 0.0
    ki: float = 0.0
    _: KW_ONLY
    feedforward: bool = False
    integral0: float = 0.0

    def __post_init__(self):
        """Check that the gains are finite numbers and feedforward a bool."""
        for name in ("kp", "kd", "ki", "integral0"):
            object.__setattr__(self, name, _validate.scalar(getattr(self, name), name))
        if not isinstance(self.feedforward, bool | np.bool_):
            raise TypeError(f"feedforward must be True or False, got {self.feedforward!r}")

    def matrices(self, n_states: int, n_inputs: int) -> ControllerMatrices:
        """Return the law as matrices, with the integral as the controller state z.

        ``D_x = [-kp, -kd]``, ``D_z = [-ki]``, ``D_r = [kp, kd, feedforward]``, ``C_x = [1, 0]``,
        ``C_r = [-1, 0, 0]`` (see :class:`ControllerMatrices`).
        """
        if n_inputs != 1:
            raise ValueError(f"PID drives a single input, but the plant has {n_inputs} inputs")
        if n_states == 1 and self.kd != 0:
            raise ValueError("kd must be 0 on a one-state plant: there is no velocity state to damp")
        D_x = np.zeros((1, n_states))
        D_x[0, 0] = -self.kp
        if n_states > 1:
            D_x[0, 1] = -self.kd
        C_x = np.zeros((1, n_states))
        C_x[0, 0] = 1.0
        return ControllerMatrices(
            D_x=D_x,
            D_z=[[-self.ki]],
            D_r=[[self.kp, self.kd if n_states > 1 else 0.0, 1.0 if self.feedforward else 0.0]],
            C_x=C_x,
            C_r=[[-1.0, 0.0, 0.0]],
            z_0=[self.integral0],
        )
