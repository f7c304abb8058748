"""Chapter 9: an LQR designed on the hover linearization, flown on the nonlinear planar quadrotor.

``linearize`` gives ``A, B`` at hover (horizontal acceleration ``-g theta``, vertical ``extra thrust / m``);
``lqr`` gives ``K``. The nonlinear drone flies ``u = u_e - K (x - x_e)`` from an initial tilt, and so does
the linear model. For small tilts the two agree; as the tilt grows they part (the linear model never loses
altitude), and far from hover the real drone sinks into the ground.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import control
import numpy as np
from matplotlib.collections import LineCollection

from lecture12 import plots
from lecture12.laws import StateFeedback, lqr
from lecture12.linearize import linearize
from lecture12.models import PlanarQuadrotor
from lecture12.simulate import Trajectory, simulate
from lecture12.widgets.params import slider
from lecture12.widgets.scene import Scene

if TYPE_CHECKING:
    from lecture12.widgets.live import Interactive

CHAPTER = 9

T_FINAL = 4.0
DT = 0.05
#: LQR weights: every state alike; torque is made expensive so the attitude loop is not instantaneous
Q = np.eye(6)
R = np.diag([1.0, 100.0])
#: the drone hovers this far above the ground, m
HOVER_HEIGHT = 1.0
#: every how many samples a body pose is drawn, and the half-span of the drawn body, m
POSE_EVERY = 10
ARM = 0.15

THETA_LIMITS = (-62.0, 160.0)
PATH_VIEW = ((-3.0, 0.6), (-1.25, 0.55))


class QuadrotorHover(Scene):
    """The initial tilt: nonlinear flight against the linear prediction, same LQR gain."""

    main_parameter = "tilt"
    title = (
        f"Planar quadrotor under LQR from an initial tilt: tilt over {T_FINAL:g} s and flight path, "
        "nonlinear against linear"
    )
    params = {"tilt": slider("tilt [deg]", 20.0, 0.0, 150.0, 5.0)}
    figsize = (7.2, 3.4)

    def build(self, figure) -> None:
        """Draw the axes, the static curves and the artists that ``update`` moves."""
        self.drone = PlanarQuadrotor()
        self.x_e, self.u_e = self.drone.hover
        self.A, self.B = linearize(self.drone.f, self.x_e, self.u_e)
        self.K, _, _ = lqr(self.A, self.B, Q, R)
        self.linear_model = control.ss(self.A, self.B, np.eye(6), np.zeros((6, 2)))
        # The linear closed loop obeys superposition: its response is proportional to the initial state.
        # One run from a tilt of 1 rad, scaled, is its prediction for every tilt (the nonlinear drone has
        # no such shortcut, which is the point of this chapter).
        unit_tilt = np.zeros(6)
        unit_tilt[2] = 1.0
        self.linear_unit = simulate(
            self.linear_model, unit_tilt, T_FINAL, policy=StateFeedback(self.K), dt=DT
        )

        angle, path = figure.subplots(1, 2, width_ratios=[1.0, 1.3])
        angle.axhline(0.0, color="0.6", lw=0.8)
        (self.theta_nonlinear,) = angle.plot(
            [], [], color=plots.COLORS["state"], lw=2, label="nonlinear drone"
        )
        (self.theta_linear,) = angle.plot(
            [], [], "--", color=plots.COLORS["prediction"], lw=2, label="linear model"
        )
        angle.set_xlim(0, T_FINAL)
        angle.set_ylim(*THETA_LIMITS)
        angle.set_xlabel("t [s]")
        angle.set_ylabel("tilt θ(t) [deg]")

        path.axhspan(PATH_VIEW[1][0] - 1, -HOVER_HEIGHT, color="#e9dcc9", zorder=0)
        path.axhline(-HOVER_HEIGHT, color="#8b6d4a", lw=1.5)
        path.text(PATH_VIEW[0][0] + 0.08, -HOVER_HEIGHT - 0.17, "ground", fontsize=8, color="#6b4f2f")
        path.plot([0], [0], "+", color=plots.COLORS["target"], ms=12, mew=1.5)
        (self.path_nonlinear,) = path.plot([], [], color=plots.COLORS["state"], lw=2)
        (self.path_linear,) = path.plot([], [], "--", color=plots.COLORS["prediction"], lw=2)
        self.bodies = LineCollection([], colors=plots.COLORS["state"], linewidths=3)
        path.add_collection(self.bodies)
        (self.crash_marker,) = path.plot([], [], "X", color=plots.COLORS["unstable"], ms=11, label="crash")
        path.set_xlim(*PATH_VIEW[0])
        path.set_ylim(*PATH_VIEW[1])
        path.set_aspect("equal", adjustable="box")
        path.set_xlabel("x [m]")
        path.set_ylabel("z [m] (0 = hover)")
        figure.legend(loc="outside upper center", ncol=3, fontsize=8, frameon=False)
        self.dynamic(
            self.theta_nonlinear,
            self.theta_linear,
            self.path_nonlinear,
            self.path_linear,
            self.bodies,
            self.crash_marker,
        )

    def initial_state(self, tilt: float) -> np.ndarray:
        """Return the hover state tilted by ``tilt`` degrees."""
        x0 = self.x_e.copy()
        x0[2] = np.radians(tilt)
        return x0

    def fly(self, tilt: float):
        """Fly the nonlinear drone and the linear prediction, under the same gain, from the same tilt."""
        x0 = self.initial_state(tilt)
        nonlinear = simulate(
            self.drone, x0, T_FINAL, policy=StateFeedback(self.K, self.x_e, self.u_e), dt=DT, bound=1e3
        )
        linear = Trajectory(self.linear_unit.t, self.linear_unit.x * x0[2], self.linear_unit.u * x0[2])
        return nonlinear, linear

    def update(self, *, tilt: float) -> str:
        """Set the artists for these values and return the status line."""
        nonlinear, linear = self.fly(tilt)
        below = np.flatnonzero(nonlinear.x[:, 1] < -HOVER_HEIGHT)
        crash = int(below[0]) if below.size else None
        shown = nonlinear.t.size if crash is None else crash + 1
        t, x = nonlinear.t[:shown], nonlinear.x[:shown]
        self.theta_nonlinear.set_data(t, np.degrees(x[:, 2]))
        self.theta_linear.set_data(linear.t, np.degrees(linear.x[:, 2]))
        self.path_nonlinear.set_data(x[:, 0], x[:, 1])
        self.path_linear.set_data(linear.x[:, 0], linear.x[:, 1])
        poses = x[::POSE_EVERY] if (shown - 1) % POSE_EVERY == 0 else np.vstack([x[::POSE_EVERY], x[-1:]])
        self.bodies.set_segments([_body(pose) for pose in poses])
        self.crash_marker.set_data(([x[-1, 0]], [x[-1, 1]]) if crash is not None else ([], []))

        compared = slice(0, shown)
        distance = np.hypot(*(x[:, :2] - linear.x[compared, :2]).T)
        worst = float(distance.max())
        angle_gap = float(np.degrees(np.abs(x[:, 2] - linear.x[compared, 2])).max())
        sink = max(float(-x[:, 1].min()), 0.0) + 0.0
        if nonlinear.diverged:
            text = f"Tilt {tilt:.0f}°: the nonlinear drone diverges ({nonlinear.message})."
        elif crash is not None:
            text = (
                f"Tilt {tilt:.0f}°: the nonlinear drone falls and hits the ground at t = {t[-1]:.2f} s, "
                "while the linear model predicts a clean recovery: far from hover the linearization fails."
            )
        else:
            text = f"Tilt {tilt:.0f}°: the nonlinear drone recovers to hover."
        text += (
            f" Max deviation from the linear prediction: {worst:.3f} m in position, {angle_gap:.1f}° in tilt"
            f" (the linear model keeps z = 0; the real drone sinks {sink:.2f} m)."
        )
        if float(nonlinear.u[:shown, 0].min()) < 0:
            text += " It would need negative thrust, which rotors cannot give."
        if _leaves(linear.x, PATH_VIEW) or _leaves(x, PATH_VIEW):
            text += " (Part of the path leaves the view.)"
        return text


def _body(pose: np.ndarray) -> np.ndarray:
    """Return the drone's arm as a segment through its centre, along the body axis (cos, sin theta)."""
    x, z, theta = pose[0], pose[1], pose[2]
    arm = ARM * np.array([np.cos(theta), np.sin(theta)])
    return np.array([[x, z] - arm, [x, z] + arm])


def _leaves(x: np.ndarray, view) -> bool:
    (x_min, x_max), (z_min, z_max) = view
    return bool(np.any((x[:, 0] < x_min) | (x[:, 0] > x_max) | (x[:, 1] < z_min) | (x[:, 1] > z_max)))


def quadrotor_hover() -> Interactive:
    """Build the Chapter 9 interactive: ``lecture12.widgets.quadrotor_hover()``."""
    from lecture12.widgets.live import Interactive  # the live view needs ipywidgets; the scene does not

    return Interactive(QuadrotorHover())
