"""Every number a quiz question asks for, and every prediction it checks, computed with the package.

A worked-number question's right choice must contain the value the package computes, and no distractor
may; a prediction question's right choice must agree with what the widget's own ``update`` reports.
"""

import numpy as np
import pytest
from support.widget_helpers import curve

import lecture12 as l12
from lecture12 import quiz, widgets
from lecture12.widgets.params import value_grid

DOUBLE = l12.double_integrator()


def _question(chapter: int, number: int) -> quiz.Question:
    return quiz.load(chapter).questions[number - 1]


def lqr_preview_command() -> str:
    K, _, _ = l12.lqr(DOUBLE.A, DOUBLE.B, np.eye(2), 1.0)
    K_shown = np.round(K, 2)  # the question quotes the gain to two decimals
    u = float(-(K_shown @ np.array([-0.6, 0.2]))[0])
    assert u == pytest.approx(float(-(K @ np.array([-0.6, 0.2]))[0]), abs=0.005)
    return f"u = {u:+.2f}"


def zoh_input_matrix() -> str:
    B = l12.discretize(DOUBLE, 0.2).B[:, 0]
    return f"B_d = [{B[0]:.3g}, {B[1]:.3g}]"


def pulse_position_at_4s() -> str:
    run = l12.simulate(DOUBLE, [0.0, 0.0], 6.0, disturbance=l12.pulse(1.0, 1.0, 2.0), dt=0.001)
    pulse = widgets.integrator_pulse()
    status = pulse.update(system="double")
    assert f"x(6 s) = {run.position[-1]:.2f}" in status
    t, x = curve(pulse, "position x(t)")
    drawn = float(np.interp(4.0, t, x))  # the solid curve the question asks the student to read
    assert drawn == pytest.approx(float(np.interp(4.0, run.t, run.position)), abs=0.01)
    return f"At {drawn:.2f}"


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
        if "unstable" in cart.update(kp=3.0, kd=0.5, ki=float(ki), wind=0.4).split(":")[0].split(";")[0]:
            edge = round(float(ki) - 0.05, 2)
            break
    assert edge == pytest.approx(3.0 * 0.5), "Routh-Hurwitz: stable iff Kd Kp > Ki"
    assert "Kp = 3 and Kd = 0.5" in _question(5, 2).question  # not the Kp = 2 edge the chapter prints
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
    drone = l12.PlanarQuadrotor(mass=0.8, inertia=0.02, gravity=9.81)
    _, B = l12.linearize(drone.f, *drone.hover)
    assert B[5, 1] == pytest.approx(50.0) and B[3, 0] == pytest.approx(0.0, abs=1e-9)
    return f"B[4, 0] = {B[4, 0]:.2f}"


def riccati_limit_q2() -> str:
    K_inf, P_inf, _ = l12.dlqr(1, 1, 2, 1)
    K_long, P_long = l12.riccati_recursion(1, 1, 2, 1, 0, N=60)
    assert P_long[0, 0, 0] == pytest.approx(P_inf[0, 0]) == pytest.approx(1 + np.sqrt(3))
    assert K_long[0, 0, 0] == pytest.approx(K_inf[0, 0])
    return f"P = {P_inf[0, 0]:.2f} and K = {K_inf[0, 0]:.2f}"


