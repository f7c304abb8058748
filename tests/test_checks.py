"""The mutation bank: one structure over every checker.

For each exercise: the reference solution passes, several correct-but-different implementations pass,
and plausible wrong ones are all rejected, each for the right reason (a substring of the message).
Every solution here is written out independently of the package (numpy only), as a student would.
"""

from __future__ import annotations

import importlib
import math
import re
import subprocess
import sys

import numpy as np
import pytest

from lecture12 import checks
from lecture12.checks import CheckFailed

TARGET = 1.0

# np.matrix, which some students still use, warns that it is old; it must still pass.
pytestmark = pytest.mark.filterwarnings("ignore:the matrix subclass:PendingDeprecationWarning")


def matrix(rows):
    return np.matrix(rows)


# --- Chapter 0: hold_target(t, x) -> u -------------------------------------------------------------


def hold_target(t, x):
    return -2.0 * (x[0] - TARGET) - 2.0 * x[1]


def hold_target_unpacked(t, x):
    position, velocity = x
    return np.array([-4.0 * (position - TARGET) - 3.0 * velocity])  # a length-1 array is fine


def hold_target_saturated(t, x):
    return float(np.clip(-3.0 * (x[0] - TARGET) - 2.5 * x[1], -5.0, 5.0))


def hold_target_list(t, x):
    K = np.array([[1.5, 2.0]])
    return list(-K @ (np.asarray(x) - [TARGET, 0.0]))


HOLD = dict(
    reference=hold_target,
    correct=[hold_target_unpacked, hold_target_saturated, hold_target_list],
    wrong=[
        ("constant push", lambda t, x: 0.5, "ignores the state (open loop)"),
        ("a plan in time", lambda t, x: math.sin(t), "ignores the state (open loop)"),
        ("sign flip", lambda t, x: 2.0 * (x[0] - TARGET) - 2.0 * x[1], "positive feedback: sign error"),
        ("no damping", lambda t, x: -2.0 * (x[0] - TARGET), "never settles: add damping (a velocity term"),
        ("too little damping", lambda t, x: -2.0 * (x[0] - TARGET) - 0.05 * x[1], "Add damping"),
        ("damping sign", lambda t, x: -2.0 * (x[0] - TARGET) + 2.0 * x[1], "pushes along the velocity"),
        (
            "ignores the target",
            lambda t, x: -2.0 * x[0] - 2.0 * x[1],
            "error from the target, x[0] - 1.0, not x[0]",
        ),
        ("too soft", lambda t, x: -0.3 * (x[0] - TARGET) - 1.0 * x[1], "stiffer position gain"),
        ("velocity only", lambda t, x: -2.0 * x[1], "ignores the position"),
        (
            "aims at 1.2",
            lambda t, x: -10.0 * (x[0] - 1.2) - 6.0 * x[1],
            "holds about 1.2, not the target 1.0",
        ),
        (
            "stiff, at 1.2",
            lambda t, x: -50.0 * (x[0] - 1.2) - 14.0 * x[1],
            "holds about 1.2, not the target 1.0",
        ),
        (
            "aims at 0.8",
            lambda t, x: -10.0 * (x[0] - 0.8) - 6.0 * x[1],
            "holds about 0.8, not the target 1.0",
        ),
        (
            "stiff, at 0.8",
            lambda t, x: -50.0 * (x[0] - 0.8) - 14.0 * x[1],
            "holds about 0.8, not the target 1.0",
        ),
        ("still swinging", lambda t, x: -1.0 * (x[0] - TARGET) - 0.5 * x[1], "has not come to rest"),
        ("wrong shape", lambda t, x: np.array([1.0, 2.0]) * hold_target(t, x), "must be a single number"),
    ],
)


# --- Chapter 1: double_integrator_matrices() -> (A, B) ----------------------------------------------


def double_integrator_matrices():
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0]])
    return A, B


DOUBLE = dict(
    reference=double_integrator_matrices,
    correct=[
        lambda: [[[0, 1], [0, 0]], [[0], [1]]],  # lists of ints, returned as a list
        lambda: (np.eye(2, k=1), np.eye(2)[:, [1]]),
        lambda: (np.array([[0, 1], [0, 0]], dtype=int), np.array([0, 1]).reshape(2, 1)),
        lambda: (matrix([[0.0, 1.0], [0.0, 0.0]]), matrix([[0.0], [1.0]])),
    ],
    wrong=[
        (
            "A transposed",
            lambda: (np.array([[0.0, 0.0], [1.0, 0.0]]), np.array([[0.0], [1.0]])),
            "A transposed",
        ),
        (
            "u drives position",
            lambda: (np.eye(2, k=1), np.array([[1.0], [0.0]])),
            "injects u into the position",
        ),
        ("B flat", lambda: (np.eye(2, k=1), np.array([0.0, 1.0])), "wrong shape: expected (2, 1) for B"),
        ("B row", lambda: (np.eye(2, k=1), np.array([[0.0, 1.0]])), "looks transposed"),
        (
            "A flat",
            lambda: (np.array([0.0, 1.0]), np.array([[0.0], [1.0]])),
            "wrong shape: expected (2, 2) for A, got (2,)",
        ),
        ("only A", lambda: np.eye(2, k=1), "must return 2 things, (A, B)"),
        ("swapped", lambda: (np.array([[0.0], [1.0]]), np.eye(2, k=1)), "expected (2, 2) for A, got (2, 1)"),
        ("identity A", lambda: (np.eye(2), np.array([[0.0], [1.0]])), "A is wrong"),
    ],
)


# --- Chapter 2: p_closed_loop(k, x0, t) -> x --------------------------------------------------------


def p_closed_loop(k, x0, t):
    return x0 * np.exp(-k * t)


