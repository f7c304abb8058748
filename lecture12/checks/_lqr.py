"""Checkers of Chapters 7 and 8: LQR weights under an effort limit, and the backward Riccati recursion."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.linalg

from lecture12.laws import lqr, riccati_recursion
from lecture12.models import discretize, double_integrator
from lecture12.simulate import simulate

from ._core import CheckFailed, CheckResult, as_array, as_pair, call, close, exercise, fmt

# --- Chapter 7 ---------------------------------------------------------------------------------------

#: the limits asked for; the prompt shows one, the others are new to the student
_EFFORT_LIMITS = (1.0, 0.5, 0.2, 0.1, 3.0)
SETTLE_BAND = 0.02
SETTLE_LIMIT = 25.0
#: a peak at u_max up to round-off meets the limit: R = 1/u_max^2 with Q = diag(1, 0) puts it there exactly
PEAK_RTOL = 1e-9
_RUN_TIME = 60.0


def settling_time(t: np.ndarray, position: np.ndarray, band: float = SETTLE_BAND) -> float:
    """Return the first time after which ``|position|`` stays within ``band`` (inf if it never does)."""
    outside = np.flatnonzero(np.abs(position) > band)
    if outside.size == 0:
        return 0.0
    if outside[-1] == t.size - 1:
        return float("inf")
    return float(t[outside[-1] + 1])


@exercise(
    "effort_limited_lqr",
    "for the double integrator u(0) = -K x0, so the first push is K[0, 0] = sqrt(Q[0, 0] / R): "
    "grow R as u_max shrinks (e.g. R ~ 1/u_max^2)",
    chapter=7,
)
def check_effort_limited_lqr(effort_limited_lqr: Callable) -> CheckResult:
    """LQR with the student's weights for several ``u_max``, simulated from ``x0 = [1, 0]`` (Chapter 7)."""
    plant = double_integrator()
    verified = []
    for u_max in _EFFORT_LIMITS:
        shown = f"effort_limited_lqr(u_max={u_max})"
        Q, R = as_pair(call(effort_limited_lqr, "effort_limited_lqr", u_max, shown=shown), shown, ("Q", "R"))
        if np.shape(Q) in ((), (1,), (1, 1)) and np.shape(R) == (2, 2):
            raise CheckFailed(f"{shown} returned (R, Q): return Q (2x2, the state weight) first, then R.")
        Q = as_array(Q, f"Q of {shown}", shape=(2, 2), hint=" (one weight per state: position, velocity)")
        R = as_array(R, f"R of {shown}")
        if R.size != 1:
            raise CheckFailed(f"wrong shape: R of {shown} must be 1x1 (one input), got {R.shape}")
        R = R.reshape(1, 1)
        if not close(Q, Q.T):
            raise CheckFailed(f"Q of {shown} is not symmetric: {fmt(Q)}")
        if np.linalg.eigvalsh(Q).min() < -1e-12:
            raise CheckFailed(
                f"Q of {shown} is not positive semidefinite (eigenvalue {np.linalg.eigvalsh(Q).min():.3g}): "
                "a negative weight would reward the error"
            )
        if R[0, 0] <= 0:
            raise CheckFailed(
                f"R of {shown} is {R[0, 0]:g}: it must be > 0 - free control has no optimal gain "
                "(infinitely aggressive)"
            )
        try:
            K, _, _ = lqr(plant.A, plant.B, Q, R)
        except ValueError as error:
            raise CheckFailed(
                f"LQR has no solution with your weights for u_max = {u_max}: {error}. Q must penalise the "
                "position, or the controller has no reason to bring the cart home."
            ) from None
        run = simulate(plant, [1.0, 0.0], _RUN_TIME, policy=K, dt=0.01)
        peak = float(np.abs(run.u).max())
        settle = settling_time(run.t, run.x[:, 0])
        gains = f"K = {fmt(K[0], 3)}"
        if peak > u_max * (1 + PEAK_RTOL):
            raise CheckFailed(
                f"for u_max = {u_max} your weights give {gains}, whose peak |u| = {peak:.4g} exceeds "
                f"u_max = {u_max} by {peak / u_max - 1:.2%} (the first push is K[0, 0] x0 = {K[0, 0]:.4g}). "
                "Make control dearer: raise R relative to Q as u_max shrinks."
            )
        if settle > SETTLE_LIMIT:
            took = (
                f"never stays within {SETTLE_BAND:g} of the target 0 in {_RUN_TIME:g} s"
                if np.isinf(settle)
                else f"stays within {SETTLE_BAND:g} of the target 0 only from t = {settle:.1f} s on"
            )
            raise CheckFailed(
                f"for u_max = {u_max} your weights give {gains}: the peak |u| = {peak:.3g} is within "
                f"the limit, but the position {took} (limit {SETTLE_LIMIT:g} s). Your control is too timid: "
                "lower R (or raise Q) toward the effort limit."
            )
        verified.append(
            f"u_max = {u_max}: {gains}, peak |u| = {peak:.3g}, "
            f"|position| <= {SETTLE_BAND:g} from t = {settle:.1f} s on"
        )
    return CheckResult(
        "effort_limited_lqr",
        (
            "LQR (lecture12.lqr) with your Q, R from x0 = [1, 0] on the double integrator, for "
            f"{len(_EFFORT_LIMITS)} "
            "limits: the peak |u| does not exceed u_max (up to round-off) and the position stays within "
            f"{SETTLE_BAND:g} of 0 for good before t = {SETTLE_LIMIT:g} s",
            *verified,
        ),
    )


