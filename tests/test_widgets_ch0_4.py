"""The interactives of Chapters 0 to 4: every control swept over its range, the plotted data checked against
the package, and the lecture's facts read off the status line."""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import lecture12 as l12
from lecture12 import widgets

CHAPTER_WIDGETS = ("feedback_cart", "integrator_pulse", "p_gain", "pid_cart", "stability_flavours")


def _module(widget):
    return importlib.import_module(type(widget).__module__)


def _set(widget, **values) -> str:
    """Set controls the way a student does (through the observed ``value``), warnings as errors."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for name, value in values.items():
            widget.controls[name].value = value
        widget.render()
    return widget.status_text


def _assert_ok(status: str) -> None:
    assert status.strip(), "empty status line"
    assert not status.startswith("error"), status


def _slider_grid(control, count: int = 5) -> list[float]:
    """Values across a slider's whole range, min and max included, on its step grid."""
    values = np.linspace(control.min, control.max, count)
    steps = np.round((values - control.min) / control.step)
    return [float(np.clip(control.min + s * control.step, control.min, control.max)) for s in steps]


def _line_xy(line):
    return np.asarray(line.get_xdata(), dtype=float), np.asarray(line.get_ydata(), dtype=float)


def test_factories_can_be_called_again():
    """Re-running a demo cell calls the factory a second time."""
    for name in CHAPTER_WIDGETS:
        first = getattr(widgets, name)()
        second = getattr(widgets, name)()
        assert type(first) is type(second)
        assert first.main_parameter in first.controls