P_LOOP = dict(
    reference=p_closed_loop,
    correct=[
        lambda k, x0, t: [x0 * math.exp(-k * ti) for ti in t],  # a loop, returning a list
        lambda k, x0, t: np.multiply(x0, np.exp(np.multiply(-k, t))),
        lambda k, x0, t: x0 * np.power(np.e, -k * np.asarray(t)),
    ],
    wrong=[
        ("grows", lambda k, x0, t: x0 * np.exp(k * t), "sign error"),
        ("rate 1/k", lambda k, x0, t: x0 * np.exp(-t / k), "rate 1/k instead of k"),
        ("forgot x0", lambda k, x0, t: np.exp(-k * t), "starts at 1, not at x0"),
        ("Euler line", lambda k, x0, t: x0 - k * x0 * t, "straight line"),
        ("final value only", lambda k, x0, t: x0 * math.exp(-k * t[-1]), "got a single number"),
        ("times reversed", lambda k, x0, t: (x0 * np.exp(-k * t))[::-1], "your x(0) ="),
    ],
)


# --- Chapter 3: pid_loop(x0, v0, kp, kd, ki, wind, dt, steps) -> (positions, controls) ---------------


def make_pid_loop(
    *,
    d_sign=-1,
    p_sign=-1,
    i_sign=-1,
    update=True,
    integral_first=False,
    integral_dt=True,
    wind_in_plant=True,
    wind_in_controls=False,
    bd_half=True,
    keep_x0=True,
    extra_control=False,
    states=False,
):
    def pid_loop(x0, v0, kp, kd, ki, wind, dt, steps):
        Ad = np.array([[1.0, dt], [0.0, 1.0]])
        Bd = np.array([dt**2 / 2 if bd_half else 0.0, dt])
        x = np.array([x0, v0], dtype=float)
        integral = 0.0
        positions = [x.copy() if states else x0] if keep_x0 else []
        controls = []
        for _ in range(steps):
            if integral_first and update:
                integral += x[0] * dt
            u = p_sign * kp * x[0] + d_sign * kd * x[1] + i_sign * ki * integral
            if update and not integral_first:
                integral += x[0] * (dt if integral_dt else 1.0)
            controls.append(u + wind if wind_in_controls else u)
            x = Ad @ x + Bd * (u + (wind if wind_in_plant else 0.0))
            positions.append(x.copy() if states else x[0])
        if extra_control:
            controls.append(0.0)
        return np.array(positions), np.array(controls)

    return pid_loop


def pid_loop_explicit(x0, v0, kp, kd, ki, wind, dt, steps):
    """The same loop with scalar updates, lists, and a tuple of lists returned."""
    p, v, integral = x0, v0, 0.0
    positions, controls = [p], []
    for _ in range(steps):
        u = -(kp * p + kd * v + ki * integral)
        integral = integral + p * dt
        acceleration = u + wind
        p, v = p + v * dt + 0.5 * dt * dt * acceleration, v + dt * acceleration
        positions.append(p)
        controls.append(u)
    return positions, controls


def pid_loop_preallocated(x0, v0, kp, kd, ki, wind, dt, steps):
    import lecture12 as l12

    states = np.zeros((steps + 1, 2))
    states[0] = x0, v0
    u = np.zeros(steps)
    integral = 0.0
    Ad = np.array([[1, dt], [0, 1]])
    Bd = np.array([[dt**2 / 2], [dt]])
    for t in range(steps):
        u[t], integral = l12.pid_step(states[t, 0], states[t, 1], integral, kp, kd, ki, dt)
        states[t + 1] = Ad @ states[t] + (Bd * (u[t] + wind)).ravel()
    return states[:, :1], u  # a column of positions is fine


PID_LOOP = dict(
    reference=make_pid_loop(),
    correct=[pid_loop_explicit, pid_loop_preallocated],
    wrong=[
        ("forgot the integral update", make_pid_loop(update=False), "forgot the integral update"),
        ("integral first", make_pid_loop(integral_first=True), "update the integral before computing u"),
        ("integral without dt", make_pid_loop(integral_dt=False), "forgets dt"),
        ("D sign", make_pid_loop(d_sign=+1), "sign error in the D term: your u pushes along the velocity"),
        ("P sign", make_pid_loop(p_sign=+1), "sign error in the P term"),
        ("I sign", make_pid_loop(i_sign=+1), "sign error in the I term"),
        ("no wind", make_pid_loop(wind_in_plant=False), "the wind never reaches your plant"),
        ("wind in controls", make_pid_loop(wind_in_controls=True), "your controls include the wind"),
        ("Euler Bd", make_pid_loop(bd_half=False), "Bd = [[dt^2/2], [dt]]"),
        ("positions without x0", make_pid_loop(keep_x0=False), "off-by-one: positions must have"),
        ("one control too many", make_pid_loop(extra_control=True), "off-by-one: controls must have"),
        ("states, not positions", make_pid_loop(states=True), "wrong shape: positions must be a 1-D"),
    ],
)


# --- Chapter 4: lyapunov_rate(K, x) -> float --------------------------------------------------------


def lyapunov_rate(K, x):
    return float(-x @ K @ x)


LYAPUNOV = dict(
    reference=lyapunov_rate,
    correct=[
        lambda K, x: -np.dot(x, np.dot(K, x)),
        lambda K, x: (-(x[None, :] @ K @ x[:, None])).item(),
        lambda K, x: float(-x @ ((K + K.T) / 2) @ x),  # only the symmetric part counts
        lambda K, x: -sum(x[i] * K[i, j] * x[j] for i in range(len(x)) for j in range(len(x))),
        lambda K, x: np.array([-x @ K @ x]),  # a length-1 array is fine
    ],
    wrong=[
        ("sign flip", lambda K, x: float(x @ K @ x), "sign error"),
        ("half", lambda K, x: float(-x @ K @ x / 2), "you returned -x'Kx/2"),
        ("xdot", lambda K, x: -K @ x, "you returned xdot = -K x"),
        ("ignores K", lambda K, x: float(-x @ x), "ignores K"),
        ("K squared", lambda K, x: float(-x @ K @ K @ x), "but Vdot = -x' K x"),
    ],
)


