"""Every number the chapters' prose claims about a widget, pinned to the widget's own ``update``.

Each test reads the sentence from the notebook cell (so an edit of the prose is caught) and recomputes the
number from the widget's status line or from the curve it draws (so a change of the widget is caught).
"""

from pathlib import Path

import nbformat
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from support.widget_helpers import curve

import lecture12 as l12
from lecture12 import widgets
from lecture12.widgets.params import value_grid

NOTEBOOKS = Path(__file__).resolve().parent.parent / "notebooks"


def cell(chapter: int, cell_id: str) -> str:
    """The source of one cell of a chapter notebook, found by its id."""
    (path,) = NOTEBOOKS.glob(f"{chapter:02d}_*.ipynb")
    for entry in nbformat.read(path, as_version=4).cells:
        if entry.id == cell_id:
            return entry.source
    raise KeyError(f"{path.name} has no cell {cell_id}")


def settling_time(t: np.ndarray, x: np.ndarray, start: float, band: float = 0.02) -> float:
    """When x enters, for good, the band of ``band`` times the distance travelled around its final value."""
    final = x[-1]
    outside = np.flatnonzero(np.abs(x - final) > band * abs(final - start))
    return float(t[outside[-1] + 1]) if outside.size else float(t[0])


def number_after(text: str, marker: str) -> float:
    """The number that follows ``marker`` in a status line."""
    rest = text.split(marker, 1)[1].lstrip()
    digits = ""
    for char in rest:
        if char.isdigit() or char in ".-+e" and not (char == "." and not digits):
            digits += char
        else:
            break
    return float(digits.rstrip(".e"))


# --- Chapter 0: feedback_cart ---------------------------------------------------------------------------


def test_ch0_the_offsets_and_the_drift():
    text = cell(0, "c576666a")
    cart = widgets.feedback_cart()
    default = number_after(cart.update(disturbance=0.4, feedback=True), "settled")
    largest = number_after(cart.update(disturbance=1.5, feedback=True), "settled")
    assert f"{default:.2f} at the default" in text and f"{largest:.2f} at 1.5" in text
    left = number_after(cart.update(disturbance=0.4, feedback=False), "left the view at t =")
    assert left < 4.0 and "within 4 s" in text
    still = cart.update(disturbance=0.0, feedback=False)
    assert "stays 1.00 from the target" in still and "1.00 from the target" in text


# --- Chapter 1: integrator_pulse ------------------------------------------------------------------------


def test_ch1_single_and_double_integrator_after_the_pulse():
    text = cell(1, "1a41796f")
    pulse = widgets.integrator_pulse()
    assert "holds at 1.00" in pulse.update(system="single") and "= 1.00)" in text
    at_six = number_after(pulse.update(system="double"), "x(6 s) =")
    assert f"reaching\n   {at_six:.2f} at $t = 6$ s" in text


# --- Chapter 2: p_gain ----------------------------------------------------------------------------------


def test_ch2_time_constants():
    text = cell(2, "9450653d")
    gain = widgets.p_gain()
    slow = number_after(gain.update(k=0.1), "one time constant is")
    assert f"$1/k = {slow:.0f}$ s" in text and "past the end of the plot" in gain.update(k=0.1)
    t, x = curve(gain, r"$x(t) = e^{-kt}\,x(0)$")
    assert f"$e^{{-0.5}} \\approx {x[-1]:.2f}$" in text and t[-1] == pytest.approx(5.0)
    assert f"Every $1/k = {number_after(gain.update(k=0.8), 'every'):.2f}$ s" in text
    assert f"time constant is {number_after(gain.update(k=5.0), 'every'):.1f} s" in text


# --- Chapter 3: pid_cart --------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def pid():
    return widgets.pid_cart()


def test_ch3_undamped_ringing(pid):
    text = cell(3, "b4bd5fb2")
    status = pid.update(kp=2.0, kd=0.0, ki=0.0, wind=0.4)
    _, x = curve(pid, "cart position")
    assert status.startswith("marginally stable")
    assert f"between $-1$ and ${x.max():.2f}$, around the offset wind$/K_p$ = 0.20" in text
    assert x.min() == pytest.approx(-1.0) and "wind/K_p = 0.20" in status


