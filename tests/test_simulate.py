"""simulate() against the lecture's closed-form trajectories and python-control."""

import control
import numpy as np
import pytest

import lecture12 as l12

DOUBLE = l12.double_integrator()


def test_p_control_on_the_single_integrator_decays_exponentially():
    trajectory = l12.simulate(l12.single_integrator(), [2.0], 5.0, policy=[[1.3]])
    np.testing.assert_allclose(trajectory.position, 2.0 * np.exp(-1.3 * trajectory.t), atol=1e-9)


def test_p_alone_on_the_double_integrator_oscillates_forever():
    x0, v0 = 0.7, -0.4
    t, x, u = l12.simulate(DOUBLE, [x0, v0], 20.0, policy=[[1.0, 0.0]])
    np.testing.assert_allclose(x[:, 0], x0 * np.cos(t) + v0 * np.sin(t), atol=1e-6)
    np.testing.assert_allclose(u[:, 0], -x[:, 0], atol=1e-12)


def test_pd_on_the_double_integrator_matches_the_lecture_closed_form():
    x0, v0 = 1.0, 0.5
    t, x, _ = l12.simulate(DOUBLE, [x0, v0], 10.0, policy=[[1.0, 2.0]])
    np.testing.assert_allclose(x[:, 0], (x0 + (x0 + v0) * t) * np.exp(-t), atol=1e-6)


def test_double_integrator_without_control_runs_away_linearly():
    eps = 1e-3
    t, x, _ = l12.simulate(DOUBLE, [0.0, eps], 10.0)
    np.testing.assert_allclose(x[:, 0], eps * t, atol=1e-6)


def test_pid_policy_carries_its_integral_in_the_simulated_state():
    def run():
        return l12.simulate(DOUBLE, [-1.0, 0.0], 5.0, policy=l12.PID(2.0, 1.5, 1.0), disturbance=0.4)

    first, second = run(), run()
    np.testing.assert_array_equal(first.x, second.x)  # nothing carries over between runs
    np.testing.assert_allclose(np.gradient(first.controller_state[:, 0], first.t), first.x[:, 0], atol=2e-3)


def test_pd_leaves_the_offset_d_over_kp_and_the_integral_erases_it():
    wind, kp = 0.4, 2.0
    pd = l12.simulate(DOUBLE, [-1.0, 0.0], 40.0, policy=l12.PID(kp, 1.5, 0.0), disturbance=wind)
    assert pd.position[-1] == pytest.approx(wind / kp, abs=1e-6)
    pid = l12.simulate(DOUBLE, [-1.0, 0.0], 60.0, policy=l12.PID(kp, 1.5, 1.0), disturbance=wind)
    assert abs(pid.position[-1]) < 1e-6
    assert pid.controller_state[-1, 0] == pytest.approx(wind / 1.0, abs=1e-5)  # -Ki I cancels the wind


def test_the_lecture_integral_law_on_the_disturbed_single_integrator():
    # u = -2x - integral(x): differentiating gives xddot = -2 xdot - x, exponentially stable
    t, x, _ = l12.simulate(
        l12.single_integrator(), [0.0], 30.0, policy=l12.PID(2.0, 0.0, 1.0), disturbance=0.5
    )
    assert abs(x[-1, 0]) < 1e-7
    # closed form for x(0) = 0, I(0) = 0: x = d t e^{-t}
    np.testing.assert_allclose(x[:, 0], 0.5 * t * np.exp(-t), atol=1e-8)


def test_linear_loop_matches_python_control_forced_response():
    dt = 0.01
    t = np.arange(0, 5 + dt / 2, dt)
    wind = 0.3 * np.sin(2 * t)
    closed = control.ss([[0, 1, 0], [-2.0, -0.5, -1.0], [1, 0, 0]], [[0], [1], [0]], np.eye(3), 0)
    reference = control.forced_response(closed, t, wind, X0=[-1.0, 0.0, 0.0])
    ours = l12.simulate(
        DOUBLE, [-1.0, 0.0], 5.0, policy=l12.PID(2.0, 0.5, 1.0), disturbance=lambda s: 0.3 * np.sin(2 * s)
    )
    np.testing.assert_allclose(ours.x, reference.states[:2].T, atol=1e-9)