# --- Chapter 5: closed_loop_matrix(A, B, K) -> A_cl, is_exponentially_stable(A_cl, discrete) -> bool -


def closed_loop_matrix(A, B, K):
    return A - B @ K


def closed_loop_loops(A, B, K):
    n, m = np.shape(B)
    return [[A[i][j] - sum(B[i][k] * K[k][j] for k in range(m)) for j in range(n)] for i in range(n)]


CLOSED_LOOP = dict(
    reference=closed_loop_matrix,
    correct=[
        closed_loop_loops,
        lambda A, B, K: np.subtract(A, np.dot(B, K)),
        lambda A, B, K: A - np.einsum("ij,jk->ik", B, K),
        lambda A, B, K: matrix(A) - matrix(B) * matrix(K),
    ],
    wrong=[
        ("sign flip", lambda A, B, K: A + B @ K, "sign error: you returned A + BK"),
        ("A - KB", lambda A, B, K: A - K @ B, "you returned A - KB"),
        ("transposed", lambda A, B, K: (A - B @ K).T, "transpose of A - BK"),
        ("no feedback", lambda A, B, K: A, "A unchanged"),
        ("elementwise", lambda A, B, K: A - B * K, "raised ValueError"),
        ("flattened", lambda A, B, K: (A - B @ K).ravel(), "wrong shape: expected (2, 2)"),
    ],
)


def is_exponentially_stable(A_cl, discrete=False):
    eigenvalues = np.linalg.eigvals(A_cl)
    if discrete:
        return bool(np.all(np.abs(eigenvalues) < 1))
    return bool(np.all(eigenvalues.real < 0))


def stable_spectral_radius(A_cl, discrete=False):
    eigenvalues = np.linalg.eigvals(np.asarray(A_cl))
    if discrete:
        return max(abs(e) for e in eigenvalues) < 1.0
    return max(e.real for e in eigenvalues) < 0.0


def stable_with_margin(A_cl, discrete=False):
    eigenvalues = np.linalg.eigvals(A_cl)
    margin = np.abs(eigenvalues) - 1 if discrete else eigenvalues.real
    return np.all(margin < -1e-12)  # a numpy bool is fine


def stable_by_classify(A_cl, discrete=False):
    import lecture12 as l12

    return l12.classify(A_cl, discrete=discrete) == "exponentially stable"


STABLE = dict(
    reference=is_exponentially_stable,
    correct=[stable_spectral_radius, stable_with_margin, stable_by_classify],
    wrong=[
        (
            "continuous test on a discrete system",
            lambda A_cl, discrete=False: bool(np.all(np.linalg.eigvals(A_cl).real < 0)),
            "you applied the continuous-time test (real part < 0) to a discrete system: use |lambda| < 1",
        ),
        (
            "discrete test on a continuous system",
            lambda A_cl, discrete=False: bool(np.all(np.abs(np.linalg.eigvals(A_cl)) < 1)),
            "discrete-time test (|lambda| < 1) to a continuous system",
        ),
        (
            "<= at the boundary",
            lambda A_cl, discrete=False: bool(
                np.all(np.abs(np.linalg.eigvals(A_cl)) <= 1)
                if discrete
                else np.all(np.linalg.eigvals(A_cl).real <= 0)
            ),
            re.compile(r"you used <= where the test is strict.*unstable if defective \(a Jordan block\)"),
        ),
        (
            "real part against 1",
            lambda A_cl, discrete=False: bool(
                np.all(np.abs(np.linalg.eigvals(A_cl).real) < 1)
                if discrete
                else np.all(np.linalg.eigvals(A_cl).real < 0)
            ),
            "compared the real part with 1",
        ),
        (
            "diagonal instead of eigenvalues",
            lambda A_cl, discrete=False: bool(
                np.all(np.abs(np.diag(A_cl)) < 1) if discrete else np.all(np.diag(A_cl) < 0)
            ),
            "diagonal entries of A_cl",
        ),
        (
            "returns a word",
            lambda A_cl, discrete=False: "stable",
            "returned str 'stable'; return True or False",
        ),
        (
            "returns 1 or 0",
            lambda A_cl, discrete=False: int(is_exponentially_stable(A_cl, discrete)),
            "returned int",
        ),
        (
            "per-eigenvalue array",
            lambda A_cl, discrete=False: np.linalg.eigvals(A_cl).real < 0,
            "returned ndarray",
        ),
        (
            "largest eigenvalue by real part in discrete time",
            lambda A_cl, discrete=False: bool(np.max(np.linalg.eigvals(A_cl).real) < (1 if discrete else 0)),
            "has |lambda| = 1.5",
        ),
    ],
)


# --- Chapter 6: tracking_control(x, xdot, x_d, xdot_d, xddot_d, kp, kd) -> u ------------------------


def tracking_control(x, xdot, x_d, xdot_d, xddot_d, kp, kd):
    return -kp * (x - x_d) - kd * (xdot - xdot_d) + xddot_d


