"""Chapter 5: drag the PD gains and watch the closed-loop eigenvalues of ``A - B K`` move.

Left: the continuous loop ``xdot = (A - B K) x`` of the double integrator with ``K = [Kp, Kd]``; its
eigenvalues solve ``lambda^2 + Kd lambda + Kp = 0`` and the stable region is the left half-plane.
Right: the same PD law run digitally, sampling every ``T`` seconds and holding the command (an exact
zero-order-hold model ``x[t+1] = (Ad - Bd K) x[t]``); there the stable region is the unit disk.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from lecture12 import plots
from lecture12.models import discretize, double_integrator
from lecture12.stability import EXPONENTIALLY_STABLE, MARGINALLY_STABLE, classify, closed_loop
from lecture12.widgets.params import slider
from lecture12.widgets.scene import Scene

if TYPE_CHECKING:
    from lecture12.widgets.live import Interactive

CHAPTER = 5

#: the visible part of each plane (the continuous one is wider than tall: poles run far left)
CONTINUOUS_VIEW = ((-6.5, 2.0), (-3.2, 3.2))
DISCRETE_VIEW = ((-1.8, 1.8), (-1.8, 1.8))


class EigenvaluePlacement(Scene):
    """Kp, Kd and a sample period: the poles of the continuous and the sampled PD loop."""

    main_parameter = "Kd"
    title = "Eigenvalues of the continuous PD loop A - BK and of the sampled loop Ad - Bd K"
    params = {
        "Kp": slider("Kp", 1.0, -1.0, 8.0, 0.1),
        "Kd": slider("Kd", 2.0, -1.0, 6.0, 0.1),
        "T": slider("sample T [s]", 0.1, 0.02, 0.6, 0.02),
    }
    figsize = (7.2, 3.3)

    def build(self, figure) -> None:
        """Draw the axes, the static curves and the artists that ``update`` moves."""
        self.plant = double_integrator()
        self._sampled: dict[float, object] = {}
        continuous, discrete = figure.subplots(1, 2)
        plots.complex_plane(continuous, extent=3.0)
        continuous.set_xlim(*CONTINUOUS_VIEW[0])
        continuous.set_ylim(*CONTINUOUS_VIEW[1])
        continuous.set_aspect("equal", adjustable="box")
        continuous.set_title("continuous: ẋ = (A − BK) x", fontsize=10)
        plots.complex_plane(discrete, discrete=True)
        discrete.set_xlim(*DISCRETE_VIEW[0])
        discrete.set_ylim(*DISCRETE_VIEW[1])
        discrete.set_aspect("equal", adjustable="box")
        discrete.set_xlabel("Re z")
        discrete.set_ylabel("Im z")
        discrete.set_title("sampled: x[t+1] = (Ad − Bd K) x[t]", fontsize=10)
        self.poles = plots.pole_markers(
            continuous, color=plots.COLORS["state"], label="eigenvalues of A − BK"
        )
        self.ideal = plots.pole_markers(
            discrete, color="0.45", hollow=True, label=r"$e^{\lambda T}$ of the continuous poles"
        )
        self.sampled = plots.pole_markers(
            discrete, color=plots.COLORS["second"], label="eigenvalues of Ad − Bd K"
        )
        self.dynamic(self.poles, self.ideal, self.sampled)
        continuous.legend(loc="lower left", fontsize=plots.SMALL_FONT)
        discrete.legend(loc="lower left", fontsize=plots.SMALL_FONT)
        self.axes = (continuous, discrete)

    def _sampled_plant(self, T: float):
        # sampling the plant (python-control's sample_system) costs more than the rest of an update, and a
        # slider has few distinct T values, so keep them
        key = round(float(T), 12)
        if key not in self._sampled:
            self._sampled[key] = discretize(self.plant, T)
        return self._sampled[key]

    def update(self, *, Kp: float, Kd: float, T: float) -> str:
        """Set the artists for these values and return the status line."""
        K = np.array([[Kp, Kd]])
        A_cl = closed_loop(self.plant.A, self.plant.B, K)
        sampled_plant = self._sampled_plant(T)
        A_cl_sampled = closed_loop(sampled_plant.A, sampled_plant.B, K)
        poles = np.linalg.eigvals(A_cl)
        sampled = np.linalg.eigvals(A_cl_sampled)
        self.poles.set_offsets(np.column_stack([poles.real, poles.imag]))
        ideal = np.exp(poles * T)
        self.ideal.set_offsets(np.column_stack([ideal.real, ideal.imag]))
        self.sampled.set_offsets(np.column_stack([sampled.real, sampled.imag]))

        verdict = classify(A_cl)
        if verdict == EXPONENTIALLY_STABLE:
            poles_text = ", ".join(map(_complex, poles))
            text = f"Both poles in the left half-plane: exponentially stable. λ = {poles_text}."
        elif verdict == MARGINALLY_STABLE:
            where = ", ".join(_complex(p) for p in poles[np.abs(poles.real) < 1e-9])
            text = f"A pole on the imaginary axis (λ = {where}): marginally stable, it never returns home."
        elif poles.real.max() > 1e-9:
            worst = poles.real.max()
            text = f"Unstable: a pole in the right half-plane (Re λ = {worst:+.2f}), that mode blows up."
        else:
            text = (
                "Unstable: a double pole at 0 (no stiffness, no damping): the cart drifts off as x(t) = εt."
            )

        radius = float(np.abs(sampled).max())
        sampled_verdict = classify(A_cl_sampled, discrete=True)
        text += f" Sampled every {T:.2f} s: "
        if sampled_verdict == EXPONENTIALLY_STABLE:
            text += f"largest |z| = {radius:.3f} < 1, exponentially stable."
        elif sampled_verdict == MARGINALLY_STABLE:
            text += f"largest |z| = {radius:.3f}, on the unit circle: marginally stable."
        elif radius > 1 + 1e-9:
            text += f"largest |z| = {radius:.3f} > 1, the digital loop is unstable."
        else:
            text += "a double pole at z = 1 on the unit circle, the digital loop is unstable."
        if sampled_verdict != EXPONENTIALLY_STABLE and verdict == EXPONENTIALLY_STABLE:
            text += " (The continuous loop is stable: the sample period is too long for these gains.)"

        hidden = []
        if _outside(poles, CONTINUOUS_VIEW):
            hidden.append("a continuous pole")
        if _outside(sampled, DISCRETE_VIEW) or _outside(ideal, DISCRETE_VIEW):
            hidden.append("a sampled pole")
        if hidden:
            text += f" ({' and '.join(hidden)} lies outside the view.)"
        return text


def _complex(value: complex) -> str:
    if abs(value.imag) < 1e-12:
        return f"{value.real:.2f}"
    return f"{value.real:.2f}{value.imag:+.2f}i" if abs(value.real) > 5e-3 else f"{value.imag:+.2f}i"


def _outside(values: np.ndarray, view) -> bool:
    (x_min, x_max), (y_min, y_max) = view
    real, imag = values.real, values.imag
    return bool(np.any((real < x_min) | (real > x_max) | (imag < y_min) | (imag > y_max)))


def eigenvalue_placement() -> Interactive:
    """Build the Chapter 5 interactive: ``lecture12.widgets.eigenvalue_placement()``."""
    from lecture12.widgets.live import Interactive  # the live view needs ipywidgets; the scene does not

    return Interactive(EigenvaluePlacement())