def test_ch3_settling_times_at_kd_2_and_4(pid):
    text = cell(3, "b4bd5fb2")
    times = {}
    for kd in (2.0, 4.0):
        pid.update(kp=2.0, kd=kd, ki=0.0, wind=0.4)
        times[kd] = settling_time(*curve(pid, "cart position"), start=-1.0)
    assert f"$K_d = 2$ settles in {times[2.0]:.1f} s" in text
    assert f"$K_d = 4$ is overdamped and takes {times[4.0]:.1f} s" in text
    assert times[4.0] > times[2.0]
    assert (times[2.0], times[4.0]) == pytest.approx((4.2, 7.0), abs=0.05)
    # the band: 2% of the distance travelled, -1 to the offset; and the stricter 2% of the final value
    _, x = curve(pid, "cart position")
    assert (
        f"2% of the 1.2 travelled (from $-1$ to the offset {x[-1]:.2f}), $|x - 0.20| \\le {0.02 * 1.2:.3f}$"
        in text
    )
    strict = {}
    for kd in (2.0, 4.0):
        pid.update(kp=2.0, kd=kd, ki=0.0, wind=0.4)
        t, x = curve(pid, "cart position")
        strict[kd] = settling_time(t, x, start=0.0)  # the band 0.02 |final - 0| = 0.02 * 0.20
    assert (
        f"$|x - 0.20| \\le {0.02 * 0.2:.3f}$, is stricter: {strict[2.0]:.1f} s and {strict[4.0]:.1f} s"
        in text
    )


def test_ch3_offset_and_integral(pid):
    text = cell(3, "b4bd5fb2")
    assert "wind/K_p = 0.20" in pid.update(kp=2.0, kd=2.0, ki=0.0, wind=0.4)
    assert "wind$/K_p$ = 0.40/2.0 = 0.20" in text
    status = pid.update(kp=2.0, kd=2.0, ki=0.4, wind=0.4)
    assert "the integral erased the offset" in status
    left = number_after(status, "|x(20 s)| =")
    assert 0 < left and f"$|x(20\\text{{ s}})| = {left:.3f}$" in text and "Exactly on the target" not in text
    routh = " ".join(cell(3, "cc5ddb46").split())
    assert "provided the loop with the integrator is asymptotically stable" in routh
    assert "asks $K_d > 0$, $K_i > 0$ and $K_pK_d > K_i$" in routh and "only marginally stable" in routh
    assert pid.update(kp=2.0, kd=0.5, ki=1.0, wind=0.4).startswith("marginally stable")  # the edge Ki = KpKd
    assert "$K_i = 2 > K_pK_d = 1$" in cell(3, "cc5ddb46")


def test_ch3_integral_overshoot(pid):
    text = cell(3, "b4bd5fb2")
    peaks = {}
    for ki in (0.4, 1.5):
        pid.update(kp=2.0, kd=2.0, ki=ki, wind=0.4)
        peaks[ki] = curve(pid, "cart position")[1].max()
    assert f"$K_i = 1.5$ peaks at {peaks[1.5]:.2f} against {peaks[0.4]:.2f}" in text


def test_ch3_too_much_integral_is_unstable(pid):
    text = cell(3, "b4bd5fb2")
    status = pid.update(kp=2.0, kd=0.5, ki=2.0, wind=0.4)
    assert status.startswith("unstable") and "leaves the view" in status
    assert "Unstable: the swings grow and leave the view" in text and "(here $1 < 2$)" in text


# --- Chapter 5: Routh-Hurwitz against the Chapter 3 widget, eigenvalue_placement ------------------------


def test_ch5_routh_edge_matches_the_pid_widget(pid):
    text = cell(5, "c5routh")
    assert "K_d K_p > K_i" in text and "the edge is $K_i = 1$" in text
    verdicts = [pid.update(kp=2.0, kd=0.5, ki=ki, wind=0.4) for ki in (0.9, 1.0, 1.1)]
    assert [v.split(";")[0].split(":")[0] for v in verdicts] == [
        "exponentially stable",
        "marginally stable",
        "unstable",
    ]