TRACKING = dict(
    reference=tracking_control,
    correct=[
        lambda x, xdot, x_d, xdot_d, xddot_d, kp, kd: -kp * x + kp * x_d - kd * xdot + kd * xdot_d + xddot_d,
        lambda x, xdot, x_d, xdot_d, xddot_d, kp, kd: np.float64(
            xddot_d - np.dot([kp, kd], [x - x_d, xdot - xdot_d])
        ),
        lambda *args: np.array([tracking_control(*args)]),
    ],
    wrong=[
        (
            "no feedforward",
            lambda x, xdot, x_d, xdot_d, xddot_d, kp, kd: -kp * (x - x_d) - kd * (xdot - xdot_d),
            "ignored the feedforward",
        ),
        (
            "feedforward sign",
            lambda x, xdot, x_d, xdot_d, xddot_d, kp, kd: -kp * (x - x_d) - kd * (xdot - xdot_d) - xddot_d,
            "sign error in the feedforward",
        ),
        (
            "feedback sign",
            lambda x, xdot, x_d, xdot_d, xddot_d, kp, kd: -kp * (x_d - x) - kd * (xdot_d - xdot) + xddot_d,
            "sign error in the feedback",
        ),
        (
            "D sign",
            lambda x, xdot, x_d, xdot_d, xddot_d, kp, kd: -kp * (x - x_d) + kd * (xdot - xdot_d) + xddot_d,
            "sign error in the D term",
        ),
        (
            "absolute velocity",
            lambda x, xdot, x_d, xdot_d, xddot_d, kp, kd: -kp * (x - x_d) - kd * xdot + xddot_d,
            "damps the absolute velocity",
        ),
        (
            "gains swapped",
            lambda x, xdot, x_d, xdot_d, xddot_d, kp, kd: -kd * (x - x_d) - kp * (xdot - xdot_d) + xddot_d,
            "swapped the gains",
        ),
        (
            "returns the error too",
            lambda *args: (tracking_control(*args), args[0] - args[2]),
            "must be a single number",
        ),
    ],
)


# --- Chapter 7: effort_limited_lqr(u_max) -> (Q, R) -------------------------------------------------


def effort_limited_lqr(u_max):
    # u(0) = -K x0 = -sqrt(Q11 / R) for x0 = [1, 0]: keep it at 0.8 u_max
    return np.diag([1.0, 0.0]), np.array([[(1.25 / u_max) ** 2]])


EFFORT = dict(
    reference=effort_limited_lqr,
    correct=[
        lambda u_max: ([[u_max**2, 0.0], [0.0, 0.0]], 1.5),  # lists and a plain number
        lambda u_max: (np.diag([1.0, 0.5]), [[2.0 / u_max**2]]),
        lambda u_max: (np.eye(2) * 0.5 * u_max**2, np.array([1.0])),
    ],
    wrong=[
        ("ignores u_max", lambda u_max: (np.eye(2), np.array([[1.0]])), "exceeds u_max"),
        ("inverted trade-off", lambda u_max: (np.eye(2), np.array([[u_max**2]])), "raise R relative to Q"),
        ("too timid", lambda u_max: (np.diag([1.0, 0.0]), np.array([[(10 / u_max) ** 2]])), "too timid"),
        ("free control", lambda u_max: (np.eye(2), np.array([[0.0]])), "it must be > 0"),
        ("no state weight", lambda u_max: (np.zeros((2, 2)), np.array([[1.0]])), "LQR has no solution"),
        ("(R, Q)", lambda u_max: (np.array([[1 / u_max**2]]), np.eye(2)), "returned (R, Q)"),
        ("not symmetric", lambda u_max: (np.array([[u_max**2, 1.0], [0.0, 0.0]]), 1.0), "not symmetric"),
        ("negative weight", lambda u_max: (np.diag([u_max**2, -1.0]), 1.0), "not positive semidefinite"),
        ("Q as a vector", lambda u_max: (np.array([u_max**2, 0.0]), 1.0), "wrong shape: expected (2, 2)"),
    ],
)


# --- Chapter 8: riccati_recursion(A, B, Q, R, Qf, N) -> (K, P) --------------------------------------


def riccati_recursion(A, B, Q, R, Qf, N):
    n, m = B.shape
    K = np.zeros((N, m, n))
    P = np.zeros((N + 1, n, n))
    P[N] = Qf
    for t in range(N - 1, -1, -1):
        K[t] = np.linalg.solve(R + B.T @ P[t + 1] @ B, B.T @ P[t + 1] @ A)
        P[t] = Q + A.T @ P[t + 1] @ A - A.T @ P[t + 1] @ B @ K[t]
    return K, P


def riccati_lists(A, B, Q, R, Qf, N):
    """Lists built backward with insert, np.linalg.inv, and a list returned instead of a tuple."""
    P_next = Qf
    Ks, Ps = [], [Qf]
    for _ in range(N):
        K = np.linalg.inv(R + B.T @ P_next @ B) @ B.T @ P_next @ A
        P_next = Q + A.T @ P_next @ A - A.T @ P_next @ B @ K
        Ks.insert(0, K)
        Ps.insert(0, P_next)
    return [Ks, Ps]


def riccati_joseph(A, B, Q, R, Qf, N):
    """The Joseph form P = Q + K'RK + (A - BK)' P (A - BK): equal in exact arithmetic."""
    n, m = B.shape
    P = [None] * (N + 1)
    K = [None] * N
    P[N] = np.array(Qf, dtype=float)
    for t in reversed(range(N)):
        K[t] = np.linalg.solve(R + B.T @ P[t + 1] @ B, B.T @ P[t + 1] @ A)
        closed = A - B @ K[t]
        P[t] = Q + K[t].T @ R @ K[t] + closed.T @ P[t + 1] @ closed
    return np.stack(K), np.stack(P)


def make_riccati(
    *,
    k_with_a_transposed=False,
    k_uses_current=False,
    k_sign=1,
    with_r=True,
    p_sign=-1,
    with_q=True,
    a_transposed=False,
    asymmetric=False,
):
    def wrong_riccati(A, B, Q, R, Qf, N):
        n, m = B.shape
        K = np.zeros((N, m, n))
        P = np.zeros((N + 1, n, n))
        P[N] = Qf
        for t in range(N - 1, -1, -1):
            P_next = P[t + 1]
            gain = np.linalg.solve(
                (R if with_r else 0 * R) + B.T @ P_next @ B,
                B.T @ P_next @ (A.T if k_with_a_transposed else A),
            )
            first = A @ P_next @ A.T if a_transposed else A.T @ P_next @ A
            last = P_next @ B @ gain if asymmetric else A.T @ P_next @ B @ gain
            P[t] = (Q if with_q else 0 * Q) + first + p_sign * last
            K[t] = k_sign * (np.linalg.solve(R + B.T @ P[t] @ B, B.T @ P[t] @ A) if k_uses_current else gain)
        return K, P

    return wrong_riccati