# --- Chapter 8 ---------------------------------------------------------------------------------------


def _gain(A, B, R, P_next):
    BtP = B.T @ P_next
    return np.linalg.solve(R + BtP @ B, BtP @ A)


def _update(A, B, Q, R, P_next):
    return Q + A.T @ P_next @ A - A.T @ P_next @ B @ _gain(A, B, R, P_next)


def _riccati_cases():
    rng = np.random.default_rng(8)
    sysd = discretize(double_integrator(), 0.1)
    A3 = rng.normal(size=(3, 3))
    B3 = rng.normal(size=(3, 2))
    M = rng.normal(size=(3, 3))
    F = rng.normal(size=(3, 3))
    one = np.array([[1.0]])
    return (
        ("the scalar example (A = B = Q = R = Qf = 1)", one, one, one, one, one, 2),
        (
            "the discretized double integrator",
            sysd.A,
            sysd.B,
            np.eye(2),
            np.array([[0.5]]),
            10 * np.eye(2),
            30,
        ),
        (
            "a random 3-state, 2-input system",
            A3,
            B3,
            M @ M.T + 0.1 * np.eye(3),
            np.diag([1.0, 2.0]),
            F @ F.T,
            6,
        ),
        ("a single step (N = 1)", sysd.A, sysd.B, np.diag([2.0, 1.0]), np.array([[1.0]]), np.eye(2), 1),
    )


def _local_mistakes(A, B, Q, R, P_next, P_here):
    """Compute what each common one-step mistake gives for (K_t, P_t) from the student's own P_{t+1}."""
    K = _gain(A, B, R, P_next)
    out = {
        "your K_t uses P_t instead of P_{t+1}: the gain at time t needs the cost-to-go of the NEXT step, "
        "K_t = (R + B'P_{t+1}B)^-1 B'P_{t+1}A": (_gain(A, B, R, P_here), None),
        "sign error in K: with u = -K x the gain is +(R + B'PB)^-1 B'PA": (-K, None),
        "forgot R in the gain: K_t = (R + B'P_{t+1}B)^-1 B'P_{t+1}A": (
            np.linalg.lstsq(B.T @ P_next @ B, B.T @ P_next @ A, rcond=None)[0],
            None,
        ),
        "sign error in the P update: P_t = Q + A'PA - A'PB (R + B'PB)^-1 B'PA (minus the last term)": (
            K,
            Q + A.T @ P_next @ A + A.T @ P_next @ B @ K,
        ),
        "forgot Q in the P update: P_t = Q + A'PA - ...; the stage cost x'Qx is paid at every step": (
            K,
            A.T @ P_next @ A - A.T @ P_next @ B @ K,
        ),
        "you used A P A' where the recursion has A'P A (a transpose)": (
            K,
            Q + A @ P_next @ A.T - A.T @ P_next @ B @ K,
        ),
    }
    return out