def _pid_matrix(kp, kd, ki):
    A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    B = np.array([[0.0], [1.0], [0.0]])
    return l12.closed_loop(A, B, [[kp, kd, ki]])


@settings(max_examples=200, deadline=None)
@given(
    kp=st.floats(0.05, 6.0),
    kd=st.floats(0.05, 4.0),
    ki=st.floats(0.05, 2.0),
)
def test_ch5_routh_hurwitz_is_the_eigenvalue_test(kp, kd, ki):
    margin = kd * kp - ki
    if abs(margin) < 1e-3:
        return  # too close to the edge for a floating-point verdict
    routh = kd > 0 and ki > 0 and margin > 0
    assert (l12.classify(_pid_matrix(kp, kd, ki)) == "exponentially stable") == routh


def test_ch5_the_edge_polynomial_factors():
    eigenvalues = np.linalg.eigvals(_pid_matrix(2.0, 0.5, 1.0))
    np.testing.assert_allclose(
        sorted(eigenvalues, key=lambda z: (z.imag, z.real)),
        [-1j * np.sqrt(2), -0.5, 1j * np.sqrt(2)],
        atol=1e-9,
    )


def test_ch5_sampled_loops():
    text = cell(5, "508a1206")
    placement = widgets.eigenvalue_placement()
    radius = number_after(placement.update(Kp=1.0, Kd=0.0, T=0.1), "largest |z| =")
    assert 1.0 < radius < 1.01 and "$|z|$ just above one" in text
    inside = number_after(placement.update(Kp=8.0, Kd=6.0, T=0.32), "largest |z| =")
    outside = number_after(placement.update(Kp=8.0, Kd=6.0, T=0.34), "largest |z| =")
    assert inside < 1.0 < outside and "between $T = 0.32$ s and $0.34$ s" in text


def test_ch5_repeated_root_response():
    text = cell(5, "c55c30e1")
    run = l12.simulate(l12.double_integrator(), [1.0, 0.5], 10.0, policy=[[1.0, 2.0]])
    np.testing.assert_allclose(run.position, (1 + 1.5 * run.t) * np.exp(-run.t), atol=1e-6)
    assert "$(1 + 1.5t)e^{-t}$" in text


# --- Chapters 4, 6, 7, 8, 9 -----------------------------------------------------------------------------


def test_ch4_energy_and_escape():
    text = cell(4, "a8a67e25")
    flavours = widgets.stability_flavours()
    escape = flavours.update(damping=-0.5)
    assert number_after(escape, "leaves the view at t =") < 3.0 and "before $t = 3$ s" in text
    assert "went 0.5 → 0.5" in flavours.update(damping=0.0) and "stays at 0.5 forever" in text
    slow = flavours.update(damping=0.05)
    assert f"still {number_after(slow, '→'):.2f} at $t = 20$ s" in text
    flavours.update(damping=0.6)
    t, x = curve(flavours, "your damping")
    late = np.abs(x[t >= 10.0]).max()
    assert f"down to {late:.0%} of the nudge by $t = 10$ s" in text
    assert "without a swing" in flavours.update(damping=2.0) and "without a single swing" in text


def test_ch6_tracking():
    text = cell(6, "256c89af")
    tracking = widgets.tracking_wind()
    windy = tracking.update(wind=1.5, feedforward=True)
    assert f"({number_after(windy, 'mean'):.3f} at wind 1.5)" in text
    lagging = tracking.update(wind=0.0, feedforward=False)
    assert f"amplitude {number_after(lagging, 'peak'):.1f}" in text
    assert f"without, {number_after(lagging, 'RMS error'):.2f}" in text
    assert number_after(tracking.update(wind=0.0, feedforward=True), "RMS error") == 0.0


def test_ch7_peak_effort():
    text = cell(7, "21505dc9")
    trade = widgets.lqr_tradeoff()
    default = number_after(trade.update(ratio=2.0), "peak |u| =")
    assert f"$\\sqrt 2 \\approx {default:.2f}$ at the default" in text
    assert default == pytest.approx(np.sqrt(2), abs=0.005)
    assert number_after(trade.update(ratio=1.0), "peak |u| =") == pytest.approx(1.0, abs=0.005)
    assert "the peak is 1 at $Q/R = 1$" in text


