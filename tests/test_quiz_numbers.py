"""Every number a quiz question asks for, and every prediction it checks, computed with the package.

A worked-number question's right choice must contain the value the package computes, and no distractor
may; a prediction question's right choice must agree with what the widget's own ``update`` reports.
"""

import numpy as np
import pytest

import lecture12 as l12
from lecture12 import quiz, widgets

DOUBLE = l12.double_integrator()


def _question(chapter: int, number: int) -> quiz.Question:
    return quiz.load(chapter).questions[number - 1]


def lqr_preview_command() -> str:
    K, _, _ = l12.lqr(DOUBLE.A, DOUBLE.B, np.eye(2), 1.0)
    K_shown = np.round(K, 2)  # the question quotes the gain to two decimals
    u = float(-(K_shown @ np.array([0.5, -0.3]))[0])
    assert u == pytest.approx(float(-(K @ np.array([0.5, -0.3]))[0]), abs=0.005)
    return f"u = {u:+.2f}"


def zoh_input_matrix() -> str:
    B = l12.discretize(DOUBLE, 0.1).B[:, 0]
    return f"B_d = [{B[0]:.3g}, {B[1]:.3g}]"


def pulse_position_at_6s() -> str:
    run = l12.simulate(DOUBLE, [0.0, 0.0], 6.0, disturbance=l12.pulse(1.0, 1.0, 2.0), dt=0.001)
    status = widgets.integrator_pulse().update(system="double")
    assert f"x(6 s) = {run.position[-1]:.2f}" in status
    return f"At {run.position[-1]:.2f}"


def p_loop_at_2_5s() -> str:
    run = l12.simulate(l12.single_integrator(), [1.0], 2.5, policy=[[0.8]])
    return f"{run.position[-1]:.2f}:"


def pid_step_by_hand() -> str:
    u, integral = l12.pid_step(0.4, -0.2, 0.5, kp=2.0, kd=1.0, ki=0.2, dt=0.1)
    return f"u = {u:.2f}, then I = {integral:.2f}"


def pd_offset_kp4() -> str:
    status = widgets.pid_cart().update(kp=4.0, kd=2.0, ki=0.0, wind=0.4)
    offset = l12.iss_offset(0.4, 4.0)
    assert f"wind/K_p = {offset:.2f}" in status
    return f"{offset:.2f}:"


def lyapunov_alpha() -> str:
    return f"α = {l12.lyapunov_decay_rate(np.array([[2.0, 2.0], [0.0, 1.0]])):.2f}"


def routh_edge() -> str:
    # the largest Ki the widget's own loop classifies as stable, found on a fine grid
    cart = widgets.pid_cart()
    edge = None
    for ki in np.arange(0.05, 2.0001, 0.05):
        if "unstable" in cart.update(kp=2.0, kd=0.5, ki=float(ki), wind=0.4).split(":")[0].split(";")[0]:
            edge = round(float(ki) - 0.05, 2)
            break
    assert edge == pytest.approx(2.0 * 0.5), "Routh-Hurwitz: stable iff Kd Kp > Ki"
    return f"Ki = {edge:.2f}"


def pd_eigenvalues() -> str:
    eigenvalues = np.linalg.eigvals(l12.closed_loop(DOUBLE.A, DOUBLE.B, [[5.0, 2.0]]))
    upper = eigenvalues[np.argmax(eigenvalues.imag)]
    return f"At {upper.real:g} ± {upper.imag:g}i"


def iss_offset() -> str:
    return f"{l12.iss_offset(0.6, 3.0):.2f}:"


def lqr_gain_q4() -> str:
    K, _, _ = l12.lqr(DOUBLE.A, DOUBLE.B, np.diag([4.0, 0.0]), 1.0)
    return f"K = [{K[0, 0]:.2f}, {K[0, 1]:.2f}]"


def riccati_step() -> str:
    K, P = l12.riccati_recursion(1, 1, 1, 1, 2, N=1)
    return f"K_t = {K[0, 0, 0]:.2f}, P_t = {P[0, 0, 0]:.2f}"


def hover_thrust_entry() -> str:
    drone = l12.PlanarQuadrotor(mass=0.5, inertia=0.01, gravity=9.81)
    _, B = l12.linearize(drone.f, *drone.hover)
    return f"B = {B[4, 0]:.2f}"


