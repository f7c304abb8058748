"""Linearization: the drone's Jacobians at hover and away from it, against the analytic ones."""

import numpy as np
import pytest

import lecture12 as l12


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


@pytest.mark.parametrize(
    ("call", "error", "pattern"),
    [
        (lambda: l12.linearize("f", [0], [0]), TypeError, "f must be callable"),
        (lambda: l12.linearize(lambda x, u: [np.nan], [0.0], [0.0]), ValueError, "f returned NaN"),
        (lambda: l12.linearize(lambda x, u: [0.0, 0.0], [0.0], [0.0]), ValueError, "must have 1 entries"),
        # a function written for other shapes: the argument is named, not a raw TypeError or IndexError
        (lambda: l12.linearize(lambda x: x, [0.0], [0.0]), ValueError, r"^f: expected a function f\(x, u\)"),
        (
            lambda: l12.linearize(lambda x, u, p: x, [0.0], [0.0]),
            ValueError,
            r"signature <lambda>\(x, u, p\)",
        ),
        (
            lambda: l12.linearize(lambda x, u: x + u[1], [0.0], [0.0]),
            ValueError,
            r"^f: calling f\(x, u\) with x of 1",
        ),
        (lambda: l12.linearize(lambda x, u: x @ u, [0.0, 1.0], [0.0]), ValueError, "u of 1 \\(u_e\\) failed"),
        (
            lambda: l12.linearize(lambda x, u: [x, u], [0.0, 1.0], [0.0]),
            ValueError,
            "^f: must return xdot as one 1-D",
        ),
    ],
)
def test_bad_input_names_the_argument(call, error, pattern):
    with pytest.raises(error, match=pattern):
        call()