def test_ch8_recursion_steps():
    text = cell(8, "d4a8cb9b")
    stepper = widgets.riccati_stepper()
    status = stepper.update(N=10, Q=1.0, R=1.0, Qf=1.0, A=1.0, steps=2)
    assert "K = 0.5, P = 1.5" in status and "K = 0.6, P = 1.6" in status
    assert "$K = 0.5$, $P = 1.5$, then $K = 0.6$, $P = 1.6$" in text
    assert "K = 0, P = 1" in stepper.update(N=10, Q=1.0, R=1.0, Qf=0.0, A=1.0, steps=1)
    assert "$K_{N-1} = 0$" in text


def test_ch9_tilts():
    text = cell(9, "52cf2664")
    hover = widgets.quadrotor_hover()
    assert number_after(hover.update(tilt=5.0), "Max deviation from the linear prediction:") < 0.01
    assert "a gap of millimetres" in text
    sink = number_after(hover.update(tilt=60.0), "the real drone sinks")
    assert f"about ${sink * 100:.0f}$ cm" in text
    assert "falls and hits the ground" in hover.update(tilt=120.0)
    assert "recovers" in hover.update(tilt=110.0) and "From $120°$ on" in text


def test_ch9_the_demo_has_no_saturation_to_show():
    text = cell(9, "cac0a0fb")
    hover = widgets.quadrotor_hover()
    tilts = value_grid(hover.scene.params["tilt"])
    assert tilts[0] == 0.0 and tilts[-1] == 150.0 and len(tilts) == 31
    assert not [tilt for tilt in tilts if "negative thrust" in hover.update(tilt=tilt)]
    assert "over the slider's whole range the LQR never even\nasks for negative thrust" in text
    assert "thrust trace" not in text


def test_ch8_the_lab_lists_the_gains_by_their_time_index():
    text = " ".join(cell(8, "0b7ab117").split())  # the line breaks of the prose do not matter
    K, P = l12.riccati_recursion(1, 1, 1, 1, 1, N=2)
    assert f"`K[1]` $= {K[1, 0, 0]:.1f}$, `K[0]` $= {K[0, 0, 0]:.1f}$" in text
    assert f"`P[2]` $= {P[2, 0, 0]:g}$, `P[1]` $= {P[1, 0, 0]:.1f}$, `P[0]` $= {P[0, 0, 0]:.1f}$" in text


def test_ch5_just_past_the_routh_edge_the_trace_leaves_the_view_slowly(pid):
    text = cell(5, "c5routhwidget")
    slow = pid.update(kp=2.0, kd=0.5, ki=1.05, wind=0.4)
    assert slow.startswith("unstable") and "leaves the view" not in slow
    assert (
        "at $K_i = 1.05$\nthe status already says unstable while the trace stays in view for all 20 s" in text
    )
    left = number_after(pid.update(kp=2.0, kd=0.5, ki=1.1, wind=0.4), "leaves the view at t =")
    assert f"from $K_i = 1.1$ on it leaves\nthe view (at $t = {left:.1f}$ s)" in text
    for ki in np.arange(1.15, 2.0001, 0.05):  # "from 1.1 on": every larger slider value leaves the view too
        assert "leaves the view" in pid.update(kp=2.0, kd=0.5, ki=float(ki), wind=0.4)


def test_ch4_every_positive_damping_is_exponential_at_rate_c_over_2():
    text = cell(4, "0c798975")
    assert "at the rate $c/2$\nfor $0 < c < 2$ (the eigenvalues are $-c/2 \\pm i\\sqrt{1 - c^2/4}$)" in text
    cart = l12.double_integrator()
    for c in (0.05, 0.6, 1.9):
        eigenvalues = np.linalg.eigvals(l12.closed_loop(cart.A, cart.B, [[1.0, c]]))
        np.testing.assert_allclose(sorted(eigenvalues.imag), [-np.sqrt(1 - c**2 / 4), np.sqrt(1 - c**2 / 4)])
        np.testing.assert_allclose(eigenvalues.real, -c / 2)
        assert l12.classify(l12.closed_loop(cart.A, cart.B, [[1.0, c]])) == "exponentially stable"


