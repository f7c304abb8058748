"""Chapter 4: the flavours of stability on ``xddot = -x - c xdot``, released from the same nudge."""

from __future__ import annotations

from typing import TYPE_CHECKING

from lecture12 import plots
from lecture12.laws import StateFeedback
from lecture12.models import double_integrator
from lecture12.simulate import simulate
from lecture12.stability import EXPONENTIALLY_STABLE, MARGINALLY_STABLE, classify, closed_loop
from lecture12.widgets.params import slider
from lecture12.widgets.scene import Scene

if TYPE_CHECKING:
    from lecture12.widgets.live import Interactive

CHAPTER = 4

#: the nudge: displaced by 1, at rest
X0 = (1.0, 0.0)
T_FINAL = 20.0
DT = 0.02
VIEW = (-2.0, 2.0)
BOUND = 1e3
#: the faint curves: one of each flavour
REFERENCES = (
    (-0.1, "c = -0.1: unstable", "unstable"),
    (0.0, "c = 0: stable only", "marginal"),
    (2.0, "c = 2: exponentially stable", "input"),
)
#: and their line styles: the flavours differ by more than colour (WCAG 1.4.1)
REFERENCE_STYLES = ("-.", ":", "--")


def damped_loop(damping: float):
    """``u = -x - c xdot`` on the double integrator, so ``xddot = -x - c xdot``."""
    return StateFeedback([[1.0, damping]])


def loop_matrix(damping: float):
    """Return the closed-loop matrix ``[[0, 1], [-1, -c]]`` of ``xddot = -x - c xdot``."""
    plant = double_integrator()
    return closed_loop(plant.A, plant.B, damped_loop(damping).K)


def release(damping: float):
    """Simulate the release from the nudge ``X0`` with damping c."""
    return simulate(double_integrator(), X0, T_FINAL, policy=damped_loop(damping), dt=DT, bound=BOUND)


class StabilityFlavours(Scene):
    """Slide the damping c through negative (runs away), zero (oscillates) and positive (comes home)."""

    main_parameter = "damping"
    title = f"x(t) of xddot = -x - c xdot over {T_FINAL:g} s from a nudge, beside one run of each flavour"
    params = {"damping": slider("Damping", 0.60, -0.5, 2.0, 0.05)}

    def build(self, figure) -> None:
        """Draw the axes, the static curves and the artists that ``update`` moves."""
        ax = figure.add_subplot()
        plots.trace_axes(ax, t_final=T_FINAL, ylim=VIEW, ylabel="x(t)", target=0.0)
        handles = []
        for (damping, label, color), style in zip(REFERENCES, REFERENCE_STYLES, strict=True):
            reference = release(damping)
            handles += ax.plot(
                reference.t, reference.position, color=plots.COLORS[color], ls=style, lw=1.2, label=label
            )
        (self.line,) = ax.plot([], [], color=plots.COLORS["state"], lw=2.2, label="your damping")
        plots.legend_above(ax, handles=[*handles, self.line])
        self.dynamic(self.line)

    def update(self, *, damping: float) -> str:
        """Set the artists for these values and return the status line."""
        run = release(damping)
        self.line.set_data(run.t, run.position)
        stability = classify(loop_matrix(damping))
        start = (X0[0] ** 2 + X0[1] ** 2) / 2
        end = float((run.x[-1] ** 2).sum() / 2)
        energy = f"energy (x² + ẋ²)/2 went {start:.2g} → {end:.2g} by t = {run.t[-1]:.0f} s"
        head = f"{stability} (c = {damping:.2f})"
        if stability == MARGINALLY_STABLE:
            return f"{head}: zero damping, stable only: it oscillates forever, never settles; {energy}."
        if stability == EXPONENTIALLY_STABLE:
            how = "it slides home without a swing" if damping >= 2.0 else "the swings die out"
            return f"{head}: positive damping drains energy, {how}; {energy}."
        left = plots.time_leaving_view(run.t, run.position, VIEW)
        where = f" (leaves the view at t = {left:.1f} s)" if left is not None else ""
        cut = f"; {run.message}" if run.diverged else ""
        return f"{head}: negative damping pumps energy in, it blows up{where}; {energy}{cut}."


def stability_flavours() -> Interactive:
    """Build the Chapter 4 interactive: ``lecture12.widgets.stability_flavours()``."""
    from lecture12.widgets.live import Interactive  # the live view needs ipywidgets; the scene does not

    return Interactive(StabilityFlavours())
