"""Control laws: the PID step, tracking with feedforward, LQR and the discrete Riccati recursion.

Chapters 2, 3, 6, 7 and 8. The controller objects that ``simulate`` runs (:class:`PID`,
:class:`StateFeedback`, :class:`TimeVaryingFeedback`) live in :mod:`lecture12.controllers` and are
re-exported here, next to the laws that design their gains.
"""

from __future__ import annotations

import control
import numpy as np
from numpy.typing import ArrayLike

from lecture12 import _validate
from lecture12.controllers import PID, StateFeedback, TimeVaryingFeedback

__all__ = [
    "pid_step",
    "tracking_law",
    "lqr",
    "dlqr",
    "riccati_recursion",
    "is_stabilizable",
    "PID",
    "StateFeedback",
    "TimeVaryingFeedback",
]


def pid_step(
    x: float, xdot: float, integral: float, kp: float, kd: float, ki: float, dt: float
) -> tuple[float, float]:
    """One step of the discrete PID law toward the target 0.

    Returns the command ``u = -kp x - kd xdot - ki I`` and the updated integral ``I + x dt``.

    Notes
    -----
    Chapter 3 ("A PID step by hand"). The command uses the integral accumulated *before* this step, and
    the integral is updated afterwards, ready for the next step.

    Examples
    --------
    The lecture's numbers: x = 0.5, xdot = -0.3, I = 0.8, Kp = 1, Kd = 2, Ki = 0.1, dt = 0.1.

    >>> u, integral = pid_step(0.5, -0.3, 0.8, kp=1.0, kd=2.0, ki=0.1, dt=0.1)
    >>> round(u, 10), round(integral, 10)
    (0.02, 0.85)
    """
    x = _validate.scalar(x, "x")
    xdot = _validate.scalar(xdot, "xdot")
    integral = _validate.scalar(integral, "integral")
    kp = _validate.scalar(kp, "kp")
    kd = _validate.scalar(kd, "kd")
    ki = _validate.scalar(ki, "ki")
    dt = _validate.scalar(dt, "dt", positive=True)
    u = -kp * x - kd * xdot - ki * integral
    return u, integral + x * dt


def tracking_law(
    x: float, xdot: float, x_d: float, xdot_d: float, xddot_d: float, kp: float, kd: float
) -> float:
    """PD on the tracking error plus the feedforward acceleration of the reference.

    ``u = -kp (x - x_d) - kd (xdot - xdot_d) + xddot_d``

    Notes
    -----
    Chapter 6. On the double integrator ``xddot = u`` the feedforward cancels the reference's own
    acceleration, leaving the error dynamics ``e'' + kd e' + kp e = 0``.

    Examples
    --------
    >>> tracking_law(1.0, 0.0, x_d=1.0, xdot_d=0.0, xddot_d=-0.5, kp=4.0, kd=2.0)
    -0.5
    """
    x, xdot, x_d, xdot_d, xddot_d, kp, kd = (
        _validate.scalar(value, name)
        for value, name in (
            (x, "x"),
            (xdot, "xdot"),
            (x_d, "x_d"),
            (xdot_d, "xdot_d"),
            (xddot_d, "xddot_d"),
            (kp, "kp"),
            (kd, "kd"),
        )
    )
    return -kp * (x - x_d) - kd * (xdot - xdot_d) + xddot_d


def is_stabilizable(A: ArrayLike, B: ArrayLike, *, discrete: bool = False, tol: float = 1e-9) -> bool:
    """Whether every unstable or marginal mode of A can be moved by B (the PBH rank test).

    Examples
    --------
    >>> is_stabilizable([[0, 1], [0, 0]], [[0], [1]])
    True
    >>> is_stabilizable([[1, 0], [0, -1]], [[0], [1]])
    False
    """
    A, B = _validate.state_space(A, B)
    n = A.shape[0]
    for eigenvalue in np.linalg.eigvals(A):
        unstable = abs(eigenvalue) >= 1 - tol if discrete else eigenvalue.real >= -tol
        if unstable:
            pencil = np.hstack([A - eigenvalue * np.eye(n), B])
            scale = max(1.0, np.abs(pencil).max())
            if np.linalg.matrix_rank(pencil, tol=1e-8 * scale) < n:
                return False
    return True


def _check_lq(A, B, Q, R, *, discrete: bool):
    A, B = _validate.state_space(A, B)
    n, m = B.shape
    Q = _validate.symmetric_psd(Q, "Q", size=n, to_match="A")
    R = _validate.symmetric_pd(R, "R", size=m, to_match=_validate.input_columns(B))
    if not is_stabilizable(A, B, discrete=discrete):
        region = "on or outside the unit circle" if discrete else "in the closed right half-plane"
        raise ValueError(
            "(A, B) is not stabilizable: A has a mode " + region + " that B cannot move, "
            "so no gain K makes the closed loop stable"
        )
    return A, B, Q, R


