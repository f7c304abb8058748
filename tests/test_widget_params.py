"""Parameters as data (``widgets.params``): the one grid of values, the neighbours, clear errors."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from support.widget_helpers import make

from lecture12.widgets import FACTORIES
from lecture12.widgets.params import (
    Param,
    checkbox,
    choice,
    int_slider,
    log_slider,
    neighbours,
    quantize,
    slider,
    value_grid,
)


def test_every_step_of_a_slider():
    assert value_grid(slider("k", 0.8, 0.1, 1.0, 0.1)) == [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
    assert value_grid(int_slider("N", 3, 1, 5)) == [1, 2, 3, 4, 5]
    # -0.5 + 10 * 0.05 is not exactly 0 in floating point; the grid's value is
    assert 0.0 in value_grid(slider("c", 0.6, -0.5, 2.0, 0.05))
    assert value_grid(log_slider("r", 1.0, -2.0, 2.0, 1.0)) == [0.01, 0.1, 1.0, 10.0, 100.0]


def test_other_kinds():
    assert value_grid(checkbox("on", False)) == [False, True]
    assert value_grid(choice("Model", [("single", "s"), ("double", "d")], "s")) == ["s", "d"]


@settings(max_examples=60, deadline=None)
@given(
    low=st.integers(-50, 50),
    span=st.integers(1, 200),
    step=st.sampled_from([0.01, 0.02, 0.05, 0.1, 0.25, 0.5, 1.0, 5.0]),
    count=st.integers(2, 40),
)
def test_a_spread_grid_keeps_both_ends_and_stays_on_the_steps(low, span, step, count):
    param = slider("x", low * step, low * step, (low + span) * step, step)
    every = value_grid(param)
    spread = value_grid(param, count)
    assert spread[0] == every[0] == quantize(low * step)
    assert spread[-1] == every[-1] == quantize((low + span) * step)
    assert set(spread) <= set(every) and spread == sorted(spread)
    assert len(spread) == min(count, span + 1)
    assert all(
        math.isclose((v - low * step) / step, round((v - low * step) / step), abs_tol=1e-6) for v in every
    )


def test_a_range_that_is_not_whole_steps_still_ends_at_max():
    assert value_grid(slider("x", 0.0, 0.0, 1.0, 0.3)) == [0.0, 0.3, 0.6, 0.9, 1.0]


def test_neighbours_nearest_first_within_the_range():
    param = slider("k", 0.8, 0.1, 5.0, 0.1)
    assert neighbours(param, 0.2, 2) == [0.3, 0.1, 0.4]
    assert neighbours(param, 0.2000000000000001, 1) == [0.3, 0.1]  # a browser's arithmetic
    assert neighbours(log_slider("r", 1.0, -1.0, 1.0, 0.5), 1.0, 1) == [quantize(10**0.5), quantize(10**-0.5)]
    assert neighbours(checkbox("on", True), True, 3) == []
    assert neighbours(param, 1.0, 0) == []


def test_formats():
    assert slider("k", 0.8, 0.1, 5.0, 0.1).format(5.0) == "5.0"  # the decimals of the step, as the readout
    assert slider("w", 0.4, 0.0, 1.5, 0.05, units="N").format(0.4) == "0.40 N"
    assert slider("k", 0.8, 0.1, 5.0, 0.1, readout=".3g").format(5.0) == "5"
    assert checkbox("on", True).format(False) == "off"
    assert choice("Model", [("single integrator  x' = u", "single")], "single").format("single") == (
        "single integrator  x' = u"
    )


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: Param("dial", 1.0, "k"), "kind"),
        (lambda: slider("", 1.0, 0.0, 2.0, 0.1), "label"),
        (lambda: slider("k", 1.0, 2.0, 0.0, 0.1), "min must be below max"),
        (lambda: slider("k", 1.0, 0.0, 2.0, 0.0), "step must be positive"),
        (lambda: slider("k", 3.0, 0.0, 2.0, 0.1), "outside"),
        (lambda: Param("float", 1.0, "k", min=0.0, max=2.0), "needs min, max and step"),
        (lambda: choice("Model", [], None), "needs options"),
        (lambda: choice("Model", [("a", 1)], 2), "not one of"),
        (lambda: Param("bool", 1, "on"), "bool default"),
        (lambda: value_grid(slider("k", 1.0, 0.0, 2.0, 0.1), 1), "count"),
    ],
)
def test_bad_declarations_say_what_is_wrong(make, message):
    with pytest.raises(ValueError, match=message):
        make()


# --- what the student reads: one format per value, units, a range ---------------------------------------


@pytest.mark.parametrize("factory", sorted(FACTORIES))
def test_the_readout_and_the_captions_print_a_value_the_same_way(factory):
    """A slider's readout and the figure's captions agree ("0.40" beside "0.40", never "0.4").

    Each float slider reads with as many decimals as its step, and its units follow the value.
    """
    widget = make(factory)
    for name, param in widget.scene.params.items():
        if param.kind != "float":
            continue
        control = widget.controls[name]
        decimals = len(f"{param.step:.6f}".rstrip("0").split(".")[1])
        assert control.readout_format == f".{decimals}f", (factory, name)
        for value in (param.min, param.default, param.max):
            shown = format(value, control.readout_format) + (f" {control.units}" if control.units else "")
            assert param.format(value) == shown, (factory, name)


def test_a_value_outside_a_slider_is_refused_by_name():
    """``update`` takes what the sliders can reach; a value past the end is an error naming it."""
    widget = make("pid_cart")
    with pytest.raises(ValueError, match=r"^kp: 1000000000\.0 is outside the slider's range \[0\.5, 6\]$"):
        widget.update(kp=1e9)
    with pytest.raises(ValueError, match=r"^kq: not a parameter of this widget \(it has kp, kd, ki, wind\)$"):
        widget.update(kq=1.0)
    with pytest.raises(ValueError, match=r"^kd: expected a number, got str '1'$"):
        widget.update(kd="1")
    with pytest.raises(ValueError, match=r"^ki: nan is outside"):
        widget.update(ki=float("nan"))
    # a value in range, the others from the controls: one consistent verdict
    status = widget.update(ki=0.5)
    assert "exponentially stable" in status and "unstable" not in status
    with pytest.raises(ValueError, match=r"^feedback: expected True or False, got 1$"):
        make("feedback_cart").update(feedback=1)