#: (chapter, question number) -> the text the right choice, and only it, contains
NUMBERS = {
    (0, 3): lqr_preview_command,
    (1, 2): zoh_input_matrix,
    (1, 3): pulse_position_at_4s,
    (2, 2): p_loop_at_2_5s,
    (3, 2): pid_step_by_hand,
    (3, 4): pd_offset_kp4,
    (4, 2): lyapunov_alpha,
    (5, 2): routh_edge,
    (5, 5): pd_eigenvalues,
    (6, 2): iss_offset,
    (7, 2): lqr_gain_q4,
    (8, 2): riccati_step,
    (8, 3): riccati_limit_q2,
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


def _left_the_view(status: str) -> float:
    return float(status.split("left the view at t = ")[1].split(" s")[0])


def test_a_quarter_of_the_push_doubles_the_time_to_leave_the_view():
    cart = widgets.feedback_cart()
    default = _left_the_view(cart.update(disturbance=0.4, feedback=False))
    quarter = _left_the_view(cart.update(disturbance=0.1, feedback=False))
    assert (
        quarter == pytest.approx(2 * default, abs=0.15) and quarter < 8.0
    )  # t = sqrt(2 gap / d), in the run
    assert f"at t = {default:.1f} s" in _question(0, 4).question
    assert f"At about {quarter:.0f} s, twice as late" in _right(0, 4)
    run_length = curve(cart, "cart position")[0][-1]
    (four_times,) = [c for c in _question(0, 4).choices if c.startswith("At about 14 s")]
    assert run_length == pytest.approx(8.0) and 14 > run_length and "within the 8 s run" in four_times


def test_four_times_the_gain_quarters_the_time_constant():
    gain = widgets.p_gain()
    before = float(gain.update(k=0.5).split("every ")[1].split(" s")[0])
    after = float(gain.update(k=2.0).split("every ")[1].split(" s")[0])
    assert after == pytest.approx(before / 4, abs=0.01) and before < 5.0  # both inside the plot
    question = _question(2, 3)
    assert "from 0.5 to 2" in question.question and "halve" not in question.question
    assert f"to {after:.2f} s" in _right(2, 3)
    assert f"from {before:.2f} s to {after:.2f} s" in question.feedback[question.answer]


def _verdict(status: str) -> str:
    return status.split(";")[0].split(":")[0]


def test_a_stiffer_spring_moves_the_routh_edge_in_the_pid_demo():
    cart = widgets.pid_cart()
    assert _verdict(cart.update(kp=2.0, kd=0.5, ki=1.5, wind=0.4)) == "unstable"
    status = cart.update(kp=4.0, kd=0.5, ki=1.5, wind=0.4)
    assert _verdict(status) == "exponentially stable" and "leaves the view" not in status
    assert "unstable at Ki = 1.5" in _question(3, 3).question
    assert "still rings after 20 s" in _right(3, 3) and "Kp Kd = 2 exceeds Ki = 1.5" in _right(3, 3)
    t, x = curve(cart, "cart position")
    slowest = max(np.roots([1.0, 0.5, 4.0, 1.5]), key=lambda root: root.real)
    last = t >= t[-1] - 2 * np.pi / abs(slowest.imag)  # the last period of the slowest swing
    question = _question(3, 3)
    feedback = question.feedback[question.answer]
    assert f"between about ${x[last].min():.2f}$ and $+{x[last].max():.2f}$" in feedback
    assert f"${slowest.real:.2f} \\pm {abs(slowest.imag):.2f}i$" in feedback and abs(x[-1]) > 0.1
    assert "0.10" not in " ".join(question.choices + question.feedback)  # Q4's answer, wind/Kp at Kp = 4


def test_slightly_negative_damping_grows_the_energy_slowly():
    flavours = widgets.stability_flavours()
    status = flavours.update(damping=-0.05)
    energy = float(status.split("→ ")[1].split(" ")[0])
    assert status.startswith("unstable") and energy > 0.5 and "leaves the view" not in status
    assert "leaves the view at t =" in flavours.update(damping=-0.5)
    question = _question(4, 4)
    assert _right(4, 4).startswith("It grows, slowly") and "stays in view for the 20 s" in _right(4, 4)
    assert f"from 0.5 to about {energy:.1f} by $t = 20$ s" in question.feedback[question.answer]


def test_the_undamped_sampled_loop_is_unstable_at_the_fastest_sampling():
    placement = widgets.eigenvalue_placement()
    assert placement.scene.params["T"].min == pytest.approx(0.02)
    status = placement.update(Kp=1.0, Kd=0.0, T=0.02)
    assert "largest |z| = 1.000 > 1" in status and "the digital loop is unstable" in status
    for T in (0.02, 0.1, 0.3):
        sampled = l12.discretize(DOUBLE, T)
        z = np.abs(np.linalg.eigvals(l12.closed_loop(sampled.A, sampled.B, [[1.0, 0.0]])))
        np.testing.assert_allclose(z, np.sqrt(1 + T**2 / 2), rtol=1e-9)
        shown = float(placement.update(Kp=1.0, Kd=0.0, T=T).split("largest |z| = ")[1].split(" ")[0])
        assert shown == pytest.approx(np.sqrt(1 + T**2 / 2), abs=5e-4)  # the widget's loop is this one
    assert "|z| = √(1 + T²/2) > 1" in _right(5, 4)


def test_without_feedforward_the_lag_and_the_wind_offset_add():
    tracking = widgets.tracking_wind()
    calm = tracking.update(wind=0.0, feedforward=False)
    assert "peak 0.200" in calm and "a lagging sine of amplitude 0.2" in _question(6, 4).question
    windy = tracking.update(wind=1.5, feedforward=False)
    mean = float(windy.split("mean ")[1].split(" ")[0])
    peak = float(windy.split("peak ")[1].split(",")[0])
    assert mean == pytest.approx(l12.iss_offset(1.5, 4.0), abs=0.005) and peak - mean == pytest.approx(
        0.2, abs=0.01
    )
    assert "amplitude about 0.2 around a mean of about 0.375" in _right(6, 4)
    question = _question(6, 4)
    assert f"a mean of {mean:.3f} and a peak of {peak:.3f}" in question.feedback[question.answer]


def test_the_lqr_peak_grows_like_the_root_of_the_ratio():
    trade = widgets.lqr_tradeoff()
    assert f"peak |u| = {np.sqrt(2):.2f}" in trade.update(ratio=2.0) and "1.41" in _question(7, 4).question
    assert 10.0 in value_grid(trade.scene.params["ratio"])
    status = trade.update(ratio=10.0)
    assert f"peak |u| = {np.sqrt(10):.2f}" in status and _right(7, 4).startswith(f"About {np.sqrt(10):.2f}")


def test_a_terminal_cost_above_the_limit_makes_p_fall():
    stepper = widgets.riccati_stepper()
    status = stepper.update(N=10, Q=1.0, R=1.0, Qf=3.0, A=1.0, steps=1)
    assert "K = 0.75, P = 1.75" in status and "ARE limit: K = 0.618, P = 1.618" in status
    assert _right(8, 4).startswith("K = 0.75, P = 1.75: P falls below Q_f = 3")


def test_a_90_degree_tilt_sinks_the_real_drone_twice_as_far():
    hover = widgets.quadrotor_hover()
    sink = {}
    for tilt in (60.0, 90.0):
        status = hover.update(tilt=tilt)
        assert "recovers" in status
        sink[tilt] = float(status.split("the real drone sinks ")[1].split(" m")[0])
    assert round(sink[60.0] * 100) == 25 and "about 25 cm" in _question(9, 4).question
    assert 0.5 < sink[90.0] and sink[90.0] > 2 * sink[60.0]
    assert "falls and hits the ground" in hover.update(tilt=120.0)
    assert _right(9, 4).startswith(
        "It sinks over half a metre, more than twice as far as at 60°, and then recovers"
    )
    question = _question(9, 4)
    assert f"about {sink[90.0]:.2f} m ({sink[60.0]:.2f} m at 60°)" in question.feedback[question.answer]


def test_the_90_degree_feedback_tells_the_flight_fly_90_gives():
    """The thrust swings past the vertical and lifts more than the weight; the early speed still sinks it."""
    hover = widgets.quadrotor_hover()
    nonlinear, _ = hover.scene.fly(90.0)
    drone = hover.scene.drone
    t, tilt, z = nonlinear.t, np.degrees(nonlinear.x[:, 2]), nonlinear.x[:, 1]
    lift = nonlinear.u[:, 0] * np.cos(nonlinear.x[:, 2]) / (drone.mass * drone.gravity)  # in units of mg
    crosses_level = float(t[np.flatnonzero(tilt < 0)[0]])
    lifts_more_than_weight = float(t[np.flatnonzero(lift > 1)[0]])
    figures = {
        "crosses level": f"level at about {crosses_level:.2f} s",
        "overshoot": f"overshoots to about −{-tilt.min():.0f}°",
        "lift above weight": f"lift exceeds weight from about {lifts_more_than_weight:.1f} s",
        "bottom": f"down until about {float(t[z.argmin()]):.2f} s",
        "sink": f"{-z.min():.2f} m",
    }
    assert tilt.min() < -30 and lift.max() > 1.2 and lifts_more_than_weight < crosses_level
    question = _question(9, 4)
    right, climbs = question.feedback[question.answer], question.feedback[3]
    assert f"peak about {lift.max():.2f} mg" in right
    for name, figure in figures.items():
        assert figure in right and figure in climbs, name
    for wrong in ("never points beyond", "less lift than weight all along", "until the drone levels"):
        assert wrong not in right + climbs


def _companion(kp: float, kd: float, ki: float) -> np.ndarray:
    """The PID cart's loop s^3 + Kd s^2 + Kp s + Ki as a state matrix (integral, position, velocity)."""
    return np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-ki, -kp, -kd]])


