"""Eigenvalue classification, Lyapunov rates and the ISS offset, on the lecture's examples."""

import numpy as np
import pytest

import lecture12 as l12

A_DOUBLE = np.array([[0.0, 1.0], [0.0, 0.0]])
B_DOUBLE = np.array([[0.0], [1.0]])


def test_closed_loop_is_a_minus_bk():
    A_cl = l12.closed_loop(A_DOUBLE, B_DOUBLE, [[3.0, 4.0]])
    np.testing.assert_array_equal(A_cl, [[0.0, 1.0], [-3.0, -4.0]])


def test_pd_eigenvalues_repeated_minus_one():
    A_cl = l12.closed_loop(A_DOUBLE, B_DOUBLE, [[1.0, 2.0]])
    np.testing.assert_allclose(np.linalg.eigvals(A_cl), [-1.0, -1.0], atol=1e-7)
    assert l12.classify(A_cl) == "exponentially stable"


def test_pd_eigenvalues_on_the_imaginary_axis_without_damping():
    A_cl = l12.closed_loop(A_DOUBLE, B_DOUBLE, [[1.0, 0.0]])
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(A_cl)), [-1j, 1j])
    assert l12.classify(A_cl) == "marginally stable"


@pytest.mark.parametrize(
    ("A_cl", "expected"),
    [
        ([[0.0]], "marginally stable"),  # single integrator, u = 0: frozen where it started
        ([[-0.8]], "exponentially stable"),  # single integrator, u = -kx
        (A_DOUBLE, "unstable"),  # double integrator, u = 0: x = eps t
        ([[0.0, 1.0], [-1.0, 0.0]], "marginally stable"),  # u = -x: undamped oscillation
        ([[0.0, 1.0], [-1.0, -2.0]], "exponentially stable"),  # u = -x - 2 xdot
        ([[0.0, 1.0], [-1.0, 0.5]], "unstable"),  # negative damping
        (np.zeros((2, 2)), "marginally stable"),  # semisimple zero eigenvalues
    ],
)
def test_classify_the_chapter4_examples(A_cl, expected):
    assert l12.classify(A_cl) == expected


@pytest.mark.parametrize(
    ("A_cl", "expected"),
    [
        ([[0.5, 0.0], [0.0, -0.9]], "exponentially stable"),
        ([[1.0, 0.0], [0.0, 0.5]], "marginally stable"),
        ([[1.0, 1.0], [0.0, 1.0]], "unstable"),  # Jordan block on the unit circle
        ([[0.0, -1.0], [1.0, 0.0]], "marginally stable"),  # rotation: |lambda| = 1
        ([[1.01]], "unstable"),
    ],
)
def test_classify_discrete_uses_the_unit_circle(A_cl, expected):
    assert l12.classify(A_cl, discrete=True) == expected


def test_continuous_and_discrete_tests_disagree_where_they_should():
    # eigenvalue -1.5: stable in continuous time, outside the unit circle in discrete time
    assert l12.classify([[-1.5]]) == "exponentially stable"
    assert l12.classify([[-1.5]], discrete=True) == "unstable"


def test_classify_tolerance_is_respected():
    assert l12.classify([[1e-12]]) == "marginally stable"
    assert l12.classify([[1e-12]], tol=1e-14) == "unstable"


def test_lyapunov_rate_and_decay_rate():
    K = np.array([[2.0, 0.5], [0.5, 1.0]])
    x = np.array([1.0, -2.0])
    assert l12.lyapunov_rate(K, x) == pytest.approx(-(x @ K @ x))
    alpha = l12.lyapunov_decay_rate(K)
    assert alpha == pytest.approx(2 * np.linalg.eigvalsh(K).min())
    # Vdot <= -alpha V on many states
    rng = np.random.default_rng(0)
    for state in rng.normal(size=(200, 2)):
        assert l12.lyapunov_rate(K, state) <= -alpha * 0.5 * state @ state + 1e-12


def test_lyapunov_decay_rate_refuses_an_indefinite_gain():
    with pytest.raises(ValueError, match="positive definite"):
        l12.lyapunov_decay_rate([[1.0, 0.0], [0.0, -1.0]])


def test_lyapunov_certificate_agrees_with_the_eigenvalue_test():
    A_cl = np.array([[0.0, 1.0], [-2.0, -0.3]])
    P = l12.lyapunov_certificate(A_cl)
    np.testing.assert_allclose(A_cl.T @ P + P @ A_cl, -np.eye(2), atol=1e-10)
    assert np.all(np.linalg.eigvalsh(P) > 0)
    with pytest.raises(ValueError, match="not Hurwitz"):
        l12.lyapunov_certificate([[0.0, 1.0], [-1.0, 0.0]])


def test_iss_offset_matches_the_simulated_steady_state():
    d, k = 0.4, 2.0
    assert l12.iss_offset(d, k) == pytest.approx(0.2)
    trajectory = l12.simulate(l12.single_integrator(), [0.0], 20.0, policy=[[k]], disturbance=d)
    assert trajectory.x[-1, 0] == pytest.approx(d / k, abs=1e-8)


def test_classify_takes_discrete_by_keyword_only():
    with pytest.raises(TypeError):
        l12.classify([[0.5]], True)
    assert l12.classify([[0.5]], discrete=True) == "exponentially stable"


A = [[0.0, 1.0], [0.0, 0.0]]
B = [[0.0], [1.0]]
I2 = np.eye(2)


@pytest.mark.parametrize(
    ("call", "error", "pattern"),
    [
        (lambda: l12.closed_loop(A, B, [[1, 2, 3]]), ValueError, r"K must have shape \(1, 2\)"),
        (lambda: l12.closed_loop(A, B, [[1], [2]]), ValueError, "looks transposed"),
        (lambda: l12.classify([[1, 2, 3]]), ValueError, "A_cl must be square"),
        (lambda: l12.classify(A, discrete="yes"), TypeError, "discrete must be True or False"),
        (lambda: l12.classify(A, tol=0), ValueError, "tol must be > 0"),
        (lambda: l12.lyapunov_rate(I2, [1, 2, 3]), ValueError, "x must have 2 entries"),
        (lambda: l12.iss_offset(0.4, 0), ValueError, "k must be > 0"),
    ],
)
def test_bad_input_names_the_argument(call, error, pattern):
    with pytest.raises(error, match=pattern):
        call()
