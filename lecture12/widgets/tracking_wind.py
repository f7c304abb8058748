"""Chapter 6: a cart chasing a moving sine under wind, with PD on the error plus feedforward.

``u = -Kp (x - x_d) - Kd (xdot - xdot_d) + xddot_d`` on the double integrator, with a constant wind force.
With the feedforward the error obeys ``e'' + Kd e' + Kp e = wind``: it settles to the steady offset
``wind / Kp``. Without it the reference's own acceleration drives the error too, and the cart lags.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from lecture12 import plots
from lecture12.laws import PID
from lecture12.models import double_integrator
from lecture12.simulate import constant, simulate, sine
from lecture12.stability import iss_offset
from lecture12.widgets.params import checkbox, slider
from lecture12.widgets.scene import Scene

if TYPE_CHECKING:
    from lecture12.widgets.live import Interactive

CHAPTER = 6

KP = 4.0
KD = 4.0
AMPLITUDE = 1.0
OMEGA = 1.0
T_FINAL = 15.0
DT = 0.02
X0 = (0.0, 0.0)
#: the error is summarized after the start-up transient, over the last full period of the sine
SUMMARY_WINDOW = 2 * np.pi / OMEGA

POSITION_LIMITS = (-1.7, 1.7)
ERROR_LIMITS = (-0.45, 0.75)


class TrackingWind(Scene):
    """Wind and a feedforward toggle: the cart tracks ``x_d(t) = sin t``, or lags behind it."""

    main_parameter = "wind"
    title = f"Cart tracking the target x_d(t) = sin t over {T_FINAL:g} s under wind, and its error"
    params = {
        "wind": slider("Wind", 0.4, 0.0, 1.5, 0.05, units="N"),
        "feedforward": checkbox("feedforward ẍ_d", True),
    }
    figsize = (7.2, 3.6)

    def build(self, figure) -> None:
        """Draw the axes, the static curves and the artists that ``update`` moves."""
        self.plant = double_integrator()
        self.reference = sine(amplitude=AMPLITUDE, omega=OMEGA)
        track, error = figure.subplots(2, 1, sharex=True, height_ratios=[3, 2])
        t = np.linspace(0.0, T_FINAL, 301)
        track.plot(
            t, self.reference.sample(t)[:, 0], ls="--", color=plots.COLORS["target"], label="target x_d(t)"
        )
        (self.cart_line,) = track.plot([], [], color=plots.COLORS["state"], lw=2, label="cart x(t)")
        (self.cart,) = track.plot([], [], marker="s", ms=9, ls="none", color=plots.COLORS["state"])
        track.set_ylim(*POSITION_LIMITS)
        track.set_ylabel("position [m]")
        error.axhline(0.0, color=plots.COLORS["target"], lw=0.8)
        (self.offset_line,) = error.plot(
            [0, T_FINAL], [0, 0], ls=":", color=plots.COLORS["marginal"], label="steady offset wind / Kp"
        )
        (self.error_line,) = error.plot([], [], color=plots.COLORS["unstable"], lw=1.5, label="error x − x_d")
        window = error.axvspan(T_FINAL - SUMMARY_WINDOW, T_FINAL, color="0.93", zorder=0, label="last period")
        error.set_xlim(0, T_FINAL * 1.02)  # room for the cart's marker at the end
        error.set_ylim(*ERROR_LIMITS)
        error.set_xlabel("t [s]")
        error.set_ylabel("error [m]")
        # one legend above the plots: the blitted curves would be drawn over a legend inside the axes
        handles = [*track.get_lines()[:2], self.error_line, self.offset_line, window]
        track.legend(
            handles=handles,
            loc="lower center",
            bbox_to_anchor=(0.5, 1.0),
            ncol=3,
            fontsize=plots.SMALL_FONT,
            frameon=False,
        )
        self.dynamic(self.cart_line, self.cart, self.offset_line, self.error_line)

    def run(self, wind: float, feedforward: bool):
        """Simulate the closed loop shown for these settings (the tests recompute it independently)."""
        return simulate(
            self.plant,
            X0,
            T_FINAL,
            policy=PID(kp=KP, kd=KD, feedforward=bool(feedforward)),
            reference=self.reference,
            disturbance=constant(wind),
            dt=DT,
        )

    def update(self, *, wind: float, feedforward: bool) -> str:
        """Set the artists for these values and return the status line."""
        trajectory = self.run(wind, feedforward)
        t = trajectory.t
        error = trajectory.position - self.reference.sample(t)[:, 0]
        self.cart_line.set_data(t, trajectory.position)
        self.cart.set_data([t[-1]], [trajectory.position[-1]])
        offset = iss_offset(wind, KP)
        self.offset_line.set_ydata([offset, offset])
        self.error_line.set_data(t, error)

        window = t >= T_FINAL - SUMMARY_WINDOW - 1e-9
        rms = float(np.sqrt(np.mean(error[window] ** 2)))
        peak = float(np.abs(error[window]).max())
        mean = float(np.mean(error[window]))
        text = (
            f"Tracking a moving target. Over the last period: RMS error {rms:.3f}, peak {peak:.3f}, "
            f"mean {_signed(mean)} (steady offset wind / Kp = {offset:.3f})."
        )
        if not feedforward:
            text += " Feedforward off: the cart lags behind the target."
        if error.min() < ERROR_LIMITS[0] or error.max() > ERROR_LIMITS[1]:
            text += " (The error leaves the view.)"
        return text


def _signed(value: float) -> str:
    return f"{round(value, 3) + 0.0:+.3f}"  # + 0.0 turns a rounded -0.0 into 0.0


def tracking_wind() -> Interactive:
    """Build the Chapter 6 interactive: ``lecture12.widgets.tracking_wind()``."""
    from lecture12.widgets.live import Interactive  # the live view needs ipywidgets; the scene does not

    return Interactive(TrackingWind())