def test_tracking_with_feedforward_has_pure_error_dynamics():
    reference = l12.sine(amplitude=1.0, omega=1.0)
    kp, kd = 4.0, 3.0
    run = l12.simulate(
        DOUBLE, [0.0, 1.0], 10.0, policy=l12.PID(kp, kd, feedforward=True), reference=reference
    )
    # starting on the reference, the error stays zero (up to the first-order hold of the feedforward)
    np.testing.assert_allclose(run.position, np.sin(run.t), atol=2e-5)
    lagging = l12.simulate(DOUBLE, [0.0, 1.0], 10.0, policy=l12.PID(kp, kd), reference=reference)
    assert np.abs(lagging.position - np.sin(lagging.t)).max() > 0.1


def test_general_policy_is_sampled_and_held():
    dt = 0.05
    sysd = l12.discretize(DOUBLE, dt)
    ours = l12.simulate(DOUBLE, [1.0, 0.0], 3.0, policy=lambda t, x: -np.array([1.0, 1.0]) @ x, dt=dt)
    x = np.array([1.0, 0.0])
    for k in range(len(ours.t) - 1):
        x = sysd.A @ x + sysd.B[:, 0] * (-(x[0] + x[1]))
        np.testing.assert_allclose(ours.x[k + 1], x, atol=1e-12)


def test_discrete_plant_with_pid_repeats_pid_step():
    dt = 0.1
    sysd = l12.discretize(DOUBLE, dt)
    run = l12.simulate(sysd, [0.5, -0.3], 1.0, policy=l12.PID(1.0, 2.0, 0.1, integral0=0.8))
    u, integral = l12.pid_step(0.5, -0.3, 0.8, kp=1.0, kd=2.0, ki=0.1, dt=dt)
    assert run.u[0, 0] == pytest.approx(u)
    assert run.controller_state[1, 0] == pytest.approx(integral)


def test_time_varying_riccati_gains_on_a_discrete_plant():
    K, _ = l12.riccati_recursion(1, 1, 1, 1, 1, N=5)
    plant = control.ss([[1.0]], [[1.0]], [[1.0]], [[0.0]], 1.0)
    run = l12.simulate(plant, [1.0], 5.0, policy=l12.TimeVaryingFeedback(K, dt=1.0))
    x = 1.0
    for t in range(5):
        x = x - K[t, 0, 0] * x
        assert run.x[t + 1, 0] == pytest.approx(x)


def test_drone_lqr_on_the_linearization_recovers_from_a_small_tilt():
    drone = l12.PlanarQuadrotor()
    x_e, u_e = drone.hover
    A, B = l12.linearize(drone.f, x_e, u_e)
    K, _, _ = l12.lqr(A, B, np.eye(6), np.eye(2))
    x0 = np.zeros(6)
    x0[2] = np.deg2rad(10)
    run = l12.simulate(drone, x0, 8.0, policy=l12.StateFeedback(K, x_e, u_e), dt=0.005)
    assert not run.diverged
    assert np.abs(run.x[-1]).max() < 1e-2
    # the linear prediction agrees for a small tilt
    linear = l12.simulate(control.ss(A, B, np.eye(6), 0), x0, 8.0, policy=K, dt=0.005)
    assert np.abs(linear.x[:, 2] - run.x[:, 2]).max() < 0.01


