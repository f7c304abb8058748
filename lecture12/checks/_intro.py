"""Checkers of Chapters 0 to 2: a feedback policy, the double integrator's matrices, the P closed loop."""

from __future__ import annotations

import numbers
from collections.abc import Callable

import numpy as np
import scipy.linalg

from lecture12.models import double_integrator
from lecture12.simulate import constant, pulse, simulate

from ._core import (
    SAMPLE_STATE,
    SAMPLE_TIME,
    CheckFailed,
    CheckResult,
    ahead,
    as_array,
    as_pair,
    as_scalar,
    call,
    close,
    exercise,
    fmt,
    simulate_policy,
)
from ._progress import cases

#: the position the Chapter 0 cart must hold
TARGET = 1.0
#: how close to TARGET the cart must stay over the last seconds of a run (a steady push leaves an offset)
SETTLE_TOL = 0.25
#: with no push left at the end, how close to TARGET it must rest
REST_TOL = 0.02
#: under a steady push, how close to TARGET + push / stiffness (the policy's measured stiffness) it must rest
OFFSET_TOL = 0.05
#: run length, s, and the window at the end that must stay within SETTLE_TOL
RUN_TIME = 20.0
SETTLED_AFTER = 15.0

# (start state, push, the push still acting at the end, what the push is)
_HOLD_CASES = (
    ((0.0, 0.0), constant(0.2), 0.2, "a steady push of +0.2"),
    ((2.0, 0.0), constant(-0.2), -0.2, "a steady push of -0.2"),
    ((1.0, 0.0), pulse(1.0, 1.0, 1.5), 0.0, "a shove of 1.0 for 0.5 s"),
    ((0.5, -0.5), pulse(-3.0, 2.0, 2.3), 0.0, "a shove of -3.0 for 0.3 s"),
    ((-1.0, 0.8), None, 0.0, "no push"),
)


@exercise(
    "hold_target",
    f"return a force u that pulls the cart toward the target position {TARGET} and brakes its "
    f"velocity, e.g. u = -kp * (x[0] - {TARGET}) - kd * x[1] with kp, kd > 0",
    chapter=0,
)
def check_hold_target(hold_target: Callable) -> CheckResult:
    """Simulate ``hold_target(t, x)`` on the double integrator from several starts and pushes (Chapter 0)."""

    @ahead(hold_target, SAMPLE_TIME, SAMPLE_STATE)
    def policy(t, x):
        u = call(hold_target, "hold_target", t, np.array(x), shown=lambda: f"hold_target({t:g}, {fmt(x, 3)})")
        if isinstance(u, float | int) and not isinstance(u, bool) and np.isfinite(u):
            return float(u)  # the common case, fast: the policy runs at every step of every simulation
        return as_scalar(u, f"hold_target(t, x) at x = {fmt(x, 3)}")

    # Probe the policy around the target before simulating, to name a sign or damping error directly.
    delta = 0.1
    probes = [(TARGET + dp, dv) for dp, dv in ((0, 0), (delta, 0), (-delta, 0), (0, delta), (0, -delta))]
    probes += [(0.0, 0.0), (2.5, -1.0), (-1.0, 0.7)]
    values = [policy(0.0, probe) for probe in probes]
    values += [policy(3.0, probe) for probe in probes[:3]]
    if np.ptp(values[: len(probes)]) < 1e-12:
        raise CheckFailed(
            f"your policy ignores the state (open loop): it returns u = {fmt(values[0])} wherever the cart "
            "is. A feedback policy reads x = [position, velocity] and pushes back toward the target "
            f"{TARGET}."
        )
    stiffness = -(values[1] - values[2]) / (2 * delta)
    damping = -(values[3] - values[4]) / (2 * delta)
    if stiffness < -1e-9:
        raise CheckFailed(
            "your policy pushes away from the target (positive feedback: sign error): to the right of "
            f"the target {TARGET} it gives u = {fmt(values[1])}, to the left u = {fmt(values[2])}. Push "
            f"back: u should be negative when x[0] > {TARGET}."
        )
    if abs(stiffness) <= 1e-9:
        raise CheckFailed(
            f"your policy ignores the position: moving the cart off the target {TARGET} does not change u, "
            f"so nothing pulls it home. Add a term proportional to x[0] - {TARGET}."
        )
    if damping < -1e-9:
        raise CheckFailed(
            "your velocity term has the wrong sign: your u pushes along the velocity (negative damping), "
            "which pumps energy in. It must oppose the motion: -kd x[1] with kd > 0."
        )

    verified = []
    for x0, push, steady, described in cases(_HOLD_CASES, lambda case: f"x0 = {list(case[0])}, {case[3]}"):
        run = simulate_policy(double_integrator(), x0, RUN_TIME, policy, disturbance=push)
        start = f"from x0 = {list(x0)} with {described}"
        if run.diverged:
            raise CheckFailed(f"the cart runs away {start}: {run.message}. Your policy must pull it back.")
        late = run.t >= SETTLED_AFTER
        position, velocity = run.x[late, 0], run.x[late, 1]
        worst = float(np.abs(position - TARGET).max())
        if worst > SETTLE_TOL:
            swing = float(np.ptp(position))
            if swing > SETTLE_TOL or np.abs(velocity).max() > 0.05:
                if abs(damping) <= 1e-9:
                    raise CheckFailed(
                        f"your cart never settles: add damping (a velocity term -kd x[1]). {start} it still "
                        f"swings between {fmt(position.min(), 3)} and {fmt(position.max(), 3)} after "
                        f"{SETTLED_AFTER:g} s: your u ignores the velocity, so nothing removes the energy."
                    )
                raise CheckFailed(
                    f"your cart has not settled {start}: it still moves between {fmt(position.min(), 3)} "
                    f"and {fmt(position.max(), 3)} after {SETTLED_AFTER:g} s. Add damping (a larger velocity "
                    "gain) or stiffness."
                )
            rest = float(position.mean())
            advice = (
                f" It settles near 0: measure the error from the target, x[0] - {TARGET}, not x[0]."
                if abs(rest) < SETTLE_TOL
                else " A steady push leaves an offset of about push / stiffness: a stiffer position gain "
                "shrinks it."
            )
            raise CheckFailed(
                f"your cart settles at {fmt(rest, 3)} {start}, not within {SETTLE_TOL} of the target "
                f"{TARGET}." + advice
            )
        _rests_where_its_stiffness_says(position, velocity, steady, stiffness, start)
        verified.append(f"{start}: within {worst:.3f} of the target {TARGET} from t = {SETTLED_AFTER:g} s on")
    return CheckResult(
        "hold_target",
        (
            f"u reads the state (closed loop), pushes back toward the target {TARGET} and opposes the "
            "velocity",
            *verified,
            f"with no push left it rests within {REST_TOL} of {TARGET}; under a steady push, within "
            f"{OFFSET_TOL} of {TARGET} + push / stiffness (your stiffness: {stiffness:.3g})",
        ),
    )