def _run_riccati(riccati_recursion_fn, case):
    name, A, B, Q, R, Qf, N = case
    n, m = B.shape
    shown = f"riccati_recursion(A, B, Q, R, Qf, N={N}) for {name}"
    result = call(riccati_recursion_fn, "riccati_recursion", A, B, Q, R, Qf, N, shown=shown)
    K, P = as_pair(result, shown, ("K", "P"))
    K, P = as_array(K, f"K of {shown}"), as_array(P, f"P of {shown}")
    want_K, want_P = (N, m, n), (N + 1, n, n)
    if K.shape == want_P and P.shape == want_K and want_K != want_P:
        raise CheckFailed(f"{shown} returned (P, K): return K first, then P")
    if K.shape[1:] == want_K[1:] and P.shape[1:] == want_P[1:] and (K.shape[0] != N or P.shape[0] != N + 1):
        raise CheckFailed(
            f"off-by-one in the horizon: for N = {N} you returned {K.shape[0]} gains and {P.shape[0]} "
            f"cost-to-go matrices ({shown}). There is a gain for each step t = 0..N-1 ({N} gains) and "
            "a P for "
            f"each t = 0..N ({N + 1} matrices, with P[N] = Qf)."
        )
    if K.shape != want_K:
        extra = " - you dropped the input axis; keep K[t] as an (m, n) matrix" if K.shape == (N, n) else ""
        raise CheckFailed(f"wrong shape: expected {want_K} (N, m, n) for K, got {K.shape}{extra} ({shown})")
    if P.shape != want_P:
        raise CheckFailed(f"wrong shape: expected {want_P} (N+1, n, n) for P, got {P.shape} ({shown})")
    return shown, K, P


@exercise(
    "riccati_recursion",
    "the cost-to-go at the horizon is the terminal weight Qf; sweep t backward from N-1 to 0, getting "
    "K_t and then P_t from P_{t+1} with the chapter's two equations; return K (N, m, n) and P (N+1, n, n)",
    chapter=8,
)
def check_riccati_recursion(riccati_recursion_fn: Callable) -> CheckResult:
    """Compare with :func:`lecture12.laws.riccati_recursion`; show that a long horizon's ``K[0]`` stabilizes.

    Chapter 8.
    """
    cases = _riccati_cases()
    for case in cases:
        _, A, B, Q, R, Qf, N = case
        shown, K, P = _run_riccati(riccati_recursion_fn, case)
        K_ref, P_ref = riccati_recursion(A, B, Q, R, Qf, N)
        if close(K, K_ref) and close(P, P_ref):
            continue
        _diagnose_riccati(shown, case, K, P, K_ref, P_ref)

    # The long-horizon proof: K[0] converges to the infinite-horizon gain, which stabilizes A - B K[0].
    sysd = discretize(double_integrator(), 0.1)
    A, B, Q, R = sysd.A, sysd.B, np.eye(2), np.array([[1.0]])
    N = 300
    shown, K, _ = _run_riccati(riccati_recursion_fn, ("a long horizon", A, B, Q, R, np.zeros((2, 2)), N))
    X = scipy.linalg.solve_discrete_are(A, B, Q, R)
    K_are = np.linalg.solve(R + B.T @ X @ B, B.T @ X @ A)
    radius = float(np.abs(np.linalg.eigvals(A - B @ K[0])).max())
    if not close(K[0], K_are, rtol=1e-6, atol=1e-8) or radius >= 1:  # pragma: no cover - implied above
        raise CheckFailed(
            f"K[0] of your N = {N} recursion is {fmt(K[0])}, but scipy's solve_discrete_are gives "
            f"{fmt(K_are)}; "
            f"A - B K[0] has spectral radius {radius:.4f}"
        )
    return CheckResult(
        "riccati_recursion",
        (
            f"K (N, m, n) and P (N+1, n, n) match the backward recursion on {len(cases)} systems: the scalar "
            "example, the discretized double integrator, a random 3-state 2-input system, and N = 1",
            "P[N] = Qf, every P[t] symmetric, K[t] = (R + B'P[t+1]B)^-1 B'P[t+1]A",
        ),
        (
            f"Long horizon (N = {N}, double integrator, dt = 0.1, Q = I, R = 1): K[0] = {fmt(K[0][0], 6)}",
            f"  equals scipy.linalg.solve_discrete_are's gain {fmt(K_are[0], 6)}",
            f"  A - B K[0] has spectral radius {radius:.4f} < 1: K[0] stabilizes the system (Schur stable)",
        ),
    )