def test_rk4_drone_matches_solve_ivp_free_fall_with_tilt():
    from scipy.integrate import solve_ivp

    drone = l12.PlanarQuadrotor()
    u = np.array([drone.hover_thrust * 1.1, 0.001])
    x0 = np.array([0, 0, 0.1, 0, 0, 0.0])
    run = l12.simulate(drone, x0, 2.0, policy=lambda t, x: u, dt=0.01)
    reference = solve_ivp(lambda t, x: drone.f(x, u), (0, 2.0), x0, t_eval=run.t, rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(run.x, reference.y.T, atol=1e-6)


def test_divergence_stops_with_a_flag_and_no_warnings():
    run = l12.simulate(DOUBLE, [1.0, 0.0], 200.0, policy=[[1.0, -1.0]], bound=1e3)
    assert run.diverged
    assert run.message.startswith("unstable: diverged at t = ")
    assert np.all(np.isfinite(run.x)) and np.abs(run.x).max() <= 1e3
    overflow = l12.simulate(DOUBLE, [1.0, 0.0], 5000.0, policy=[[1.0, -5.0]])
    assert overflow.diverged and np.all(np.isfinite(overflow.x))


def test_drone_divergence_is_flagged():
    drone = l12.PlanarQuadrotor()
    run = l12.simulate(drone, np.zeros(6), 100.0, policy=lambda t, x: [0.0, 0.0], bound=50.0)
    assert run.diverged and run.t[-1] < 100.0
    assert "diverged" in run.message


def test_trajectory_is_frozen_and_unpacks():
    run = l12.simulate(l12.single_integrator(), [1.0], 1.0, policy=[[1.0]])
    t, x, u = run
    assert x.shape == (len(t), 1) and u.shape == (len(t), 1)
    with pytest.raises(ValueError):
        run.x[0, 0] = 5.0
    with pytest.raises(AttributeError):
        run.t = None


def test_pulse_input_on_both_integrators():
    push = l12.pulse(1.0, 0.0, 1.0)
    single = l12.simulate(l12.single_integrator(), [0.0], 3.0, disturbance=push, dt=0.01)
    double = l12.simulate(DOUBLE, [0.0, 0.0], 3.0, disturbance=push, dt=0.01)
    # the single integrator stops when the pulse ends; the double keeps drifting
    after = np.searchsorted(single.t, 1.02)
    assert single.position[-1] == pytest.approx(single.position[after], abs=1e-12)
    assert double.position[-1] > double.position[after] + 1.5


@pytest.mark.parametrize(
    ("kwargs", "error", "pattern"),
    [
        (dict(x0=[1.0]), ValueError, "x0 must have 2 entries"),
        (dict(x0=[np.nan, 0]), ValueError, "x0 has NaN"),
        (dict(t_final=0), ValueError, "t_final must be > 0"),
        (dict(dt=0), ValueError, "dt must be > 0"),
        (dict(dt=-0.01), ValueError, "dt must be > 0"),
        (dict(policy=[[1.0, 2.0, 3.0]]), ValueError, r"policy gain K must have shape \(1, 2\)"),
        (dict(policy="fast"), TypeError, "policy must be None, a gain matrix"),
        (dict(policy=lambda t, x: [1.0, 2.0]), ValueError, "must return 1 input value"),
        (
            dict(policy=lambda t, x: 1 / 0),
            RuntimeError,
            "policy\\(t, x\\) failed at t = 0.000 s: ZeroDivisionError",
        ),
        (dict(disturbance=[1.0, 2.0, 3.0]), ValueError, "disturbance must give a vector of length 2"),
        (dict(disturbance=lambda t: np.nan), ValueError, "disturbance produced NaN"),
        (dict(reference=1.0), ValueError, "reference is only used by a PID policy"),
        (dict(policy=l12.PID(1.0), reference=lambda t: (1, 2)), ValueError, "reference must return"),
        (dict(bound=0), ValueError, "bound must be > 0"),
    ],
)
def test_simulate_rejects_bad_arguments(kwargs, error, pattern):
    args = dict(x0=[1.0, 0.0], t_final=1.0)
    args.update(kwargs)
    x0, t_final = args.pop("x0"), args.pop("t_final")
    with pytest.raises(error, match=pattern):
        l12.simulate(DOUBLE, x0, t_final, **args)


def test_simulate_rejects_unknown_systems_and_mismatched_controllers():
    with pytest.raises(TypeError, match="system must be a control.StateSpace"):
        l12.simulate([[0, 1], [0, 0]], [0, 0], 1.0)
    with pytest.raises(ValueError, match="kd must be 0 on a one-state plant"):
        l12.simulate(l12.single_integrator(), [1.0], 1.0, policy=l12.PID(1.0, 1.0))
    with pytest.raises(ValueError, match="PID drives a single input"):
        l12.simulate(l12.PlanarQuadrotor(), np.zeros(6), 1.0, policy=l12.PID(1.0))
    sysd = l12.discretize(DOUBLE, 0.1)
    with pytest.raises(ValueError, match="dt must match the discrete system's sample period"):
        l12.simulate(sysd, [0, 0], 1.0, dt=0.05)
    with pytest.raises(ValueError, match=r"K must have shape \(1, 2\)"):
        l12.simulate(DOUBLE, [0, 0], 1.0, policy=l12.StateFeedback([[1.0, 2.0, 3.0]]))