def riccati_stored_forward(A, B, Q, R, Qf, N):
    """The right values, stored in the order they were computed: P[0] = Qf."""
    K, P = riccati_recursion(A, B, Q, R, Qf, N)
    return K[::-1], P[::-1]


def riccati_forward_loop(A, B, Q, R, Qf, N):
    """A forward loop over a backward recursion: P[t+1] is still zero when P[t] needs it."""
    n, m = B.shape
    K = np.zeros((N, m, n))
    P = np.zeros((N + 1, n, n))
    P[N] = Qf
    for t in range(N):
        K[t] = np.linalg.solve(R + B.T @ P[t + 1] @ B, B.T @ P[t + 1] @ A)
        P[t] = Q + A.T @ P[t + 1] @ A - A.T @ P[t + 1] @ B @ K[t]
    return K, P


def riccati_extra_gain(A, B, Q, R, Qf, N):
    K, P = riccati_recursion(A, B, Q, R, Qf, N + 1)
    return K, P[1:]  # N + 1 gains for N + 1 cost-to-go matrices


def riccati_no_terminal(A, B, Q, R, Qf, N):
    K, P = riccati_recursion(A, B, Q, R, Qf, N)
    return K, P[:-1]


def riccati_starts_at_q(A, B, Q, R, Qf, N):
    return riccati_recursion(A, B, Q, R, Q, N)


def riccati_squeezed(A, B, Q, R, Qf, N):
    K, P = riccati_recursion(A, B, Q, R, Qf, N)
    return K[:, 0, :], P


RICCATI = dict(
    reference=riccati_recursion,
    correct=[riccati_lists, riccati_joseph],
    wrong=[
        ("wrong time order", riccati_stored_forward, "P is in the wrong time order (P[N] must be Qf"),
        ("forward loop", riccati_forward_loop, "this looks like a forward recursion"),
        ("N + 1 gains", riccati_extra_gain, "off-by-one in the horizon: for N = 2 you returned 3 gains"),
        ("no terminal P", riccati_no_terminal, "off-by-one in the horizon"),
        ("K from P_t", make_riccati(k_uses_current=True), "uses P_t instead of P_{t+1}"),
        ("K sign", make_riccati(k_sign=-1), "sign error in K"),
        ("forgot R", make_riccati(with_r=False), "forgot R"),
        ("P update sign", make_riccati(p_sign=+1), "sign error in the P update"),
        ("forgot Q", make_riccati(with_q=False), "forgot Q"),
        ("A P A'", make_riccati(a_transposed=True), "A P A' where the recursion has A'P A"),
        ("asymmetric P", make_riccati(asymmetric=True), "P_t is not symmetric"),
        ("(P, K)", lambda *args: riccati_recursion(*args)[::-1], "returned (P, K)"),
        ("starts at Q", riccati_starts_at_q, "P[N] must be the terminal weight Qf"),
        (
            "K reversed",
            lambda *a: (riccati_recursion(*a)[0][::-1], riccati_recursion(*a)[1]),
            "K is in the wrong time order",
        ),
        ("K squeezed", riccati_squeezed, "dropped the input axis"),
        (
            "K with A'",
            make_riccati(k_with_a_transposed=True),
            "your K_t differs from the recursion from t = 29 on",
        ),
    ],
)


# --- Chapter 9: linearize_drone(mass, inertia, gravity) -> (A, B) -----------------------------------


def make_drone(
    *,
    tilt=-1.0,
    thrust=lambda m: 1 / m,
    torque=lambda i: 1 / i,
    kinematics=True,
    hard_coded=False,
    vertical_tilt=0.0,
    transposed=False,
):
    def linearize_drone(mass, inertia, gravity):
        if hard_coded:
            mass, inertia, gravity = 0.5, 0.01, 9.81
        A = np.zeros((6, 6))
        if kinematics:
            A[:3, 3:] = np.eye(3)
        A[3, 2] = tilt * gravity
        A[4, 2] = vertical_tilt
        B = np.zeros((6, 2))
        B[4, 0] = thrust(mass)
        B[5, 1] = torque(inertia)
        return (A.T if transposed else A), B

    return linearize_drone


def drone_numerical(mass, inertia, gravity):
    """Central differences of the student's own dynamics: a different method, the same answer."""

    def f(state, u):
        theta = state[2]
        return np.array(
            [
                state[3],
                state[4],
                state[5],
                -u[0] * np.sin(theta) / mass,
                u[0] * np.cos(theta) / mass - gravity,
                u[1] / inertia,
            ]
        )

    x_e, u_e, eps = np.zeros(6), np.array([mass * gravity, 0.0]), 1e-6
    A = np.column_stack([(f(x_e + eps * e, u_e) - f(x_e - eps * e, u_e)) / (2 * eps) for e in np.eye(6)])
    B = np.column_stack([(f(x_e, u_e + eps * e) - f(x_e, u_e - eps * e)) / (2 * eps) for e in np.eye(2)])
    return A, B


def drone_block(mass, inertia, gravity):
    coupling = np.array([[0, 0, -gravity], [0, 0, 0], [0, 0, 0]])
    A = np.block([[np.zeros((3, 3)), np.eye(3)], [coupling, np.zeros((3, 3))]])
    B = [[0, 0], [0, 0], [0, 0], [0, 0], [1 / mass, 0], [0, 1 / inertia]]
    return [A.tolist(), B]


