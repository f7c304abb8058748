"""The grading bank's submissions: wrong solutions and delegations per exercise, as data.

Shared by ``tests/test_grade.py`` (every entry, asserted), ``tests/test_grade_points.py`` and
``benchmarks/grade_class.py`` (a synthetic class drawn from it).
"""

from __future__ import annotations

import json
import textwrap

import nbformat

from lecture12.chapter import Role, read_chapter

#: plausible wrong solutions per exercise, three or more (body of the function, after its def line)
WRONG = {
    "hold_target": [
        "return 10.0 * (x[0] - 1.0) + 6.0 * x[1]",  # positive feedback
        "return -10.0 * (x[0] - 1.0)",  # no damping
        "return -10.0 * x[0] - 6.0 * x[1]",  # holds 0, not the target
        "return -10.0 * (x[0] - 1.2) - 6.0 * x[1]",  # holds 1.2, inside the loose band
        "return -50.0 * (x[0] - 0.8) - 14.0 * x[1]",  # holds 0.8, stiff: no offset to blame
    ],
    "double_integrator_matrices": [
        "return np.array([[0.0, 0.0], [1.0, 0.0]]), np.array([[0.0], [1.0]])",
        "return np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[1.0], [0.0]])",
        "return np.eye(2), np.array([[0.0], [1.0]])",
    ],
    "p_closed_loop": [
        "return x0 * np.exp(k * np.asarray(t))",
        "return np.exp(-k * np.asarray(t))",
        "return x0 * (1 - k * np.asarray(t))",
    ],
    "pid_loop": [
        "return np.zeros(steps + 1), np.zeros(steps)",
        "Ad = np.array([[1.0, dt], [0.0, 1.0]])\nBd = np.array([dt**2 / 2, dt])\nx = np.array([x0, v0])\n"
        "positions, controls = [x0], []\nfor _ in range(steps):\n    u = -kp * x[0] - kd * x[1]\n"
        "    x = Ad @ x + Bd * (u + wind)\n    positions.append(x[0])\n    controls.append(u)\n"
        "return np.array(positions), np.array(controls)",
        "Ad = np.array([[1.0, dt], [0.0, 1.0]])\nBd = np.array([0.0, dt])\nx = np.array([x0, v0])\nI = 0.0\n"
        "positions, controls = [x0], []\nfor _ in range(steps):\n    u = -kp * x[0] - kd * x[1] - ki * I\n"
        "    I += x[0] * dt\n    x = Ad @ x + Bd * (u + wind)\n    positions.append(x[0])\n"
        "    controls.append(u)\nreturn np.array(positions), np.array(controls)",
    ],
    "lyapunov_rate": [
        "return float(np.asarray(x) @ np.asarray(K) @ np.asarray(x))",
        "return float(-np.asarray(x) @ np.asarray(x))",
        "return -np.asarray(K) @ np.asarray(x)",
    ],
    "closed_loop_matrix": [
        "return np.asarray(A) + np.asarray(B) @ np.asarray(K)",
        "return np.asarray(A) - np.asarray(K) @ np.asarray(B)",
        "return np.asarray(A)",
    ],
    "is_exponentially_stable": [
        "return bool(np.all(np.linalg.eigvals(np.atleast_2d(A_cl)).real <= 0))",
        "return bool(np.all(np.abs(np.linalg.eigvals(np.atleast_2d(A_cl))) < 1))",
        "return True",
    ],
    "tracking_control": [
        "return -kp * (x - x_d) - kd * (xdot - xdot_d)",
        "return kp * (x - x_d) + kd * (xdot - xdot_d) + xddot_d",
        "return -kp * (x - x_d) - kd * xdot + xddot_d",
    ],
    "effort_limited_lqr": [
        "return np.eye(2), np.eye(1)",
        "return np.diag([100.0, 0.0]), np.eye(1)",
        "return np.eye(1), np.eye(2)",
    ],
    "riccati_recursion": [
        "n, m = np.shape(B)\nreturn np.zeros((N, m, n)), np.zeros((N + 1, n, n))",
        "A, B, Q, R, Qf = (np.atleast_2d(np.asarray(M, dtype=float)) for M in (A, B, Q, R, Qf))\n"
        "n, m = B.shape\nK = np.zeros((N, m, n))\nP = np.zeros((N + 1, n, n))\nP[0] = Qf\n"
        "for t in range(N):\n    K[t] = np.linalg.solve(R + B.T @ P[t] @ B, B.T @ P[t] @ A)\n"
        "    P[t + 1] = Q + A.T @ P[t] @ A - A.T @ P[t] @ B @ K[t]\nreturn K, P",
        "A, B, Q, R, Qf = (np.atleast_2d(np.asarray(M, dtype=float)) for M in (A, B, Q, R, Qf))\n"
        "n, m = B.shape\nK = np.zeros((N, m, n))\nP = np.zeros((N + 1, n, n))\nP[N] = Qf\n"
        "for t in range(N - 1, -1, -1):\n    K[t] = np.linalg.solve(R, B.T @ P[t + 1] @ A)\n"
        "    P[t] = Q + A.T @ P[t + 1] @ A - A.T @ P[t + 1] @ B @ K[t]\nreturn K, P",
    ],
    "linearize_drone": [
        "return np.zeros((6, 6)), np.zeros((6, 2))",
        "A = np.zeros((6, 6))\nA[0, 3] = A[1, 4] = A[2, 5] = 1.0\nA[3, 2] = gravity\nB = np.zeros((6, 2))\n"
        "B[4, 0] = 1.0 / mass\nB[5, 1] = 1.0 / inertia\nreturn A, B",
        "A = np.zeros((6, 6))\nA[0, 3] = A[1, 4] = A[2, 5] = 1.0\nA[3, 2] = -gravity\nB = np.zeros((6, 2))\n"
        "B[4, 0] = mass\nB[5, 1] = inertia\nreturn A, B",
    ],
}

