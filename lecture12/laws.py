"""Control laws: the PID step, tracking with feedforward, LQR and the discrete Riccati recursion.

Chapters 2, 3, 6, 7 and 8. The controller objects (:class:`PID`, :class:`StateFeedback`,
:class:`TimeVaryingFeedback`) carry no mutable state: any state a controller integrates, such as the PID
integral, is part of the simulated state (see :func:`lecture12.simulate.simulate`).
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from lecture12 import _validate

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


def pid_step(x, xdot, integral, kp, kd, ki, dt) -> tuple[float, float]:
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


def tracking_law(x, xdot, x_d, xdot_d, xddot_d, kp, kd) -> float:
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


def is_stabilizable(A, B, *, discrete: bool = False, tol: float = 1e-9) -> bool:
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
    Q = _validate.symmetric_psd(Q, "Q", size=n)
    R = _validate.symmetric_pd(R, "R", size=m)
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


def lqr(A, B, Q, R) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The continuous-time infinite-horizon LQR: ``K = R^-1 B' P`` with P from the algebraic Riccati equation.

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


def dlqr(A, B, Q, R) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The discrete-time infinite-horizon LQR for ``x[t+1] = A x[t] + B u[t]``, through python-control.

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


def riccati_recursion(A, B, Q, R, Qf, N) -> tuple[np.ndarray, np.ndarray]:
    """The backward Riccati recursion of finite-horizon discrete LQR.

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
    Q = _validate.symmetric_psd(Q, "Q", size=n)
    R = _validate.symmetric_pd(R, "R", size=m)
    Qf = _validate.symmetric_psd(Qf, "Qf", size=n)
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


# --- controller objects used by simulate ------------------------------------------------------------


@dataclass(frozen=True)
class StateFeedback:
    """Linear state feedback about an operating point: ``u = u_e - K (x - x_e)``.

    Examples
    --------
    >>> policy = StateFeedback([[1.0, 2.0]])
    >>> policy(0.0, np.array([0.5, -0.3])).tolist()
    [0.09999999999999998]
    """

    K: np.ndarray
    x_e: np.ndarray | None = None
    u_e: np.ndarray | None = None

    def __post_init__(self):
        K = _validate.matrix(self.K, "K")
        m, n = K.shape
        x_e = np.zeros(n) if self.x_e is None else _validate.vector(self.x_e, "x_e", size=n)
        u_e = np.zeros(m) if self.u_e is None else _validate.vector(self.u_e, "u_e", size=m)
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "x_e", x_e)
        object.__setattr__(self, "u_e", u_e)

    def __call__(self, t, x) -> np.ndarray:
        return self.u_e - self.K @ (np.asarray(x, dtype=float) - self.x_e)

    def linear_form(self, n: int, m: int) -> dict:
        _check_gain_shape(self.K, n, m)
        return dict(
            Dx=-self.K,
            Dz=np.zeros((m, 0)),
            Dr=np.zeros((m, 3)),
            u0=self.u_e + self.K @ self.x_e,
            Cx=np.zeros((0, n)),
            Cz=np.zeros((0, 0)),
            Cr=np.zeros((0, 3)),
        )


@dataclass(frozen=True)
class TimeVaryingFeedback:
    """``u_t = -K[t] x_t`` for a sequence of gains, as :func:`riccati_recursion` returns them.

    Step ``t`` covers the time ``[t dt, (t+1) dt)``; after the last gain the last one is held.

    Examples
    --------
    >>> K, _ = riccati_recursion(1, 1, 1, 1, 1, N=2)
    >>> policy = TimeVaryingFeedback(K, dt=1.0)
    >>> policy(0.0, [1.0]).tolist(), policy(1.0, [1.0]).tolist(), policy(5.0, [1.0]).tolist()
    ([-0.6], [-0.5], [-0.5])
    """

    K: np.ndarray
    dt: float

    def __post_init__(self):
        K = np.asarray(self.K, dtype=float)
        if K.ndim != 3 or K.shape[0] < 1:
            raise ValueError(f"K must be a sequence of gains with shape (N, m, n), got shape {K.shape}")
        if not np.all(np.isfinite(K)):
            raise ValueError("K has NaN or infinite entries")
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "dt", _validate.scalar(self.dt, "dt", positive=True))

    def __call__(self, t, x) -> np.ndarray:
        step = min(int(np.floor(t / self.dt + 1e-9)), self.K.shape[0] - 1)
        return -self.K[step] @ np.asarray(x, dtype=float)


@dataclass(frozen=True)
class PID:
    """PID on the position (state 0) of a 1-D plant, tracking a reference, with optional feedforward.

    ``u = -kp (x - x_d) - kd (xdot - xdot_d) - ki I + [feedforward] xddot_d``, with ``dI/dt = x - x_d``.

    The integral ``I`` is part of the simulated state, so rerunning a simulation starts it from
    ``integral0`` every time. On a one-state plant (the single integrator) there is no velocity state,
    so ``kd`` must be 0.

    Notes
    -----
    Chapters 3 and 6. With ``ki = 0`` and ``feedforward=True`` this is the tracking controller of Chapter 6.
    On a discrete-time plant the integral is updated exactly as in :func:`pid_step`.

    Examples
    --------
    >>> PID(kp=1.0, kd=2.0, ki=0.1)
    PID(kp=1.0, kd=2.0, ki=0.1, feedforward=False, integral0=0.0)
    """

    kp: float
    kd: float = 0.0
    ki: float = 0.0
    feedforward: bool = False
    integral0: float = 0.0

    def __post_init__(self):
        for name in ("kp", "kd", "ki", "integral0"):
            object.__setattr__(self, name, _validate.scalar(getattr(self, name), name))
        if not isinstance(self.feedforward, bool | np.bool_):
            raise TypeError(f"feedforward must be True or False, got {self.feedforward!r}")

    def linear_form(self, n: int, m: int) -> dict:
        """The law as matrices: ``u = Dx x + Dz z + Dr r + u0`` and ``zdot = Cx x + Cz z + Cr r``.

        Here z is the integral and ``r = (x_d, xdot_d, xddot_d)`` the reference.
        """
        if m != 1:
            raise ValueError(f"PID drives a single input, but the plant has {m} inputs")
        if n == 1 and self.kd != 0:
            raise ValueError("kd must be 0 on a one-state plant: there is no velocity state to damp")
        Dx = np.zeros((1, n))
        Dx[0, 0] = -self.kp
        if n > 1:
            Dx[0, 1] = -self.kd
        Dr = np.array([[self.kp, self.kd if n > 1 else 0.0, 1.0 if self.feedforward else 0.0]])
        Cx = np.zeros((1, n))
        Cx[0, 0] = 1.0
        return dict(
            Dx=Dx,
            Dz=np.array([[-self.ki]]),
            Dr=Dr,
            u0=np.zeros(1),
            Cx=Cx,
            Cz=np.zeros((1, 1)),
            Cr=np.array([[-1.0, 0.0, 0.0]]),
        )

    def initial_state(self) -> np.ndarray:
        return np.array([self.integral0])


def _check_gain_shape(K: np.ndarray, n: int, m: int) -> None:
    if K.shape != (m, n):
        raise ValueError(
            f"K must have shape ({m}, {n}) for a plant with {n} states and {m} inputs, got {K.shape}"
        )
