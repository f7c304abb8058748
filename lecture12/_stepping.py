"""How :func:`lecture12.simulate.simulate` steps each kind of plant and controller.

The plant is a :class:`Plant` of one :class:`PlantKind`; the controller is either a
:class:`~lecture12.controllers.ControllerMatrices` (:func:`run_linear_law`) or a general
``u = policy(t, x)`` (:func:`run_policy`). Every run returns its raw samples as :class:`Samples`; cutting
a diverged run and wrapping it as a ``Trajectory`` is ``simulate``'s job.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple, Protocol, runtime_checkable

import control
import numpy as np
import scipy.linalg

from lecture12 import _validate
from lecture12.controllers import ControllerMatrices
from lecture12.models import PlanarQuadrotor, quadrotor_dynamics

#: The step of a continuous-time run when the caller gives none, s.
DEFAULT_DT = 0.01


class PlantKind(enum.Enum):
    """How a plant is stepped: exactly (linear, continuous or discrete) or by RK4 (nonlinear)."""

    CONTINUOUS = "continuous"
    DISCRETE = "discrete"
    NONLINEAR = "nonlinear"


@dataclass(frozen=True)
class Plant:
    """The plant as the steppers see it: its kind and size, (A, B) if linear, ``f(x, u)`` if not."""

    kind: PlantKind
    n: int
    m: int
    A: np.ndarray | None = None
    B: np.ndarray | None = None
    sample_period: float | None = None
    f: Callable | None = None

    @staticmethod
    def of(system) -> Plant:
        """Read a ``control.StateSpace`` or a nonlinear model with ``f(x, u)``, ``n_states``, ``n_inputs``."""
        if isinstance(system, control.StateSpace):
            A, B = np.asarray(system.A, dtype=float), np.asarray(system.B, dtype=float)
            n, m = B.shape
            if system.isctime(strict=True):
                return Plant(PlantKind.CONTINUOUS, n, m, A, B)
            if system.dt is True or system.dt is None:
                raise ValueError("system is discrete-time with an unspecified sample period; give it a dt")
            return Plant(PlantKind.DISCRETE, n, m, A, B, sample_period=float(system.dt))
        if isinstance(system, PlanarQuadrotor):  # its unvalidated dynamics, for the hot loop
            return Plant(
                PlantKind.NONLINEAR,
                system.n_states,
                system.n_inputs,
                f=lambda x, u: quadrotor_dynamics(x, u, system),
            )
        if (
            callable(getattr(system, "f", None))
            and hasattr(system, "n_states")
            and hasattr(system, "n_inputs")
        ):
            return Plant(PlantKind.NONLINEAR, int(system.n_states), int(system.n_inputs), f=system.f)
        raise TypeError(
            "system must be a control.StateSpace or a nonlinear model with f(x, u), n_states and n_inputs, "
            f"got {type(system).__name__}"
        )

    def step(self, dt) -> float:
        """Return the run's step: a discrete plant's sample period (dt must agree), else dt or the default."""
        if self.kind is PlantKind.DISCRETE:
            if dt is not None and not np.isclose(
                _validate.scalar(dt, "dt", positive=True), self.sample_period
            ):
                raise ValueError(
                    f"dt must match the discrete system's sample period {self.sample_period}, got {dt}"
                )
            return self.sample_period
        return DEFAULT_DT if dt is None else _validate.scalar(dt, "dt", positive=True)


class Samples(NamedTuple):
    """A run's samples: times (N,), plant states (N, n), inputs (N, m), controller states (N, k)."""

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    z: np.ndarray


def run_linear_law(
    plant: Plant, x0: np.ndarray, t: np.ndarray, d: np.ndarray, r: np.ndarray, law: ControllerMatrices, bound
) -> Samples:
    """Run a linear controller on any plant; ``d`` (N, n) and ``r`` (N, 3) are sampled at ``t``."""
    if plant.kind is PlantKind.NONLINEAR:

        def control_law(time, x, z, ref):
            return law.control(x, z, ref)

        def controller_rate(time, x, z, ref):
            return law.rate(x, z, ref)

        return _runge_kutta(plant, x0, t, d, r, control_law, controller_rate, law.z_0, bound)
    return _linear_loop(plant, x0, t, d, r, law)


