"""Chapter 8: step the backward Riccati recursion of finite-horizon discrete LQR, one t at a time.

The scalar system ``x[t+1] = A x[t] + B u[t]`` (``A = B = 1`` by default, as in the lecture's hand example)
with cost ``Qf x_N^2 + sum (Q x_t^2 + R u_t^2)``. Starting from ``P_N = Qf`` each step back computes
``K_t = (R + B P B)^-1 B P A`` and ``P_t = Q + A P A - A P B K_t``; both march toward the algebraic Riccati
values (dashed). On the right, the state driven by the time-varying gains ``u_t = -K_t x_t``.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import control
import numpy as np
from matplotlib.patches import Rectangle
from matplotlib.ticker import MaxNLocator

from lecture12 import plots
from lecture12.laws import TimeVaryingFeedback, dlqr, riccati_recursion
from lecture12.simulate import simulate
from lecture12.widgets.params import int_slider, slider, value_grid
from lecture12.widgets.scene import Scene

if TYPE_CHECKING:
    from lecture12.widgets.live import Interactive

CHAPTER = 8

B = 1.0
X0 = 1.0
MAX_HORIZON = 30


class RiccatiStepper(Scene):
    """Horizon, weights and a "steps back" counter for the scalar backward Riccati recursion."""

    main_parameter = "steps"
    title = "Backward Riccati recursion: P_t and K_t by time step t, and x_t under those gains"
    params = {
        "N": int_slider("horizon N", 10, 1, MAX_HORIZON),
        "Q": slider("Q", 1.0, 0.1, 3.0, 0.1),
        "R": slider("R", 1.0, 0.1, 3.0, 0.1),
        "Qf": slider("Qf", 1.0, 0.0, 5.0, 0.1),
        "A": slider("A", 1.0, 0.5, 1.5, 0.1),
        "steps": int_slider("steps back", 2, 0, MAX_HORIZON),
    }
    figsize = (7.2, 3.4)

    def build(self, figure) -> None:
        """Draw the axes, the static curves and the artists that ``update`` moves."""
        gains, state = figure.subplots(1, 2, width_ratios=[1.35, 1.0])
        (self.P_line,) = gains.plot(
            [], [], "o-", color=plots.COLORS["state"], ms=4, label=r"$P_t$ (cost-to-go)"
        )
        (self.K_line,) = gains.plot([], [], "s-", color=plots.COLORS["second"], ms=4, label=r"$K_t$ (gain)")
        self.P_limit = gains.axhline(0.0, ls="--", color=plots.COLORS["state"], lw=1, label="ARE limit")
        self.K_limit = gains.axhline(0.0, ls="--", color=plots.COLORS["second"], lw=1)
        (self.current,) = gains.plot([], [], "o", ms=11, mfc="none", mec="k", mew=1.5, label="current step")
        gains.set_xlabel("time step t")

        state.axhline(0.0, color=plots.COLORS["target"], lw=0.8)
        (self.x_line,) = state.plot(
            [], [], "^-", color=plots.COLORS["state"], ms=3, label=r"$u_t = -K_t\,x_t$"
        )
        (self.x_steady,) = state.plot([], [], "--", color="0.5", lw=1.2, label=r"$u_t = -K_\infty x_t$")
        state.set_xlabel("time step t")
        state.set_ylabel(r"$x_t$ from $x_0 = 1$")
        # one legend above both plots: blitted lines would be drawn over a legend inside the axes
        figure.legend(loc="outside upper center", ncol=3, fontsize=plots.SMALL_FONT, frameon=False)
        # past the horizon: shaded, so a short N reads as short on the fixed time axis
        self.beyond = [
            ax.add_patch(
                Rectangle((0.0, 0.0), 0.0, 1.0, transform=ax.get_xaxis_transform(), color="0.6", alpha=0.15)
            )
            for ax in (gains, state)
        ]
        self.dynamic(
            *self.beyond,
            self.P_line,
            self.K_line,
            self.P_limit,
            self.K_limit,
            self.current,
            self.x_line,
            self.x_steady,
        )
        self.axes = (gains, state)
        # one time axis for every horizon, so moving N changes only the dynamic artists and the
        # background (axes, ticks, labels) is never redrawn
        for ax in self.axes:
            ax.set_xlim(-0.5, MAX_HORIZON + 0.5)
            ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        self._limits = None

    def sweep_values(self, parameter: str, values: dict) -> list:
        """List the sweep; one over "steps back" stops at the horizon (further steps would repeat t = 0)."""
        if parameter == "steps":
            return [steps for steps in value_grid(self.params["steps"]) if steps <= int(values["N"])]
        return super().sweep_values(parameter, values)

    def update(self, *, N: int, Q: float, R: float, Qf: float, A: float, steps: int) -> str:
        """Set the artists for these values and return the status line."""
        K, P = riccati_recursion(A, B, Q, R, Qf, N)
        K_inf, P_inf, _ = dlqr(A, B, Q, R)
        k_t, p_t = K[:, 0, 0], P[:, 0, 0]
        k_inf, p_inf = float(K_inf[0, 0]), float(P_inf[0, 0])
        done = min(int(steps), N)
        first = N - done  # the earliest time computed so far
        times = np.arange(N + 1)
        for band in self.beyond:
            band.set_x(N + 0.5)
            band.set_width(MAX_HORIZON - N)
        self.P_line.set_data(times[first:], p_t[first:])
        self.K_line.set_data(times[first:N], k_t[first:N])
        self.P_limit.set_ydata([p_inf, p_inf])
        self.K_limit.set_ydata([k_inf, k_inf])
        self.current.set_data([first], [p_t[first]])

        plant = control.ss(A, B, 1.0, 0.0, dt=1.0)
        with_gains = simulate(plant, [X0], N, policy=TimeVaryingFeedback(K, dt=1.0))
        with_steady = simulate(plant, [X0], N, policy=K_inf)
        self.x_line.set_data(with_gains.t, with_gains.position)
        self.x_steady.set_data(with_steady.t, with_steady.position)
        self._set_limits(max(p_t.max(), k_t.max(), p_inf), max(with_gains.x.max(), with_steady.x.max()))

        if done == 0:
            text = f"P_N = Qf = {Qf:.4g} at t = N = {N}. Step back to run the recursion."
        else:
            parts = [_step(s, N, k_t, p_t) for s in range(1, min(done, 2) + 1)]
            if done > 2:
                parts.append(("... " if done > 3 else "") + _step(done, N, k_t, p_t))
            text = " ".join(parts)
            if done == N:
                text += " The sweep has reached t = 0."
        gap = abs(p_t[first] - p_inf)
        text += f" ARE limit: K = {k_inf:.4g}, P = {p_inf:.4g} (P_t is {gap:.2g} away)."
        if steps > N:
            text += f" (The horizon has only N = {N} step{'s' if N > 1 else ''}.)"
        return text

    def _set_limits(self, gain_top: float, state_top: float) -> None:
        """Set the value axes in coarse steps (1, 1.5, 2, 3, 5, 7.5 x 10^k).

        The background is redrawn only when a curve outgrows them. The time axes are fixed for every
        horizon (set in ``build``), so moving N only blits.
        """
        state_limit = 1.1 if state_top <= 1.05 else _nice_ceiling(1.05 * state_top)
        limits = (_nice_ceiling(1.1 * gain_top), state_limit)
        if limits == self._limits:
            return
        gains, state = self.axes
        gains.set_ylim(0.0, limits[0])
        state.set_ylim(-0.05 * limits[1], limits[1])
        self._limits = limits
        self.invalidate()


def _step(s: int, N: int, k_t: np.ndarray, p_t: np.ndarray) -> str:
    t = N - s
    return f"Step {s} back (t = {t}): K = {k_t[t]:.4g}, P = {p_t[t]:.4g}."


def _nice_ceiling(value: float) -> float:
    """Return the smallest of 1, 1.5, 2, 3, 5, 7.5 times a power of ten that is >= value."""
    power = 10.0 ** math.floor(math.log10(value))
    for factor in (1.0, 1.5, 2.0, 3.0, 5.0, 7.5, 10.0):
        if factor * power >= value - 1e-12:
            return factor * power
    return 10.0 * power


def riccati_stepper() -> Interactive:
    """Build the Chapter 8 interactive: ``lecture12.widgets.riccati_stepper()``."""
    from lecture12.widgets.live import Interactive  # the live view needs ipywidgets; the scene does not

    return Interactive(RiccatiStepper())
