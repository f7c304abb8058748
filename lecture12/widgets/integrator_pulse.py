"""Chapter 1: an input pulse into the single integrator (x steps and holds) and the double (x drifts on)."""

from __future__ import annotations

import functools
from typing import TYPE_CHECKING

from lecture12 import plots
from lecture12.models import double_integrator, single_integrator
from lecture12.simulate import Trajectory, pulse, simulate
from lecture12.widgets.params import choice
from lecture12.widgets.scene import Scene

if TYPE_CHECKING:
    from lecture12.widgets.live import Interactive

CHAPTER = 1

#: u = 1 for 1 s <= t < 2 s, 0 otherwise
PULSE = pulse(1.0, 1.0, 2.0)
T_FINAL = 6.0
DT = 0.02
SYSTEMS = {"single": single_integrator, "double": double_integrator}
X_VIEW = (-0.3, 5.0)


def _apply_pulse(t, x):
    return PULSE(t)


@functools.cache
def response(system: str) -> Trajectory:
    """Simulate from rest under the input pulse, for ``system`` "single" or "double" (computed once)."""
    if system not in SYSTEMS:
        raise ValueError(f"system must be one of {sorted(SYSTEMS)}, got {system!r}")
    plant = SYSTEMS[system]()
    return simulate(plant, [0.0] * plant.nstates, T_FINAL, policy=_apply_pulse, dt=DT)


class IntegratorPulse(Scene):
    """Toggle which integrator the pulse drives; the state's response is traced under the input."""

    main_parameter = "system"
    title = f"Input pulse u(t) and the integrator's state over {T_FINAL:g} s"
    params = {
        "system": choice(
            "Model",
            [("single integrator  ẋ = u", "single"), ("double integrator  ẍ = u", "double")],
            "single",
        ),
    }
    figsize = (7.2, 3.4)

    def build(self, figure) -> None:
        """Draw the axes, the static curves and the artists that ``update`` moves."""
        top, bottom = figure.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [1, 2.4]})
        plots.trace_axes(top, t_final=T_FINAL, ylim=(-0.2, 1.3), ylabel="input u(t)")
        top.set_xlabel("")
        plots.trace_axes(bottom, t_final=T_FINAL, ylim=X_VIEW, ylabel="state")
        top.axvspan(PULSE.start, PULSE.stop, color="0.93", zorder=0)
        top.text((PULSE.start + PULSE.stop) / 2, 1.05, "pulse", ha="center", va="bottom", fontsize=8)
        bottom.axvspan(PULSE.start, PULSE.stop, color="0.93", zorder=0)
        (self.input_line,) = top.plot([], [], color=plots.COLORS["input"], lw=2, drawstyle="steps-post")
        (self.other,) = bottom.plot([], [], color="0.75", lw=1.5, label="x(t), the other integrator")
        (self.velocity,) = bottom.plot(
            [], [], color=plots.COLORS["second"], lw=1.3, ls="--", label="velocity ẋ(t), double only"
        )
        (self.position,) = bottom.plot([], [], color=plots.COLORS["state"], lw=2.2, label="position x(t)")
        plots.legend_above(bottom, bbox_to_anchor=(0.0, 0.98), fontsize=8)
        self.dynamic(self.input_line, self.other, self.velocity, self.position)

    def update(self, *, system: str) -> str:
        """Set the artists for these values and return the status line."""
        run = response(system)
        other = response("double" if system == "single" else "single")
        self.input_line.set_data(run.t, run.u[:, 0])
        self.position.set_data(run.t, run.position)
        self.other.set_data(other.t, other.position)
        final = float(run.position[-1])
        if system == "single":
            self.velocity.set_data([], [])
            return (
                "Single integrator: input sets velocity directly. x moves only while the pulse is on, "
                f"then holds at {final:.2f}."
            )
        speed = float(run.x[-1, 1])
        self.velocity.set_data(run.t, run.x[:, 1])
        return (
            "Double integrator: input sets acceleration. After the pulse ends x keeps drifting at "
            f"{speed:.2f} per second (momentum): x({T_FINAL:g} s) = {final:.2f}. Its velocity (dashed) is "
            "exactly the single integrator's x."
        )


def integrator_pulse() -> Interactive:
    """Build the Chapter 1 interactive: ``lecture12.widgets.integrator_pulse()``."""
    from lecture12.widgets.live import Interactive  # the live view needs ipywidgets; the scene does not

    return Interactive(IntegratorPulse())
