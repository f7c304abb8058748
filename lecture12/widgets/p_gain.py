"""Chapter 2: the proportional gain k on the single integrator, ``x(t) = e^{-kt} x(0)``."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from lecture12 import plots
from lecture12.models import single_integrator
from lecture12.simulate import simulate
from lecture12.widgets.params import slider
from lecture12.widgets.scene import Scene

if TYPE_CHECKING:
    from lecture12.widgets.live import Interactive

CHAPTER = 2

X0 = 1.0
T_FINAL = 5.0
DT = 0.02


class PGain(Scene):
    """Slide k: the error curve of ``xdot = -k x`` gets steeper as k grows."""

    main_parameter = "k"
    title = f"Error x(t) of xdot = -k x from x(0) = 1 over {T_FINAL:g} s"
    params = {"k": slider("Gain k", 0.8, 0.1, 5.0, 0.1, units="1/s")}

    def build(self, figure) -> None:
        """Draw the axes, the static curves and the artists that ``update`` moves."""
        ax = figure.add_subplot()
        plots.trace_axes(ax, t_final=T_FINAL, ylim=(-0.05, 1.05), ylabel="error x(t)", target=0.0)
        (self.line,) = ax.plot([], [], color=plots.COLORS["state"], lw=2, label=r"$x(t) = e^{-kt}\,x(0)$")
        # one time constant 1/k: the error is down to x(0)/e
        (self.time_constant,) = ax.plot(
            [],
            [],
            color=plots.COLORS["second"],
            marker="o",
            markevery=[1],
            ls=":",
            lw=1.2,
            label=r"$t = 1/k$: $x = x(0)/e$",
        )
        plots.legend_above(ax)
        self.dynamic(self.line, self.time_constant)
        self.ax = ax

    @staticmethod
    def trajectory(k: float):
        """Simulate the run shown for gain k (the tests recompute it the same way)."""
        return simulate(single_integrator(), [X0], T_FINAL, policy=[[k]], dt=DT)

    def update(self, *, k: float) -> str:
        """Set the artists for these values and return the status line."""
        trajectory = self.trajectory(k)
        self.line.set_data(trajectory.t, trajectory.position)
        time_constant = 1.0 / k
        level = X0 / np.e
        if time_constant <= T_FINAL:
            self.time_constant.set_data([time_constant, time_constant, 0.0], [0.0, level, level])
            where = f"the error shrinks by e every {time_constant:.2f} s"
        else:
            self.time_constant.set_data([], [])
            where = f"one time constant is {time_constant:.1f} s, past the end of the plot: it crawls home"
        return f"k = {k:.2f}: {where}. Larger k = faster decay toward the target."


def p_gain() -> Interactive:
    """Build the Chapter 2 interactive: ``lecture12.widgets.p_gain()``."""
    from lecture12.widgets.live import Interactive  # the live view needs ipywidgets; the scene does not

    return Interactive(PGain())
