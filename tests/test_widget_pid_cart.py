"""The Chapter 3 interactive: PID on the cart against the wind."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from support.widget_helpers import assert_ok, drive, drive_and_render, grid, line_xy, make, module_of

import lecture12 as l12


def _pid_label(kp, kd, ki):
    """An independent oracle for the loop's classification, from the characteristic polynomial."""
    polynomial = [1.0, kd, kp] if ki == 0 else [1.0, kd, kp, ki]
    worst = np.roots(polynomial).real.max()
    if worst < -1e-9:
        return "exponentially stable"
    return "unstable" if worst > 1e-7 else "marginally stable"


def _check_pid_cart(widget, kp, kd, ki, wind):
    module = module_of(widget)
    status = drive_and_render(widget, kp=kp, kd=kd, ki=ki, wind=wind)
    assert_ok(status)
    expected = l12.simulate(
        l12.double_integrator(),
        [-1.0, 0.0],
        module.T_FINAL,
        policy=l12.PID(kp=kp, kd=kd, ki=ki),
        disturbance=l12.constant(wind),
        dt=module.DT,
        bound=module.BOUND,
    )
    t, x = line_xy(widget.scene.line)
    np.testing.assert_allclose(t, expected.t)
    np.testing.assert_allclose(x, expected.position, rtol=1e-9, atol=1e-9)
    assert status.startswith(_pid_label(kp, kd, ki)), status
    np.testing.assert_allclose(widget.scene.offset_line.get_ydata(), [wind / kp] * 2)
    if ki == 0:
        assert f"wind/K_p = {wind / kp:.2f}" in status
    if expected.diverged:
        assert expected.message in status
    return status, t, x


def test_pid_cart_defaults_follow_the_lecture():
    widget = make("pid_cart")
    assert widget.main_parameter in ("kd", "ki")
    expected = {"kp": ("Kp (stiffness)", 2.0), "kd": ("Kd (damping)", 0.5), "ki": ("Ki (integral)", 0.0)}
    for name, (label, value) in expected.items():
        assert widget.controls[name].description == label
        assert widget.controls[name].value == pytest.approx(value)
    assert "Try K_d = 0 first (rings), then raise it." in widget.status_text
    assert widget.status_text.startswith("exponentially stable")


@pytest.mark.parametrize("kp", [0.5, 2.0, 6.0])
@pytest.mark.slow
def test_pid_cart_sweep(kp):
    widget = make("pid_cart")
    controls = widget.controls
    assert (controls["kp"].min, controls["kp"].max) == (0.5, 6.0)
    for kd in grid(widget, "kd", 4):
        for ki in [0.0, 0.4, 1.0, controls["ki"].max]:
            for wind in [controls["wind"].min, 0.0, 0.4, controls["wind"].max]:
                _check_pid_cart(widget, kp, kd, ki, wind)


def test_pid_cart_rings_without_damping():
    """Kd = Ki = 0: marginally stable, an undying cosine around the offset wind/Kp."""
    widget = make("pid_cart")
    status, t, x = _check_pid_cart(widget, 2.0, 0.0, 0.0, 0.4)
    assert status.startswith("marginally stable")
    offset = 0.4 / 2.0
    np.testing.assert_allclose(x, offset + (-1.0 - offset) * np.cos(np.sqrt(2.0) * t), atol=1e-8)


def test_pid_cart_damping_kills_the_ringing_and_leaves_the_offset():
    widget = make("pid_cart")
    offset = 0.4 / 2.0
    overshoots = []
    for kd in [0.0, 0.5, 1.0, 2.0]:
        _, t, x = _check_pid_cart(widget, 2.0, kd, 0.0, 0.4)
        overshoots.append(x.max() - offset)
    # Kd = 0 swings as far past the offset as it started below it; more damping, less overshoot
    assert overshoots[0] == pytest.approx(1.0 + offset, abs=1e-3)
    assert all(a > b for a, b in zip(overshoots, overshoots[1:], strict=False)), overshoots
    # with damping it settles at the steady offset wind / Kp, not at the target
    assert x[-1] == pytest.approx(offset, abs=1e-3)


def test_pid_cart_integral_erases_the_offset():
    widget = make("pid_cart")
    finals = []
    for ki in [0.0, 0.1, 0.4, 0.8]:
        status, _, x = _check_pid_cart(widget, 2.0, 2.0, ki, 0.4)
        finals.append(abs(x[-1]))
    assert finals[0] == pytest.approx(0.2, abs=1e-3)
    assert all(a > b for a, b in zip(finals, finals[1:], strict=False)), finals
    assert finals[-1] < 0.01
    assert "the integral erased the offset" in status


def test_pid_cart_too_much_integral_goes_unstable():
    widget = make("pid_cart")
    status, _, _ = _check_pid_cart(widget, 2.0, 0.5, 2.0, 0.4)
    assert status.startswith("unstable") and "K_p K_d > K_i" in status
    assert "leaves the view" in status or "diverged" in status
    status, _, _ = _check_pid_cart(widget, 2.0, 0.5, 1.0, 0.4)
    assert status.startswith("marginally stable")


