"""Checkers of Chapters 4 and 5: the Lyapunov rate, the closed-loop matrix and the eigenvalue test."""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np
import scipy.linalg

from lecture12 import stability
from lecture12.laws import lqr

from ._core import CheckFailed, CheckResult, as_array, as_scalar, call, close, exercise, fmt

_RNG_SEED = 1612


def _lyapunov_cases():
    rng = np.random.default_rng(_RNG_SEED)
    cases = [
        (np.eye(2), np.array([3.0, 4.0])),
        (np.array([[2.0]]), np.array([-1.5])),
        (np.array([[1.0, 2.0], [0.0, 3.0]]), np.array([0.5, -1.0])),  # not symmetric
        (np.array([[0.0, 1.0], [-1.0, 0.0]]), np.array([1.0, 2.0])),  # skew: Vdot = 0
    ]
    K = rng.normal(size=(3, 3))
    cases.append((K, rng.normal(size=3)))
    K = rng.normal(size=(4, 4))
    cases.append((K @ K.T + np.eye(4), rng.normal(size=4)))
    return cases


@exercise(
    "lyapunov_rate",
    "V = x'x/2 changes at Vdot = x' xdot, and along xdot = -K x that is -x' K x (one number)",
    chapter=4,
)
def check_lyapunov_rate(lyapunov_rate: Callable) -> CheckResult:
    """Compare ``lyapunov_rate(K, x)`` with ``-x'Kx`` on non-symmetric and random gains (Chapter 4)."""
    cases = _lyapunov_cases()
    answers = []
    for K, x in cases:
        shown = f"lyapunov_rate(K={fmt(K, 3)}, x={fmt(x, 3)})"
        result = call(lyapunov_rate, "lyapunov_rate", K, x, shown=shown)
        if result is not None and np.ndim(result) >= 1 and np.size(result) == x.size and x.size > 1:
            if close(np.ravel(result), -K @ x):
                raise CheckFailed(
                    f"you returned xdot = -K x, a vector ({shown}); Vdot is the scalar x' xdot = -x' K x."
                )
        answers.append(as_scalar(result, f"the result of {shown}"))
    expected = [stability.lyapunov_rate(K, x) for K, x in cases]
    if not np.allclose(answers, expected, rtol=1e-9, atol=1e-12):
        mistakes = (
            (
                [-e for e in expected],
                "sign error: you returned +x'Kx. Along xdot = -K x, Vdot = x' xdot = -x' K x.",
            ),
            (
                [e / 2 for e in expected],
                "you returned -x'Kx/2: V = x'x/2, but its rate is x' xdot - the 1/2 cancels against "
                "the 2 from "
                "differentiating x'x.",
            ),
            ([-float(x @ x) for _, x in cases], "your rate ignores K: Vdot = x' xdot with xdot = -K x."),
        )
        for wrong, message in mistakes:
            if np.allclose(answers, wrong, rtol=1e-9, atol=1e-12):
                raise CheckFailed(message)
        i = int(np.argmax(~np.isclose(answers, expected, rtol=1e-9, atol=1e-12)))
        K, x = cases[i]
        raise CheckFailed(
            f"lyapunov_rate(K={fmt(K, 3)}, x={fmt(x, 3)}): yours is {fmt(answers[i])}, but Vdot = -x' K x = "
            f"{fmt(expected[i])}."
        )
    return CheckResult(
        "lyapunov_rate",
        (
            f"Vdot = -x' K x on {len(cases)} cases: 1x1, 2x2, non-symmetric, skew (Vdot = 0), random "
            "3x3 and 4x4",
            "for a positive definite K, Vdot < 0 whenever x != 0: V proves exponential stability",
        ),
    )


def _closed_loop_cases():
    rng = np.random.default_rng(_RNG_SEED + 1)
    cases = [
        (np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]), np.array([[1.0, 2.0]])),
        (rng.normal(size=(3, 3)), rng.normal(size=(3, 2)), rng.normal(size=(2, 3))),
        (rng.normal(size=(2, 2)), rng.normal(size=(2, 2)), rng.normal(size=(2, 2))),  # B square: KB exists
        (rng.normal(size=(4, 4)), rng.normal(size=(4, 1)), rng.normal(size=(1, 4))),
    ]
    return cases