def run_policy(
    plant: Plant, x0: np.ndarray, t: np.ndarray, d: np.ndarray, policy: Callable, bound
) -> Samples:
    """Run a general ``u = policy(t, x)``: held between samples on a linear plant, at every RK4 stage else."""
    if plant.kind is PlantKind.NONLINEAR:

        def control_law(time, x, z, ref):
            return _evaluate_policy(policy, time, x, plant.m)

        def controller_rate(time, x, z, ref):
            return np.zeros(0)

        no_reference = np.zeros((t.size, 0))
        return _runge_kutta(plant, x0, t, d, no_reference, control_law, controller_rate, np.zeros(0), bound)
    return _sampled(plant, x0, t, d, policy, bound)


def first_order_hold(M: np.ndarray, G: np.ndarray, dt: float):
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


def linear_recursion(Phi: np.ndarray, drive: np.ndarray, xi0: np.ndarray, block: int = 48) -> np.ndarray:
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


def _linear_loop(plant: Plant, x0, t, d, r, law: ControllerMatrices) -> Samples:
    """Run a linear plant and controller as one linear system in ``xi = (x, z)``.

    Continuous time is discretized exactly (first-order hold of the exogenous input), discrete time is
    iterated, with the controller state advanced by the rectangle rule.
    """
    n, m = plant.n, plant.m
    A, B = plant.A, plant.B
    nz = law.n_controller_states
    # the exogenous input w = [d (n), r (REFERENCE_SIZE), 1 (carries the constant u_0)]
    w = np.hstack([d, r, np.ones((t.size, 1))])
    Dw = np.hstack([np.zeros((m, n)), law.D_r, law.u_0.reshape(m, 1)])
    Cw = np.hstack([np.zeros((nz, n)), law.C_r, np.zeros((nz, 1))])
    d_into_x = np.eye(n, w.shape[1])  # d adds to xdot directly: [I, 0, 0]
    dt = t[1] - t[0]
    if plant.kind is PlantKind.CONTINUOUS:
        M = np.block([[A + B @ law.D_x, B @ law.D_z], [law.C_x, law.C_z]])
        G = np.vstack([d_into_x + B @ Dw, Cw])
        Phi, gamma_early, gamma_late = first_order_hold(M, G, dt)
        drive = w[:-1] @ gamma_early.T + w[1:] @ gamma_late.T
    else:
        Phi = np.block([[A + B @ law.D_x, B @ law.D_z], [dt * law.C_x, np.eye(nz) + dt * law.C_z]])
        G = np.vstack([d_into_x + B @ Dw, dt * Cw])
        drive = w[:-1] @ G.T
    with np.errstate(over="ignore", invalid="ignore"):
        xi = linear_recursion(Phi, drive, np.concatenate([x0, law.z_0]))
        x, z = xi[:, :n], xi[:, n:]
        u = x @ law.D_x.T + z @ law.D_z.T + w @ Dw.T
    return Samples(t, x, u, z)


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


@runtime_checkable
class RunsAhead(Protocol):
    """A policy evaluated in another process, which is handed the whole :class:`HeldLoop` first.

    The grader's stand-in for a student's function (:mod:`lecture12.checks`' ``ahead``) is one: it runs
    the same loop where the function lives and answers every sample from that run.
    """

    def run_ahead(self, loop: HeldLoop) -> None:
        """Run ``loop`` where the policy's function lives, before the first sample."""


