"""Checker of the Chapter 3 lab: the full discrete PID loop on the windy cart."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from lecture12.laws import pid_step

from ._core import CheckFailed, CheckResult, as_array, as_pair, call, close, exercise, fmt


def pid_reference(x0, v0, kp, kd, ki, wind, dt, steps, *, mistake: str | None = None):
    """Run the loop of Chapter 3 built on :func:`lecture12.laws.pid_step`, or with one named ``mistake``.

    The mistakes are the wrong variants a checker compares a failing answer with.
    """
    Ad = np.array([[1.0, dt], [0.0, 1.0]])
    Bd = np.array([0.0, dt]) if mistake == "euler_bd" else np.array([dt**2 / 2, dt])
    x = np.array([x0, v0], dtype=float)
    integral = 0.0
    positions, controls = [float(x0)], []
    for _ in range(steps):
        if mistake == "integral_first":
            integral += x[0] * dt
        u, updated = pid_step(x[0], x[1], integral, kp, kd, ki, dt)
        if mistake == "d_sign":
            u += 2 * kd * x[1]
        elif mistake == "p_sign":
            u += 2 * kp * x[0]
        elif mistake == "i_sign":
            u += 2 * ki * integral
        if mistake == "no_integral_dt":
            updated = integral + x[0]
        elif mistake in ("no_integral_update", "integral_first"):
            updated = integral
        pushed = u if mistake == "no_wind" else u + wind
        controls.append(u + wind if mistake == "wind_in_controls" else u)
        x = Ad @ x + Bd * pushed
        integral = updated
        positions.append(float(x[0]))
    return np.array(positions), np.array(controls)


_MISTAKES = {
    "no_integral_update": "forgot the integral update: your I never changes, so the I term does nothing. "
    "After computing u, accumulate the position: I <- I + p dt.",
    "integral_first": "you update the integral before computing u: the command uses the integral accumulated "
    "BEFORE this step (u = -kp p - kd v - ki I, then I <- I + p dt).",
    "no_integral_dt": "your integral update forgets dt: the integral of the position grows by p dt per step, "
    "not by p.",
    "d_sign": "sign error in the D term: your u pushes along the velocity instead of braking it (use -kd v).",
    "p_sign": "sign error in the P term: your u pushes away from the target (use -kp p).",
    "i_sign": "sign error in the I term: your integral pushes the same way as the accumulated error "
    "(use -ki I).",
    "no_wind": "the wind never reaches your plant: the cart moves as x[t+1] = Ad x[t] + Bd (u[t] + wind).",
    "wind_in_controls": "your controls include the wind: return the controller's own u, and add the wind "
    "only inside the plant update.",
    "euler_bd": "your Bd is [[0], [dt]]: within a step the position also moves by u dt^2/2, so "
    "Bd = [[dt^2/2], [dt]].",
}

# (x0, v0, kp, kd, ki, wind, dt, steps): every term, the wind and a non-zero start velocity matter
_CASES = (
    (-1.0, 0.0, 2.0, 0.5, 0.3, 0.4, 0.05, 200),
    (0.5, -0.3, 1.0, 2.0, 0.1, 0.0, 0.1, 60),
    (0.8, 0.6, 3.0, 1.2, 0.8, -0.5, 0.02, 300),
    (0.0, 0.0, 1.5, 0.0, 0.0, 0.3, 0.1, 1),
)
_SEED_CASE = 20240531


def _cases():
    rng = np.random.default_rng(_SEED_CASE)
    x0, v0 = rng.uniform(-1, 1, size=2)
    kp, kd, ki = rng.uniform(0.5, 3.0), rng.uniform(0.5, 2.0), rng.uniform(0.05, 0.5)
    wind = rng.uniform(-0.6, 0.6)
    return (*_CASES, (float(x0), float(v0), float(kp), float(kd), float(ki), float(wind), 0.04, 150))


def _run(pid_loop, case):
    x0, v0, kp, kd, ki, wind, dt, steps = case
    shown = (
        f"pid_loop(x0={x0:.3g}, v0={v0:.3g}, kp={kp:.3g}, kd={kd:.3g}, ki={ki:.3g}, wind={wind:.3g}, "
        f"dt={dt}, steps={steps})"
    )
    result = call(pid_loop, "pid_loop", x0, v0, kp, kd, ki, wind, dt, steps, shown=shown)
    positions, controls = as_pair(result, shown, ("positions", "controls"))
    positions = _sequence(positions, "positions", steps + 1, shown)
    controls = _sequence(controls, "controls", steps, shown)
    return shown, positions, controls


def _sequence(value, what, length, shown):
    array = as_array(value, f"{what} of {shown}")
    if array.ndim == 2 and 1 in array.shape:
        array = array.reshape(-1)
    if array.ndim != 1:
        raise CheckFailed(
            f"wrong shape: {what} must be a 1-D sequence of {length} numbers, got shape {array.shape}"
        )
    if array.size != length:
        first = " (x0 first, then one position after each step)" if what == "positions" else " (one per step)"
        raise CheckFailed(
            f"off-by-one: {what} must have {length} entries{first} for steps = "
            f"{length - (what == 'positions')}, "
            f"got {array.size} ({shown})"
        )
    return array


@exercise(
    "pid_loop",
    "each step: u = -kp p - kd v - ki I; record u; move the cart with x <- Ad x + Bd (u + wind); "
    "then I <- I + p dt (p = the position u saw)",
    chapter=3,
)
def check_pid_loop(pid_loop: Callable) -> CheckResult:
    """Run ``pid_loop`` on several gain sets against the reference loop; show the wind offset (Chapter 3)."""
    cases = _cases()
    answers = [_run(pid_loop, case) for case in cases]
    for case, (shown, positions, controls) in zip(cases, answers, strict=True):
        expected_positions, expected_controls = pid_reference(*case)
        if close(positions, expected_positions) and close(controls, expected_controls):
            continue
        diagnosis = _diagnose(cases, answers)
        if diagnosis:
            raise CheckFailed(diagnosis)
        if abs(positions[0] - case[0]) > 1e-12:
            raise CheckFailed(
                f"positions[0] must be the start x0 = {case[0]:.3g}, yours is {positions[0]:.3g} ({shown})"
            )
        bad_u = np.flatnonzero(~np.isclose(controls, expected_controls, rtol=1e-6, atol=1e-9))
        bad_p = np.flatnonzero(~np.isclose(positions, expected_positions, rtol=1e-6, atol=1e-9))
        if bad_u.size and (not bad_p.size or bad_u[0] < bad_p[0]):
            step = int(bad_u[0])
            raise CheckFailed(
                f"your controls differ from the PID law from step {step} on ({shown}): yours u[{step}] = "
                f"{fmt(controls[step])}, expected {fmt(expected_controls[step])} = -kp p - kd v - ki I."
            )
        step = int(bad_p[0])
        raise CheckFailed(
            f"your positions differ from the plant from step {step} on ({shown}): yours "
            f"{fmt(positions[step])}, "
            f"expected {fmt(expected_positions[step])}. The cart moves as x[t+1] = Ad x[t] + Bd (u[t] "
            "+ wind)."
        )

    # The lesson of the lab, computed with the student's own loop: the integral erases the wind offset.
    kp, kd, wind, dt, steps = 2.0, 2.0, 0.4, 0.01, 4000
    offsets = {}
    for ki in (0.0, 1.0):
        _, positions, _ = _run(pid_loop, (0.0, 0.0, kp, kd, ki, wind, dt, steps))
        offsets[ki] = float(positions[-1])
    if not np.isclose(offsets[0.0], wind / kp, atol=2e-3) or abs(offsets[1.0]) > 2e-3:  # pragma: no cover
        raise CheckFailed(
            f"with wind = {wind} your loop settles at {offsets[0.0]:.4f} (Ki = 0) and "
            f"{offsets[1.0]:.4f} (Ki = 1); "
            f"expected wind/Kp = {wind / kp:.4f} and 0"
        )
    return CheckResult(
        "pid_loop",
        (
            f"positions and controls match the discrete PID loop on {len(cases)} cases (one seeded at "
            "random), "
            "including the wind, the start velocity and a single step",
            "u uses the integral before the step; I <- I + p dt afterwards",
        ),
        (
            f"Steady offset under wind = {wind} (Kp = {kp}, Kd = {kd}, after {steps * dt:g} s):",
            f"  Ki = 0: your cart settles at p = {offsets[0.0]:+.4f}  (wind/Kp = {wind / kp:+.4f})",
            f"  Ki = 1: your cart settles at p = {offsets[1.0]:+.4f}  (the integral term erases the offset)",
        ),
    )


def _diagnose(cases, answers) -> str | None:
    """Return the message of the one named mistake that reproduces every answer, if any."""
    for mistake, message in _MISTAKES.items():
        reproduced = True
        for case, (_, positions, controls) in zip(cases, answers, strict=True):
            wrong_positions, wrong_controls = pid_reference(*case, mistake=mistake)
            if not (close(positions, wrong_positions) and close(controls, wrong_controls)):
                reproduced = False
                break
        if reproduced:
            return message
    return None