def _solve_lq(A, B, Q, R, *, discrete: bool):
    """Validate, call python-control's ``lqr``/``dlqr``, and insist on a stabilizing solution."""
    A, B, Q, R = _check_lq(A, B, Q, R, discrete=discrete)
    equation, boundary = (
        ("discrete Riccati", "the unit circle") if discrete else ("Riccati", "the imaginary axis")
    )
    problem = (
        f"the {equation} equation has no stabilizing solution for this (A, B, Q): a mode of A on {boundary}"
    )
    try:
        K, P, eigenvalues = (control.dlqr if discrete else control.lqr)(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError, control.ControlArgument) as error:
        raise ValueError(f"{problem} is invisible to Q ({error})") from None
    # without slycot, python-control can return a non-stabilizing solution here instead of failing
    eigenvalues = np.asarray(eigenvalues)
    margin = np.abs(eigenvalues) - 1 if discrete else eigenvalues.real
    if not np.all(margin < 0):
        worst = eigenvalues[np.argmax(margin)]
        raise ValueError(
            f"{problem} is invisible to Q, so A - BK keeps an eigenvalue at {worst:.3g}; "
            "penalize that state in Q"
        )
    return np.asarray(K), np.asarray(P), eigenvalues


def lqr(A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Solve the continuous-time infinite-horizon LQR: ``K = R^-1 B' P``, P from the Riccati equation.

    Parameters
    ----------
    A : (n, n) array_like
    B : (n, m) array_like
    Q : (n, n) array_like, symmetric positive semidefinite
    R : (m, m) array_like, symmetric positive definite

    Returns
    -------
    K : (m, n) ndarray
        The optimal gain, ``u = -K x``.
    P : (n, n) ndarray
        The solution of ``A'P + PA + Q = P B R^-1 B' P``; ``x' P x`` is the optimal cost-to-go.
    closed_loop_eigenvalues : (n,) ndarray
        The eigenvalues of ``A - B K``, all with negative real part.

    Notes
    -----
    Chapter 7. The cost is ``J = integral of (x'Qx + u'Ru) dt``. Solved by python-control's ``lqr``.

    Examples
    --------
    The double integrator with Q = I, R = 1 has ``K = [1, sqrt(3)]``:

    >>> K, P, eigenvalues = lqr([[0, 1], [0, 0]], [[0], [1]], np.eye(2), 1)
    >>> np.round(K, 6).tolist()
    [[1.0, 1.732051]]
    """
    return _solve_lq(A, B, Q, R, discrete=False)


def dlqr(A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Solve the discrete-time infinite-horizon LQR for ``x[t+1] = A x[t] + B u[t]``, through python-control.

    Returns ``(K, P, closed_loop_eigenvalues)``; the eigenvalues of ``A - B K`` lie inside the unit circle.

    Notes
    -----
    Chapter 8: the fixed point of :func:`riccati_recursion` as the horizon grows.

    Examples
    --------
    The scalar example of Chapter 8 (A = B = Q = R = 1) converges to P = (1 + sqrt 5) / 2:

    >>> K, P, _ = dlqr(1, 1, 1, 1)
    >>> round(float(P[0, 0]), 6), round(float(K[0, 0]), 6)
    (1.618034, 0.618034)
    """
    return _solve_lq(A, B, Q, R, discrete=True)


def riccati_recursion(
    A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike, Qf: ArrayLike, N: int
) -> tuple[np.ndarray, np.ndarray]:
    """Run the backward Riccati recursion of finite-horizon discrete LQR.

    Parameters
    ----------
    A : (n, n) array_like
    B : (n, m) array_like
    Q : (n, n) array_like, symmetric positive semidefinite
    R : (m, m) array_like, symmetric positive definite
    Qf : (n, n) array_like, symmetric positive semidefinite, the terminal weight
    N : int, >= 1, the horizon

    Returns
    -------
    K : (N, m, n) ndarray
        ``K[t]`` is the optimal gain at time t, ``u_t = -K[t] x_t``, for t = 0..N-1.
    P : (N+1, n, n) ndarray
        ``P[t]`` is the cost-to-go matrix, ``V_t(x) = x' P[t] x``, for t = 0..N, with ``P[N] = Qf``.

    Notes
    -----
    Chapter 8. Starting from ``P_N = Qf`` and sweeping backward::

        K_t = (R + B' P_{t+1} B)^-1 B' P_{t+1} A
        P_t = Q + A' P_{t+1} A - A' P_{t+1} B (R + B' P_{t+1} B)^-1 B' P_{t+1} A

    The cost is ``x_N' Qf x_N + sum_t (x_t' Q x_t + u_t' R u_t)``. This is written out by hand because it is
    what the lecture teaches; it is tested against scipy's discrete ARE solver.

    Examples
    --------
    The scalar example (A = B = Q = R = Qf = 1): the last two steps give K = 0.5, P = 1.5, then K = 0.6,
    P = 1.6.

    >>> K, P = riccati_recursion(1, 1, 1, 1, 1, N=2)
    >>> K[:, 0, 0].round(6).tolist(), P[:, 0, 0].round(6).tolist()
    ([0.6, 0.5], [1.6, 1.5, 1.0])
    """
    A, B = _validate.state_space(A, B)
    n, m = B.shape
    Q = _validate.symmetric_psd(Q, "Q", size=n, to_match="A")
    R = _validate.symmetric_pd(R, "R", size=m, to_match=_validate.input_columns(B))
    Qf = _validate.symmetric_psd(Qf, "Qf", size=n, to_match="A")
    N = _validate.integer(N, "N", minimum=1)
    K = np.empty((N, m, n))
    P = np.empty((N + 1, n, n))
    P[N] = Qf
    for t in range(N - 1, -1, -1):
        P_next = P[t + 1]
        BtP = B.T @ P_next
        K[t] = np.linalg.solve(R + BtP @ B, BtP @ A)
        P_t = Q + A.T @ P_next @ A - A.T @ P_next @ B @ K[t]
        P[t] = (P_t + P_t.T) / 2  # symmetric in exact arithmetic; keep rounding from breaking it
    return K, P
