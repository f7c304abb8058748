"""The Chapter 1 interactive: a pulse into the single and the double integrator."""

from __future__ import annotations

import numpy as np
import pytest
from support.widget_helpers import assert_ok, drive_and_render, line_xy, make, module_of

import lecture12 as l12


def _pulse_response(t, system):
    """Closed forms for the unit pulse on [1, 2) from rest."""
    inside = np.clip(t - 1.0, 0.0, 1.0)
    if system == "single":
        return inside, None
    position = np.where(t < 2.0, inside**2 / 2, 0.5 + (t - 2.0))
    return position, inside


@pytest.mark.parametrize("system", ["single", "double"])
def test_integrator_pulse_matches_the_closed_form(system):
    widget = make("integrator_pulse")
    drive_and_render(widget, system="double" if system == "single" else "single")
    status = drive_and_render(widget, system=system)
    assert_ok(status)
    t, x = line_xy(widget.scene.position)
    position, velocity = _pulse_response(t, system)
    np.testing.assert_allclose(x, position, atol=1e-9)
    t_u, u = line_xy(widget.scene.input_line)
    np.testing.assert_allclose(u, l12.pulse(1.0, 1.0, 2.0).sample(t_u), atol=0)
    _, v = line_xy(widget.scene.velocity)
    if system == "single":
        assert status.startswith("Single integrator: input sets velocity directly.")
        assert "holds at 1.00" in status
        assert v.size == 0
    else:
        assert status.startswith("Double integrator: input sets acceleration.")
        assert "keeps drifting at 1.00 per second" in status and "= 4.50" in status
        np.testing.assert_allclose(v, velocity, atol=1e-9)
    # the faint curve is the other integrator
    _, other = line_xy(widget.scene.other)
    other_position, _ = _pulse_response(t, "double" if system == "single" else "single")
    np.testing.assert_allclose(other, other_position, atol=1e-9)


@pytest.mark.slow
def test_integrator_pulse_defaults_and_render():
    widget = make("integrator_pulse")
    assert widget.controls["system"].value == "single"
    assert widget.status_text.startswith("Single integrator: input sets velocity directly.")
    assert widget.sweep_values() == ["single", "double"]
    before = widget.render()
    drive_and_render(widget, system="double")
    assert widget.render() != before
    with pytest.raises(ValueError, match="system"):
        module_of(widget).response("triple")