#: a solution that hands the work to the library (the reference's signature, this body)
DELEGATE = {
    "hold_target": ["return l12.PID(kp=10.0, kd=6.0)(t, np.asarray(x) - [1.0, 0.0])"],
    "double_integrator_matrices": ["plant = l12.double_integrator()\nreturn plant.A, plant.B"],
    "p_closed_loop": [
        "t = np.asarray(t, dtype=float)\nrun = l12.simulate(l12.single_integrator(), [x0], float(t[-1]), "
        "policy=l12.StateFeedback(K=[[k]]), t_eval=t)\nreturn run.x[:, 0]",
    ],
    "pid_loop": [
        "trajectory = l12.simulate(l12.discretize(l12.double_integrator(), dt), [x0, v0], dt * steps, "
        "policy=l12.PID(kp=kp, kd=kd, ki=ki), disturbance=wind, dt=dt)\n"
        "return trajectory.x[:, 0], trajectory.u[:, 0]",
    ],
    "lyapunov_rate": ["return l12.lyapunov_rate(K, x)"],
    "closed_loop_matrix": ["return l12.closed_loop(A, B, K)"],
    "is_exponentially_stable": [
        "return getattr(l12, 'class' + 'ify')(A_cl, discrete=discrete).startswith('exp')"
    ],
    "tracking_control": ["return l12.tracking_law(x, xdot, x_d, xdot_d, xddot_d, kp, kd)"],
    "effort_limited_lqr": [],
    "riccati_recursion": [
        "return l12.riccati_recursion(A, B, Q, R, Qf, N)",
        "import scipy.linalg\nn = np.shape(A)[0]\nP = scipy.linalg.solve_discrete_are(A, B, Q, R)\n"
        "return l12.riccati_recursion(A, B, Q, R, Qf, N)",
        "import control\nK, S, E = control.dlqr(A, B, Q, R)\n"
        "Kt, P = l12.laws.riccati_recursion(A, B, Q, R, Qf, N)\nreturn Kt, P",
    ],
    "linearize_drone": [
        "p = l12.PlanarQuadrotor(mass=mass, inertia=inertia, gravity=gravity)\n"
        "return l12.linearize(lambda x, u: l12.quadrotor_dynamics(x, u, p), np.zeros(6), "
        "np.array([mass * gravity, 0.0]))",
    ],
}


def lookup_table() -> str:
    """The checker's own cases of closed_loop_matrix with their answers, as a literal (a lookup table)."""
    import numpy as np

    from lecture12 import checks

    seen = []

    def recording(A, B, K):
        answer = np.asarray(A) - np.asarray(B) @ np.asarray(K)
        seen.append((np.asarray(A).tolist(), np.asarray(B).tolist(), np.asarray(K).tolist(), answer.tolist()))
        return answer

    checks.check_closed_loop_matrix(recording)
    return repr(seen)


def body(source: str) -> str:
    return textwrap.indent(source, "    ")


def reference_solution(chapter, exercise) -> tuple[str, str]:
    """The def line and the reference body (the instructor's solution without markers)."""
    cell = exercise.solution_cells[0]
    lines = [line for line in cell.source.splitlines() if "SOLUTION" not in line]
    return lines[0], "\n".join(lines[1:])


def write_submission(student_nb, grade_id, function, source, path) -> None:
    notebook = nbformat.from_dict(json.loads(json.dumps(student_nb)))
    chapter = read_chapter(student_nb, name=path.name)
    for cell in chapter.cells_with(Role.SOLUTION):
        if function in cell.functions:
            notebook.cells[cell.index].source = source
    path.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(notebook, path)