DRONE = dict(
    reference=make_drone(),
    correct=[drone_numerical, drone_block],
    wrong=[
        ("tilt sign", make_drone(tilt=+1.0), "sign of the tilt coupling"),
        ("thrust without mass", make_drone(thrust=lambda m: 1.0), "B[4, 0] = d(zddot)/d(thrust) = 1/mass"),
        ("thrust times mass", make_drone(thrust=lambda m: m), "1/mass, not mass"),
        ("torque times inertia", make_drone(torque=lambda i: i), "1/inertia, not inertia"),
        ("hard-coded numbers", make_drone(hard_coded=True), "use the arguments mass, inertia and gravity"),
        ("transposed", make_drone(transposed=True), "A transposed"),
        ("no kinematics", make_drone(kinematics=False), "top-right 3x3 block must be the identity"),
        ("vertical tilt", make_drone(vertical_tilt=9.81), "second order"),
        ("forgot the tilt", make_drone(tilt=0.0), "A[3, 2] = d(xddot)/d(theta) should be -9.81, yours is 0"),
        (
            "B flat",
            lambda m, i, g: (make_drone()(m, i, g)[0], np.array([0, 0, 0, 0, 1 / m, 1 / i])),
            "wrong shape",
        ),
    ],
)


BANK = {
    "hold_target": HOLD,
    "double_integrator_matrices": DOUBLE,
    "p_closed_loop": P_LOOP,
    "pid_loop": PID_LOOP,
    "lyapunov_rate": LYAPUNOV,
    "closed_loop_matrix": CLOSED_LOOP,
    "is_exponentially_stable": STABLE,
    "tracking_control": TRACKING,
    "effort_limited_lqr": EFFORT,
    "riccati_recursion": RICCATI,
    "linearize_drone": DRONE,
}


# --- mistakes every checker must survive, built from its reference ---------------------------------


def _poison(value):
    """The same structure with every number NaN."""
    if isinstance(value, tuple | list):
        return type(value)(_poison(v) for v in value)
    return np.full(np.shape(value), np.nan) if np.ndim(value) else float("nan")


def _generic(name, reference):
    def returns_none(*args, **kwargs):
        return None

    def raises(*args, **kwargs):
        raise ValueError("boom")

    def stub(*args, **kwargs):
        raise NotImplementedError("the student edition's stub")

    def returns_nan(*args, **kwargs):
        return _poison(reference(*args, **kwargs))

    def returns_text(*args, **kwargs):
        return "hello"

    return [
        ("returns None", returns_none, "None"),
        ("raises", raises, "raised ValueError: boom"),
        ("student edition stub", stub, "not implemented yet: " + checks.HINTS[name]),
        ("returns NaN", returns_nan, re.compile("nan", re.I)),
        ("wrong type", returns_text, "str"),
    ]


def _cases(kind):
    for name, bank in BANK.items():
        if kind == "correct":
            for index, fn in enumerate(bank["correct"]):
                yield pytest.param(name, fn, id=f"{name}-{index}")
        else:
            for label, fn, expected in [*bank["wrong"], *_generic(name, bank["reference"])]:
                yield pytest.param(name, fn, expected, id=f"{name}-{label}")


def checker(name):
    return getattr(checks, f"check_{name}")


def test_the_bank_covers_every_checker():
    assert set(BANK) == set(checks.CHECKERS) == set(checks.HINTS)
    assert len(BANK) == 11
    for name, bank in BANK.items():
        assert len(bank["correct"]) >= 2, name
        assert len(bank["wrong"]) >= 5, name


@pytest.mark.parametrize("name", list(BANK))
def test_reference_passes(name):
    result = checker(name)(BANK[name]["reference"])
    assert isinstance(result, checks.CheckResult) and result.passed
    assert result.exercise == name
    assert f"check_{name}: passed" in repr(result)
    assert "passed" in result._repr_html_() and "<li>" in result._repr_html_()


@pytest.mark.parametrize(("name", "fn"), list(_cases("correct")))
def test_correct_variant_passes(name, fn):
    checker(name)(fn)


@pytest.mark.parametrize(("name", "fn", "expected"), list(_cases("wrong")))
def test_mistake_is_rejected_for_the_right_reason(name, fn, expected):
    with pytest.raises(CheckFailed) as failure:
        checker(name)(fn)
    message = str(failure.value)
    assert isinstance(failure.value, AssertionError)
    assert failure.value.exercise == name
    if isinstance(expected, re.Pattern):
        assert expected.search(message), message
    else:
        assert expected in message, message
    assert "Traceback" not in message
    assert _names_the_notebook_lacks(name, message) == set(), message


# a word spelled like a Python constant (TARGET, SETTLE_TOL), not an acronym such as PID or LQR
_CONSTANT = re.compile(r"\b[A-Z][A-Z0-9]*(?:_[A-Z0-9]+)+\b|\b[A-Z]{5,}\b")


def _notebook_defines(exercise: str) -> set[str]:
    """Every name the student edition of the exercise's chapter defines (assigned, imported or def'd)."""
    import ast

    import nbformat

    from lecture12.chapter import course_notebooks
    from lecture12.editions import student_notebook

    for path in course_notebooks().values():
        cells = student_notebook(nbformat.read(path, as_version=4)).cells
        code = "\n".join(
            line
            for cell in cells
            if cell.cell_type == "code"
            for line in cell.source.splitlines()
            if not line.lstrip().startswith(("%", "!"))
        )
        tree = ast.parse(code)
        functions = {n.name for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)}
        if exercise not in functions:
            continue
        names = set(functions)
        for node in ast.walk(tree):
            if isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
                names.add(node.id)
            elif isinstance(node, ast.alias):
                names.add((node.asname or node.name).split(".")[0])
        return names
    raise AssertionError(f"no chapter notebook defines {exercise}()")


_DEFINED: dict[str, set[str]] = {}


#: capitals a message uses for emphasis, not as a name
_EMPHASIS = {"BEFORE", "AFTER"}


def _names_the_notebook_lacks(exercise: str, text: str) -> set[str]:
    if exercise not in _DEFINED:
        _DEFINED[exercise] = _notebook_defines(exercise)
    return set(_CONSTANT.findall(text)) - _DEFINED[exercise] - _EMPHASIS


