"""Bad input gets a clear error naming the argument, never a deep traceback or a silent NaN."""

import numpy as np
import pytest

import lecture12 as l12

A = [[0.0, 1.0], [0.0, 0.0]]
B = [[0.0], [1.0]]
I2 = np.eye(2)


@pytest.mark.parametrize(
    ("call", "error", "pattern"),
    [
        (lambda: l12.lqr([[0, 1, 2], [0, 0, 1]], B, I2, 1), ValueError, "A must be square"),
        (lambda: l12.lqr(A, [[0], [1], [2]], I2, 1), ValueError, "B must have 2 rows"),
        (lambda: l12.lqr(A, B, np.eye(3), 1), ValueError, "Q must be 2x2"),
        (lambda: l12.lqr(A, B, [[1, 2], [0, 1]], 1), ValueError, "Q must be symmetric"),
        (lambda: l12.lqr(A, B, -I2, 1), ValueError, "Q must be positive semidefinite"),
        (lambda: l12.lqr(A, B, I2, 0), ValueError, "R must be positive definite"),
        (lambda: l12.lqr(A, B, I2, -1), ValueError, "R must be positive definite"),
        (lambda: l12.lqr(A, B, I2, [[1, 1], [0, 1]]), ValueError, "R must be 1x1"),
        (lambda: l12.lqr([[np.nan, 1], [0, 0]], B, I2, 1), ValueError, "A has NaN"),
        (lambda: l12.lqr(A, [[np.inf], [1]], I2, 1), ValueError, "B has NaN or infinite"),
        (lambda: l12.lqr([[1, 0], [0, -1]], B, I2, 1), ValueError, "not stabilizable"),
        (lambda: l12.lqr(A, B, np.zeros((2, 2)), 1), ValueError, "no stabilizing solution"),
        (
            lambda: l12.dlqr([[1.0, 0], [0, 0.5]], [[1], [1]], np.zeros((2, 2)), 1),
            ValueError,
            "no stabilizing",
        ),
        (lambda: l12.lqr(None, B, I2, 1), TypeError, "A must be a matrix"),
        (lambda: l12.lqr("abc", B, I2, 1), TypeError, "A must be a matrix"),
        (lambda: l12.dlqr([[2.0, 0], [0, 0.5]], [[0], [1]], I2, 1), ValueError, "not stabilizable"),
        (lambda: l12.riccati_recursion(A, B, I2, 1, I2, 0), ValueError, "N must be >= 1"),
        (lambda: l12.riccati_recursion(A, B, I2, 1, I2, 2.5), TypeError, "N must be an integer"),
        (lambda: l12.riccati_recursion(A, B, I2, 1, [[1, 0], [1, 1]], 3), ValueError, "Qf must be symmetric"),
        (lambda: l12.riccati_recursion(A, B, I2, [[0.0]], I2, 3), ValueError, "R must be positive definite"),
        (lambda: l12.pid_step(0.5, -0.3, 0.8, 1, 2, 0.1, dt=0), ValueError, "dt must be > 0"),
        (lambda: l12.pid_step(0.5, -0.3, 0.8, 1, 2, 0.1, dt=-0.1), ValueError, "dt must be > 0"),
        (lambda: l12.pid_step(np.nan, -0.3, 0.8, 1, 2, 0.1, 0.1), ValueError, "x must be finite"),
        (lambda: l12.pid_step([1, 2], -0.3, 0.8, 1, 2, 0.1, 0.1), TypeError, "x must be a real number"),
        (lambda: l12.closed_loop(A, B, [[1, 2, 3]]), ValueError, r"K must have shape \(1, 2\)"),
        (lambda: l12.closed_loop(A, B, [[1], [2]]), ValueError, "looks transposed"),
        (lambda: l12.classify([[1, 2, 3]]), ValueError, "A_cl must be square"),
        (lambda: l12.classify(A, discrete="yes"), TypeError, "discrete must be True or False"),
        (lambda: l12.classify(A, tol=0), ValueError, "tol must be > 0"),
        (lambda: l12.lyapunov_rate(I2, [1, 2, 3]), ValueError, "x must have 2 entries"),
        (lambda: l12.iss_offset(0.4, 0), ValueError, "k must be > 0"),
        (lambda: l12.discretize(l12.double_integrator(), 0), ValueError, "dt must be > 0"),
        (lambda: l12.discretize(A, 0.1), TypeError, "system must be a control.StateSpace"),
        (
            lambda: l12.discretize(l12.discretize(l12.double_integrator(), 0.1), 0.1),
            ValueError,
            "continuous-time",
        ),
        (lambda: l12.linearize("f", [0], [0]), TypeError, "f must be callable"),
        (lambda: l12.linearize(lambda x, u: [np.nan], [0.0], [0.0]), ValueError, "f returned NaN"),
        (lambda: l12.linearize(lambda x, u: [0.0, 0.0], [0.0], [0.0]), ValueError, "must have 1 entries"),
        (lambda: l12.PlanarQuadrotor(mass=-1), ValueError, "mass must be > 0"),
        (lambda: l12.PlanarQuadrotor().f([0, 0, 0], [1, 0]), ValueError, "x must have 6 entries"),
        (lambda: l12.PID(kp=np.nan), ValueError, "kp must be finite"),
        (lambda: l12.PID(kp=1.0, feedforward="yes"), TypeError, "feedforward must be True or False"),
        (lambda: l12.StateFeedback([[1.0, 2.0]], x_e=[0.0]), ValueError, "x_e must have 2 entries"),
        (lambda: l12.TimeVaryingFeedback(np.ones((2, 2)), dt=1.0), ValueError, r"shape \(N, m, n\)"),
        (lambda: l12.pulse(1.0, 2.0, 1.0), ValueError, "stop must be after start"),
    ],
)
def test_bad_input_names_the_argument(call, error, pattern):
    with pytest.raises(error, match=pattern):
        call()


def test_a_wrong_size_weight_names_what_it_must_match():
    two_inputs = [[0.0, 1.0], [1.0, 0.0]]
    expected = r"R must be 2x2 to match the 2 columns of B \(one per input\), got shape \(1, 1\)"
    with pytest.raises(ValueError, match=expected):
        l12.lqr(A, two_inputs, I2, 1.0)
    with pytest.raises(ValueError, match=expected):
        l12.riccati_recursion(A, two_inputs, I2, 1.0, I2, 3)
    with pytest.raises(ValueError, match=r"R must be 1x1 to match the 1 column of B \(one per input\)"):
        l12.dlqr(A, B, I2, np.eye(2))
    with pytest.raises(ValueError, match="Q must be 2x2 to match A,"):
        l12.lqr(A, B, np.eye(3), 1.0)
    with pytest.raises(ValueError, match="Qf must be 2x2 to match A,"):
        l12.riccati_recursion(A, B, I2, 1.0, np.eye(3), 3)
    with pytest.raises(ValueError, match="Q must be 2x2 to match A_cl,"):
        l12.lyapunov_certificate([[0.0, 1.0], [-1.0, -2.0]], Q=np.eye(3))


DOUBLE = l12.double_integrator()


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
