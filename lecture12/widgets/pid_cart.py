"""Chapter 3: tune a PID cart against a steady wind: ringing (no Kd), damping, the offset wind/Kp, and Ki."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from lecture12 import plots
from lecture12.laws import PID
from lecture12.models import double_integrator
from lecture12.simulate import constant, simulate
from lecture12.stability import EXPONENTIALLY_STABLE, MARGINALLY_STABLE, classify, closed_loop, iss_offset
from lecture12.widgets.params import slider
from lecture12.widgets.scene import Scene

if TYPE_CHECKING:
    from lecture12.widgets.live import Interactive

CHAPTER = 3

X0 = (-1.0, 0.0)
TARGET = 0.0
T_FINAL = 20.0
DT = 0.02
VIEW = (-1.6, 1.6)
BOUND = 1e3
#: the cart counts as "on the target" when |x| stays below this over the last period of its slowest swing
SETTLED = 0.02
#: a root whose imaginary part is below this (relative to its size) is counted as real
REAL_TOL = 1e-6


def loop_matrix(kp: float, kd: float, ki: float) -> np.ndarray:
    """Return the closed-loop matrix the status classifies.

    With ``ki = 0`` the integral never reaches the cart, so the loop is the PD loop ``[[0, 1], [-Kp, -Kd]]``
    on ``[x, xdot]``. Otherwise the integral ``I`` (``dI/dt = x``) is a third state and the loop is
    ``closed_loop`` of the augmented plant under ``K = [Kp, Kd, Ki]``.
    """
    if ki == 0:
        plant = double_integrator()
        return closed_loop(plant.A, plant.B, [[kp, kd]])
    A = [[0.0, 1.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]
    B = [[0.0], [1.0], [0.0]]
    return closed_loop(A, B, [[kp, kd, ki]])


def loop_roots(kp: float, kd: float, ki: float) -> np.ndarray:
    """Return the closed loop's eigenvalues, the slowest (largest real part) first."""
    roots = np.linalg.eigvals(loop_matrix(kp, kd, ki))
    return roots[np.argsort(-roots.real, kind="stable")]


def _is_real(root: complex) -> bool:
    return abs(root.imag) <= REAL_TOL * max(1.0, abs(root))


def last_period(roots: np.ndarray) -> float:
    """Return the window the "on the target" verdict looks at, in seconds.

    If the slowest root swings, one period ``2 pi / |Im s|`` of it, so a cart that still swings is seen at
    both ends of its swing; if the slowest root is real (a creep that only shrinks), one time constant
    ``1 / |Re s|`` of it. Never longer than half the run.
    """
    slowest = roots[0]
    window = 1.0 / max(abs(slowest.real), 1e-12) if _is_real(slowest) else 2 * np.pi / abs(slowest.imag)
    return float(min(window, T_FINAL / 2))


def _moves(kp: float, kd: float, ki: float) -> dict[str, tuple[float, float, float]]:
    """Return the gains after one slider step of K_i or K_d either way, within the sliders' ranges."""
    ki_step, kd_step = PIDCart.params["ki"], PIDCart.params["kd"]
    moves = {
        "raise K_i": (kp, kd, ki + ki_step.step),
        "lower K_i": (kp, kd, ki - ki_step.step),
        "raise K_d": (kp, kd + kd_step.step, ki),
        "lower K_d": (kp, kd - kd_step.step, ki),
    }
    limits = {1: kd_step, 2: ki_step}
    return {
        name: gains
        for name, gains in moves.items()
        if all(limits[i].min - 1e-9 <= gains[i] <= limits[i].max + 1e-9 for i in limits) and gains[2] > 1e-12
    }


def speed_advice(kp: float, kd: float, ki: float) -> str:
    """Return what to move to make a stable PID loop settle sooner, read off its roots.

    The slowest root sets how soon the cart arrives. If it is real, it is the integral's creep onto the
    target and more ``K_i`` speeds it; if it is a swinging pair, more ``K_i`` pushes the pair toward the
    axis, and less ``K_i`` (or a better ``K_d``) is what speeds it. Only moves of one slider step that
    really make the slowest root faster are advised; when none does, the status says so.
    """
    slowest = loop_roots(kp, kd, ki)[0]
    if _is_real(slowest):
        described = f"the slowest root s = {slowest.real:.2f} is real, the integral's creep onto the target"
        order = ["raise K_i", "raise K_d", "lower K_d"]
    else:
        described = (
            f"the slowest roots {slowest.real:.2f} ± {abs(slowest.imag):.2f}i are a swinging pair, "
            "which more K_i would push toward the axis"
        )
        order = ["lower K_i", "raise K_d", "lower K_d"]
    moves = _moves(kp, kd, ki)
    helps = [name for name in order if name in moves and loop_roots(*moves[name])[0].real < slowest.real]
    if not helps:
        return f"{described}; one step of K_i or K_d no longer speeds it."
    return f"{described}: {' or '.join(helps[:2])} to finish sooner."