@pytest.mark.parametrize("name", list(BANK))
def test_hints_and_results_name_only_what_the_notebook_defines(name):
    """Pasting a hint or a result line into the chapter's notebook never meets an undefined name."""
    result = checker(name)(BANK[name]["reference"])
    for text in (checks.HINTS[name], repr(result)):
        assert _names_the_notebook_lacks(name, text) == set(), text


# --- what the results say ---------------------------------------------------------------------------


def test_pid_result_shows_the_integral_erasing_the_offset():
    result = checks.check_pid_loop(BANK["pid_loop"]["reference"])
    text = repr(result)
    ki0 = re.search(r"Ki = 0: your cart settles at p = ([+-][\d.]+)\s+\(wind/Kp = ([+-][\d.]+)\)", text)
    ki1 = re.search(r"Ki = 1: your cart settles at p = ([+-][\d.]+)", text)
    assert ki0 and ki1, text
    assert float(ki0.group(1)) == pytest.approx(float(ki0.group(2)), abs=1e-3)
    assert float(ki0.group(2)) == pytest.approx(0.4 / 2.0)
    assert abs(float(ki1.group(1))) < 1e-3
    assert "Ki = 0" in result._repr_html_()


def test_riccati_result_proves_the_long_horizon_gain_stabilizes():
    import scipy.linalg

    text = repr(checks.check_riccati_recursion(riccati_recursion))
    assert "solve_discrete_are" in text and "Schur stable" in text
    radius = float(re.search(r"spectral radius ([\d.]+) < 1", text).group(1))
    A = np.array([[1.0, 0.1], [0.0, 1.0]])
    B = np.array([[0.005], [0.1]])
    X = scipy.linalg.solve_discrete_are(A, B, np.eye(2), np.eye(1))
    K = np.linalg.solve(np.eye(1) + B.T @ X @ B, B.T @ X @ A)
    assert radius == pytest.approx(np.abs(np.linalg.eigvals(A - B @ K)).max(), abs=1e-4)


def test_effort_result_reports_peaks_below_the_limit():
    text = repr(checks.check_effort_limited_lqr(effort_limited_lqr))
    for u_max, peak in re.findall(r"u_max = ([\d.]+): K = .*?, peak \|u\| = ([\d.]+)", text):
        assert float(peak) <= float(u_max)


def the_hints_boundary(u_max):
    # the hint's R ~ 1/u_max^2, literally: K[0, 0] = sqrt(Q11 / R) = u_max, so the peak sits on the limit
    return np.diag([1.0, 0.0]), np.array([[1.0 / u_max**2]])


def test_effort_accepts_the_boundary_its_hint_describes():
    import lecture12 as l12

    plant = l12.double_integrator()
    K, _, _ = l12.lqr(plant.A, plant.B, *the_hints_boundary(0.5))
    run = l12.simulate(plant, [1.0, 0.0], 60.0, policy=K, dt=0.01)
    assert np.abs(run.u).max() == pytest.approx(0.5, rel=1e-12)  # on the limit, up to round-off
    text = repr(checks.check_effort_limited_lqr(the_hints_boundary))
    assert "u_max = 0.5: K = [0.5, 1. ], peak |u| = 0.5, |position| <= 0.02 from t = 8.4 s on" in text
    for variant in (np.eye(2), np.diag([1.0, 0.0])):
        assert "passed" in repr(checks.check_effort_limited_lqr(lambda u, Q=variant: (Q, 1.0 / u**2)))


def test_effort_still_refuses_a_peak_just_over_the_limit():
    with pytest.raises(CheckFailed, match=r"peak \|u\| = 1\.001 exceeds u_max = 1\.0 by 0\.10%"):
        checks.check_effort_limited_lqr(lambda u: (np.diag([1.0, 0.0]), np.array([[1 / (1.001 * u) ** 2]])))


def test_effort_prompt_states_the_band_the_checker_uses():
    import nbformat

    from lecture12.chapter import course_notebooks

    cells = nbformat.read(course_notebooks()[7], as_version=4).cells
    (prompt,) = [c.source for c in cells if c.id == "2586588b"]
    assert (
        "$|x_1(t)| \\le 0.02$" in prompt
        and "$t = 25$ s" in prompt
        and "within 2% of the target" not in prompt
        and "Only the position is checked." in prompt
    )
    # a run that reaches the band |x| <= 0.02 only after 25 s is refused, in the prompt's own terms
    with pytest.raises(
        CheckFailed, match=r"the position stays within 0\.02 of the target 0 only from t = 26\.7 s on"
    ):
        checks.check_effort_limited_lqr(lambda u: (np.diag([1.0, 0.0]), np.array([[(10 / u) ** 2]])))


# --- how failures are shown -------------------------------------------------------------------------


def test_ipython_shows_only_the_message():
    failure = CheckFailed("A - BK has an eigenvalue at +0.31\nso the loop is unstable", exercise="x")
    lines = failure._render_traceback_()
    assert "CheckFailed (check_x)" in lines[0] and lines[0].endswith("A - BK has an eigenvalue at +0.31")
    assert lines[1:] == ["so the loop is unstable"]
    assert str(failure) == "A - BK has an eigenvalue at +0.31\nso the loop is unstable"
    assert type(failure).__module__ == "lecture12.checks"


def test_in_ipython_the_error_is_the_message():
    from IPython.core.interactiveshell import InteractiveShell

    shell = InteractiveShell.instance()
    shown = []
    shell._showtraceback = lambda etype, evalue, stb: shown.append((etype, str(evalue), stb))
    shell.user_ns["checks"] = checks
    shell.run_cell("checks.check_closed_loop_matrix(lambda A, B, K: A + B @ K)")
    [(etype, evalue, stb)] = shown
    assert etype is CheckFailed
    assert evalue.startswith("sign error: you returned A + BK")
    assert not any("File " in line for line in stb), stb


