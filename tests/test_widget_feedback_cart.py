"""The Chapter 0 interactive: a feedback law holds the cart on the target against a push."""

from __future__ import annotations

import re

import numpy as np
import pytest
from support.widget_helpers import assert_ok, drive_and_render, grid, line_xy, make, module_of

import lecture12 as l12


def test_feedback_cart_defaults_follow_the_lecture():
    widget = make("feedback_cart")
    assert widget.controls["disturbance"].value == pytest.approx(0.40)
    assert widget.controls["disturbance"].description == "Disturbance"
    assert widget.controls["feedback"].value is True
    assert widget.controls["feedback"].description == "feedback on"
    assert "settled 0.040 m from the target" in widget.status_text


@pytest.mark.parametrize("feedback", [True, False])
def test_feedback_cart_sweep_matches_the_package(feedback):
    widget = make("feedback_cart")
    module = module_of(widget)
    for disturbance in grid(widget, "disturbance", 7):
        status = drive_and_render(widget, disturbance=disturbance, feedback=feedback)
        assert_ok(status)
        t, x = line_xy(widget.scene.line)
        if feedback:
            # the same PD law, built independently as a PID tracking the target
            expected = l12.simulate(
                l12.double_integrator(),
                [0.0, 0.0],
                module.T_FINAL,
                policy=l12.PID(kp=module.KP, kd=module.KD),
                reference=module.TARGET,
                disturbance=disturbance,
                dt=module.DT,
            )
            np.testing.assert_allclose(t, expected.t)
            np.testing.assert_allclose(x, expected.position, atol=1e-9)
            # it settles at the steady offset push / Kp, whatever the push
            assert abs(x[-1] - module.TARGET) == pytest.approx(disturbance / module.KP, abs=1e-3)
            assert f"settled {abs(x[-1] - module.TARGET):.3f} m from the target" in status
            # one offset, one number: the status names no second value for it (0.06 beside 0.07)
            numbers = {float(n) for n in re.findall(r"(?<![\d.])\d\.\d{3}(?!\d)", status)}
            assert numbers == {round(disturbance / module.KP, 3)}, status
            cart_x, _ = line_xy(widget.scene.cart)
            np.testing.assert_allclose(cart_x, [x[-1]])
        else:
            # no feedback: the push integrates twice, x = d t^2 / 2 from rest at 0
            np.testing.assert_allclose(x, disturbance * t**2 / 2, atol=1e-9)
            if disturbance > 0:
                assert "drifting away: no feedback" in status
            else:
                assert "nothing pulls it home" in status


def test_feedback_cart_without_feedback_leaves_the_view():
    widget = make("feedback_cart")
    module = module_of(widget)
    status = drive_and_render(widget, disturbance=0.40, feedback=False)
    low, high = module.VIEW
    # x = 0.2 t^2 passes the top of the view at t = sqrt(high / 0.2)
    assert f"left the view at t = {np.sqrt(high / 0.2):.1f} s" in status
    assert widget.scene.cart.get_xdata() == [] or len(widget.scene.cart.get_xdata()) == 0
    assert "off the track" in widget.scene.off_track.get_text()


def test_feedback_cart_render_changes_with_each_control():
    widget = make("feedback_cart")
    before = widget.render()
    drive_and_render(widget, disturbance=1.2)
    after_push = widget.render()
    drive_and_render(widget, feedback=False)
    after_toggle = widget.render()
    assert before != after_push != after_toggle