def run(kp: float, kd: float, ki: float, wind: float):
    """Simulate the cart under ``u = -Kp x - Kd xdot - Ki I``, the wind a constant push on the input."""
    return simulate(
        double_integrator(),
        X0,
        T_FINAL,
        policy=PID(kp=kp, kd=kd, ki=ki),
        disturbance=constant(wind),
        dt=DT,
        bound=BOUND,
    )


class PIDCart(Scene):
    """A double-integrator cart from x = -1 toward the target 0, a constant wind pushing it right."""

    main_parameter = "kd"
    title = f"Cart position over {T_FINAL:g} s from x = -1 toward the target 0 under PID, against a wind"
    params = {
        "kp": slider("Kp (stiffness)", 2.0, 0.5, 6.0, 0.1, units="N/m"),
        "kd": slider("Kd (damping)", 0.5, 0.0, 4.0, 0.1, units="N·s/m"),
        "ki": slider("Ki (integral)", 0.0, 0.0, 2.0, 0.05, units="N/(m·s)"),
        "wind": slider("Wind", 0.40, -1.0, 1.0, 0.05, units="N"),
    }

    def build(self, figure) -> None:
        """Draw the axes, the static curves and the artists that ``update`` moves."""
        ax = figure.add_subplot()
        plots.trace_axes(ax, t_final=T_FINAL, ylim=VIEW, ylabel="position x(t) [m]", target=TARGET)
        (self.offset_line,) = ax.plot(
            [0.0, T_FINAL], [np.nan, np.nan], color=plots.COLORS["marginal"], ls=":", lw=1.5,
            label="wind / Kp (the P/PD offset)",
        )  # fmt: skip
        (self.without_integral,) = ax.plot(
            [], [], color=plots.COLORS["reference"], lw=1.5, label="same gains, Ki = 0 (drawn when Ki > 0)"
        )
        (self.line,) = ax.plot([], [], color=plots.COLORS["state"], lw=2, label="cart position")
        plots.legend_above(ax)
        self.dynamic(self.offset_line, self.without_integral, self.line)

    def update(self, *, kp: float, kd: float, ki: float, wind: float) -> str:
        """Set the artists for these values and return the status line."""
        trajectory = run(kp, kd, ki, wind)
        self.line.set_data(trajectory.t, trajectory.position)
        offset = iss_offset(wind, kp)
        self.offset_line.set_ydata([offset, offset])
        if ki == 0:
            self.without_integral.set_data([], [])
        else:
            reference = run(kp, kd, 0.0, wind)
            self.without_integral.set_data(reference.t, reference.position)

        stability = classify(loop_matrix(kp, kd, ki))
        final = abs(float(trajectory.position[-1]) - TARGET)
        if ki != 0 and stability == EXPONENTIALLY_STABLE:
            window = last_period(loop_roots(kp, kd, ki))
            tail = trajectory.t >= T_FINAL - window - 1e-9
            swing = float(np.abs(trajectory.position[tail] - TARGET).max())
        if ki == 0 and stability == MARGINALLY_STABLE:
            status = (
                f"{stability}: with K_d = 0 nothing damps it, so it rings forever around the offset "
                f"wind/K_p = {offset:.2f}. Raise K_d."
            )
        elif ki == 0:
            status = (
                f"{stability}; it settles at the steady offset wind/K_p = {offset:.2f}. "
                "Try K_d = 0 first (rings), then raise it. Then raise K_i to erase the offset."
            )
        elif stability == EXPONENTIALLY_STABLE and swing <= SETTLED:
            status = (
                f"{stability}; the integral erased the offset wind/K_p = {offset:.2f}: "
                f"|x({T_FINAL:g} s)| = {final:.3f}, and |x| ≤ {swing:.3f} over the last {window:.1f} s."
            )
        elif stability == EXPONENTIALLY_STABLE:
            status = (
                f"{stability}; the integral is erasing the offset wind/K_p = {offset:.2f}, but |x| still "
                f"reaches {swing:.3f} in the last {window:.1f} s; {speed_advice(kp, kd, ki)}"
            )
        elif stability == MARGINALLY_STABLE:
            status = (
                f"{stability}: K_p K_d = K_i exactly, the edge where the integral's push just balances the "
                "damping, so it rings forever. Lower K_i or raise K_d."
            )
        else:
            status = (
                f"{stability}: K_i = {ki:.2f} is too strong for this damping "
                "(with the integral the loop is s³ + K_d s² + K_p s + K_i, and Routh-Hurwitz asks "
                "K_p K_d > K_i: Chapter 5). Lower K_i or raise K_d."
            )
        if trajectory.diverged:
            return f"{status} ({trajectory.message})"
        left = plots.time_leaving_view(trajectory.t, trajectory.position, VIEW)
        if left is not None:
            return f"{status} (the trace leaves the view at t = {left:.1f} s)"
        return status


def pid_cart() -> Interactive:
    """Build the Chapter 3 interactive: ``lecture12.widgets.pid_cart()``."""
    from lecture12.widgets.live import Interactive  # the live view needs ipywidgets; the scene does not

    return Interactive(PIDCart())