def test_ch7_detectability_ties_the_stabilizing_root_to_the_optimum():
    import scipy.linalg

    text = cell(7, "73ff63b0")
    P = scipy.linalg.solve_continuous_are(np.array([[1.0]]), np.array([[1.0]]), np.zeros((1, 1)), np.eye(1))
    K = P  # R^-1 B' P with B = R = 1
    assert P[0, 0] == pytest.approx(2.0) and 1.0 - K[0, 0] == pytest.approx(-1.0)
    for root in (0.0, P[0, 0]):  # A'P + PA + Q - PBR^-1B'P = 2P - P^2: P = 0 (u = 0, cost 0) solves it too
        assert 2 * root - root**2 == pytest.approx(0.0)
    assert "$2P - P^2 = 0$ has the stabilizing root $P = 2$, so $K = 2$ and\n$A - BK = -1$" in text


def test_ch7_the_glosses_count_the_modes_on_the_axis():
    """xdot = u, Q = 0, R = 1: no unstable mode, yet no stabilizing solution; the glosses must exclude it."""
    text = " ".join(cell(7, "73ff63b0").split())
    gloss = "every mode with $\\operatorname{Re}\\lambda \\ge 0$"
    assert f"**stabilizable** ({gloss} can be reached" in text and f"**detectable** ({gloss} shows up" in text
    assert "every unstable mode" not in text
    demo = " ".join(cell(7, "c7detect").split())  # the demo's Q = diag(q, 0): the same gloss, not "unstable"
    assert "unstable mode" not in demo and "no mode with $\\operatorname{Re}\\lambda \\ge 0$" in demo
    assert "$\\dot x = u$ with $Q = 0$, $R = 1$" in text and "`l12.lqr` refuses it" in text
    for P in np.linspace(0.0, 3.0, 31):  # the ARE is -P^2 = 0: its only root P = 0 leaves A - BK = 0
        assert (-(P**2) == pytest.approx(0.0)) == (P == 0.0)
    assert l12.classify([[0.0 - 1.0 * 0.0]]) == "marginally stable"
    with pytest.raises(ValueError, match="no stabilizing solution") as raised:
        l12.lqr([[0.0]], [[1.0]], [[0.0]], [[1.0]])
    assert "invisible to Q" in str(raised.value) and "penalize that state in Q" in str(raised.value)


def test_ch4_the_flavours_table_pictures_each_rung_rightly():
    text = " ".join(cell(4, "f673f07f").split())
    assert "a bounded response alone is not enough" in text and "for every distance $\\varepsilon$" in text
    assert "$\\dot x = -x^3$: from $x_0$, $x(t) = x_0/\\sqrt{1 + 2x_0^2t}$" in text
    assert (
        "heavily damped: it snaps back" not in text and "the same pendulum with a little friction" not in text
    )
    t = np.linspace(0.0, 50.0, 5001)
    closed_form = 1.0 / np.sqrt(1 + 2 * t)  # x0 = 1
    np.testing.assert_allclose(np.gradient(closed_form, t), -(closed_form**3), rtol=2e-2, atol=1e-4)
    rates = -np.log(closed_form[1:]) / t[1:]  # an exponential bound would keep this above a constant
    assert rates[-1] < 0.05 and np.all(np.diff(rates[100:]) < 0)
    flavours = widgets.stability_flavours()  # the light-friction pendulum of the demo: exponentially stable
    assert flavours.update(damping=0.1).startswith("exponentially stable")


def test_ch4_lasalle_is_stated_with_its_hypotheses():
    text = " ".join(cell(4, "c4lasalle").split())
    assert "compact set $\\Omega$ that is positively invariant" in text
    assert "the largest invariant set *inside* $\\{x \\in \\Omega : \\dot V(x) = 0\\}$" in text