@exercise(
    "closed_loop_matrix",
    "with u = -K x, xdot = A x + B u becomes (A - B K) x; mind the order: B (n x m) times K (m x n)",
    chapter=5,
)
def check_closed_loop_matrix(closed_loop_matrix: Callable) -> CheckResult:
    """Compare ``closed_loop_matrix(A, B, K)`` with ``A - BK`` for several sizes of system (Chapter 5)."""
    cases = _closed_loop_cases()
    for A, B, K in cases:
        n = A.shape[0]
        shown = f"closed_loop_matrix(A, B, K) with A {A.shape}, B {B.shape}, K {K.shape}"
        result = call(closed_loop_matrix, "closed_loop_matrix", A.copy(), B.copy(), K.copy(), shown=shown)
        A_cl = as_array(result, f"the A_cl of {shown}", shape=(n, n), hint=" (A_cl is n x n like A)")
        expected = stability.closed_loop(A, B, K)
        if close(A_cl, expected):
            continue
        if close(A_cl, A + B @ K):
            raise CheckFailed(
                f"sign error: you returned A + BK ({shown}). The law u = -K x gives xdot = A x - B K x "
                "= (A - BK) x."
            )
        if _broadcasts(A, K, B) and close(A_cl, A - K @ B):
            raise CheckFailed(
                f"you returned A - KB ({shown}): the input enters as B u = B (-K x), so the product is B K."
            )
        if close(A_cl, expected.T):
            raise CheckFailed(f"you returned the transpose of A - BK ({shown}).")
        if close(A_cl, A):
            raise CheckFailed(
                f"you returned A unchanged ({shown}): the feedback u = -K x must enter as - B K."
            )
        raise CheckFailed(
            f"{shown}: your A_cl differs from A - BK = {fmt(expected, 3)}; yours is {fmt(A_cl, 3)}."
        )
    return CheckResult(
        "closed_loop_matrix",
        (
            f"A_cl = A - BK on {len(cases)} systems: the PD double integrator, 3 states x 2 inputs, a "
            "square B "
            "(where A - KB would also fit), 4 states x 1 input",
            "for the double integrator with K = [1, 2]: A_cl = [[0, 1], [-1, -2]], a double eigenvalue at -1",
        ),
    )


def _broadcasts(A, K, B) -> bool:
    """Whether the mistaken A - K B can even be formed (K B is m x m)."""
    try:
        np.broadcast_shapes(A.shape, (K.shape[0], B.shape[1]))
    except ValueError:
        return False
    return True


def _rotation(angle, radius):
    c, s = np.cos(angle), np.sin(angle)
    return radius * np.array([[c, -s], [s, c]])


# (A_cl, discrete, why the case is there)
_FIXED_CASES = (
    (np.array([[0.0, 1.0], [-1.0, -2.0]]), False, "the PD double integrator, eigenvalues -1, -1"),
    (np.array([[0.0, 1.0], [-1.0, 0.0]]), False, "the undamped spring, eigenvalues +-i (marginal)"),
    (np.array([[0.0, 0.0], [0.0, -1.0]]), False, "an eigenvalue exactly at 0 (marginal)"),
    (np.array([[0.31, 1.0], [0.0, -2.0]]), False, "an eigenvalue at +0.31"),
    (np.array([[-1.5, 0.0], [0.0, -0.2]]), False, "eigenvalues -1.5 and -0.2"),
    (np.array([[0.5, 0.0], [0.0, 0.9]]), True, "discrete, eigenvalues 0.5 and 0.9"),
    (
        np.array([[-1.5, 0.0], [0.0, 0.5]]),
        True,
        "discrete, an eigenvalue at -1.5 (left half-plane, outside the circle)",
    ),
    (np.array([[1.0, 0.0], [0.0, 0.5]]), True, "discrete, an eigenvalue exactly on the unit circle at 1"),
    (np.array([[-1.0, 0.0], [0.0, 0.2]]), True, "discrete, an eigenvalue exactly on the unit circle at -1"),
    (_rotation(0.7, 1.02), True, "discrete, complex eigenvalues of magnitude 1.02 with real part 0.78"),
    (_rotation(2.0, 0.95), True, "discrete, complex eigenvalues of magnitude 0.95"),
    (
        np.array([[0.2, 0.3, 0.0], [-0.3, 0.2, 0.0], [0.0, 0.0, -0.4]]),
        False,
        "3x3 with eigenvalues 0.2 +- 0.3i",
    ),
    (np.array([[0.2, 0.3, 0.0], [-0.3, 0.2, 0.0], [0.0, 0.0, -0.4]]), True, "the same matrix, now discrete"),
)


@functools.cache
def _stability_cases():
    """Return the fixed cases, then seeded random and sampled loops (solved on first use, not at import)."""
    return _FIXED_CASES + _sampled_and_random_loops()


def _sampled_and_random_loops():
    """Seeded random systems under an LQR gain and a random gain, and sampled (discrete) loops."""
    rng = np.random.default_rng(_RNG_SEED + 2)
    A, B = rng.normal(size=(4, 4)), rng.normal(size=(4, 2))
    K_lqr, _, _ = lqr(A, B, np.eye(4), np.eye(2))
    Ad, Bd = np.array([[1.0, 0.1], [0.0, 1.0]]), np.array([[0.005], [0.1]])
    return (
        (A - B @ K_lqr, False, "a random 4-state, 2-input system under its LQR gain"),
        (A - B @ rng.normal(size=(2, 4)), False, "the same system under a random gain"),
        (
            scipy.linalg.expm(0.1 * np.array([[0.0, 1.0], [-1.0, -2.0]])),
            True,
            "the PD loop sampled every 0.1 s",
        ),
        (
            Ad - Bd @ np.array([[150.0, 5.0]]),
            True,
            "the sampled double integrator with a gain too large for dt = 0.1",
        ),
    )


