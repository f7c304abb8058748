"""The lecture's hand-worked control-law numbers, and LQR/Riccati against scipy's ARE solvers."""

import control
import numpy as np
import pytest
import scipy.linalg
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import lecture12 as l12


def test_pid_step_matches_the_lecture():
    u, integral = l12.pid_step(0.5, -0.3, 0.8, kp=1.0, kd=2.0, ki=0.1, dt=0.1)
    # -0.5 (P) + 0.6 (D) - 0.08 (I)
    assert u == pytest.approx(0.02, abs=1e-12)
    assert integral == pytest.approx(0.85, abs=1e-12)


def test_pid_step_uses_the_integral_before_updating_it():
    u, integral = l12.pid_step(0.0, 0.0, 1.0, kp=0.0, kd=0.0, ki=1.0, dt=0.1)
    assert u == -1.0
    assert integral == 1.0


def test_tracking_law_feedforward_and_error_terms():
    assert l12.tracking_law(0.0, 0.0, 0.0, 0.0, 0.7, kp=3.0, kd=2.0) == pytest.approx(0.7)
    assert l12.tracking_law(1.0, 0.5, 0.0, 0.0, 0.0, kp=3.0, kd=2.0) == pytest.approx(-4.0)
    # for a fixed setpoint it collapses to PD
    assert l12.tracking_law(0.2, -0.1, 0.0, 0.0, 0.0, kp=1.0, kd=2.0) == pytest.approx(-0.2 + 0.2)


def test_scalar_riccati_steps_match_the_lecture():
    K, P = l12.riccati_recursion(1, 1, 1, 1, 1, N=2)
    assert K.shape == (2, 1, 1) and P.shape == (3, 1, 1)
    assert P[2, 0, 0] == 1.0  # P_N = Qf
    assert K[1, 0, 0] == pytest.approx(0.5) and P[1, 0, 0] == pytest.approx(1.5)
    assert K[0, 0, 0] == pytest.approx(0.6) and P[0, 0, 0] == pytest.approx(1.6)


def test_scalar_riccati_converges_to_the_positive_root_of_the_scalar_are():
    # scalar DARE with A = B = Q = R = 1: P = 1 + P - P^2 / (1 + P)  <=>  P^2 - P - 1 = 0
    positive_root = (1 + np.sqrt(5)) / 2
    K, P = l12.riccati_recursion(1, 1, 1, 1, 1, N=60)
    assert P[0, 0, 0] == pytest.approx(positive_root, rel=1e-12)
    assert K[0, 0, 0] == pytest.approx(positive_root / (1 + positive_root), rel=1e-12)
    assert P[0, 0, 0] == pytest.approx(scipy.linalg.solve_discrete_are(1, 1, 1, 1)[0, 0])


def test_double_integrator_lqr_gain_for_identity_weights():
    # closed form: P = [[sqrt3, 1], [1, sqrt3]], K = R^-1 B' P = [1, sqrt3]
    K, P, eigenvalues = l12.lqr([[0, 1], [0, 0]], [[0], [1]], np.eye(2), 1.0)
    np.testing.assert_allclose(K, [[1.0, np.sqrt(3)]], atol=1e-10)
    np.testing.assert_allclose(P, [[np.sqrt(3), 1.0], [1.0, np.sqrt(3)]], atol=1e-10)
    assert np.all(eigenvalues.real < 0)
    np.testing.assert_allclose(np.sort_complex(eigenvalues), np.sort_complex(np.roots([1, np.sqrt(3), 1])))


def test_lqr_solves_the_are_and_is_stable_for_the_drone():
    drone = l12.PlanarQuadrotor()
    A, B = l12.linearize(drone.f, *drone.hover)
    Q, R = np.diag([10, 10, 1, 1, 1, 1.0]), np.eye(2)
    K, P, eigenvalues = l12.lqr(A, B, Q, R)
    residual = A.T @ P + P @ A + Q - P @ B @ np.linalg.solve(R, B.T @ P)
    assert np.abs(residual).max() < 1e-8 * np.abs(P).max()
    assert l12.classify(l12.closed_loop(A, B, K)) == "exponentially stable"


