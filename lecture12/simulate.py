"""Closed-loop simulation: ``simulate(system, x0, t_final, *, policy, ...) -> Trajectory``.

How each case is integrated:

- a continuous linear plant (``control.StateSpace``) with a linear controller (a gain matrix,
  :class:`~lecture12.laws.StateFeedback` or :class:`~lecture12.laws.PID`): the whole closed loop, the PID
  integral included, is one linear system, discretized exactly with ``expm``. Disturbance and reference
  are interpolated linearly between samples (first-order hold, like python-control's ``forced_response``),
  so the result is exact for constant or piecewise-linear signals;
- a continuous linear plant with any other policy ``u = policy(t, x)``: the policy is sampled every ``dt``
  and held (a digital controller); the plant between samples is integrated exactly;
- a discrete-time plant: iterated exactly, with the PID integral updated as in
  :func:`~lecture12.laws.pid_step`;
- a nonlinear plant with ``f(x, u)`` (the planar quadrotor): classic RK4 with step ``dt``, the policy
  evaluated at every stage.

A run whose state leaves ``|x| <= bound`` (or stops being finite) is cut there and flagged ``diverged``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import control
import numpy as np
import scipy.linalg

from lecture12 import _validate
from lecture12.laws import PID, StateFeedback
from lecture12.models import PlanarQuadrotor, quadrotor_dynamics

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
    controller_state: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    diverged: bool = False
    message: str = "completed"

    def __post_init__(self):
        for name in ("t", "x", "u", "controller_state"):
            array = np.array(getattr(self, name), dtype=float)
            array.setflags(write=False)
            object.__setattr__(self, name, array)

    def __iter__(self):
        yield self.t
        yield self.x
        yield self.u

    @property
    def position(self) -> np.ndarray:
        """The first state over time."""
        return self.x[:, 0]


# --- exogenous signals ------------------------------------------------------------------------------


@dataclass(frozen=True)
class constant:  # noqa: N801 - reads as a function at the call site
    """A constant signal, for a steady wind: ``disturbance=constant(0.4)``.

    Examples
    --------
    >>> constant(0.4).sample(np.array([0.0, 1.0, 2.0])).tolist()
    [0.4, 0.4, 0.4]
    """

    value: float | np.ndarray

    def __call__(self, t):
        return self.value

    def sample(self, t: np.ndarray) -> np.ndarray:
        return np.broadcast_to(np.asarray(self.value, dtype=float), (t.size, *np.shape(self.value)))


@dataclass(frozen=True)
class pulse:  # noqa: N801
    """``value`` for ``start <= t < stop`` and 0 otherwise: a brief shove or an input pulse.

    Examples
    --------
    >>> pulse(1.0, start=0.5, stop=1.0).sample(np.array([0.0, 0.5, 0.9, 1.0])).tolist()
    [0.0, 1.0, 1.0, 0.0]
    """

    value: float | np.ndarray
    start: float
    stop: float

    def __post_init__(self):
        start = _validate.scalar(self.start, "start")
        stop = _validate.scalar(self.stop, "stop")
        if stop <= start:
            raise ValueError(f"stop must be after start, got start={start}, stop={stop}")

    def __call__(self, t):
        return np.asarray(self.value, dtype=float) * float(self.start <= t < self.stop)

    def sample(self, t: np.ndarray) -> np.ndarray:
        on = ((t >= self.start) & (t < self.stop)).astype(float)
        value = np.asarray(self.value, dtype=float)
        return on.reshape(-1, *([1] * value.ndim)) * value


@dataclass(frozen=True)
class setpoint:  # noqa: N801
    """A fixed target: ``x_d = value``, ``xdot_d = xddot_d = 0``.

    Examples
    --------
    >>> setpoint(1.0)(3.0)
    (1.0, 0.0, 0.0)
    """

    value: float

    def __call__(self, t):
        return (float(self.value), 0.0, 0.0)

    def sample(self, t: np.ndarray) -> np.ndarray:
        out = np.zeros((t.size, 3))
        out[:, 0] = self.value
        return out


@dataclass(frozen=True)
class sine:  # noqa: N801
    """A moving target ``x_d(t) = amplitude sin(omega t)`` with its two derivatives (Chapter 6).

    Examples
    --------
    >>> [round(float(v), 6) for v in sine(amplitude=2.0, omega=0.5)(0.0)]
    [0.0, 1.0, -0.0]
    """

    amplitude: float = 1.0
    omega: float = 1.0

    def __call__(self, t):
        a, w = self.amplitude, self.omega
        return (a * np.sin(w * t), a * w * np.cos(w * t), -a * w * w * np.sin(w * t))

    def sample(self, t: np.ndarray) -> np.ndarray:
        return np.column_stack(self(t))


# --- the simulator ----------------------------------------------------------------------------------


def simulate(
    system,
    x0,
    t_final: float,
    *,
    policy=None,
    disturbance=None,
    reference=None,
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
    policy : None, (m, n) array_like, StateFeedback, PID or callable
        ``None`` applies ``u = 0``; a matrix K applies ``u = -K x``; a callable is ``u = policy(t, x)``.
    disturbance : None, number, array_like or callable
        An additive term ``d(t)`` in ``xdot = f(x, u) + d``: a vector of length n, or, for a
        single-input linear plant, a number read as a force on the input channel (``B d``).
        Use :class:`constant` or :class:`pulse`, or any function of t.
    reference : None, number or callable
        What a :class:`~lecture12.laws.PID` tracks: a setpoint, or ``r(t) -> (x_d, xdot_d, xddot_d)``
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
    plant = _Plant.of(system)
    x0 = _validate.vector(x0, "x0", size=plant.n)
    t_final = _validate.scalar(t_final, "t_final", positive=True)
    bound = _validate.scalar(bound, "bound", positive=True)
    dt = plant.step(dt)
    steps = max(1, int(round(t_final / dt)))
    t = dt * np.arange(steps + 1)

    d = _sample_disturbance(disturbance, t, plant)
    r = _sample_reference(reference, t)
    controller = _controller(policy, plant)
    if reference is not None and not isinstance(controller, PID):
        raise ValueError("reference is only used by a PID policy; pass policy=PID(...) to track it")

    if plant.kind == "nonlinear":
        return _simulate_nonlinear(plant, x0, t, d, r, controller, bound)
    if isinstance(controller, StateFeedback | PID):
        return _simulate_linear_loop(plant, x0, t, d, r, controller, bound)
    return _simulate_sampled(plant, x0, t, d, controller, bound)


@dataclass(frozen=True)
class _Plant:
    kind: str  # "continuous", "discrete" or "nonlinear"
    n: int
    m: int
    A: np.ndarray | None = None
    B: np.ndarray | None = None
    sample_period: float | None = None
    f: Callable | None = None

    @staticmethod
    def of(system) -> _Plant:
        if isinstance(system, control.StateSpace):
            A, B = np.asarray(system.A, dtype=float), np.asarray(system.B, dtype=float)
            n, m = B.shape
            if system.isctime(strict=True):
                return _Plant("continuous", n, m, A, B)
            if system.dt is True or system.dt is None:
                raise ValueError("system is discrete-time with an unspecified sample period; give it a dt")
            return _Plant("discrete", n, m, A, B, sample_period=float(system.dt))
        if isinstance(system, PlanarQuadrotor):
            return _Plant(
                "nonlinear", system.n_states, system.n_inputs, f=lambda x, u: quadrotor_dynamics(x, u, system)
            )
        if (
            callable(getattr(system, "f", None))
            and hasattr(system, "n_states")
            and hasattr(system, "n_inputs")
        ):
            return _Plant("nonlinear", int(system.n_states), int(system.n_inputs), f=system.f)
        raise TypeError(
            "system must be a control.StateSpace or a nonlinear model with f(x, u), n_states and n_inputs, "
            f"got {type(system).__name__}"
        )

    def step(self, dt) -> float:
        if self.kind == "discrete":
            if dt is not None and not np.isclose(
                _validate.scalar(dt, "dt", positive=True), self.sample_period
            ):
                raise ValueError(
                    f"dt must match the discrete system's sample period {self.sample_period}, got {dt}"
                )
            return self.sample_period
        return 0.01 if dt is None else _validate.scalar(dt, "dt", positive=True)


def _controller(policy, plant: _Plant):
    if policy is None:
        return StateFeedback(np.zeros((plant.m, plant.n)))
    if isinstance(policy, StateFeedback | PID):
        return policy
    if callable(policy):
        return policy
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
    return StateFeedback(K)


def _sample_disturbance(disturbance, t: np.ndarray, plant: _Plant) -> np.ndarray:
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
        return np.zeros((t.size, 3))
    if not callable(reference):
        return setpoint(_validate.scalar(reference, "reference")).sample(t)
    if hasattr(reference, "sample"):
        values = np.asarray(reference.sample(t), dtype=float)
    else:
        values = np.array([np.atleast_1d(np.asarray(reference(float(ti)), dtype=float)) for ti in t])
    if values.ndim == 1:
        values = values[:, None]
    if values.shape[1] == 1:
        values = np.hstack([values, np.zeros((t.size, 2))])
    if values.shape[1] != 3:
        raise ValueError(
            f"reference must return x_d or (x_d, xdot_d, xddot_d) at each time, got {values.shape[1]} values"
        )
    if not np.all(np.isfinite(values)):
        raise ValueError("reference produced NaN or infinite values")
    return values


def _first_order_hold(M: np.ndarray, G: np.ndarray, dt: float):
    """Exact discretization of ``xi' = M xi + G w`` with w linear between samples."""
    size, inputs = G.shape
    big = np.zeros((size + 2 * inputs, size + 2 * inputs))
    big[:size, :size] = M * dt
    big[:size, size : size + inputs] = G * dt
    big[size : size + inputs, size + inputs :] = np.eye(inputs)
    E = scipy.linalg.expm(big)
    Phi = E[:size, :size]
    gamma_late = E[:size, size + inputs :]
    gamma_early = E[:size, size : size + inputs] - gamma_late
    return Phi, gamma_early, gamma_late