@settings(max_examples=30, deadline=None)
@given(
    kp=st.integers(5, 60).map(lambda i: i / 10),
    kd=st.integers(0, 40).map(lambda i: i / 10),
    ki=st.integers(0, 40).map(lambda i: i / 20),
    wind=st.integers(-20, 20).map(lambda i: i / 20),
)
@pytest.mark.slow
def test_pid_cart_any_setting(kp, kd, ki, wind):
    _check_pid_cart(make("pid_cart"), kp, kd, ki, wind)


def test_pid_cart_render_changes_with_each_control():
    widget = make("pid_cart")
    images = [widget.render()]
    for name, value in [("kp", 4.0), ("kd", 1.5), ("ki", 0.3), ("wind", -0.5)]:
        drive_and_render(widget, **{name: value})
        images.append(widget.render())
    assert len(set(images)) == len(images)


def _slowest(kp, kd, ki):
    """The closed loop's slowest root, from the characteristic polynomial (independent of the widget)."""
    roots = np.roots([1.0, kd, kp, ki])
    return roots[np.argmax(roots.real)]


MOVES = {
    "raise K_i": lambda kp, kd, ki, step: (kp, kd, ki + step["ki"]),
    "lower K_i": lambda kp, kd, ki, step: (kp, kd, ki - step["ki"]),
    "raise K_d": lambda kp, kd, ki, step: (kp, kd + step["kd"], ki),
    "lower K_d": lambda kp, kd, ki, step: (kp, kd - step["kd"], ki),
}


@pytest.fixture(scope="module")
def pid_statuses():
    """The status of every stable setting with an integral on a grid of the sliders (wind 0.4)."""
    widget = make("pid_cart")
    statuses = {}
    for kp in grid(widget, "kp", 6):
        for kd in grid(widget, "kd", 7):
            for ki in grid(widget, "ki", 9)[1:]:
                if _slowest(kp, kd, ki).real < -1e-9:
                    statuses[kp, kd, ki] = (
                        drive(widget, kp=kp, kd=kd, ki=ki, wind=0.4),
                        line_xy(widget.scene.line),
                    )
    return widget, statuses


@pytest.mark.slow
def test_following_the_status_advice_never_slows_the_slowest_root(pid_statuses):
    widget, statuses = pid_statuses
    step = {name: widget.scene.params[name].step for name in ("kd", "ki")}
    advised = 0
    for (kp, kd, ki), (status, _) in statuses.items():
        if "to finish sooner" not in status:
            continue
        advice = status.split(": ")[-1]
        moves = [name for name in MOVES if name in advice]
        assert moves, status
        slowest = _slowest(kp, kd, ki)
        if abs(slowest.imag) > 1e-6:  # a swinging pair: more K_i pushes it toward the axis
            assert "raise K_i" not in advice and "swinging pair" in status, status
        for move in moves:
            advised += 1
            after = _slowest(*MOVES[move](kp, kd, ki, step))
            assert after.real <= slowest.real + 1e-12, (kp, kd, ki, move, slowest, after)
    assert advised > 100


def test_the_issue_settings_are_told_to_lower_ki_not_raise_it():
    """At the demo's defaults and at Ch3 Q3's setting the slow mode swings: raising K_i backfires."""
    widget = make("pid_cart")
    for kp, kd, ki in ((2.0, 0.5, 0.8), (4.0, 0.5, 1.5)):
        status = drive(widget, kp=kp, kd=kd, ki=ki, wind=0.4)
        assert "lower K_i" in status and "raise K_i" not in status, status
        assert abs(_slowest(kp, kd, ki + 0.05).real) < abs(_slowest(kp, kd, ki).real)  # raising it is slower


def test_erased_the_offset_only_when_the_last_swing_is_inside_the_band(pid_statuses):
    """The verdict looks at a whole period of the slowest swing, not one sample at 20 s."""
    _, statuses = pid_statuses
    erased = 0
    for (kp, kd, ki), (status, (t, x)) in statuses.items():
        slowest = _slowest(kp, kd, ki)
        real = abs(slowest.imag) <= 1e-6 * max(1.0, abs(slowest))
        window = min(1 / abs(slowest.real) if real else 2 * np.pi / abs(slowest.imag), t[-1] / 2)
        last_max = np.abs(x[t >= t[-1] - window - 1e-9]).max()
        if "erased the offset" in status:
            erased += 1
            assert last_max <= 0.02, (kp, kd, ki, status)
        else:
            assert "is erasing the offset" in status and last_max > 0.02, (kp, kd, ki, status)
    assert erased > 10
    widget = make("pid_cart")
    status = drive(widget, kp=1.0, kd=1.5, ki=0.95, wind=0.4)
    t, x = line_xy(widget.scene.line)
    assert abs(x[-1]) <= 0.02 and np.abs(x[t >= 15]).max() > 0.2  # one sample on target, still swinging
    assert "is erasing the offset" in status and "swinging pair" in status
