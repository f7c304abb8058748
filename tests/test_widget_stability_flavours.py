"""The Chapter 4 interactive: the flavours of stability."""

from __future__ import annotations

import numpy as np
import pytest
from support.widget_helpers import assert_ok, drive_and_render, grid, line_xy, make, module_of

import lecture12 as l12


def _released(c, t):
    """Closed form of xddot = -x - c xdot from x = 1 at rest (|c| < 2 underdamped, c = 2 critical)."""
    if c == 2.0:
        return (1.0 + t) * np.exp(-t)  # the lecture's (x0 + (x0 + v0) t) e^{-t}
    omega = np.sqrt(1.0 - c**2 / 4)
    return np.exp(-c * t / 2) * (np.cos(omega * t) + c / (2 * omega) * np.sin(omega * t))


def test_stability_flavours_sweep_every_step():
    widget = make("stability_flavours")
    control = widget.controls["damping"]
    assert control.value == pytest.approx(0.60) and control.min < 0 < control.max
    for c in grid(widget, "damping", None):  # every step of the slider
        status = drive_and_render(widget, damping=c)
        assert_ok(status)
        t, x = line_xy(widget.scene.line)
        np.testing.assert_allclose(x, _released(c, t), rtol=1e-7, atol=1e-8)
        label = l12.classify([[0.0, 1.0], [-1.0, -c]])
        assert status.startswith(label)
        if c > 0:
            assert label == "exponentially stable" and "positive damping" in status
        elif c == 0:
            assert label == "marginally stable" and "oscillates forever" in status
            np.testing.assert_allclose(x, np.cos(t), atol=1e-8)
        else:
            assert label == "unstable" and "blows up" in status


def test_stability_flavours_extremes():
    widget = make("stability_flavours")
    status = drive_and_render(widget, damping=-0.5)
    # the envelope e^{t/4} passes the top of the view (|x| = 2) within the run
    assert "leaves the view" in status
    status = drive_and_render(widget, damping=0.0)
    assert "went 0.5 → 0.5" in status  # no damping: the energy is conserved
    status = drive_and_render(widget, damping=2.0)
    assert "slides home without a swing" in status
    t, x = line_xy(widget.scene.line)
    assert x.min() >= 0.0


def test_stability_flavours_reference_curves_and_render():
    widget = make("stability_flavours")
    module = module_of(widget)
    # the reference curves: drawn before "your damping", in their own line styles (not faint any more)
    faint = [line for line in widget.figure.axes[0].get_lines() if line.get_linestyle() in ("-.", ":", "--")]
    faint = [line for line in faint if line.get_label() != "target"]
    assert [label for _, label, _ in module.REFERENCES] == [line.get_label() for line in faint]
    for line, (c, _, _) in zip(faint, module.REFERENCES, strict=True):
        t, x = line_xy(line)
        np.testing.assert_allclose(x, _released(c, t), rtol=1e-7, atol=1e-8)
    before = widget.render()
    drive_and_render(widget, damping=-0.2)
    assert widget.render() != before