def test_ch4_the_identity_lyapunov_function_is_only_sufficient():
    text = " ".join(cell(4, "58a5149d").split())
    K = np.array([[1.0, 10.0], [0.0, 1.0]])
    np.testing.assert_allclose(np.linalg.eigvals(K), [1.0, 1.0])
    np.testing.assert_allclose(np.linalg.eigvalsh((K + K.T) / 2), [-4.0, 6.0])
    assert l12.classify(-K) == "exponentially stable" and l12.lyapunov_rate(K, [1.0, -1.0]) > 0
    P = l12.lyapunov_certificate(-K)
    assert np.linalg.eigvalsh(P).min() > 0
    assert (
        "K = \\begin{bmatrix} 1 & 10 \\\\ 0 & 1\\end{bmatrix}" in text
        and "(eigenvalues $6$ and $-4$)" in text
    )
    assert "`l12.lyapunov_certificate`" in text and "sufficient, not necessary" in text


def test_ch5_the_state_rate_is_not_called_lambda():
    for cell_id in ("5256eecf", "c55c30e1"):
        text = cell(5, cell_id)
        assert "e^{-rt}" in text and "e^{-\\lambda t}" not in text and "\\lambda < 1" not in text, cell_id


def test_ch5_the_jordan_caveat_holds_on_the_unit_circle():
    text = " ".join(cell(5, "12a8d88b").split())
    assert "marginally stable only if it is semisimple" in text and "$t\\lambda^{t-1}$" in text
    jordan = np.array([[1.0, 1.0], [0.0, 1.0]])  # the discrete double integrator's |lambda| = 1 block
    assert l12.classify(jordan, discrete=True) == "unstable"
    assert l12.classify(np.diag([1.0, -1.0]), discrete=True) == "marginally stable"
    assert np.linalg.matrix_power(jordan, 50)[0, 1] == pytest.approx(50.0)  # t lambda^(t-1)
    assert "a semisimple $0$ on the axis is a frozen mode, not an oscillation" in " ".join(
        cell(9, "355e60d0").split()
    )


def test_ch6_the_steady_offset_is_not_the_peak_error_of_a_ringing_loop():
    import scipy.signal

    text = " ".join(cell(6, "c6issexample").split())
    assert "an underdamped loop's peak error under a bounded $d$ can exceed its DC gain" in text
    # xddot + 0.4 xdot + x = d: DC gain 1, yet |d| <= 1 switching with the ringing drives |x| far past 1
    loop = scipy.signal.lti([1.0], [1.0, 0.4, 1.0])
    t = np.linspace(0.0, 60.0, 60001)
    d = np.sign(np.sin(np.sqrt(1 - 0.04) * t))
    _, x, _ = scipy.signal.lsim(loop, d, t)
    assert np.abs(x).max() > 3.0 and float(loop.freqresp([0.0])[1][0].real) == pytest.approx(1.0)
    for chapter, cell_id in ((6, "f3f80c8d"), (6, "256c89af")):
        assert "steady offset" in cell(chapter, cell_id)


def test_ch8_and_ch9_state_the_hypotheses_they_use():
    assert "$Q \\succeq 0$, $Q_f \\succeq 0$ and $R \\succ 0$" in " ".join(cell(8, "3e976ebc").split())
    bridge = " ".join(cell(9, "43140938").split())
    assert "**Lyapunov's indirect method**" in bridge and "$f$ is $C^1$" in bridge
    assert "the linearization decides nothing" in bridge and "applies to this linear model" in bridge


def test_ch7_the_notation_defines_q_by_the_slider():
    demo = " ".join(cell(7, "8a8d3038").split())
    assert "diag(Q/R" not in demo and "$Q = \\mathrm{diag}(q,\\ 0)$" in demo and "with $q$ the slider" in demo
    assert "the ratio $Q/R$" not in cell(7, "1caf9bee")
    plant = l12.double_integrator()  # scaling Q and R together leaves K alone: only q / r matters
    scaled, plain = (l12.lqr(plant.A, plant.B, np.diag([2.0 * c, 0.0]), c)[0] for c in (3.0, 1.0))
    np.testing.assert_allclose(scaled, plain)


