"""The labelled sliders (``lecture12.widgets.controls``), kernel side: ipywidgets' slider traits, clamping,
clear errors, and a front end that needs no network. Their browser behaviour (accessible name, keyboard,
``aria-valuetext``, focus ring) is tested in ``tests/test_accessibility_browser.py``."""

from __future__ import annotations

import re

import pytest

from lecture12.widgets.controls import IntSlider, LogSlider, Slider

SHARED = {"value", "min", "max", "step", "description", "readout", "readout_format", "disabled"}


@pytest.mark.parametrize("kind", [Slider, IntSlider, LogSlider])
def test_the_traits_of_ipywidgets_sliders_are_synced(kind):
    control = kind(description="gain")
    synced = set(control.keys)
    assert SHARED | {"continuous_update", "units"} <= synced
    assert control.get_state()["description"] == "gain"


def test_a_float_slider_clamps_like_ipywidgets():
    control = Slider(value=0.5, min=0.0, max=4.0, step=0.1, description="Kd (damping)")
    assert (control.value, control.min, control.max, control.step) == (0.5, 0.0, 4.0, 0.1)
    control.value = -3
    assert control.value == 0.0
    control.value = 2  # an int from the browser's JSON becomes a float
    assert control.value == 2.0 and isinstance(control.value, float)
    control.max = 1.0  # a narrower range pulls the value in
    assert control.value == 1.0
    # the range given with the value is applied first, whatever the order of the arguments
    assert Slider(value=250, min=200, max=300, step=1).value == 250


def test_observe_value_fires_once_per_change():
    control = IntSlider(value=10, min=1, max=60, description="horizon N")
    seen = []
    control.observe(lambda change: seen.append((change["old"], change["new"])), names="value")
    control.value = 11
    control.value = 11
    control.value = 99
    assert seen == [(10, 11), (11, 60)]


def test_a_log_slider_keeps_the_value_and_rounds_like_its_front_end():
    control = LogSlider(value=2.0, base=10, min=-2, max=3, step=0.05, description="Q/R ratio")
    assert control.value == 2.0 and control.readout_format == ".3g"
    control.value = 10**0.35  # what the browser sends after one step right: 12 significant digits
    assert control.value == 2.23872113857
    control.value = 1e9
    assert control.value == 1000.0
    control.value = 1e-9
    assert control.value == 0.01


@pytest.mark.parametrize(
    ("kind", "arguments", "named"),
    [
        (Slider, {"step": 0}, "step"),
        (Slider, {"step": -0.1}, "step"),
        (Slider, {"min": 5.0, "max": 1.0}, "m"),
        (Slider, {"value": float("nan")}, "value"),
        (IntSlider, {"step": 0}, "step"),
        (LogSlider, {"base": 1.0}, "base"),
        (LogSlider, {"value": -1.0}, "value"),
    ],
)
def test_bad_arguments_raise_naming_the_argument(kind, arguments, named):
    with pytest.raises(ValueError, match=rf"^{named}"):
        kind(**arguments)


def test_the_front_end_is_local_and_names_the_slider():
    script, style = Slider._esm, Slider._css
    source = str(script)
    assert "export default" in source and "render" in source
    # nothing is fetched: no URL, no import
    assert not re.search(r"https?://|\bimport\s*\(|^\s*import\s", source, re.MULTILINE)
    # a native range input with a <label for> (its accessible name) and aria-valuetext
    assert 'input.type = "range"' in source and "label.htmlFor = id" in source
    assert "aria-valuetext" in source
    assert ":focus-visible" in str(style)