def _rests_where_its_stiffness_says(position, velocity, steady, stiffness, start) -> None:
    """Refuse a cart that rests off TARGET by more than the push it feels explains.

    A policy of stiffness k under a steady push d rests at TARGET + d / k, and with no push on TARGET
    itself; a policy aimed at another point rests there instead, which the loose band alone would pass.
    """
    expected = TARGET + steady / stiffness
    tol = REST_TOL if steady == 0 else OFFSET_TOL
    worst = float(np.abs(position - expected).max())
    if worst <= tol:
        return
    rest = float(position[-1])
    if np.ptp(position) > tol or np.abs(velocity).max() > 0.05:
        raise CheckFailed(
            f"your cart has not come to rest {start}: it still moves between {fmt(position.min(), 3)} and "
            f"{fmt(position.max(), 3)} after {SETTLED_AFTER:g} s. Add damping (a larger velocity gain) or "
            "stiffness, so it settles within the run."
        )
    if steady == 0:
        explained = f"with no push left it should rest on the target {TARGET} itself"
    else:
        explained = (
            f"a push of {steady:+g} against your stiffness {stiffness:.3g} explains a rest at "
            f"target + push / stiffness = {fmt(expected, 3)}"
        )
    raise CheckFailed(
        f"your cart rests at {fmt(rest, 3)} {start}, but {explained}: your policy holds about "
        f"{fmt(rest - steady / stiffness, 3)}, not the target {TARGET}. Measure the error from the target: "
        f"u = -kp * (x[0] - {TARGET}) - kd * x[1]."
    )


@exercise(
    "double_integrator_matrices",
    "x = [position, velocity]: the position's rate is the velocity and u sets the velocity's rate, "
    "so A is 2x2 and B is 2x1",
    chapter=1,
)
def check_double_integrator_matrices(double_integrator_matrices: Callable) -> CheckResult:
    """Compare ``(A, B)`` with the double integrator ``xddot = u`` (Chapter 1)."""
    result = call(double_integrator_matrices, "double_integrator_matrices")
    A, B = as_pair(result, "double_integrator_matrices()", ("A", "B"))
    A = as_array(A, "A", shape=(2, 2), hint=" (2 states x 2 states)")
    if np.ndim(B) == 1:
        raise CheckFailed(
            f"wrong shape: expected (2, 1) for B (2 states x 1 input), got {np.shape(B)}: write B as a "
            "column, "
            "[[0], [1]]"
        )
    B = as_array(
        B,
        "B",
        shape=(2, 1),
        hint=" (2 states x 1 input)" + (" - it looks transposed" if np.shape(B) == (1, 2) else ""),
    )
    plant = double_integrator()
    A_ref, B_ref = plant.A, plant.B
    if not close(A, A_ref):
        if close(A, A_ref.T):
            raise CheckFailed(
                "you wrote A transposed: row i of A gives the rate of state i, and the position's rate "
                "is the "
                "velocity, so A = [[0, 1], [0, 0]] (A[0, 1] = 1)."
            )
        rate = A @ np.array([0.3, 0.7])
        raise CheckFailed(
            f"A is wrong: for x = [0.3, 0.7] your A x = {fmt(rate)}, but without input the position "
            "changes at "
            "the velocity (0.7) and the velocity does not change (0)."
        )
    if not close(B, B_ref):
        if close(B, B_ref[::-1]):
            raise CheckFailed(
                "your B injects u into the position: u is the acceleration, so it drives the velocity, "
                "B = [[0], [1]]."
            )
        raise CheckFailed(
            f"B is wrong: your B u for u = 1 is {fmt(B[:, 0])}; u = 1 must add 1 to the velocity's rate."
        )
    # An independent check of what the matrices mean: a unit step of u moves the position as t^2 / 2.
    t = 1.7
    big = np.zeros((3, 3))
    big[:2, :2], big[:2, 2:] = A * t, B * t
    state = scipy.linalg.expm(big)[:2, 2]
    if not close(state, [t**2 / 2, t]):  # pragma: no cover - implied by the comparison above
        raise CheckFailed("a unit input does not move the position as t^2/2")
    return CheckResult(
        "double_integrator_matrices",
        (
            "A = [[0, 1], [0, 0]]: the position's rate is the velocity, the velocity holds on its own",
            "B = [[0], [1]]: u is the acceleration",
            f"a unit input from rest gives position t^2/2 = {t**2 / 2:.3f} and velocity {t} at t = {t} s",
        ),
    )