def _mistaken_answers(A_cl, discrete):
    """Return the answers of the common mistakes on one case, keyed by the message that explains them."""
    eigenvalues = np.linalg.eigvals(A_cl)
    continuous = bool(np.all(eigenvalues.real < 0))
    return {
        "you applied the continuous-time test (real part < 0) to a discrete system: use |lambda| < 1 "
        "(for x[t+1] = A_cl x[t] every eigenvalue must lie inside the unit circle)": (
            continuous if discrete else None
        ),
        "you applied the discrete-time test (|lambda| < 1) to a continuous system: for xdot = A_cl x every "
        "eigenvalue needs a negative real part": None if discrete else bool(np.all(np.abs(eigenvalues) < 1)),
        "you used <= where the test is strict: an eigenvalue ON the boundary (real part 0, or |lambda| = 1) "
        "never decays: it is marginally stable if semisimple and unstable if defective (a Jordan block), "
        "never exponentially stable": bool(
            np.all(np.abs(eigenvalues) <= 1) if discrete else np.all(eigenvalues.real <= 0)
        ),
        "you compared the real part with 1 in discrete time: a complex eigenvalue can have real part < 1 and "
        "still lie outside the unit circle; use the magnitude |lambda|": bool(
            np.all(np.abs(eigenvalues.real) < 1)
        )
        if discrete
        else None,
        "you tested the diagonal entries of A_cl, not its eigenvalues": bool(
            np.all(np.abs(np.diag(A_cl)) < 1) if discrete else np.all(np.diag(A_cl) < 0)
        ),
    }


@exercise(
    "is_exponentially_stable",
    "compute the eigenvalues of A_cl (np.linalg.eigvals): continuous needs every real part < 0, "
    "discrete every magnitude < 1 (strictly)",
    chapter=5,
)
def check_is_exponentially_stable(is_exponentially_stable: Callable) -> CheckResult:
    """Compare the eigenvalue test with :func:`lecture12.stability.classify` on boundary cases (Chapter 5)."""
    cases = _stability_cases()
    answers = []
    for A_cl, discrete, why in cases:
        if discrete:
            shown = f"is_exponentially_stable(A_cl, discrete=True) for {why}"
            result = call(
                is_exponentially_stable, "is_exponentially_stable", A_cl.copy(), discrete=True, shown=shown
            )
        else:
            shown = f"is_exponentially_stable(A_cl) for {why}"
            result = call(is_exponentially_stable, "is_exponentially_stable", A_cl.copy(), shown=shown)
        if result is None:
            raise CheckFailed(f"your {shown} returned None: return True or False")
        if not isinstance(result, bool | np.bool_):
            raise CheckFailed(
                f"your {shown} returned {type(result).__name__} {result!r}; return True or False"
            )
        answers.append(bool(result))
    wrong = [
        i
        for i, (case, answer) in enumerate(zip(cases, answers, strict=True))
        if answer != (stability.classify(case[0], discrete=case[1]) == stability.EXPONENTIALLY_STABLE)
    ]
    if not wrong:
        return CheckResult(
            "is_exponentially_stable",
            (
                f"the right verdict on {len(answers)} matrices, continuous and discrete, with seeded random "
                "systems and sampled loops among them",
                "continuous: every real part < 0 (marginal cases on the imaginary axis rejected)",
                "discrete: every |lambda| < 1 (eigenvalues on the unit circle, and a left-half-plane "
                "eigenvalue outside it, rejected)",
            ),
        )
    correct = [stability.classify(c[0], discrete=c[1]) == stability.EXPONENTIALLY_STABLE for c in cases]
    mistakes = [_mistaken_answers(case[0], case[1]) for case in cases]
    case = cases[wrong[0]]
    for message in mistakes[0]:
        predicted = [
            right if m[message] is None else m[message] for m, right in zip(mistakes, correct, strict=True)
        ]
        if predicted == answers:
            _fail(message, case, answers[wrong[0]])
    _fail("", case, answers[wrong[0]])


def _fail(message, case, answer):
    A_cl, discrete, why = case
    eigenvalues = np.linalg.eigvals(A_cl)
    if discrete:
        worst = eigenvalues[np.argmax(np.abs(eigenvalues))]
        fact = f"its largest eigenvalue {_complex(worst)} has |lambda| = {abs(worst):.3g}"
    else:
        worst = eigenvalues[np.argmax(eigenvalues.real)]
        fact = f"its rightmost eigenvalue {_complex(worst)} has real part {worst.real:+.3g}"
    kind = "x[t+1] = A_cl x[t]" if discrete else "xdot = A_cl x"
    verdict = "stable" if answer else "not stable"
    loop = stability.classify(A_cl, discrete=discrete)
    text = f"for {why} ({kind}) you said {verdict}, but {fact}: the loop is {loop}"
    raise CheckFailed(f"{message}.\n{text}." if message else text + ".")


def _complex(value) -> str:
    value = complex(value)
    if abs(value.imag) < 1e-12:
        return f"{value.real:.3g}"
    return f"{value.real:.3g} {'+' if value.imag > 0 else '-'} {abs(value.imag):.3g}i"