def _linear_recursion(Phi: np.ndarray, drive: np.ndarray, xi0: np.ndarray, block: int = 48) -> np.ndarray:
    """All states of ``xi[k+1] = Phi xi[k] + drive[k]``, in O(sqrt N) Python steps instead of N.

    The run is cut into blocks of ``block`` steps. Within every block the response to the drive from a
    zero start is advanced for all blocks at once; block start states are then chained, and each block is
    filled in as ``Phi^i xi_start + response_i``.
    """
    steps, size = drive.shape
    out = np.empty((steps + 1, size))
    out[0] = xi0
    if steps == 0:
        return out
    n_blocks = -(-steps // block)
    padded = np.zeros((n_blocks * block, size))
    padded[:steps] = drive
    padded = padded.reshape(n_blocks, block, size)
    powers = np.empty((block + 1, size, size))
    powers[0] = np.eye(size)
    for i in range(1, block + 1):
        powers[i] = Phi @ powers[i - 1]
    response = np.zeros((n_blocks, block + 1, size))
    for i in range(block):
        response[:, i + 1] = response[:, i] @ Phi.T + padded[:, i]
    starts = np.empty((n_blocks + 1, size))
    starts[0] = xi0
    for b in range(n_blocks):
        starts[b + 1] = powers[block] @ starts[b] + response[b, block]
    # states[b, i] = Phi^i starts[b] + response[b, i], i = 1..block
    filled = np.einsum("ijk,bk->bij", powers[1:], starts[:-1]) + response[:, 1:]
    out[1:] = filled.reshape(-1, size)[:steps]
    return out


def _cut_divergence(t, x, u, z, bound) -> Trajectory:
    magnitude = np.abs(x).max(axis=1)
    bad = ~(magnitude <= bound)  # also catches NaN
    if not bad.any():
        return Trajectory(t, x, u, z)
    k = int(np.argmax(bad))
    keep = max(k, 1)
    return Trajectory(
        t[:keep],
        x[:keep],
        u[:keep],
        z[:keep],
        diverged=True,
        message=f"unstable: diverged at t = {t[k]:.2f} s (|x| passed {bound:g})",
    )


def _simulate_linear_loop(plant: _Plant, x0, t, d, r, controller, bound) -> Trajectory:
    n, m = plant.n, plant.m
    A, B = plant.A, plant.B
    form = controller.linear_form(n, m)
    nz = form["Cz"].shape[0]
    z0 = controller.initial_state() if nz else np.zeros(0)
    # exogenous w = [d (n), r (3), 1]
    w = np.hstack([d, r, np.ones((t.size, 1))])
    Dw = np.hstack([np.zeros((m, n)), form["Dr"], form["u0"].reshape(m, 1)])
    Cw = np.hstack([np.zeros((nz, n)), form["Cr"], np.zeros((nz, 1))])
    dt = t[1] - t[0]
    if plant.kind == "continuous":
        M = np.block([[A + B @ form["Dx"], B @ form["Dz"]], [form["Cx"], form["Cz"]]])
        G = np.vstack([np.hstack([np.eye(n), np.zeros((n, 4))]) + B @ Dw, Cw])
        Phi, gamma_early, gamma_late = _first_order_hold(M, G, dt)
        drive = w[:-1] @ gamma_early.T + w[1:] @ gamma_late.T
    else:
        Phi = np.block(
            [[A + B @ form["Dx"], B @ form["Dz"]], [dt * form["Cx"], np.eye(nz) + dt * form["Cz"]]]
        )
        G = np.vstack([np.hstack([np.eye(n), np.zeros((n, 4))]) + B @ Dw, dt * Cw])
        drive = w[:-1] @ G.T
    with np.errstate(over="ignore", invalid="ignore"):
        xi = _linear_recursion(Phi, drive, np.concatenate([x0, z0]))
        x, z = xi[:, :n], xi[:, n:]
        u = x @ form["Dx"].T + z @ form["Dz"].T + w @ Dw.T
    return _cut_divergence(t, x, u, z, bound)


def _evaluate_policy(policy, t, x, m) -> np.ndarray:
    try:
        u = np.asarray(policy(t, x), dtype=float).reshape(-1)
    except Exception as error:
        raise RuntimeError(
            f"policy(t, x) failed at t = {t:.3f} s: {type(error).__name__}: {error}"
        ) from error
    if u.size != m:
        raise ValueError(f"policy(t, x) must return {m} input value(s), got {u.size}")
    return u


def _simulate_sampled(plant: _Plant, x0, t, d, policy, bound) -> Trajectory:
    n, m = plant.n, plant.m
    dt = t[1] - t[0]
    x = np.empty((t.size, n))
    u = np.zeros((t.size, m))
    x[0] = x0
    if plant.kind == "continuous":
        G = np.hstack([plant.B, np.eye(n)])
        Phi, early, late = _first_order_hold(plant.A, G, dt)
        # the input is held over the step (zero-order hold): use the full integral for it
        gamma_u = early[:, :m] + late[:, :m]
        early_d, late_d = early[:, m:], late[:, m:]
    else:
        Phi, gamma_u, early_d, late_d = plant.A, plant.B, np.eye(n), np.zeros((n, n))
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(t.size - 1):
            u[k] = _evaluate_policy(policy, t[k], x[k], m)
            x[k + 1] = Phi @ x[k] + gamma_u @ u[k] + early_d @ d[k] + late_d @ d[k + 1]
            if not np.abs(x[k + 1]).max() <= bound:
                return _cut_divergence(t[: k + 2], x[: k + 2], u[: k + 2], np.zeros((k + 2, 0)), bound)
        u[-1] = _evaluate_policy(policy, t[-1], x[-1], m)
    return _cut_divergence(t, x, u, np.zeros((t.size, 0)), bound)


def _simulate_nonlinear(plant: _Plant, x0, t, d, r, controller, bound) -> Trajectory:
    n, m = plant.n, plant.m
    f = plant.f
    dt = t[1] - t[0]
    if isinstance(controller, StateFeedback | PID):
        form = controller.linear_form(n, m)
        nz = form["Cz"].shape[0]
        z0 = controller.initial_state() if nz else np.zeros(0)

        def control_law(time, x, z, ref):
            return form["Dx"] @ x + form["Dz"] @ z + form["Dr"] @ ref + form["u0"]

        def controller_rate(time, x, z, ref):
            return form["Cx"] @ x + form["Cz"] @ z + form["Cr"] @ ref

    else:
        nz, z0 = 0, np.zeros(0)

        def control_law(time, x, z, ref):
            return _evaluate_policy(controller, time, x, m)

        def controller_rate(time, x, z, ref):
            return np.zeros(0)

    def rate(time, xi, dist, ref):
        x, z = xi[:n], xi[n:]
        u = control_law(time, x, z, ref)
        return np.concatenate([np.asarray(f(x, u), dtype=float) + dist, controller_rate(time, x, z, ref)])

    xi = np.empty((t.size, n + nz))
    xi[0] = np.concatenate([x0, z0])
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(t.size - 1):
            d_mid, r_mid = (d[k] + d[k + 1]) / 2, (r[k] + r[k + 1]) / 2
            k1 = rate(t[k], xi[k], d[k], r[k])
            k2 = rate(t[k] + dt / 2, xi[k] + dt / 2 * k1, d_mid, r_mid)
            k3 = rate(t[k] + dt / 2, xi[k] + dt / 2 * k2, d_mid, r_mid)
            k4 = rate(t[k + 1], xi[k] + dt * k3, d[k + 1], r[k + 1])
            xi[k + 1] = xi[k] + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            if not np.abs(xi[k + 1, :n]).max() <= bound:
                cut = k + 2
                u = np.array([control_law(t[i], xi[i, :n], xi[i, n:], r[i]) for i in range(cut)])
                return _cut_divergence(t[:cut], xi[:cut, :n], u, xi[:cut, n:], bound)
        u = np.array([control_law(t[i], xi[i, :n], xi[i, n:], r[i]) for i in range(t.size)])
    return _cut_divergence(t, xi[:, :n], u, xi[:, n:], bound)