#: (chapter, question number) -> the text the right choice, and only it, contains
NUMBERS = {
    (0, 3): lqr_preview_command,
    (1, 2): zoh_input_matrix,
    (1, 3): pulse_position_at_6s,
    (2, 2): p_loop_at_2_5s,
    (3, 2): pid_step_by_hand,
    (3, 4): pd_offset_kp4,
    (4, 2): lyapunov_alpha,
    (5, 2): routh_edge,
    (5, 5): pd_eigenvalues,
    (6, 2): iss_offset,
    (7, 2): lqr_gain_q4,
    (8, 2): riccati_step,
    (9, 2): hover_thrust_entry,
}


def test_every_number_question_is_pinned():
    questions = [q for chapter in quiz.CHAPTERS for q in quiz.load(chapter).questions]
    asked = {(q.chapter, q.number) for q in questions if q.kind == "number"}
    assert asked <= set(NUMBERS), f"number questions without a computation: {sorted(asked - set(NUMBERS))}"


@pytest.mark.parametrize("key", NUMBERS, ids=[f"ch{c}q{n}" for c, n in NUMBERS])
def test_the_right_choice_holds_the_computed_number_and_no_distractor_does(key):
    question = _question(*key)
    expected = NUMBERS[key]()
    shown = [text.replace("−", "-") for text in question.choices]  # the choices use Unicode minus signs
    assert [expected in text for text in shown] == [i == question.answer for i in range(4)], (
        expected,
        question.choices,
    )


# --- predictions against the widgets' own status lines --------------------------------------------------


def _right(chapter: int, number: int) -> str:
    question = _question(chapter, number)
    assert question.kind == "predict"
    return question.choices[question.answer]


def test_feedback_off_the_cart_leaves_the_view_within_a_few_seconds():
    status = widgets.feedback_cart().update(disturbance=0.4, feedback=False)
    left = float(status.split("left the view at t = ")[1].split(" s")[0])
    assert left < 4.0 and "leaves the view within a few seconds" in _right(0, 4)


def test_doubling_k_halves_the_time_constant():
    gain = widgets.p_gain()
    before = float(gain.update(k=0.8).split("every ")[1].split(" s")[0])
    after = float(gain.update(k=1.6).split("every ")[1].split(" s")[0])
    assert after == pytest.approx(before / 2, abs=0.01)
    assert f"to {1 / 1.6:.3f} s" in _right(2, 3)


def test_ki_past_kp_kd_is_unstable_in_the_pid_demo():
    status = widgets.pid_cart().update(kp=2.0, kd=0.5, ki=2.0, wind=0.4)
    assert status.startswith("unstable") and "leaves the view" in status
    assert "unstable" in _right(3, 3)


def test_zero_damping_conserves_the_energy():
    status = widgets.stability_flavours().update(damping=0.0)
    assert "went 0.5 → 0.5" in status and "stays at 0.5" in _right(4, 4)


def test_the_undamped_sampled_loop_is_unstable():
    status = widgets.eigenvalue_placement().update(Kp=1.0, Kd=0.0, T=0.1)
    z = float(status.split("largest |z| = ")[1].split(" ")[0])
    assert 1.0 < z < 1.01 and "the digital loop is unstable" in status
    assert "|z| just above 1" in _right(5, 4)


def test_without_feedforward_the_error_is_a_sine_of_amplitude_0_2():
    status = widgets.tracking_wind().update(wind=0.0, feedforward=False)
    assert "peak 0.200" in status and "amplitude about 0.2" in _right(6, 4)


def test_the_default_lqr_ratio_peaks_at_root_2():
    status = widgets.lqr_tradeoff().update(ratio=2.0)
    assert f"peak |u| = {np.sqrt(2):.2f}" in status and "1.41" in _right(7, 4)


def test_with_no_terminal_cost_the_last_gain_is_zero():
    status = widgets.riccati_stepper().update(N=10, Q=1.0, R=1.0, Qf=0.0, A=1.0, steps=1)
    assert "K = 0," in status and _right(8, 4).startswith("0.00")


def test_a_60_degree_tilt_sinks_the_real_drone():
    status = widgets.quadrotor_hover().update(tilt=60.0)
    sink = float(status.split("the real drone sinks ")[1].split(" m")[0])
    assert sink > 0.1 and "recovers" in status and "sinks noticeably" in _right(9, 4)
