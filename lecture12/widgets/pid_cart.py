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
#: |x(T_FINAL)| below this counts as "on the target"
SETTLED = 0.02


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
        "kp": slider("Kp (stiffness)", 2.0, 0.5, 6.0, 0.1),
        "kd": slider("Kd (damping)", 0.5, 0.0, 4.0, 0.1),
        "ki": slider("Ki (integral)", 0.0, 0.0, 2.0, 0.05),
        "wind": slider("Wind", 0.40, -1.0, 1.0, 0.05),
    }

    def build(self, figure) -> None:
        """Draw the axes, the static curves and the artists that ``update`` moves."""
        ax = figure.add_subplot()
        plots.trace_axes(ax, t_final=T_FINAL, ylim=VIEW, ylabel="position x(t)", target=TARGET)
        (self.offset_line,) = ax.plot(
            [0.0, T_FINAL], [np.nan, np.nan], color=plots.COLORS["marginal"], ls=":", lw=1.5,
            label="wind / Kp (the P/PD offset)",
        )  # fmt: skip
        (self.without_integral,) = ax.plot([], [], color="0.75", lw=1.5, label="same gains, Ki = 0")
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
        elif stability == EXPONENTIALLY_STABLE and final <= SETTLED:
            status = (
                f"{stability}; the integral erased the offset wind/K_p = {offset:.2f}: "
                f"|x({T_FINAL:g} s)| = {final:.3f}."
            )
        elif stability == EXPONENTIALLY_STABLE:
            status = (
                f"{stability}; the integral is erasing the offset wind/K_p = {offset:.2f}, still "
                f"|x({T_FINAL:g} s)| = {final:.3f}: raise K_i to finish sooner."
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