_P_CASES = (
    (0.8, 1.0, np.linspace(0.0, 5.0, 51)),
    (2.5, -3.0, np.array([0.7, 0.0, 2.2, 0.05, 1.3])),
    (0.3, 0.4, np.linspace(0.0, 20.0, 9)),
    (0.0, 1.5, np.array([0.0, 1.0, 10.0])),
)


@exercise(
    "p_closed_loop",
    "xdot = -k x decays exponentially: x(t) = exp(-k t) x0, evaluated at every time in t",
    chapter=2,
)
def check_p_closed_loop(p_closed_loop: Callable) -> CheckResult:
    """Compare with ``x(t) = e^{-kt} x(0)`` and with a simulation of ``u = -kx`` (Chapter 2)."""
    from lecture12.models import single_integrator

    for k, x0, t in _P_CASES:
        shown = f"p_closed_loop(k={k}, x0={x0}, t={fmt(t, 3)})"
        x = call(p_closed_loop, "p_closed_loop", k, x0, t.copy(), shown=shown)
        if (isinstance(x, numbers.Real) or (isinstance(x, np.ndarray) and x.ndim == 0)) and t.size > 1:
            raise CheckFailed(
                f"wrong shape: expected {t.shape} (one value per time in t) for {shown}, got a single number"
            )
        x = as_array(x, f"the result of {shown}", shape=t.shape, hint=" (one value per time in t)")
        expected = x0 * np.exp(-k * t)
        if close(x, expected):
            continue
        if k > 0 and close(x, x0 * np.exp(k * t)):
            raise CheckFailed(
                f"your response grows like exp(+k t) ({shown}): sign error. u = -k x pushes back, so the "
                "error decays as exp(-k t)."
            )
        if k > 0 and close(x, x0 * np.exp(-t / k)):
            raise CheckFailed(
                f"your response decays at rate 1/k instead of k ({shown}): x(t) = exp(-k t) x0."
            )
        if close(x, np.exp(-k * t)) and x0 != 1:
            raise CheckFailed(f"your response starts at 1, not at x0 = {x0} ({shown}): multiply by x0.")
        if close(x, x0 - k * x0 * t):
            raise CheckFailed(
                f"your response is a straight line ({shown}): that is one Euler step x0 - k x0 t, not the "
                "exponential exp(-k t) x0 that solves xdot = -k x."
            )
        if not np.isclose(x[np.argmin(t)], expected[np.argmin(t)]):
            raise CheckFailed(
                f"your x(0) = {fmt(x[np.argmin(t)])} for {shown}; the response must start at x0."
            )
        worst = int(np.argmax(np.abs(x - expected)))
        raise CheckFailed(
            f"{shown}: at t = {t[worst]:g} yours is {fmt(x[worst])}, but exp(-k t) x0 = "
            f"{fmt(expected[worst])}."
        )
    # The closed form against the simulated loop u = -k x on the single integrator.
    k, x0, t = _P_CASES[0]
    run = simulate(single_integrator(), [x0], float(t[-1]), policy=[[k]], dt=float(t[1] - t[0]))
    if not close(run.x[:, 0], call(p_closed_loop, "p_closed_loop", k, x0, t.copy()), rtol=1e-6):
        raise CheckFailed("your response does not match a simulation of u = -k x")  # pragma: no cover
    return CheckResult(
        "p_closed_loop",
        (
            f"x(t) = exp(-k t) x0 on {len(_P_CASES)} cases (k = {', '.join(str(c[0]) for c in _P_CASES)}), "
            "unsorted times, and k = 0 (the frozen integrator)",
            "matches a simulation of u = -k x on the single integrator",
        ),
    )
