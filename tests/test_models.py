"""Plants and linearization: the lecture's A and B, exact discretization, the drone's Jacobians."""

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


def _analytic_jacobians(drone, x, u):
    theta, thrust = x[2], u[0]
    m, inertia = drone.mass, drone.inertia
    A = np.zeros((6, 6))
    A[0:3, 3:6] = np.eye(3)
    A[3, 2] = -thrust * np.cos(theta) / m
    A[4, 2] = -thrust * np.sin(theta) / m
    B = np.zeros((6, 2))
    B[3, 0] = -np.sin(theta) / m
    B[4, 0] = np.cos(theta) / m
    B[5, 1] = 1 / inertia
    return A, B


@pytest.mark.parametrize(
    "params", [dict(), dict(mass=1.2, inertia=0.03, gravity=9.81), dict(mass=0.1, inertia=2e-4, gravity=3.7)]
)
def test_drone_linearization_matches_the_analytic_jacobian_at_hover(params):
    drone = l12.PlanarQuadrotor(**params)
    x_e, u_e = drone.hover
    assert np.abs(drone.f(x_e, u_e)).max() == 0.0
    A, B = l12.linearize(drone.f, x_e, u_e)
    A_ref, B_ref = _analytic_jacobians(drone, x_e, u_e)
    np.testing.assert_allclose(A, A_ref, atol=1e-6)
    np.testing.assert_allclose(B, B_ref, rtol=1e-8, atol=1e-6)
    # at hover: horizontal acceleration = -g * tilt, vertical = extra thrust / m
    assert A[3, 2] == pytest.approx(-drone.gravity)
    assert B[4, 0] == pytest.approx(1 / drone.mass)


def test_drone_linearization_away_from_hover():
    drone = l12.PlanarQuadrotor()
    x = np.array([0.3, -0.2, 0.4, 0.1, 0.0, -0.2])
    u = np.array([6.0, 0.01])
    A, B = l12.linearize(drone.f, x, u)
    A_ref, B_ref = _analytic_jacobians(drone, x, u)
    np.testing.assert_allclose(A, A_ref, atol=1e-7)
    np.testing.assert_allclose(B, B_ref, atol=1e-7)


def test_drone_params_are_frozen():
    drone = l12.PlanarQuadrotor()
    with pytest.raises(AttributeError):
        drone.mass = 2.0
    assert drone.hover_thrust == pytest.approx(drone.mass * drone.gravity)
