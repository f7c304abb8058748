"""Chapter 7: one Q/R slider reshapes the LQR response of the double-integrator cart.

The cost is ``J = integral of (x'Qx + u'Ru) dt`` with ``Q = diag(Q/R, 0)`` (the position error
only) and ``R = 1``; the optimal law is ``u = -K x`` with ``K = R^-1 B'P``. A large ratio makes error
expensive (fast, large input); a small one makes effort expensive (slow, gentle input). The closed-loop
poles of ``A - B K`` move on the right.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from lecture12 import plots
from lecture12.laws import StateFeedback, lqr
from lecture12.models import double_integrator
from lecture12.simulate import simulate
from lecture12.widgets.params import log_slider
from lecture12.widgets.scene import Scene

if TYPE_CHECKING:
    from lecture12.widgets.live import Interactive

CHAPTER = 7

X0 = (1.0, 0.0)
T_FINAL = 12.0
DT = 0.02
#: the slider's range, as powers of ten
LOG_RANGE = (-2.0, 2.0)
#: below / above these ratios the verdict is "gentle" / "aggressive"
GENTLE_BELOW = 0.3
AGGRESSIVE_ABOVE = 10.0

POSITION_LIMITS = (-0.25, 1.1)
EFFORT_LIMITS = (-10.5, 2.5)
POLE_VIEW = ((-2.6, 0.6), (-2.6, 2.6))


def weights(ratio: float) -> tuple[np.ndarray, np.ndarray]:
    """Return the LQR weights for a Q/R ratio: ``Q = diag(ratio, 0)`` (the position error only), ``R = 1``."""
    return np.diag([ratio, 0.0]), np.eye(1)


class LQRTradeoff(Scene):
    """Slide Q/R on a log scale: position, control effort and closed-loop poles together."""

    main_parameter = "ratio"
    title = f"LQR cart from x = 1: position and effort over {T_FINAL:g} s, and the closed-loop poles"
    params = {"ratio": log_slider("Q/R ratio", 2.0, LOG_RANGE[0], LOG_RANGE[1], 0.05)}
    figsize = (7.2, 3.6)

    def build(self, figure) -> None:
        """Draw the axes, the static curves and the artists that ``update`` moves."""
        self.plant = double_integrator()
        grid = figure.add_gridspec(2, 2, width_ratios=[1.7, 1.0])
        position = figure.add_subplot(grid[0, 0])
        effort = figure.add_subplot(grid[1, 0], sharex=position)
        poles = figure.add_subplot(grid[:, 1])

        position.axhline(0.0, color=plots.COLORS["target"], ls="--", lw=1)
        (self.position_line,) = position.plot([], [], color=plots.COLORS["state"], lw=2)
        position.set_ylim(*POSITION_LIMITS)
        position.set_ylabel("position x(t) [m]")
        position.tick_params(labelbottom=False)

        effort.axhline(0.0, color="0.6", lw=0.8)
        (self.effort_line,) = effort.plot([], [], color=plots.COLORS["input"], lw=2)
        effort.set_xlim(0, T_FINAL)
        effort.set_ylim(*EFFORT_LIMITS)
        effort.set_xlabel("t [s]")
        effort.set_ylabel("effort u(t) [N]")

        plots.complex_plane(poles, extent=3.0)
        poles.set_xlim(*POLE_VIEW[0])
        poles.set_ylim(*POLE_VIEW[1])
        poles.set_aspect("auto")
        # where the poles travel over the whole slider range, drawn once
        locus = np.concatenate(
            [lqr(self.plant.A, self.plant.B, *weights(r))[2] for r in np.logspace(*LOG_RANGE, 41)]
        )
        poles.plot(locus.real, locus.imag, ".", color="0.6", ms=3)
        self.pole_dots = plots.pole_markers(poles, color=plots.COLORS["state"])
        poles.set_title("poles of A − BK*\n(grey: over the whole range)", fontsize=plots.SMALL_FONT)
        self.dynamic(self.position_line, self.effort_line, self.pole_dots)

    def update(self, *, ratio: float) -> str:
        """Set the artists for these values and return the status line."""
        Q, R = weights(ratio)
        K, _, eigenvalues = lqr(self.plant.A, self.plant.B, Q, R)
        trajectory = simulate(self.plant, X0, T_FINAL, policy=StateFeedback(K), dt=DT)
        self.position_line.set_data(trajectory.t, trajectory.position)
        self.effort_line.set_data(trajectory.t, trajectory.u[:, 0])
        self.pole_dots.set_offsets(np.column_stack([eigenvalues.real, eigenvalues.imag]))

        peak = float(np.abs(trajectory.u).max())
        slowest = 1.0 / float(-eigenvalues.real.max())
        gain = f"K = [{K[0, 0]:.2f}, {K[0, 1]:.2f}]"
        if ratio < GENTLE_BELOW:
            verdict = "Expensive effort (large R): slow, gentle, small input."
        elif ratio > AGGRESSIVE_ABOVE:
            verdict = "Expensive error, cheap control (large Q): fast, aggressive, large input."
        else:
            verdict = "Balanced: moderate speed, moderate effort."
        text = f"{verdict} {gain}, peak |u| = {peak:.2f}, slowest time constant {slowest:.2f} s."
        if trajectory.u.min() < EFFORT_LIMITS[0] or trajectory.u.max() > EFFORT_LIMITS[1]:
            text += " (The effort leaves the view.)"
        return text


def lqr_tradeoff() -> Interactive:
    """Build the Chapter 7 interactive: ``lecture12.widgets.lqr_tradeoff()``."""
    from lecture12.widgets.live import Interactive  # the live view needs ipywidgets; the scene does not

    return Interactive(LQRTradeoff())
