"""Stability tests: the closed loop A - BK, eigenvalue classification, Lyapunov rates, steady offsets.

Chapters 4, 5 and 6.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from lecture12 import _validate

__all__ = [
    "closed_loop",
    "classify",
    "EXPONENTIALLY_STABLE",
    "MARGINALLY_STABLE",
    "UNSTABLE",
    "lyapunov_rate",
    "lyapunov_decay_rate",
    "lyapunov_certificate",
    "iss_offset",
]

EXPONENTIALLY_STABLE = "exponentially stable"
MARGINALLY_STABLE = "marginally stable"
UNSTABLE = "unstable"

#: Default tolerance of :func:`classify`: how close to the boundary (real part 0, or magnitude 1) an
#: eigenvalue must be to count as on it.
BOUNDARY_TOL = 1e-9


def closed_loop(A: ArrayLike, B: ArrayLike, K: ArrayLike) -> np.ndarray:
    """Return the closed-loop matrix ``A - B K`` of ``xdot = A x + B u`` under ``u = -K x``.

    Notes
    -----
    Chapter 5. For the double integrator and the PD gain ``K = [Kp, Kd]`` it is ``[[0, 1], [-Kp, -Kd]]``.

    Examples
    --------
    >>> closed_loop([[0, 1], [0, 0]], [[0], [1]], [[1, 2]]).tolist()
    [[0.0, 1.0], [-1.0, -2.0]]
    """
    A, B = _validate.state_space(A, B)
    n, m = B.shape
    K = _validate.matrix(K, "K")
    if K.shape != (m, n):
        if K.shape == (n, m) and n != m:
            hint = " (it looks transposed)"
        else:
            hint = ""
        raise ValueError(f"K must have shape ({m}, {n}) (inputs x states), got {K.shape}{hint}")
    return A - B @ K


def classify(A_cl: ArrayLike, *, discrete: bool = False, tol: float = BOUNDARY_TOL) -> str:
    """Classify ``xdot = A_cl x`` (or ``x[t+1] = A_cl x[t]`` with ``discrete=True``) by its eigenvalues.

    Returns one of ``"exponentially stable"``, ``"marginally stable"`` or ``"unstable"``.

    Parameters
    ----------
    A_cl : (n, n) array_like
        The closed-loop matrix.
    discrete : bool
        False: compare the eigenvalues' real parts with 0 (left half-plane). True: compare their magnitudes
        with 1 (unit circle).
    tol : float
        An eigenvalue whose real part is within ``tol`` of 0 (continuous) or whose magnitude is within
        ``tol`` of 1 (discrete) is counted as on the boundary. Default ``1e-9``.

    Notes
    -----
    Chapter 5. Exponentially stable iff every eigenvalue is strictly inside the stable region (Hurwitz, or
    spectral radius < 1). With none outside but some on the boundary, the loop is marginally stable if those
    boundary eigenvalues are semisimple (their Jordan blocks are 1x1, so modes oscillate or hold), and
    unstable if any is defective: the double integrator with ``u = 0`` has a double eigenvalue at 0 with a
    single eigenvector, and drifts off as ``x(t) = eps t``.

    Examples
    --------
    >>> classify([[0, 1], [-1, -2]])
    'exponentially stable'
    >>> classify([[0, 1], [-1, 0]])
    'marginally stable'
    >>> classify([[0, 1], [0, 0]])
    'unstable'
    >>> classify([[0.5, 0.0], [0.0, 0.9]], discrete=True)
    'exponentially stable'
    """
    A_cl = _validate.square(A_cl, "A_cl")
    if not isinstance(discrete, bool | np.bool_):
        raise TypeError(f"discrete must be True or False, got {discrete!r}")
    tol = _validate.scalar(tol, "tol", positive=True)
    eigenvalues = np.linalg.eigvals(A_cl)
    margin = np.abs(eigenvalues) - 1.0 if discrete else eigenvalues.real
    if np.all(margin < -tol):
        return EXPONENTIALLY_STABLE
    if np.any(margin > tol):
        return UNSTABLE
    n = A_cl.shape[0]
    scale = max(1.0, float(np.abs(A_cl).max()))
    for eigenvalue in eigenvalues[np.abs(margin) <= tol]:
        # Numerically, a defective eigenvalue splits into a cluster of radius ~ sqrt(machine eps).
        algebraic = int(np.sum(np.abs(eigenvalues - eigenvalue) <= 1e-6 * scale))
        geometric = n - np.linalg.matrix_rank(A_cl - eigenvalue * np.eye(n), tol=1e-7 * scale)
        if geometric < algebraic:
            return UNSTABLE
    return MARGINALLY_STABLE


def lyapunov_rate(K: ArrayLike, x: ArrayLike) -> float:
    """Return the rate ``Vdot = -x' K x`` of ``V = 1/2 x'x`` along ``xdot = -K x``.

    Notes
    -----
    Chapter 4: ``Vdot = x' xdot = -x' K x``, negative for every ``x != 0`` when K is positive definite.

    Examples
    --------
    >>> lyapunov_rate(np.eye(2), [3.0, 4.0])
    -25.0
    """
    K = _validate.square(K, "K")
    x = _validate.vector(x, "x", size=K.shape[0])
    return float(-x @ K @ x)


def lyapunov_decay_rate(K: ArrayLike) -> float:
    """Return the decay rate ``alpha = 2 lambda_min(K)`` in ``Vdot <= -alpha V`` for ``xdot = -K x``.

    Only the symmetric part of K contributes to ``x' K x``, so its smallest eigenvalue is used.

    Raises
    ------
    ValueError
        If the symmetric part of K is not positive definite: then V does not certify exponential stability.

    Notes
    -----
    Chapter 4: ``Vdot = -x'Kx <= -lambda_min(K) |x|^2 = -2 lambda_min(K) V``.

    Examples
    --------
    >>> lyapunov_decay_rate([[3.0, 0.0], [0.0, 0.5]])
    1.0
    """
    K = _validate.square(K, "K")
    smallest = float(np.linalg.eigvalsh((K + K.T) / 2).min())
    if smallest <= 0:
        raise ValueError(
            f"K must be positive definite for V = x'x/2 to prove exponential stability; the smallest "
            f"eigenvalue of its symmetric part is {smallest:.3g}"
        )
    return 2.0 * smallest


def lyapunov_certificate(A_cl: ArrayLike, *, Q: ArrayLike | None = None) -> np.ndarray:
    """Solve ``A_cl' P + P A_cl = -Q`` for a quadratic Lyapunov function ``V = x' P x``.

    Returns P; it is positive definite exactly when ``A_cl`` is Hurwitz (for positive definite Q).

    Raises
    ------
    ValueError
        If A_cl is not Hurwitz, so that no quadratic Lyapunov function exists.

    Notes
    -----
    Chapter 4, generalised beyond ``V = x'x/2``. Solved with scipy's ``solve_continuous_lyapunov``.

    Examples
    --------
    >>> P = lyapunov_certificate([[0, 1], [-1, -2]])
    >>> bool(np.all(np.linalg.eigvalsh(P) > 0))
    True
    """
    A_cl = _validate.square(A_cl, "A_cl")
    n = A_cl.shape[0]
    Q = np.eye(n) if Q is None else _validate.symmetric_pd(Q, "Q", size=n, to_match="A_cl")
    if classify(A_cl) != EXPONENTIALLY_STABLE:
        worst = float(np.linalg.eigvals(A_cl).real.max())
        raise ValueError(
            f"A_cl is not Hurwitz (an eigenvalue has real part {worst:+.3g}), so no quadratic Lyapunov "
            "function V = x'Px proves stability"
        )
    P = scipy.linalg.solve_continuous_lyapunov(A_cl.T, -Q)
    return (P + P.T) / 2


def iss_offset(d: float, k: float) -> float:
    """Return the steady offset ``d / k`` of ``xdot = -k x + d`` under a constant disturbance d.

    The same ``d / k`` is where any loop whose restoring stiffness is k rests under a constant push (the PD
    cart's ``d / Kp`` of Chapters 0 and 3). The name is the lecture's: only for the first-order loop is this
    also the ISS bound; an underdamped loop's peak error under a varying bounded d can exceed it.

    Notes
    -----
    Chapter 6: input-to-state stability. Setting ``xdot = 0`` gives ``x = d/k``; a bigger gain shrinks it.

    Examples
    --------
    >>> iss_offset(0.4, 2.0)
    0.2
    """
    d = _validate.scalar(d, "d")
    k = _validate.scalar(k, "k", positive=True)
    return d / k
