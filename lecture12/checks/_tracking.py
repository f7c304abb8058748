"""Checker of Chapter 6: PD on the tracking error plus the reference's feedforward acceleration."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from lecture12.laws import tracking_law
from lecture12.models import double_integrator
from lecture12.simulate import sine

from ._core import (
    CheckFailed,
    CheckResult,
    ahead,
    as_scalar,
    call,
    exercise,
    fmt,
    of_time,
    simulate_policy,
    state_entry,
)

_NAMES = ("x", "xdot", "x_d", "xdot_d", "xddot_d", "kp", "kd")

# Each value distinct so that a swapped argument shows.
_CASES = (
    (1.0, 0.0, 1.0, 0.0, -0.5, 4.0, 2.0),
    (0.3, -0.2, 0.8, 0.5, 1.2, 2.0, 1.5),
    (-1.1, 0.7, 0.2, -0.4, -2.0, 9.0, 0.6),
    (0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0),
)
_SEED = 616


def _cases():
    rng = np.random.default_rng(_SEED)
    random = [
        (*(float(v) for v in rng.normal(size=5)), float(rng.uniform(0.5, 10)), float(rng.uniform(0.2, 4)))
        for _ in range(3)
    ]
    return (*_CASES, *random)


_MISTAKES = (
    (
        lambda x, xd, r, rd, rdd, kp, kd: -kp * (x - r) - kd * (xd - rd),
        "you ignored the feedforward xddot_d: without it the feedback must create the reference's own "
        "acceleration from an error, so the cart always lags a moving target. Add + xddot_d.",
    ),
    (
        lambda x, xd, r, rd, rdd, kp, kd: -kp * (x - r) - kd * (xd - rd) - rdd,
        "sign error in the feedforward: the reference accelerates at xddot_d, so add + xddot_d.",
    ),
    (
        lambda x, xd, r, rd, rdd, kp, kd: kp * (x - r) + kd * (xd - rd) + rdd,
        "sign error in the feedback: your u pushes along the tracking error (positive feedback). "
        "Use -kp (x - x_d) - kd (xdot - xdot_d).",
    ),
    (
        lambda x, xd, r, rd, rdd, kp, kd: -kp * (x - r) + kd * (xd - rd) + rdd,
        "sign error in the D term: your u pushes along the error's velocity instead of braking it "
        "(use -kd (xdot - xdot_d)).",
    ),
    (
        lambda x, xd, r, rd, rdd, kp, kd: -kp * (x - r) - kd * xd + rdd,
        "your D term damps the absolute velocity xdot, not the tracking error's rate xdot - xdot_d: "
        "the cart then brakes against the reference's own motion.",
    ),
    (
        lambda x, xd, r, rd, rdd, kp, kd: -kd * (x - r) - kp * (xd - rd) + rdd,
        "you swapped the gains: kp multiplies the position error x - x_d, kd the velocity error.",
    ),
)


@exercise(
    "tracking_control",
    "PD on the tracking error plus the reference's acceleration: u = -kp (x - x_d) - kd (xdot - "
    "xdot_d) + xddot_d",
    chapter=6,
)
def check_tracking_control(tracking_control: Callable) -> CheckResult:
    """Compare with :func:`lecture12.laws.tracking_law`, then track a moving sine with it (Chapter 6)."""
    cases = _cases()
    answers = []
    for case in cases:
        shown = (
            "tracking_control(" + ", ".join(f"{n}={v:.3g}" for n, v in zip(_NAMES, case, strict=True)) + ")"
        )
        answers.append(
            as_scalar(call(tracking_control, "tracking_control", *case, shown=shown), f"the u of {shown}")
        )
    expected = [tracking_law(*case) for case in cases]
    if not np.allclose(answers, expected, rtol=1e-9, atol=1e-12):
        for mistake, message in _MISTAKES:
            if np.allclose(answers, [mistake(*case) for case in cases], rtol=1e-9, atol=1e-12):
                raise CheckFailed(message)
        i = int(np.argmax(~np.isclose(answers, expected, rtol=1e-9, atol=1e-12)))
        shown = ", ".join(f"{n}={v:.3g}" for n, v in zip(_NAMES, cases[i], strict=True))
        raise CheckFailed(
            f"for {shown} your u = {fmt(answers[i])}, but -kp (x - x_d) - kd (xdot - xdot_d) + xddot_d = "
            f"{fmt(expected[i])}."
        )

    # Track the moving sine of the lecture's widget with the student's law on the double integrator.
    reference = sine(amplitude=1.0, omega=1.5)
    kp, kd = 4.0, 3.0

    signals = [of_time(lambda t, i=i: reference(t)[i]) for i in range(3)]

    @ahead(tracking_control, state_entry(0), state_entry(1), *signals, kp, kd)
    def policy(t, x):
        x_d, xdot_d, xddot_d = reference(t)
        return as_scalar(
            call(tracking_control, "tracking_control", x[0], x[1], x_d, xdot_d, xddot_d, kp, kd),
            "tracking_control(...)",
        )

    run = simulate_policy(double_integrator(), [0.5, 0.0], 12.0, policy, dt=0.005)
    late = run.t >= 8.0
    error = float(np.abs(run.x[late, 0] - reference.sample(run.t[late])[:, 0]).max())
    if error > 0.02:  # pragma: no cover - implied by the law matching above
        raise CheckFailed(f"tracking a moving sine with your law leaves an error of {error:.3f}")
    return CheckResult(
        "tracking_control",
        (
            f"u = -kp (x - x_d) - kd (xdot - xdot_d) + xddot_d on {len(cases)} cases (3 seeded at random)",
            f"tracking x_d = sin(1.5 t) from x0 = 0.5 with kp = {kp}, kd = {kd}: error {error:.1e} after 8 s "
            "(the feedforward leaves only e'' + kd e' + kp e = 0)",
        ),
    )
