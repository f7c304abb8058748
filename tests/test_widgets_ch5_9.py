"""The chapter 5-9 interactives: every control over its range, the plotted data against the package."""

from __future__ import annotations

import importlib
import itertools
import warnings

import numpy as np
import pytest

import lecture12 as l12
from lecture12 import widgets


def make(name: str):
    """Build a widget through its factory, as a notebook does."""
    return getattr(widgets, name)()


def grid(control, count: int = 5) -> list:
    """``count`` values spread over a slider's whole range, ends included (exponents for a log slider)."""
    if hasattr(control, "base"):
        return [float(control.base**e) for e in np.linspace(control.min, control.max, count)]
    if isinstance(control.value, bool):
        return [False, True]
    values = np.linspace(control.min, control.max, count)
    if isinstance(control.value, int):
        return sorted({int(round(v)) for v in values})
    return [float(v) for v in values]


def drive(widget, **values) -> str:
    """Set controls the way a student does (through ``control.value``) and return the status shown."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for name, value in values.items():
            widget.controls[name].value = value
    status = widget.status_text
    assert status, f"empty status for {values}"
    assert not status.startswith("error"), f"{values}: {status}"
    return status


def sweep(widget, names: list[str], count: int = 5):
    """Every combination of ``count`` values of each named control, driven through the controls."""
    for combination in itertools.product(*(grid(widget.controls[name], count) for name in names)):
        values = dict(zip(names, combination, strict=True))
        yield values, drive(widget, **values)


def assert_render_changes(widget, name: str, value) -> None:
    before = widget.render()
    drive(widget, **{name: value})
    assert widget.render() != before, f"the figure did not change when {name} changed"


def offsets_as_complex(scatter) -> np.ndarray:
    points = np.asarray(scatter.get_offsets(), dtype=float)
    return np.sort_complex(points[:, 0] + 1j * points[:, 1])


# --- chapter 5: eigenvalue placement ---------------------------------------------------------------


@pytest.fixture
def placement():
    return make("eigenvalue_placement")


def test_placement_defaults_read_the_lecture(placement):
    assert placement.values == {"Kp": 1.0, "Kd": 2.0, "T": pytest.approx(0.1)}
    assert placement.status_text.startswith("Both poles in the left half-plane: exponentially stable.")
    np.testing.assert_allclose(offsets_as_complex(placement.poles), [-1, -1], atol=1e-6)


def test_placement_sweep_plots_the_package_eigenvalues(placement):
    plant = l12.double_integrator()
    for values, status in sweep(placement, ["Kp", "Kd", "T"], count=4):
        K = [[values["Kp"], values["Kd"]]]
        A_cl = l12.closed_loop(plant.A, plant.B, K)
        np.testing.assert_allclose(
            offsets_as_complex(placement.poles), np.sort_complex(np.linalg.eigvals(A_cl)), atol=1e-9
        )
        sampled = l12.discretize(plant, values["T"])
        A_sampled = l12.closed_loop(sampled.A, sampled.B, K)
        np.testing.assert_allclose(
            offsets_as_complex(placement.sampled), np.sort_complex(np.linalg.eigvals(A_sampled)), atol=1e-9
        )
        continuous = l12.classify(A_cl)
        if continuous == "exponentially stable":
            assert status.startswith("Both poles in the left half-plane")
        else:
            assert continuous in status.lower()
        sampled_unstable = l12.classify(A_sampled, discrete=True) == "unstable"
        assert ("digital loop is unstable" in status) == sampled_unstable


def test_placement_kd_zero_is_marginal_and_negative_kp_unstable(placement):
    status = drive(placement, Kd=0.0, Kp=1.0)
    assert "marginally stable" in status and "+1.00i" in status
    assert "unstable" in drive(placement, Kp=-1.0, Kd=2.0).split(".")[0].lower()
    assert "double pole at 0" in drive(placement, Kp=0.0, Kd=0.0)


def test_placement_long_sample_period_breaks_a_stable_loop(placement):
    status = drive(placement, Kp=8.0, Kd=6.0, T=0.6)
    assert status.startswith("Both poles in the left half-plane")
    assert "digital loop is unstable" in status and "sample period is too long" in status
    assert "outside the view" in status


def test_placement_render_changes(placement):
    assert_render_changes(placement, "Kd", 0.0)
    assert_render_changes(placement, "T", 0.5)


# --- chapter 6: tracking under wind ------------------------------------------------------------------


@pytest.fixture
def tracking():
    return make("tracking_wind")


def status_number(status: str, label: str) -> float:
    """The number printed right after ``label`` in a status line."""
    tail = status.split(label, 1)[1].strip()
    return float(tail.split()[0].rstrip(",.()"))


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
        np.testing.assert_allclose(tracking.cart_line.get_xdata(), expected.t)
        np.testing.assert_allclose(tracking.cart_line.get_ydata(), expected.position, atol=1e-12)
        target = np.sin(module.OMEGA * expected.t) * module.AMPLITUDE
        np.testing.assert_allclose(tracking.error_line.get_ydata(), expected.position - target, atol=1e-12)
        offset = l12.iss_offset(values["wind"], module.KP)
        np.testing.assert_allclose(tracking.offset_line.get_ydata(), [offset, offset])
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


# --- chapter 7: the LQR Q/R trade-off ----------------------------------------------------------------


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
        np.testing.assert_allclose(tradeoff.position_line.get_xdata(), expected.t)
        np.testing.assert_allclose(tradeoff.position_line.get_ydata(), expected.position, atol=1e-9)
        np.testing.assert_allclose(tradeoff.effort_line.get_ydata(), expected.u[:, 0], atol=1e-9)
        A_cl = l12.closed_loop(plant.A, plant.B, K)
        assert l12.classify(A_cl) == "exponentially stable"  # optimal AND stable
        np.testing.assert_allclose(
            offsets_as_complex(tradeoff.pole_dots), np.sort_complex(np.linalg.eigvals(A_cl)), atol=1e-9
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


# --- chapter 8: the Riccati stepper ------------------------------------------------------------------


@pytest.fixture
def stepper():
    return make("riccati_stepper")


def test_stepper_defaults_read_the_lecture(stepper):
    assert stepper.values == {"N": 10, "Q": 1.0, "R": 1.0, "Qf": 1.0, "A": 1.0, "steps": 2}
    status = stepper.status_text
    assert status.startswith("Step 1 back (t = 9): K = 0.5, P = 1.5. Step 2 back (t = 8): K = 0.6, P = 1.6.")
    golden = (1 + np.sqrt(5)) / 2  # the positive root of P^2 - P - 1 = 0
    assert f"ARE limit: K = {golden - 1:.4g}, P = {golden:.4g}" in status
    np.testing.assert_allclose(stepper.P_line.get_ydata(), [1.6, 1.5, 1.0])
    np.testing.assert_allclose(stepper.K_line.get_ydata(), [0.6, 0.5])


def check_stepper_artists(stepper, values) -> None:
    N, A, steps = values["N"], values["A"], values["steps"]
    K, P = l12.riccati_recursion(A, 1.0, values["Q"], values["R"], values["Qf"], N)
    K_inf, P_inf, _ = l12.dlqr(A, 1.0, values["Q"], values["R"])
    first = N - min(steps, N)
    np.testing.assert_allclose(stepper.P_line.get_xdata(), np.arange(first, N + 1))
    np.testing.assert_allclose(stepper.P_line.get_ydata(), P[first:, 0, 0])
    np.testing.assert_allclose(stepper.K_line.get_ydata(), K[first:, 0, 0])
    np.testing.assert_allclose(stepper.P_limit.get_ydata(), [P_inf[0, 0]] * 2)
    np.testing.assert_allclose(stepper.K_limit.get_ydata(), [K_inf[0, 0]] * 2)
    # x_{t+1} = (A - K_t) x_t, iterated by hand
    x = [1.0]
    for k in K[:, 0, 0]:
        x.append((A - k) * x[-1])
    np.testing.assert_allclose(stepper.x_line.get_ydata(), x, rtol=1e-12, atol=1e-15)
    steady = (A - K_inf[0, 0]) ** np.arange(N + 1)
    np.testing.assert_allclose(stepper.x_steady.get_ydata(), steady, rtol=1e-12, atol=1e-15)


def test_stepper_sweep_horizon_and_steps(stepper):
    for values, status in sweep(stepper, ["N", "steps"], count=5):
        check_stepper_artists(stepper, stepper.values)
        done = min(values["steps"], values["N"])
        if done:
            assert f"Step {done} back (t = {values['N'] - done})" in status
        if values["steps"] > values["N"]:
            assert "has only" in status


def test_stepper_sweep_weights_and_plant(stepper):
    drive(stepper, N=12, steps=12)
    for pair in (["Q", "R"], ["Qf", "A"], ["R", "A"]):
        for _ in sweep(stepper, pair, count=4):
            check_stepper_artists(stepper, stepper.values)


def test_stepper_long_recursion_meets_the_riccati_limit(stepper):
    status = drive(stepper, N=30, steps=30, Qf=0.0)
    assert "The sweep has reached t = 0." in status
    K_inf, P_inf, _ = l12.dlqr(1, 1, 1, 1)
    np.testing.assert_allclose(stepper.P_line.get_ydata()[0], P_inf[0, 0], rtol=1e-9)
    np.testing.assert_allclose(stepper.K_line.get_ydata()[0], K_inf[0, 0], rtol=1e-9)


def test_stepper_render_changes(stepper):
    assert_render_changes(stepper, "steps", 5)
    assert_render_changes(stepper, "N", 20)
    assert_render_changes(stepper, "Qf", 4.0)


# --- chapter 9: LQR at hover on the nonlinear drone ------------------------------------------------------


@pytest.fixture
def hover():
    return make("quadrotor_hover")


def hover_runs(tilt: float):
    """The nonlinear flight and the linear prediction, recomputed from the public API."""
    import control

    module = importlib.import_module("lecture12.widgets.quadrotor_hover")
    drone = l12.PlanarQuadrotor()
    x_e, u_e = drone.hover
    A, B = l12.linearize(drone.f, x_e, u_e)
    K, _, _ = l12.lqr(A, B, module.Q, module.R)
    x0 = np.zeros(6)
    x0[2] = np.radians(tilt)
    policy = l12.StateFeedback(K, x_e, u_e)
    nonlinear = l12.simulate(drone, x0, module.T_FINAL, policy=policy, dt=module.DT, bound=1e3)
    linear_model = control.ss(A, B, np.eye(6), np.zeros((6, 2)))
    linear = l12.simulate(linear_model, x0, module.T_FINAL, policy=K, dt=module.DT)
    return nonlinear, linear, module.HOVER_HEIGHT


def test_hover_defaults(hover):
    assert hover.values == {"tilt": 20.0}
    assert hover.status_text.startswith("Tilt 20°: the nonlinear drone recovers to hover.")


def test_hover_sweep_plots_nonlinear_and_linear_runs(hover):
    deviations = []
    for values, status in sweep(hover, ["tilt"], count=16):
        nonlinear, linear, height = hover_runs(values["tilt"])
        crashed = np.flatnonzero(nonlinear.x[:, 1] < -height)
        shown = nonlinear.t.size if crashed.size == 0 else crashed[0] + 1
        np.testing.assert_allclose(hover.theta_nonlinear.get_xdata(), nonlinear.t[:shown])
        np.testing.assert_allclose(hover.theta_nonlinear.get_ydata(), np.degrees(nonlinear.x[:shown, 2]))
        np.testing.assert_allclose(hover.path_nonlinear.get_xdata(), nonlinear.x[:shown, 0])
        np.testing.assert_allclose(hover.path_nonlinear.get_ydata(), nonlinear.x[:shown, 1])
        np.testing.assert_allclose(hover.theta_linear.get_ydata(), np.degrees(linear.x[:, 2]), atol=1e-9)
        np.testing.assert_allclose(hover.path_linear.get_xdata(), linear.x[:, 0], atol=1e-9)
        np.testing.assert_allclose(hover.path_linear.get_ydata(), 0.0, atol=1e-9)  # no altitude change
        gap = np.hypot(*(nonlinear.x[:shown, :2] - linear.x[:shown, :2]).T).max()
        assert status_number(status, "linear prediction:") == pytest.approx(gap, abs=1e-3)
        if not crashed.size:  # a crash cuts the comparison short, so only flights that recover are ranked
            deviations.append(gap)
        assert ("hits the ground" in status) == bool(crashed.size)
        assert (len(hover.crash_marker.get_xdata()) == 1) == bool(crashed.size)
    # the linearization is exact at hover and drifts off as the tilt grows
    assert deviations[0] == pytest.approx(0.0, abs=1e-9)
    assert deviations == sorted(deviations) and len(deviations) > 8


def test_hover_small_tilt_matches_and_large_tilt_falls(hover):
    small = drive(hover, tilt=5.0)
    assert "recovers" in small and status_number(small, "linear prediction:") < 0.01
    assert "recovers" in drive(hover, tilt=90.0)
    large = drive(hover, tilt=150.0)
    assert "falls and hits the ground" in large
    assert "linearization fails" in large


def test_hover_render_changes(hover):
    assert_render_changes(hover, "tilt", 60.0)


# --- every chapter 5-9 widget ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "factory", ["eigenvalue_placement", "tracking_wind", "lqr_tradeoff", "riccati_stepper", "quadrotor_hover"]
)
def test_scrubber_sweeps_the_main_parameter(factory):
    widget = make(factory)
    before = dict(widget.values)
    frames = widget.frames()
    assert len(frames) >= 2
    assert all(status and not status.startswith("error") for _, _, status in frames)
    assert len({png for _, png, _ in frames}) == len(frames), "two scrubber frames are identical"
    assert widget.values == before
    assert "<input type='range'" in widget.scrubber_html(values=[frames[0][0], frames[-1][0]])
