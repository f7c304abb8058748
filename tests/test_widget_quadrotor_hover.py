"""The Chapter 9 interactive: LQR at hover on the nonlinear planar quadrotor."""

from __future__ import annotations

import importlib

import numpy as np
import pytest
from support.widget_helpers import assert_render_changes, drive, make, status_number, sweep

import lecture12 as l12


@pytest.fixture
def hover():
    return make("quadrotor_hover")


def hover_runs(tilt: float):
    """The nonlinear flight and the linear prediction, recomputed from the public API."""
    import control

    module = importlib.import_module("lecture12.widgets.quadrotor_hover")
    drone = l12.PlanarQuadrotor()
    x_e, u_e = drone.hover
    A, B = l12.linearize(drone.f, x_e, u_e)
    K, _, _ = l12.lqr(A, B, module.Q, module.R)
    x0 = np.zeros(6)
    x0[2] = np.radians(tilt)
    policy = l12.StateFeedback(K, x_e, u_e)
    nonlinear = l12.simulate(drone, x0, module.T_FINAL, policy=policy, dt=module.DT, bound=1e3)
    linear_model = control.ss(A, B, np.eye(6), np.zeros((6, 2)))
    linear = l12.simulate(linear_model, x0, module.T_FINAL, policy=K, dt=module.DT)
    return nonlinear, linear, module.HOVER_HEIGHT


def test_hover_defaults(hover):
    assert hover.values == {"tilt": 20.0}
    assert hover.status_text.startswith("Tilt 20°: the nonlinear drone recovers to hover.")


def test_hover_sweep_plots_nonlinear_and_linear_runs(hover):
    deviations = []
    for values, status in sweep(hover, ["tilt"], count=16):
        nonlinear, linear, height = hover_runs(values["tilt"])
        crashed = np.flatnonzero(nonlinear.x[:, 1] < -height)
        shown = nonlinear.t.size if crashed.size == 0 else crashed[0] + 1
        np.testing.assert_allclose(hover.scene.theta_nonlinear.get_xdata(), nonlinear.t[:shown])
        np.testing.assert_allclose(
            hover.scene.theta_nonlinear.get_ydata(), np.degrees(nonlinear.x[:shown, 2])
        )
        np.testing.assert_allclose(hover.scene.path_nonlinear.get_xdata(), nonlinear.x[:shown, 0])
        np.testing.assert_allclose(hover.scene.path_nonlinear.get_ydata(), nonlinear.x[:shown, 1])
        np.testing.assert_allclose(
            hover.scene.theta_linear.get_ydata(), np.degrees(linear.x[:, 2]), atol=1e-9
        )
        np.testing.assert_allclose(hover.scene.path_linear.get_xdata(), linear.x[:, 0], atol=1e-9)
        np.testing.assert_allclose(hover.scene.path_linear.get_ydata(), 0.0, atol=1e-9)  # no altitude change
        gap = np.hypot(*(nonlinear.x[:shown, :2] - linear.x[:shown, :2]).T).max()
        assert status_number(status, "linear prediction:") == pytest.approx(gap, abs=1e-3)
        if not crashed.size:  # a crash cuts the comparison short, so only flights that recover are ranked
            deviations.append(gap)
        assert ("hits the ground" in status) == bool(crashed.size)
        assert (len(hover.scene.crash_marker.get_xdata()) == 1) == bool(crashed.size)
    # the linearization is exact at hover and drifts off as the tilt grows
    assert deviations[0] == pytest.approx(0.0, abs=1e-9)
    assert deviations == sorted(deviations) and len(deviations) > 8


def test_hover_small_tilt_matches_and_large_tilt_falls(hover):
    small = drive(hover, tilt=5.0)
    assert "recovers" in small and status_number(small, "linear prediction:") < 0.01
    assert "recovers" in drive(hover, tilt=90.0)
    large = drive(hover, tilt=150.0)
    assert "falls and hits the ground" in large
    assert "linearization fails" in large


def test_hover_render_changes(hover):
    assert_render_changes(hover, "tilt", 60.0)
