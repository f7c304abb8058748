"""Chapter 0: a feedback law holds a cart on a target against a steady push; without it, the cart drifts."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from lecture12 import plots
from lecture12.laws import StateFeedback
from lecture12.models import double_integrator
from lecture12.simulate import constant, simulate
from lecture12.stability import iss_offset
from lecture12.widgets.params import checkbox, slider
from lecture12.widgets.scene import Scene

if TYPE_CHECKING:
    from lecture12.widgets.live import Interactive

CHAPTER = 0

TARGET = 1.0
X0 = (0.0, 0.0)
T_FINAL = 8.0
DT = 0.02
#: the PD law u = -KP (x - TARGET) - KD xdot (critically damped, a little under)
KP = 10.0
KD = 6.0
VIEW = (-0.5, 2.5)


class FeedbackCart(Scene):
    """A double-integrator cart pushed by a constant disturbance, with and without PD feedback."""

    main_parameter = "disturbance"
    title = f"Cart position over {T_FINAL:g} s under a steady push, the target at {TARGET:g}"
    params = {
        "disturbance": slider("Disturbance", 0.40, 0.0, 1.5, 0.05, units="N"),
        "feedback": checkbox("feedback on", True),
    }
    figsize = (7.2, 3.4)

    def build(self, figure) -> None:
        """Draw the axes, the static curves and the artists that ``update`` moves."""
        trace, track = figure.subplots(2, 1, gridspec_kw={"height_ratios": [4, 1]})
        plots.trace_axes(trace, t_final=T_FINAL, ylim=VIEW, ylabel="position x(t) [m]", target=TARGET)
        (self.other,) = trace.plot(
            [], [], color=plots.COLORS["reference"], lw=1.5, label="with feedback flipped"
        )
        (self.line,) = trace.plot([], [], color=plots.COLORS["state"], lw=2.2, label="cart position")
        plots.legend_above(trace)
        self.cart = plots.cart_track(track, xlim=VIEW, target=TARGET)
        self.off_track = track.text(0.99, 0.5, "", transform=track.transAxes, ha="right", va="center")
        self.dynamic(self.other, self.line, self.cart, self.off_track)
        self.trace = trace

    @staticmethod
    def trajectory(disturbance: float, feedback: bool):
        """Simulate the run shown for these settings (the tests recompute it the same way)."""
        policy = StateFeedback([[KP, KD]], x_e=[TARGET, 0.0]) if feedback else None
        return simulate(
            double_integrator(), X0, T_FINAL, policy=policy, disturbance=constant(disturbance), dt=DT
        )

    def update(self, *, disturbance: float, feedback: bool) -> str:
        """Set the artists for these values and return the status line."""
        run = self.trajectory(disturbance, feedback)
        other = self.trajectory(disturbance, not feedback)
        self.line.set_data(run.t, run.position)
        self.other.set_data(other.t, other.position)
        final = float(run.position[-1])
        low, high = VIEW
        if low <= final <= high:
            self.cart.set_data([final], [0.0])
            self.off_track.set_text("")
        else:
            self.cart.set_data([], [])
            self.off_track.set_text("cart off the track →" if final > high else "← cart off the track")
        error = abs(final - TARGET)
        if feedback:
            offset = iss_offset(disturbance, KP)
            if abs(error - offset) < 5e-4:  # one offset, one number
                return (
                    f"Feedback on: settled {offset:.3f} m from the target despite the push: the steady "
                    f"offset push / K_p = {disturbance:.2f} / {KP:g}."
                )
            return (
                f"Feedback on: {error:.3f} m from the target at t = {T_FINAL:g} s, settling toward the "
                f"steady offset push / K_p = {offset:.3f} m."
            )
        left = plots.time_leaving_view(run.t, run.position, VIEW)
        if left is not None:
            return f"Feedback off: drifting away: no feedback (the cart left the view at t = {left:.1f} s)."
        if np.ptp(run.position) > 1e-9:
            return f"Feedback off: drifting away: no feedback ({error:.2f} from the target and moving)."
        return f"Feedback off: no push, so it stays {error:.2f} from the target, but nothing pulls it home."


def feedback_cart() -> Interactive:
    """Build the Chapter 0 interactive: ``lecture12.widgets.feedback_cart()``."""
    from lecture12.widgets.live import Interactive  # the live view needs ipywidgets; the scene does not

    return Interactive(FeedbackCart())