def test_ch8_whether_p_grows_depends_on_qf_against_the_limit():
    text = " ".join(cell(8, "bacd70b1").split())
    stepper = widgets.riccati_stepper()
    limit = number_after(
        stepper.update(N=10, Q=1.0, R=1.0, Qf=5.0, A=1.0, steps=1), "ARE limit: K = 0.618, P ="
    )
    assert f"$P_\\infty \\approx {limit:.3f}$" in text
    _, P = l12.riccati_recursion(1, 1, 1, 1, 1, N=2)
    assert f"$P$ grew, $1 \\to {P[1, 0, 0]:.1f} \\to {P[0, 0, 0]:.1f}$" in text and P[2, 0, 0] == 1.0
    falls = number_after(stepper.update(N=10, Q=1.0, R=1.0, Qf=5.0, A=1.0, steps=1), "P =")
    assert f"$Q_f = 5$ gives $P_{{N-1}} = 1 + 5/6 \\approx {falls:.2f}$" in text and falls < 5.0
    for Qf, grows in ((0.0, True), (1.0, True), (5.0, False)):
        _, P = l12.riccati_recursion(1, 1, 1, 1, Qf, N=12)
        steps = np.diff(P[::-1, 0, 0])  # P_N, P_{N-1}, ..., P_0: going back in time
        assert np.all(steps > -1e-12) if grows else np.all(steps < 1e-12), (Qf, steps)
        assert abs(P[0, 0, 0] - limit) < 1e-3


#: where the course corrects the lecture's slides: (chapter, cell) -> a phrase of what the slides say
SLIDES_CORRECTED = {
    (1, "34b2b9f2"): '"a 4-vector for a 2-D drone"',
    (3, "b4bd5fb2"): "settles *below* the target",
    (4, "2ef345cf"): '"equivalent for linear systems"',
    (4, "0c798975"): "four curves",
    (5, "5f45680b"): "marginal stability",
    (7, "73ff63b0"): "derived for Apollo",
    (8, "b56f8292"): '"the algebraic Riccati equation from Chapter 7"',
    (3, "cc5ddb46"): "to exactly zero",
    (4, "f673f07f"): "a little friction",
    (4, "c4theorem"): "$\\dot V \\le -\\alpha V$ gives exponential stability",
    (5, "c55c30e1"): "decays like $e^{-t}$",
    (6, "64a2e455"): "exponential stability implies ISS",
    (7, "8a8d3038"): "large $R$ is cheap control",
    (8, "bacd70b1"): "earlier states have more steps",
    (9, "355e60d0"): "equivalent for linear systems",
}


@pytest.mark.parametrize("where", SLIDES_CORRECTED, ids=[f"ch{c}-{i}" for c, i in SLIDES_CORRECTED])
def test_each_correction_of_the_slides_is_said_where_it_is_made(where):
    text = " ".join(cell(*where).split())
    note = text.split("The slides say", 1)[1].split(".", 1)[0] if "The slides say" in text else ""
    assert " ".join(SLIDES_CORRECTED[where].split()) in note and "strictly," in note, text


def test_ch3_the_default_wind_blows_the_cart_above_the_target(pid):
    assert "for the\n   default wind of $+0.40$ is above" in cell(3, "b4bd5fb2")
    assert pid.scene.params["wind"].default == pytest.approx(0.4)
    pid.update(kp=2.0, kd=2.0, ki=0.0, wind=0.4)
    assert curve(pid, "cart position")[1][-1] == pytest.approx(0.2, abs=1e-3)  # above the target 0


def test_ch5_the_edge_runs_last_20_s(pid):
    pid.update(kp=2.0, kd=0.5, ki=1.05, wind=0.4)
    assert curve(pid, "cart position")[0][-1] == pytest.approx(20.0) and "all 20 s" in cell(
        5, "c5routhwidget"
    )


def test_ch1_the_planar_drone_state_has_six_entries():
    x_e, u_e = l12.PlanarQuadrotor().hover
    assert x_e.shape == (6,) and u_e.shape == (2,) and "has six entries" in cell(1, "34b2b9f2")