def test_the_integral_erases_the_offset_only_under_rouths_three_conditions():
    """Ch3 Q1 and Q3 state all of Routh's conditions; KpKd > Ki alone admits an unstable loop."""
    routh = "$K_d > 0$, $K_i > 0$ and $K_p K_d > K_i$"
    one = _question(3, 1)
    assert "asymptotically stable ($K_d > 0$, $K_i > 0$, $K_pK_d > K_i$" in one.feedback[one.answer]
    assert "on the edge $K_i = K_pK_d$ it rings forever" in one.feedback[one.answer]
    three = _question(3, 3)
    growing = [f for c, f in zip(three.choices, three.feedback, strict=True) if "growing amplitude" in c]
    assert routh in growing[0] and "exponentially stable iff " + routh in three.feedback[three.answer]
    assert l12.classify(_companion(2.0, 0.5, 1.0)) == "marginally stable"  # the edge Ki = Kp Kd
    assert l12.classify(_companion(1.0, -1.0, -2.0)) == "unstable"  # Kp Kd = -1 > Ki = -2, yet Kd < 0
    assert l12.classify(_companion(4.0, 0.5, 1.5)) == "exponentially stable"


def test_lqr_conditions_are_called_sufficient_not_needed():
    question = _question(7, 3)
    right = question.feedback[question.answer]
    assert "sufficient conditions" in right and "they are not necessary" in right and "needs" not in right
    plant = (
        l12.double_integrator()
    )  # Q = 0 on the velocity, yet Hurwitz: the conditions hold, as the choice says
    K, _, _ = l12.lqr(plant.A, plant.B, np.diag([2.0, 0.0]), 1.0)
    assert l12.classify(l12.closed_loop(plant.A, plant.B, K)) == "exponentially stable"
