"""Plants: the lecture's A and B, exact discretization, the drone's parameters."""

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg

import lecture12 as l12


def test_integrators_have_the_lecture_matrices():
    single, double = l12.single_integrator(), l12.double_integrator()
    np.testing.assert_array_equal(single.A, [[0.0]])
    np.testing.assert_array_equal(single.B, [[1.0]])
    np.testing.assert_array_equal(double.A, [[0.0, 1.0], [0.0, 0.0]])
    np.testing.assert_array_equal(double.B, [[0.0], [1.0]])


def test_zero_order_hold_is_exact():
    dt = 0.25
    sysd = l12.discretize(l12.double_integrator(), dt)
    np.testing.assert_allclose(sysd.A, [[1.0, dt], [0.0, 1.0]])
    np.testing.assert_allclose(sysd.B, [[dt**2 / 2], [dt]])
    A = np.array([[0.0, 1.0], [-2.0, -0.3]])
    B = np.array([[0.0], [1.0]])
    import control

    sysd = l12.discretize(control.ss(A, B, np.eye(2), 0), dt)
    np.testing.assert_allclose(sysd.A, scipy.linalg.expm(A * dt))
    integral = scipy.integrate.quad_vec(lambda s: scipy.linalg.expm(A * s) @ B, 0, dt)[0]
    np.testing.assert_allclose(sysd.B, integral, atol=1e-10)


def test_drone_params_are_frozen():
    drone = l12.PlanarQuadrotor()
    with pytest.raises(AttributeError):
        drone.mass = 2.0
    assert drone.hover_thrust == pytest.approx(drone.mass * drone.gravity)


A = [[0.0, 1.0], [0.0, 0.0]]


@pytest.mark.parametrize(
    ("call", "error", "pattern"),
    [
        (lambda: l12.discretize(l12.double_integrator(), 0), ValueError, "dt must be > 0"),
        (lambda: l12.discretize(A, 0.1), TypeError, "system must be a control.StateSpace"),
        (
            lambda: l12.discretize(l12.discretize(l12.double_integrator(), 0.1), 0.1),
            ValueError,
            "continuous-time",
        ),
        (lambda: l12.PlanarQuadrotor(mass=-1), ValueError, "mass must be > 0"),
        (lambda: l12.PlanarQuadrotor().f([0, 0, 0], [1, 0]), ValueError, "x must have 6 entries"),
    ],
)
def test_bad_input_names_the_argument(call, error, pattern):
    with pytest.raises(error, match=pattern):
        call()
