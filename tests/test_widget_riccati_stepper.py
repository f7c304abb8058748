"""The Chapter 8 interactive: the backward Riccati recursion, step by step."""

from __future__ import annotations

import numpy as np
import pytest
from support.widget_helpers import assert_render_changes, drive, grid, make, sweep

import lecture12 as l12


@pytest.fixture
def stepper():
    return make("riccati_stepper")


def test_stepper_defaults_read_the_lecture(stepper):
    assert stepper.values == {"N": 10, "Q": 1.0, "R": 1.0, "Qf": 1.0, "A": 1.0, "steps": 2}
    status = stepper.status_text
    assert status.startswith("Step 1 back (t = 9): K = 0.5, P = 1.5. Step 2 back (t = 8): K = 0.6, P = 1.6.")
    golden = (1 + np.sqrt(5)) / 2  # the positive root of P^2 - P - 1 = 0
    assert f"ARE limit: K = {golden - 1:.4g}, P = {golden:.4g}" in status
    np.testing.assert_allclose(stepper.scene.P_line.get_ydata(), [1.6, 1.5, 1.0])
    np.testing.assert_allclose(stepper.scene.K_line.get_ydata(), [0.6, 0.5])


def check_stepper_artists(stepper, values) -> None:
    N, A, steps = values["N"], values["A"], values["steps"]
    K, P = l12.riccati_recursion(A, 1.0, values["Q"], values["R"], values["Qf"], N)
    K_inf, P_inf, _ = l12.dlqr(A, 1.0, values["Q"], values["R"])
    first = N - min(steps, N)
    np.testing.assert_allclose(stepper.scene.P_line.get_xdata(), np.arange(first, N + 1))
    np.testing.assert_allclose(stepper.scene.P_line.get_ydata(), P[first:, 0, 0])
    np.testing.assert_allclose(stepper.scene.K_line.get_ydata(), K[first:, 0, 0])
    np.testing.assert_allclose(stepper.scene.P_limit.get_ydata(), [P_inf[0, 0]] * 2)
    np.testing.assert_allclose(stepper.scene.K_limit.get_ydata(), [K_inf[0, 0]] * 2)
    # x_{t+1} = (A - K_t) x_t, iterated by hand
    x = [1.0]
    for k in K[:, 0, 0]:
        x.append((A - k) * x[-1])
    np.testing.assert_allclose(stepper.scene.x_line.get_ydata(), x, rtol=1e-12, atol=1e-15)
    steady = (A - K_inf[0, 0]) ** np.arange(N + 1)
    np.testing.assert_allclose(stepper.scene.x_steady.get_ydata(), steady, rtol=1e-12, atol=1e-15)


def test_stepper_sweep_horizon_and_steps(stepper):
    for values, status in sweep(stepper, ["N", "steps"], count=5):
        check_stepper_artists(stepper, stepper.values)
        done = min(values["steps"], values["N"])
        if done:
            assert f"Step {done} back (t = {values['N'] - done})" in status
        if values["steps"] > values["N"]:
            assert "has only" in status


@pytest.mark.slow
def test_stepper_sweep_weights_and_plant(stepper):
    drive(stepper, N=12, steps=12)
    for pair in (["Q", "R"], ["Qf", "A"], ["R", "A"]):
        for _ in sweep(stepper, pair, count=4):
            check_stepper_artists(stepper, stepper.values)


def test_stepper_long_recursion_meets_the_riccati_limit(stepper):
    status = drive(stepper, N=30, steps=30, Qf=0.0)
    assert "The sweep has reached t = 0." in status
    K_inf, P_inf, _ = l12.dlqr(1, 1, 1, 1)
    np.testing.assert_allclose(stepper.scene.P_line.get_ydata()[0], P_inf[0, 0], rtol=1e-9)
    np.testing.assert_allclose(stepper.scene.K_line.get_ydata()[0], K_inf[0, 0], rtol=1e-9)


def test_stepper_render_changes(stepper):
    assert_render_changes(stepper, "steps", 5)
    assert_render_changes(stepper, "N", 20)
    assert_render_changes(stepper, "Qf", 4.0)


def test_stepper_horizon_redraws_no_background(stepper):
    """The horizon slider once redrew the whole figure on every step (its time axis followed N),
    which made it the slowest slider in the browser. The time axis now covers every horizon."""
    stepper.render()
    background = stepper.scene._background
    limits = [ax.get_xlim() for ax in stepper.figure.axes]
    for N in grid(stepper, "N", None):
        drive(stepper, N=N, steps=N)
        stepper.render()
        assert stepper.scene._background is background, f"N = {N} redrew the background"
    assert [ax.get_xlim() for ax in stepper.figure.axes] == limits
    assert limits[0][1] >= stepper.scene.params["N"].max  # every horizon fits