@dataclass(frozen=True)
class HeldLoop:
    """A general policy on a linear plant, sampled every step and held, as plain arrays.

    ``u[k] = policy(t[k], x[k])`` and ``x[k+1] = Phi x[k] + gamma_u u[k] + drive[k]``; the run stops after
    the first state outside ``|x| <= bound``. A policy that is evaluated in another process (the grader's
    stand-in for a student's function, which runs in a sandbox) may define ``run_ahead(loop)``: it is
    given this loop before the first sample, so that it can run the same :meth:`run` where the function
    lives and answer every sample from that run.

    Attributes
    ----------
    t : ndarray, shape (N,)
        The sample times.
    x0 : ndarray, shape (n,)
        The start state.
    Phi, gamma_u : ndarray, shapes (n, n) and (n, m)
        The exact step of the state and of the held input.
    drive : ndarray, shape (N - 1, n)
        What the disturbance adds over each step.
    bound : float
        The largest state magnitude before the run counts as diverged.
    """

    t: np.ndarray
    x0: np.ndarray
    Phi: np.ndarray
    gamma_u: np.ndarray
    drive: np.ndarray
    bound: float

    def run(self, policy: Callable) -> Samples:
        """Run the loop with ``policy`` (the one implementation, in the grader and in its sandbox)."""
        t, Phi, gamma_u, drive, bound = self.t, self.Phi, self.gamma_u, self.drive, self.bound
        n, m = gamma_u.shape
        x = np.empty((t.size, n))
        u = np.zeros((t.size, m))
        x[0] = self.x0
        with np.errstate(over="ignore", invalid="ignore"):
            for k in range(t.size - 1):
                u[k] = _evaluate_policy(policy, t[k], x[k], m)
                x[k + 1] = Phi @ x[k] + gamma_u @ u[k] + drive[k]
                if not all(-bound <= value <= bound for value in x[k + 1].tolist()):  # NaN fails too
                    return Samples(t[: k + 2], x[: k + 2], u[: k + 2], np.zeros((k + 2, 0)))
            u[-1] = _evaluate_policy(policy, t[-1], x[-1], m)
        return Samples(t, x, u, np.zeros((t.size, 0)))


def _sampled(plant: Plant, x0, t, d, policy, bound) -> Samples:
    """Run a general policy on a linear plant: sampled every step and held, the plant stepped exactly."""
    n, m = plant.n, plant.m
    dt = t[1] - t[0]
    if plant.kind is PlantKind.CONTINUOUS:
        G = np.hstack([plant.B, np.eye(n)])
        Phi, early, late = first_order_hold(plant.A, G, dt)
        # the input is held over the step (zero-order hold): use the full integral for it
        gamma_u = early[:, :m] + late[:, :m]
        early_d, late_d = early[:, m:], late[:, m:]
    else:
        Phi, gamma_u, early_d, late_d = plant.A, plant.B, np.eye(n), np.zeros((n, n))
    d = np.asarray(d, dtype=float)
    drive = d[:-1] @ early_d.T + d[1:] @ late_d.T
    # contiguous float arrays: the same layout (and so the same bits) as a copy in another process
    arrays = [np.ascontiguousarray(a, dtype=float) for a in (t, x0, Phi, gamma_u, drive)]
    loop = HeldLoop(*arrays, float(bound))
    if isinstance(policy, RunsAhead):
        policy.run_ahead(loop)
    return loop.run(policy)


def _runge_kutta(plant: Plant, x0, t, d, r, control_law, controller_rate, z0, bound) -> Samples:
    """Classic RK4 on ``xi = (x, z)`` with ``u = control_law(t, x, z, r)``, ``zdot = controller_rate(...)``.

    The plant and the control law are evaluated at every stage; a run stops after the first step whose
    state leaves ``|x| <= bound``.
    """
    n = plant.n
    f = plant.f
    dt = t[1] - t[0]
    nz = z0.size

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
                return Samples(t[:cut], xi[:cut, :n], u, xi[:cut, n:])
        u = np.array([control_law(t[i], xi[i, :n], xi[i, n:], r[i]) for i in range(t.size)])
    return Samples(t, xi[:, :n], u, xi[:, n:])