def test_ch7_prints_the_closed_form_gain_that_quiz_q2_asks_for():
    """Q = diag(q, 0), R = 1 on the double integrator: K = [sqrt q, sqrt(2 sqrt q)], derived in the text."""
    from lecture12 import quiz

    text = " ".join(cell(7, "c7detect").split())
    assert "$q - p_2^2 = 0$, $p_1 - p_2p_3 = 0$ and $2p_2 - p_3^2 = 0$" in text
    assert "$$K = B^\\top P = \\big[\\sqrt q,\\ \\sqrt{2\\sqrt q}\\,\\big],$$" in text
    plant = l12.double_integrator()
    for q in (0.5, 2.0, 4.0, 9.0):
        K, P, _ = l12.lqr(plant.A, plant.B, np.diag([q, 0.0]), 1.0)
        np.testing.assert_allclose(K[0], [np.sqrt(q), np.sqrt(2 * np.sqrt(q))], rtol=1e-9)
        np.testing.assert_allclose(P[0, 0], np.sqrt(q) * np.sqrt(2 * np.sqrt(q)), rtol=1e-9)  # p1 = p2 p3
    K, _, _ = l12.lqr(plant.A, plant.B, np.diag([2.0, 0.0]), 1.0)
    assert f"$[{K[0, 0]:.2f},\\ {K[0, 1]:.2f}]$ at $q = 2$" in text
    question = quiz.load(7).questions[1]
    right = question.choices[question.answer]
    assert "the chapter's closed form" in right and "diag(4, 0)" in question.question


def test_ch7_shows_why_a_quadratic_value_gives_a_linear_law():
    """Ch0's objective and Q5 lean on this: the HJB bracket's minimizer is -R^-1 B'P x, linear in x."""
    import scipy.optimize

    from lecture12 import quiz

    text = " ".join(cell(7, "e850998c").split())
    assert "$2Ru + B^\\top \\nabla V(x) = 0$" in text and "$\\nabla V = 2Px$ is *linear* in $x$" in text
    assert "$u = -R^{-1}B^\\top Px = -K^*x$ is linear too" in text
    plant = l12.double_integrator()
    K, P, _ = l12.lqr(plant.A, plant.B, np.eye(2), 1.0)
    for x in np.random.default_rng(3).normal(size=(5, 2)):

        def bracket(u, x=x):
            return x @ x + u**2 + 2 * (P @ x) @ (plant.A @ x + plant.B[:, 0] * u)

        best = scipy.optimize.minimize_scalar(bracket).x
        assert best == pytest.approx(float(-(K @ x)[0]), abs=1e-6)
        assert bracket(best) == pytest.approx(0.0, abs=1e-9)  # the HJB: the minimum is zero on V = x'Px
    punchline = " ".join(cell(0, "81e4adea").split())
    assert (
        "its gradient $2Px$ is linear in $x$" in punchline and "(the two lines are in Chapter 7)" in punchline
    )
    question = quiz.load(0).questions[4]
    right = question.choices[question.answer]
    assert "linear gradient" in right and "(Chapter 7)" in right


def test_the_steady_offset_is_not_called_the_iss_offset():
    """wind / Kp is where a constant push leaves a loop; only for xdot = -kx + d is it also the ISS bound."""
    from lecture12 import quiz

    tracking = widgets.tracking_wind()
    status = tracking.update(wind=1.5, feedforward=True)
    assert f"(steady offset wind / Kp = {l12.iss_offset(1.5, 4.0):.3f})" in status
    labels = [
        text.get_text()
        for ax in tracking.scene.figure.axes
        if ax.get_legend()
        for text in ax.get_legend().get_texts()
    ]
    assert "steady offset wind / Kp" in labels
    written = [entry.source for path in NOTEBOOKS.glob("*.ipynb") for entry in nbformat.read(path, 4).cells]
    written += [str(question) for chapter in range(10) for question in quiz.load(chapter).questions]
    for text in [status, *labels, *written]:
        flat = " ".join(text.split())
        assert "ISS offset" not in flat and "(ISS) offset" not in flat, flat[:200]
