"""The Chapter 7 interactive: the LQR Q/R trade-off."""

from __future__ import annotations

import importlib

import numpy as np
import pytest
from support.widget_helpers import (
    assert_render_changes,
    drive,
    make,
    offsets_as_complex,
    status_number,
    sweep,
)

import lecture12 as l12


@pytest.fixture
def tradeoff():
    return make("lqr_tradeoff")


def test_tradeoff_defaults_read_the_lecture(tradeoff):
    assert tradeoff.values == {"ratio": pytest.approx(2.0)}
    assert tradeoff.status_text.startswith("Balanced: moderate speed, moderate effort.")
    # Q = diag(2, 0), R = 1: K = [sqrt 2, sqrt(2 sqrt 2)]
    assert f"K = [{np.sqrt(2):.2f}, {np.sqrt(2 * np.sqrt(2)):.2f}]" in tradeoff.status_text


def test_tradeoff_sweep_plots_the_package_lqr(tradeoff):
    module = importlib.import_module("lecture12.widgets.lqr_tradeoff")
    plant = l12.double_integrator()
    peaks, time_constants = [], []
    for values, status in sweep(tradeoff, ["ratio"], count=9):
        K, _, _ = l12.lqr(plant.A, plant.B, np.diag([values["ratio"], 0.0]), 1.0)
        expected = l12.simulate(plant, [1.0, 0.0], module.T_FINAL, policy=K, dt=module.DT)
        np.testing.assert_allclose(tradeoff.scene.position_line.get_xdata(), expected.t)
        np.testing.assert_allclose(tradeoff.scene.position_line.get_ydata(), expected.position, atol=1e-9)
        np.testing.assert_allclose(tradeoff.scene.effort_line.get_ydata(), expected.u[:, 0], atol=1e-9)
        A_cl = l12.closed_loop(plant.A, plant.B, K)
        assert l12.classify(A_cl) == "exponentially stable"  # optimal AND stable
        np.testing.assert_allclose(
            offsets_as_complex(tradeoff.scene.pole_dots), np.sort_complex(np.linalg.eigvals(A_cl)), atol=1e-9
        )
        assert f"K = [{K[0, 0]:.2f}, {K[0, 1]:.2f}]" in status
        peaks.append(status_number(status, "peak |u| ="))
        time_constants.append(status_number(status, "slowest time constant"))
    # more weight on the error: more effort, faster response
    assert peaks == sorted(peaks) and peaks[-1] > 50 * peaks[0]
    assert time_constants == sorted(time_constants, reverse=True)


def test_tradeoff_verdicts_at_the_ends(tradeoff):
    gentle = drive(tradeoff, ratio=0.01)
    assert gentle.startswith("Expensive effort (large R): slow, gentle, small input.")
    aggressive = drive(tradeoff, ratio=100.0)
    assert aggressive.startswith("Expensive error, cheap control (large Q): fast, aggressive, large input.")
    assert "leaves the view" not in gentle + aggressive


def test_tradeoff_render_changes(tradeoff):
    assert_render_changes(tradeoff, "ratio", 30.0)
