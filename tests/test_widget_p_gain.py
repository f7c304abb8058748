"""The Chapter 2 interactive: the P gain on the single integrator."""

from __future__ import annotations

import numpy as np
import pytest
from support.widget_helpers import assert_ok, drive_and_render, grid, line_xy, make, module_of


def test_p_gain_sweep_is_the_exponential():
    widget = make("p_gain")
    module = module_of(widget)
    assert widget.controls["k"].value == pytest.approx(0.80)
    for k in grid(widget, "k", 11):
        status = drive_and_render(widget, k=k)
        assert_ok(status)
        assert "Larger k = faster decay" in status
        t, x = line_xy(widget.scene.line)
        np.testing.assert_allclose(t[-1], module.T_FINAL)
        np.testing.assert_allclose(x, np.exp(-k * t) * module.X0, rtol=1e-9, atol=1e-12)
        marker_t, marker_x = line_xy(widget.scene.time_constant)
        if 1 / k <= module.T_FINAL:
            assert marker_t[1] == pytest.approx(1 / k)
            assert marker_x[1] == pytest.approx(module.X0 / np.e)
            assert f"every {1 / k:.2f} s" in status
        else:
            assert marker_t.size == 0
            assert "crawls home" in status


def test_p_gain_render_changes():
    widget = make("p_gain")
    before = widget.render()
    drive_and_render(widget, k=3.0)
    assert widget.render() != before
