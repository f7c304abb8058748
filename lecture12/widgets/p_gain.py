"""Chapter 2: the proportional gain k on the single integrator, ``x(t) = e^{-kt} x(0)``."""

from __future__ import annotations

import ipywidgets
import numpy as np

from lecture12 import plots
from lecture12.models import single_integrator
from lecture12.simulate import simulate
from lecture12.widgets._base import Interactive

X0 = 1.0
T_FINAL = 5.0


class PGain(Interactive):
    """Slide k: the error curve of ``xdot = -k x`` gets steeper as k grows."""

    main_parameter = "k"

    def build(self, figure) -> None:
        ax = figure.add_subplot()
        ax.axhline(0.0, color=plots.COLORS["target"], ls="--", lw=1, label="target")
        ax.set_xlim(0, T_FINAL)
        ax.set_ylim(-0.05, 1.05)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("x(t)")
        (self.line,) = ax.plot([], [], color=plots.COLORS["state"], lw=2, label="x(t) = e^{-kt} x(0)")
        self.dynamic(self.line)
        ax.legend(loc="upper right")
        self.ax = ax

    def make_controls(self):
        return {
            "k": ipywidgets.FloatSlider(value=0.8, min=0.1, max=5.0, step=0.1, description="gain k"),
        }

    def update(self, *, k: float) -> str:
        trajectory = simulate(single_integrator(), [X0], T_FINAL, policy=[[k]], dt=0.02)
        self.line.set_data(trajectory.t, trajectory.position)
        time_constant = 1.0 / k
        return f"k = {k:.2f}: the error shrinks by e every {time_constant:.2f} s. Larger k = faster decay."


def p_gain() -> PGain:
    """The Chapter 2 interactive: ``lecture12.widgets.p_gain()``."""
    return PGain()