def test_factory_survives_a_direct_submodule_import():
    """Importing a widget's module first (as a test or a benchmark does) must not shadow its factory."""
    script = (
        "from lecture12.widgets.pid_cart import PIDCart\n"
        "from lecture12 import widgets\n"
        "assert isinstance(widgets.pid_cart(), PIDCart)\n"
        "assert isinstance(widgets.pid_cart(), PIDCart)\n"
    )
    root = Path(__file__).resolve().parent.parent
    env = {**os.environ, "PYTHONPATH": str(root), "MPLBACKEND": "Agg"}
    command = [sys.executable, "-c", script]
    result = subprocess.run(command, env=env, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr


@pytest.mark.parametrize("name", CHAPTER_WIDGETS)
def test_scrubber_frames_sweep_the_main_parameter(name):
    widget = getattr(widgets, name)()
    status = widget.status_text
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        frames = widget.frames()
    values = [value for value, _, _ in frames]
    assert values == widget.sweep_values() and len(values) >= 2
    for _, png, frame_status in frames:
        assert png.startswith(b"\x89PNG")
        _assert_ok(frame_status)
    assert len({png for _, png, _ in frames}) == len(frames), "two settings drew the same picture"
    assert widget.update(**widget.values) == status  # the sweep left the controls' setting in place


# --- Chapter 0: feedback_cart ------------------------------------------------------------------------


def test_feedback_cart_defaults_follow_the_lecture():
    widget = widgets.feedback_cart()
    assert widget.controls["disturbance"].value == pytest.approx(0.40)
    assert widget.controls["disturbance"].description == "Disturbance"
    assert widget.controls["feedback"].value is True
    assert widget.controls["feedback"].description == "feedback on"
    assert "settled 0.04 from the target" in widget.status_text


@pytest.mark.parametrize("feedback", [True, False])
def test_feedback_cart_sweep_matches_the_package(feedback):
    widget = widgets.feedback_cart()
    module = _module(widget)
    for disturbance in _slider_grid(widget.controls["disturbance"], 7):
        status = _set(widget, disturbance=disturbance, feedback=feedback)
        _assert_ok(status)
        t, x = _line_xy(widget.line)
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
            assert f"settled {abs(x[-1] - module.TARGET):.2f} from the target" in status
            cart_x, _ = _line_xy(widget.cart)
            np.testing.assert_allclose(cart_x, [x[-1]])
        else:
            # no feedback: the push integrates twice, x = d t^2 / 2 from rest at 0
            np.testing.assert_allclose(x, disturbance * t**2 / 2, atol=1e-9)
            if disturbance > 0:
                assert "drifting away: no feedback" in status
            else:
                assert "nothing pulls it home" in status


def test_feedback_cart_without_feedback_leaves_the_view():
    widget = widgets.feedback_cart()
    module = _module(widget)
    status = _set(widget, disturbance=0.40, feedback=False)
    low, high = module.VIEW
    # x = 0.2 t^2 passes the top of the view at t = sqrt(high / 0.2)
    assert f"left the view at t = {np.sqrt(high / 0.2):.1f} s" in status
    assert widget.cart.get_xdata() == [] or len(widget.cart.get_xdata()) == 0
    assert "off the track" in widget.off_track.get_text()


def test_feedback_cart_render_changes_with_each_control():
    widget = widgets.feedback_cart()
    before = widget.render()
    _set(widget, disturbance=1.2)
    after_push = widget.render()
    _set(widget, feedback=False)
    after_toggle = widget.render()
    assert before != after_push != after_toggle


# --- Chapter 2: p_gain -------------------------------------------------------------------------------


def test_p_gain_sweep_is_the_exponential():
    widget = widgets.p_gain()
    module = _module(widget)
    assert widget.controls["k"].value == pytest.approx(0.80)
    for k in _slider_grid(widget.controls["k"], 11):
        status = _set(widget, k=k)
        _assert_ok(status)
        assert "Larger k = faster decay" in status
        t, x = _line_xy(widget.line)
        np.testing.assert_allclose(t[-1], module.T_FINAL)
        np.testing.assert_allclose(x, np.exp(-k * t) * module.X0, rtol=1e-9, atol=1e-12)
        marker_t, marker_x = _line_xy(widget.time_constant)
        if 1 / k <= module.T_FINAL:
            assert marker_t[1] == pytest.approx(1 / k)
            assert marker_x[1] == pytest.approx(module.X0 / np.e)
            assert f"every {1 / k:.2f} s" in status
        else:
            assert marker_t.size == 0
            assert "crawls home" in status


def test_p_gain_render_changes():
    widget = widgets.p_gain()
    before = widget.render()
    _set(widget, k=3.0)
    assert widget.render() != before


# --- Chapter 1: integrator_pulse ---------------------------------------------------------------------


def _pulse_response(t, system):
    """Closed forms for the unit pulse on [1, 2) from rest."""
    inside = np.clip(t - 1.0, 0.0, 1.0)
    if system == "single":
        return inside, None
    position = np.where(t < 2.0, inside**2 / 2, 0.5 + (t - 2.0))
    return position, inside


@pytest.mark.parametrize("system", ["single", "double"])
def test_integrator_pulse_matches_the_closed_form(system):
    widget = widgets.integrator_pulse()
    _set(widget, system="double" if system == "single" else "single")
    status = _set(widget, system=system)
    _assert_ok(status)
    t, x = _line_xy(widget.position)
    position, velocity = _pulse_response(t, system)
    np.testing.assert_allclose(x, position, atol=1e-9)
    t_u, u = _line_xy(widget.input_line)
    np.testing.assert_allclose(u, l12.pulse(1.0, 1.0, 2.0).sample(t_u), atol=0)
    _, v = _line_xy(widget.velocity)
    if system == "single":
        assert status.startswith("Single integrator: input sets velocity directly.")
        assert "holds at 1.00" in status
        assert v.size == 0
    else:
        assert status.startswith("Double integrator: input sets acceleration.")
        assert "keeps drifting at 1.00 per second" in status and "= 4.50" in status
        np.testing.assert_allclose(v, velocity, atol=1e-9)
    # the faint curve is the other integrator
    _, other = _line_xy(widget.other)
    other_position, _ = _pulse_response(t, "double" if system == "single" else "single")
    np.testing.assert_allclose(other, other_position, atol=1e-9)


def test_integrator_pulse_defaults_and_render():
    widget = widgets.integrator_pulse()
    assert widget.controls["system"].value == "single"
    assert widget.status_text.startswith("Single integrator: input sets velocity directly.")
    assert widget.sweep_values() == ["single", "double"]
    before = widget.render()
    _set(widget, system="double")
    assert widget.render() != before
    with pytest.raises(ValueError, match="system"):
        _module(widget).response("triple")


# --- Chapter 3: pid_cart -----------------------------------------------------------------------------


def _pid_label(kp, kd, ki):
    """An independent oracle for the loop's classification, from the characteristic polynomial."""
    polynomial = [1.0, kd, kp] if ki == 0 else [1.0, kd, kp, ki]
    worst = np.roots(polynomial).real.max()
    if worst < -1e-9:
        return "exponentially stable"
    return "unstable" if worst > 1e-7 else "marginally stable"


def _check_pid_cart(widget, kp, kd, ki, wind):
    module = _module(widget)
    status = _set(widget, kp=kp, kd=kd, ki=ki, wind=wind)
    _assert_ok(status)
    expected = l12.simulate(
        l12.double_integrator(),
        [-1.0, 0.0],
        module.T_FINAL,
        policy=l12.PID(kp=kp, kd=kd, ki=ki),
        disturbance=l12.constant(wind),
        dt=module.DT,
        bound=module.BOUND,
    )
    t, x = _line_xy(widget.line)
    np.testing.assert_allclose(t, expected.t)
    np.testing.assert_allclose(x, expected.position, rtol=1e-9, atol=1e-9)
    assert status.startswith(_pid_label(kp, kd, ki)), status
    np.testing.assert_allclose(widget.offset_line.get_ydata(), [wind / kp] * 2)
    if ki == 0:
        assert f"wind/K_p = {wind / kp:.2f}" in status
    if expected.diverged:
        assert expected.message in status
    return status, t, x


def test_pid_cart_defaults_follow_the_lecture():
    widget = widgets.pid_cart()
    assert widget.main_parameter in ("kd", "ki")
    expected = {"kp": ("Kp (stiffness)", 2.0), "kd": ("Kd (damping)", 0.5), "ki": ("Ki (integral)", 0.0)}
    for name, (label, value) in expected.items():
        assert widget.controls[name].description == label
        assert widget.controls[name].value == pytest.approx(value)
    assert "Try K_d = 0 first (rings), then raise it." in widget.status_text
    assert widget.status_text.startswith("exponentially stable")


@pytest.mark.parametrize("kp", [0.5, 2.0, 6.0])
def test_pid_cart_sweep(kp):
    widget = widgets.pid_cart()
    controls = widget.controls
    assert (controls["kp"].min, controls["kp"].max) == (0.5, 6.0)
    for kd in _slider_grid(controls["kd"], 4):
        for ki in [0.0, 0.4, 1.0, controls["ki"].max]:
            for wind in [controls["wind"].min, 0.0, 0.4, controls["wind"].max]:
                _check_pid_cart(widget, kp, kd, ki, wind)


def test_pid_cart_rings_without_damping():
    """Kd = Ki = 0: marginally stable, an undying cosine around the offset wind/Kp."""
    widget = widgets.pid_cart()
    status, t, x = _check_pid_cart(widget, 2.0, 0.0, 0.0, 0.4)
    assert status.startswith("marginally stable")
    offset = 0.4 / 2.0
    np.testing.assert_allclose(x, offset + (-1.0 - offset) * np.cos(np.sqrt(2.0) * t), atol=1e-8)


def test_pid_cart_damping_kills_the_ringing_and_leaves_the_offset():
    widget = widgets.pid_cart()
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
    widget = widgets.pid_cart()
    finals = []
    for ki in [0.0, 0.1, 0.4, 0.8]:
        status, _, x = _check_pid_cart(widget, 2.0, 2.0, ki, 0.4)
        finals.append(abs(x[-1]))
    assert finals[0] == pytest.approx(0.2, abs=1e-3)
    assert all(a > b for a, b in zip(finals, finals[1:], strict=False)), finals
    assert finals[-1] < 0.01
    assert "the integral erased the offset" in status


def test_pid_cart_too_much_integral_goes_unstable():
    widget = widgets.pid_cart()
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
def test_pid_cart_any_setting(kp, kd, ki, wind):
    _check_pid_cart(widgets.pid_cart(), kp, kd, ki, wind)


def test_pid_cart_render_changes_with_each_control():
    widget = widgets.pid_cart()
    images = [widget.render()]
    for name, value in [("kp", 4.0), ("kd", 1.5), ("ki", 0.3), ("wind", -0.5)]:
        _set(widget, **{name: value})
        images.append(widget.render())
    assert len(set(images)) == len(images)


# --- Chapter 4: stability_flavours -------------------------------------------------------------------


def _released(c, t):
    """Closed form of xddot = -x - c xdot from x = 1 at rest (|c| < 2 underdamped, c = 2 critical)."""
    if c == 2.0:
        return (1.0 + t) * np.exp(-t)  # the lecture's (x0 + (x0 + v0) t) e^{-t}
    omega = np.sqrt(1.0 - c**2 / 4)
    return np.exp(-c * t / 2) * (np.cos(omega * t) + c / (2 * omega) * np.sin(omega * t))


def test_stability_flavours_sweep_every_step():
    widget = widgets.stability_flavours()
    control = widget.controls["damping"]
    assert control.value == pytest.approx(0.60) and control.min < 0 < control.max
    steps = int(round((control.max - control.min) / control.step))
    for c in np.round(control.min + control.step * np.arange(steps + 1), 10):
        c = float(c)
        status = _set(widget, damping=c)
        _assert_ok(status)
        t, x = _line_xy(widget.line)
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
    widget = widgets.stability_flavours()
    status = _set(widget, damping=-0.5)
    # the envelope e^{t/4} passes the top of the view (|x| = 2) within the run
    assert "leaves the view" in status
    status = _set(widget, damping=0.0)
    assert "went 0.5 → 0.5" in status  # no damping: the energy is conserved
    status = _set(widget, damping=2.0)
    assert "slides home without a swing" in status
    t, x = _line_xy(widget.line)
    assert x.min() >= 0.0


def test_stability_flavours_reference_curves_and_render():
    widget = widgets.stability_flavours()
    module = _module(widget)
    faint = [line for line in widget.figure.axes[0].get_lines() if line.get_alpha()]
    assert [label for _, label, _ in module.REFERENCES] == [line.get_label() for line in faint]
    for line, (c, _, _) in zip(faint, module.REFERENCES, strict=True):
        t, x = _line_xy(line)
        np.testing.assert_allclose(x, _released(c, t), rtol=1e-7, atol=1e-8)
    before = widget.render()
    _set(widget, damping=-0.2)
    assert widget.render() != before