def _random_stabilizable(data, discrete: bool):
    n = data.draw(st.integers(1, 4), label="n")
    m = data.draw(st.integers(1, 3), label="m")
    seed = data.draw(st.integers(0, 2**32 - 1), label="seed")
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n))
    B = rng.normal(size=(n, m))
    if not l12.is_stabilizable(A, B, discrete=discrete):
        B = np.eye(n)[:, :m] + B  # nudge into the generic (controllable) case
    C = rng.normal(size=(n, n))
    Q = C @ C.T + 0.1 * np.eye(n)
    D = rng.normal(size=(m, m))
    R = D @ D.T + 0.5 * np.eye(m)
    return A, B, Q, R


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_lqr_matches_scipy_continuous_are(data):
    A, B, Q, R = _random_stabilizable(data, discrete=False)
    if not l12.is_stabilizable(A, B):
        return
    K, P, eigenvalues = l12.lqr(A, B, Q, R)
    P_ref = scipy.linalg.solve_continuous_are(A, B, Q, R)
    np.testing.assert_allclose(P, P_ref, rtol=1e-6, atol=1e-8 * max(1.0, np.abs(P_ref).max()))
    np.testing.assert_allclose(K, np.linalg.solve(R, B.T @ P_ref), rtol=1e-6, atol=1e-8)
    assert np.all(np.linalg.eigvals(A - B @ K).real < 0)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
@pytest.mark.slow
def test_converged_riccati_recursion_matches_scipy_discrete_are(data):
    A, B, Q, R = _random_stabilizable(data, discrete=True)
    if not l12.is_stabilizable(A, B, discrete=True):
        return
    A = A / max(1.0, np.abs(np.linalg.eigvals(A)).max() / 1.5)  # keep the transient short
    P_ref = scipy.linalg.solve_discrete_are(A, B, Q, R)
    K_ref = np.linalg.solve(R + B.T @ P_ref @ B, B.T @ P_ref @ A)
    K, P = l12.riccati_recursion(A, B, Q, R, np.zeros_like(Q), N=400)
    scale = max(1.0, np.abs(P_ref).max())
    np.testing.assert_allclose(P[0], P_ref, rtol=1e-6, atol=1e-8 * scale)
    np.testing.assert_allclose(K[0], K_ref, rtol=1e-6, atol=1e-8 * scale)
    assert np.abs(np.linalg.eigvals(A - B @ K[0])).max() < 1
    np.testing.assert_allclose(P, np.transpose(P, (0, 2, 1)))  # every P_t symmetric


def test_riccati_recursion_matches_a_hand_unrolled_matrix_step():
    A = np.array([[1.0, 0.1], [0.0, 1.0]])
    B = np.array([[0.005], [0.1]])
    Q, R, Qf = np.diag([1.0, 0.1]), np.array([[0.01]]), np.diag([5.0, 1.0])
    K, P = l12.riccati_recursion(A, B, Q, R, Qf, N=3)
    S = R + B.T @ Qf @ B
    K_last = np.linalg.solve(S, B.T @ Qf @ A)
    P_last = Q + A.T @ Qf @ A - A.T @ Qf @ B @ K_last
    np.testing.assert_allclose(K[2], K_last)
    np.testing.assert_allclose(P[2], P_last)
    np.testing.assert_allclose(P[3], Qf)


def test_dlqr_agrees_with_python_control():
    sysd = l12.discretize(l12.double_integrator(), 0.1)
    K, P, eigenvalues = l12.dlqr(sysd.A, sysd.B, np.eye(2), 1.0)
    K_ref, P_ref, _ = control.dlqr(sysd.A, sysd.B, np.eye(2), 1.0)
    np.testing.assert_allclose(K, K_ref)
    assert np.all(np.abs(eigenvalues) < 1)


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
    ],
)
def test_bad_input_names_the_argument(call, error, pattern):
    with pytest.raises(error, match=pattern):
        call()
