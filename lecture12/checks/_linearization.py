"""Checker of Chapter 9: the planar quadrotor's Jacobians at hover."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from lecture12.linearize import linearize
from lecture12.models import PlanarQuadrotor

from ._core import CheckFailed, CheckResult, as_array, as_pair, call, close, exercise, fmt

_STATES = PlanarQuadrotor.state_names
_RATES = ("xdot", "zdot", "thetadot", "xddot", "zddot", "thetaddot")
_INPUTS = PlanarQuadrotor.input_names

# (mass, inertia, gravity): the lecture's drone first, then ones the prompt does not show
_PARAMETERS = ((0.5, 0.01, 9.81), (1.2, 0.03, 9.81), (0.8, 0.02, 3.71))


def _entry(matrix: str, i: int, j: int) -> str:
    column = _STATES[j] if matrix == "A" else _INPUTS[j]
    return f"{matrix}[{i}, {j}] = d({_RATES[i]})/d({column})"


def _named_mistake(A, B, A_ref, B_ref, mass, inertia, gravity) -> str | None:
    if close(A, A_ref.T):
        return "you returned A transposed: row i of A holds the partial derivatives of the rate of state i"
    if not close(A[:3, 3:], np.eye(3)):
        return (
            "A's top-right 3x3 block must be the identity: the rates of x, z, theta are the velocities "
            "xdot, zdot, thetadot"
        )
    if np.isclose(A[3, 2], gravity) and np.isclose(A_ref[3, 2], -gravity):
        return (
            "sign of the tilt coupling: tilting by theta > 0 turns the thrust toward -x "
            "(xddot = -T sin(theta)/m), so A[3, 2] = d(xddot)/d(theta) = -g at hover"
        )
    if np.isclose(B[4, 0], 1.0) and mass != 1:
        return "thrust enters zddot as T/m: B[4, 0] = d(zddot)/d(thrust) = 1/mass"
    if np.isclose(B[4, 0], mass):
        return "thrust enters zddot as T/m: B[4, 0] is 1/mass, not mass"
    if np.isclose(B[5, 1], inertia):
        return "torque enters thetaddot as tau/I: B[5, 1] is 1/inertia, not inertia"
    if not np.isclose(A[4, 2], 0):
        return (
            "at hover d(zddot)/d(theta) = -T sin(theta)/m = 0: tilting changes the vertical thrust only to "
            "second order"
        )
    return None


@exercise(
    "linearize_drone",
    "differentiate xddot = -T sin(theta)/m, zddot = T cos(theta)/m - g, thetaddot = tau/I at theta = 0, "
    "T = m g; the state is [x, z, theta, xdot, zdot, thetadot], the input [thrust, torque]",
    chapter=9,
)
def check_linearize_drone(linearize_drone: Callable) -> CheckResult:
    """Compare with the Jacobians of :class:`lecture12.PlanarQuadrotor` for several drones (Chapter 9)."""
    answers = []
    for mass, inertia, gravity in _PARAMETERS:
        shown = f"linearize_drone(mass={mass}, inertia={inertia}, gravity={gravity})"
        result = call(linearize_drone, "linearize_drone", mass, inertia, gravity, shown=shown)
        A, B = as_pair(result, shown, ("A", "B"))
        A = as_array(A, f"A of {shown}", shape=(6, 6), hint=" (6 states x 6 states)")
        B = as_array(B, f"B of {shown}", shape=(6, 2), hint=" (6 states x 2 inputs: thrust, torque)")
        answers.append((A, B))
    wrong = []
    for (mass, inertia, gravity), (A, B) in zip(_PARAMETERS, answers, strict=True):
        drone = PlanarQuadrotor(mass=mass, inertia=inertia, gravity=gravity)
        A_ref, B_ref = linearize(drone.f, *drone.hover)
        if not (close(A, A_ref, rtol=1e-5, atol=1e-6) and close(B, B_ref, rtol=1e-5, atol=1e-6)):
            wrong.append(((mass, inertia, gravity), A, B, A_ref, B_ref))
    if not wrong:
        return CheckResult(
            "linearize_drone",
            (
                "A (6x6) and B (6x2) match the Jacobians of the nonlinear drone at hover for "
                f"{len(_PARAMETERS)} "
                "drones (mass, inertia and gravity varied)",
                "near hover: xddot = -g theta, zddot = (extra thrust)/m, thetaddot = tau/I",
            ),
        )
    (mass, inertia, gravity), A, B, A_ref, B_ref = wrong[0]
    drone = f"mass={mass}, inertia={inertia}, gravity={gravity}"
    if len(wrong) < len(_PARAMETERS):
        raise CheckFailed(
            f"your A, B are right for some drones but not for {drone}: use the arguments mass, inertia and "
            "gravity instead of fixed numbers."
        )
    named = _named_mistake(A, B, A_ref, B_ref, mass, inertia, gravity)
    if named:
        raise CheckFailed(f"{named} (for {drone}).")
    lines = []
    for matrix, mine, ref in (("A", A, A_ref), ("B", B, B_ref)):
        for i, j in zip(*np.nonzero(~np.isclose(mine, ref, rtol=1e-5, atol=1e-6)), strict=True):
            lines.append(f"{_entry(matrix, i, j)} should be {fmt(ref[i, j])}, yours is {fmt(mine[i, j])}")
    shown = "; ".join(lines[:3]) + (f"; and {len(lines) - 3} more" if len(lines) > 3 else "")
    raise CheckFailed(f"your Jacobians at hover are wrong for {drone}: {shown}.")
