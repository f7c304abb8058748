"""The Chapter 6 interactive: tracking a moving target under wind."""

from __future__ import annotations

import importlib

import numpy as np
import pytest
from support.widget_helpers import assert_render_changes, drive, make, status_number, sweep

import lecture12 as l12


@pytest.fixture
def tracking():
    return make("tracking_wind")


def test_tracking_defaults_read_the_lecture(tracking):
    assert tracking.values == {"wind": pytest.approx(0.4), "feedforward": True}
    assert tracking.status_text.startswith("Tracking a moving target.")


def test_tracking_sweep_plots_the_package_simulation(tracking):
    module = importlib.import_module("lecture12.widgets.tracking_wind")
    for values, status in sweep(tracking, ["wind", "feedforward"], count=5):
        expected = l12.simulate(
            l12.double_integrator(),
            [0.0, 0.0],
            module.T_FINAL,
            policy=l12.PID(kp=module.KP, kd=module.KD, feedforward=values["feedforward"]),
            reference=l12.sine(amplitude=module.AMPLITUDE, omega=module.OMEGA),
            disturbance=l12.constant(values["wind"]),
            dt=module.DT,
        )
        np.testing.assert_allclose(tracking.scene.cart_line.get_xdata(), expected.t)
        np.testing.assert_allclose(tracking.scene.cart_line.get_ydata(), expected.position, atol=1e-12)
        target = np.sin(module.OMEGA * expected.t) * module.AMPLITUDE
        np.testing.assert_allclose(
            tracking.scene.error_line.get_ydata(), expected.position - target, atol=1e-12
        )
        offset = l12.iss_offset(values["wind"], module.KP)
        np.testing.assert_allclose(tracking.scene.offset_line.get_ydata(), [offset, offset])
        assert status.startswith("Tracking a moving target.")
        assert ("lags" in status) == (not values["feedforward"])


def test_tracking_feedforward_leaves_only_the_wind_offset(tracking):
    status = drive(tracking, wind=0.4, feedforward=True)
    # e'' + Kd e' + Kp e = wind settles at wind / Kp = 0.1: no oscillating part is left
    assert status_number(status, "peak") == pytest.approx(0.1, abs=1e-3)
    assert status_number(status, "RMS error") == pytest.approx(0.1, abs=1e-3)
    assert status_number(drive(tracking, wind=0.0), "peak") == pytest.approx(0.0, abs=1e-3)


def test_tracking_without_feedforward_lags(tracking):
    with_ff = status_number(drive(tracking, wind=0.0, feedforward=True), "peak")
    without = drive(tracking, feedforward=False)
    # the sine's own acceleration drives e'' + 4 e' + 4 e = sin t: amplitude 1 / |4 - 1 + 4i| = 0.2
    assert status_number(without, "peak") == pytest.approx(0.2, abs=2e-3)
    assert status_number(without, "peak") > with_ff + 0.15
    assert "lags" in without


def test_tracking_render_changes(tracking):
    assert_render_changes(tracking, "wind", 1.0)
    assert_render_changes(tracking, "feedforward", False)