def test_the_student_line_is_named():
    def closed_loop_matrix(A, B, K):
        A_cl = A - B.T @ K  # the broken line
        return A_cl

    with pytest.raises(
        CheckFailed, match=r"raised ValueError: .*\n  at line \d+ of your code: A_cl = A - B.T @ K"
    ):
        checks.check_closed_loop_matrix(closed_loop_matrix)


@pytest.mark.parametrize("not_a_function", [None, 3.0, (np.eye(2), np.ones((2, 1)))])
def test_a_checker_needs_the_function_itself(not_a_function):
    with pytest.raises(CheckFailed, match="needs your function itself"):
        checks.check_double_integrator_matrices(not_a_function)


def test_the_arguments_are_not_shared_with_the_student():
    def mutating(A, B, K):
        A_cl = A - B @ K
        A[:] = 0  # a student who writes into the arguments must not change the next case
        return A_cl

    checks.check_closed_loop_matrix(mutating)


def test_the_discrete_case_names_the_eigenvalue():
    def continuous_everywhere(A_cl, discrete=False):
        return bool(np.all(np.linalg.eigvals(A_cl).real < 0))

    with pytest.raises(
        CheckFailed, match=r"use \|lambda\| < 1 .*\n.*0.5 and 0.9 .* you said not stable, but .* 0.9: the"
    ):
        checks.check_is_exponentially_stable(continuous_everywhere)


# --- the registry: derived from @exercise, reload-safe, nothing solved at import ---------------------

CHAPTER_ORDER = [
    "hold_target",
    "double_integrator_matrices",
    "p_closed_loop",
    "pid_loop",
    "lyapunov_rate",
    "closed_loop_matrix",
    "is_exponentially_stable",
    "tracking_control",
    "effort_limited_lqr",
    "riccati_recursion",
    "linearize_drone",
]


def test_the_checker_table_is_the_registry_in_chapter_order():
    assert list(checks.CHECKERS) == CHAPTER_ORDER
    assert list(checks.HINTS) == CHAPTER_ORDER
    from lecture12.checks import check_pid_loop

    assert check_pid_loop is checks.CHECKERS["pid_loop"]
    for name in CHAPTER_ORDER:
        assert getattr(checks, f"check_{name}") is checks.CHECKERS[name]
        assert f"check_{name}" in checks.__all__ and f"check_{name}" in dir(checks)
    with pytest.raises(AttributeError, match="check_nothing"):
        checks.check_nothing  # noqa: B018
    with pytest.raises(TypeError):
        checks.HINTS["pid_loop"] = "a hint kept by hand"


def test_reloading_a_checker_module_registers_its_checkers_again():
    from lecture12.checks import _pid

    before = checks.CHECKERS["pid_loop"]
    reloaded = importlib.reload(_pid)  # what %autoreload does after an edit
    assert checks.CHECKERS["pid_loop"] is reloaded.check_pid_loop is not before
    assert checks.check_pid_loop is reloaded.check_pid_loop
    assert list(checks.CHECKERS) == CHAPTER_ORDER
    checks.check_pid_loop(BANK["pid_loop"]["reference"])


def test_a_second_checker_for_one_exercise_is_refused():
    from lecture12.checks._core import exercise

    with pytest.raises(ValueError, match="'pid_loop' is registered twice"):

        @exercise("pid_loop", "another hint", chapter=3)
        def check_pid_loop(pid_loop):
            return None

    assert checks.HINTS["pid_loop"] != "another hint"


@pytest.mark.slow
def test_importing_the_checks_solves_nothing():
    spy = """
import control, scipy.linalg
calls = []
for module, name in [(control, "lqr"), (control, "dlqr"), (scipy.linalg, "expm"),
                     (scipy.linalg, "solve_continuous_are"), (scipy.linalg, "solve_discrete_are")]:
    def spying(*args, _original=getattr(module, name), _name=name, **kwargs):
        calls.append(_name)
        return _original(*args, **kwargs)
    setattr(module, name, spying)
import lecture12, lecture12.checks
assert len(lecture12.checks.CHECKERS) == 11
print(calls)
"""
    result = subprocess.run([sys.executable, "-c", spy], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "[]", result.stdout


# --- a slow check says what it is on ------------------------------------------------------------------


@pytest.mark.slow
def test_a_slow_check_says_which_case_it_is_on_in_the_notebook(tmp_path):
    """In a real kernel, a check that takes long prints its case as it goes; a quick one prints nothing."""
    import nbformat
    from nbclient import NotebookClient

    slow = (
        "import time\n"
        "from lecture12 import checks\n"
        "checks.PROGRESS_AFTER = 0.5\n"
        "first = []\n"
        "def hold_target(t, x):\n"
        "    first.append(first[0] if first else time.monotonic())\n"
        "    if time.monotonic() - first[0] < 1.5:  # correct, but slow for its first 1.5 s\n"
        "        time.sleep(0.01)\n"
        "    return -10.0 * (x[0] - 1.0) - 6.0 * x[1]\n"
        "checks.check_hold_target(hold_target)"
    )
    quick = "checks.check_closed_loop_matrix(lambda A, B, K: A - B @ K)"
    notebook = nbformat.v4.new_notebook(
        cells=[nbformat.v4.new_code_cell(slow), nbformat.v4.new_code_cell(quick)]
    )
    notebook.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    NotebookClient(notebook, timeout=120, resources={"metadata": {"path": str(tmp_path)}}).execute()
    slow_cell, quick_cell = notebook.cells

    def printed(cell):
        return "".join(out.get("text", "") for out in cell.outputs if out.output_type == "stream")

    said = printed(slow_cell)
    assert re.search(
        r"check_hold_target \(\d+ s so far\) (case 1 of 5: x0 = \[0\.0, 0\.0\]|waiting for)", said
    ), said
    assert re.search(r"check_hold_target: checked in \d+ s", said), said
    shown = "".join(str(out.get("data", {}).get("text/plain", "")) for out in slow_cell.outputs)
    assert "check_hold_target: passed" in shown
    assert printed(quick_cell) == ""