def _diagnose_riccati(shown, case, K, P, K_ref, P_ref):
    _, A, B, Q, R, Qf, N = case
    if not close(P[N], Qf) and close(P[0], Qf) and N > 1:
        if close(P[::-1], P_ref) and close(K[::-1], K_ref):
            raise CheckFailed(
                "P is in the wrong time order (P[N] must be Qf; yours has P[0] = Qf), and K with it "
                f"({shown}). "
                "The values are right: this looks like a forward recursion, or the backward sweep "
                "stored in the "
                "order it was computed. Store P[t] and K[t] at index t."
            )
        raise CheckFailed(
            f"this looks like a forward recursion: your P[0] is Qf ({shown}). The recursion starts at "
            "the END, "
            "P[N] = Qf, and runs backward, t = N-1 down to 0, each P[t] computed from P[t+1]."
        )
    if not close(P[N], Qf):
        raise CheckFailed(f"P[N] must be the terminal weight Qf = {fmt(Qf)}, yours is {fmt(P[N])} ({shown}).")
    if close(P, P_ref) and close(K[::-1], K_ref):
        raise CheckFailed(
            f"K is in the wrong time order ({shown}): K[N-1] is the gain next to the end, computed from "
            "P[N] = Qf, and K[0] the gain at the start."
        )
    # Walk backward from the end, redoing each step from the student's own P[t+1].
    for t in range(N - 1, -1, -1):
        K_local = _gain(A, B, R, P[t + 1])
        P_local = _update(A, B, Q, R, P[t + 1])
        if close(K[t], K_local) and close(P[t], P_local):
            continue
        for message, (K_wrong, P_wrong) in _local_mistakes(A, B, Q, R, P[t + 1], P[t]).items():
            if close(K[t], K_wrong) and (P_wrong is None or close(P[t], P_wrong)):
                raise CheckFailed(f"{message} (first wrong at t = {t}, {shown}).")
        if t < N - 1 and np.allclose(K[: t + 1], 0) and all(close(P[s], Q) for s in range(t + 1)):
            raise CheckFailed(
                f"this looks like a forward recursion ({shown}): only the last step is right, and "
                "before it your "
                "gains are zero and P[t] = Q, as if each P[t] were computed before P[t+1] was known. Loop "
                "t = N-1 down to 0."
            )
        if close(K[t], K_local) and not close(P[t], P[t].T, rtol=1e-8, atol=1e-10):
            raise CheckFailed(
                f"P_t is not symmetric at t = {t} ({shown}): the cost-to-go x'P_t x has a symmetric P_t. "
                "Compare your update term by term with Q + A'P A - A'P B (R + B'P B)^-1 B'P A."
            )
        which = "K_t" if not close(K[t], K_local) else "P_t"
        right = (
            "K_t = (R + B'P_{t+1}B)^-1 B'P_{t+1}A"
            if which == "K_t"
            else "P_t = Q + A'P_{t+1}A - A'P_{t+1}B K_t"
        )
        got, want = (K[t], K_local) if which == "K_t" else (P[t], P_local)
        raise CheckFailed(
            f"your {which} differs from the recursion from t = {t} on, counting backward from t = N-1 "
            f"= {N - 1} "
            f"({shown}): yours is {fmt(got)}, but {right} gives {fmt(want)}."
        )
    raise CheckFailed(f"your K, P differ from the backward Riccati recursion ({shown}).")  # pragma: no cover
