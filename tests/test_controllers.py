"""The controller objects and the matrices they hand to simulate."""

import numpy as np
import pytest

import lecture12 as l12
from lecture12.controllers import REFERENCE_SIZE, ControllerMatrices, LinearPolicy


def test_pid_matrices_are_the_lecture_law():
    form = l12.PID(kp=1.0, kd=2.0, ki=0.1).matrices(2, 1)
    x, z, r = np.array([0.5, -0.3]), np.array([0.8]), np.zeros(3)
    u = form.D_x @ x + form.D_z @ z + form.D_r @ r + form.u_0
    assert u[0] == pytest.approx(0.02)


def test_state_feedback_about_an_operating_point():
    policy = l12.StateFeedback([[2.0, 0.0]], x_e=[1.0, 0.0], u_e=[0.5])
    np.testing.assert_allclose(policy(0.0, [1.5, 0.0]), [0.5 - 1.0])


def test_controller_matrices_fill_in_zeros_and_check_every_shape():
    law = ControllerMatrices(D_x=[[-1.0, -2.0]], u_0=[0.5])
    assert (law.n_states, law.n_inputs, law.n_controller_states) == (2, 1, 0)
    assert law.D_r.shape == (1, REFERENCE_SIZE) and law.C_z.shape == (0, 0)
    assert not law.reads_reference
    with pytest.raises(ValueError, match=r"D_z must have shape \(1, 1\) for 2 plant states, 1 inputs and 1"):
        ControllerMatrices(D_x=[[-1.0, -2.0]], D_z=[[1.0, 2.0]], z_0=[0.0])
    with pytest.raises(ValueError, match=r"C_r must have shape \(1, 3\)"):
        ControllerMatrices(D_x=[[-1.0, -2.0]], C_r=[[1.0]], z_0=[0.0])
    with pytest.raises(ValueError, match="u_0 has NaN"):
        ControllerMatrices(D_x=[[-1.0, -2.0]], u_0=[np.nan])
    with pytest.raises(TypeError):
        ControllerMatrices([[-1.0, -2.0]])  # every field by name
    with pytest.raises(ValueError, match="read-only"):
        law.D_x[0, 0] = 5.0


def test_the_builtin_controllers_follow_the_protocol():
    pid = l12.PID(2.0, 1.5, 1.0, integral0=0.25).matrices(2, 1)
    assert pid.reads_reference and pid.n_controller_states == 1
    np.testing.assert_array_equal(pid.z_0, [0.25])
    feedback = l12.StateFeedback([[2.0, 1.0]], x_e=[1.0, 0.0]).matrices(2, 1)
    np.testing.assert_array_equal(feedback.u_0, [2.0])
    assert isinstance(l12.PID(1.0), LinearPolicy) and isinstance(l12.StateFeedback([[1.0]]), LinearPolicy)
    assert not isinstance(l12.TimeVaryingFeedback(np.ones((2, 1, 1)), dt=1.0), LinearPolicy)


class IntegralAction:
    """A controller written outside the package: PID with the same gains, through the protocol."""

    def matrices(self, n_states, n_inputs):
        return ControllerMatrices(
            D_x=[[-2.0, -1.5]],
            D_z=[[-1.0]],
            D_r=[[2.0, 1.5, 0.0]],
            C_x=[[1.0, 0.0]],
            C_r=[[-1.0, 0.0, 0.0]],
            z_0=[0.0],
        )


@pytest.mark.parametrize(
    "system", [l12.double_integrator(), l12.discretize(l12.double_integrator(), 0.05)], ids=["ct", "dt"]
)
def test_a_linear_policy_from_outside_is_simulated_like_the_builtin_one(system):
    options = dict(disturbance=0.4, reference=l12.sine(0.5, 1.0))
    ours = l12.simulate(system, [-1.0, 0.0], 5.0, policy=IntegralAction(), **options)
    builtin = l12.simulate(system, [-1.0, 0.0], 5.0, policy=l12.PID(2.0, 1.5, 1.0), **options)
    np.testing.assert_array_equal(ours.x, builtin.x)
    np.testing.assert_array_equal(ours.u, builtin.u)
    np.testing.assert_array_equal(ours.controller_state, builtin.controller_state)


@pytest.mark.parametrize(
    ("call", "error", "pattern"),
    [
        (lambda: l12.PID(kp=np.nan), ValueError, "kp must be finite"),
        (lambda: l12.PID(kp=1.0, feedforward="yes"), TypeError, "feedforward must be True or False"),
        (lambda: l12.StateFeedback([[1.0, 2.0]], x_e=[0.0]), ValueError, "x_e must have 2 entries"),
        (lambda: l12.TimeVaryingFeedback(np.ones((2, 2)), dt=1.0), ValueError, r"shape \(N, m, n\)"),
    ],
)
def test_bad_input_names_the_argument(call, error, pattern):
    with pytest.raises(error, match=pattern):
        call()
