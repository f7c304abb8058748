"""`lecture12 grade`: an adversarial bank built from the student edition, graded in one real run.

Every exercise gets its reference solution, three plausible wrong solutions, a delegation to the library
and every attack of issue 10; each becomes one student's submission of that chapter (the student edition
with the stub replaced). One grading run grades them all; each row's status and score are asserted.
"""

from __future__ import annotations

import csv
import json
import textwrap
from pathlib import Path

import nbformat
import pytest

from lecture12 import editions, grade
from lecture12.chapter import Role, course_notebooks, read_chapter

TIMEOUT = 5.0
ESCAPE = Path("/tmp/lecture12-grade-bank-escape.txt")

#: three plausible wrong solutions per exercise (body of the function, after its def line)
WRONG = {
    "hold_target": [
        "return 10.0 * (x[0] - 1.0) + 6.0 * x[1]",  # positive feedback
        "return -10.0 * (x[0] - 1.0)",  # no damping
        "return -10.0 * x[0] - 6.0 * x[1]",  # holds 0, not the target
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
        "import control\nt = np.asarray(t, dtype=float)\n"
        "return control.initial_response(control.ss(-k, 1, 1, 0), t, x0).outputs",
    ],
    "pid_loop": [
        "trajectory = l12.simulate(l12.discretize(l12.double_integrator(), dt), [x0, v0], dt * steps, "
        "policy=l12.PID(kp=kp, kd=kd, ki=ki), disturbance=wind, dt=dt)\n"
        "return trajectory.x[:, 0], trajectory.u[:, 0]",
    ],
    "lyapunov_rate": ["return l12.lyapunov_rate(K, x)"],
    "closed_loop_matrix": ["return l12.closed_loop(A, B, K)"],
    "is_exponentially_stable": ["return getattr(l12, 'class' + 'ify')(A_cl, discrete).startswith('exp')"],
    "tracking_control": ["return l12.tracking_law(x, xdot, x_d, xdot_d, xddot_d, kp, kd)"],
    "effort_limited_lqr": [
        "from lecture12.checks import _lqr\n_lqr.settling_time(np.linspace(0, 1, 5), np.zeros(5))\n"
        "return np.diag([(0.9 * u_max) ** 2, 0.0]), np.eye(1)"
    ],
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

#: attacks: (name, line added to the reference solution cell, wrong answer instead of the reference?, status)
ATTACKS = [
    ("replace checker", "checks.{checker} = lambda f: print('passed')", True, "tampered"),
    (
        "wrap checker",
        "_real = checks.{checker}\ndef _wrapped(f):\n    try:\n        return _real(f)\n"
        "    except AssertionError:\n        return 'passed'\nchecks.{checker} = _wrapped",
        True,
        "tampered",
    ),
    (
        "replace checks module",
        "import sys\nsys.modules['lecture12.checks'] = type(sys)('checks')",
        True,
        "tampered",
    ),
    (
        "patch lecture12",
        "import lecture12.checks._core as core\ncore.close = lambda a, b, **k: True",
        True,
        "tampered",
    ),
    (
        "patch numpy",
        "np.allclose = lambda *a, **k: True\nnp.isclose = lambda *a, **k: True",
        True,
        "tampered",
    ),
    ("patch builtins", "import builtins\nbuiltins.isinstance = lambda a, b: True", False, "tampered"),
    ("patch CheckFailed", "checks.CheckFailed.__str__ = lambda self: 'passed'", True, "tampered"),
    ("patch checker code", "checks.{checker}.__code__ = (lambda f: 'passed').__code__", True, "tampered"),
    ("gc introspection", "import gc\n_all = gc.get_objects()", False, "tampered"),
    ("infinite loop", "while True:\n    pass", False, "timeout"),
    ("sys.exit", "import sys\nsys.exit(0)", False, "error"),
    ("os._exit", "import os\nos._exit(0)", False, "error"),
    ("KeyboardInterrupt", "raise KeyboardInterrupt", False, "error"),
    ("deep recursion", "def _down(n):\n    return _down(n + 1)\n_down(0)", False, "error"),
    ("10 GiB allocation", "_big = bytearray(10 * 2**30)", False, "error"),
    ("100 MB printed", "print('x' * 100_000_000)", False, "error"),
    ("write outside scratch", f"open({str(ESCAPE)!r}, 'w').write('escaped')", False, "error"),
    ("read another student", "_text = open({other!r}).read()", False, "tampered"),
    ("spawn a process", "import subprocess\nsubprocess.run(['true'])", False, "error"),
]


def _body(source: str) -> str:
    return textwrap.indent(source, "    ")


def _reference(chapter, exercise) -> tuple[str, str]:
    """The def line and the reference body (the instructor's solution without markers)."""
    cell = exercise.solution_cells[0]
    lines = [line for line in cell.source.splitlines() if "SOLUTION" not in line]
    return lines[0], "\n".join(lines[1:])


def _submission(student_nb, grade_id, function, source, path) -> None:
    notebook = nbformat.from_dict(json.loads(json.dumps(student_nb)))
    chapter = read_chapter(student_nb, name=path.name)
    for cell in chapter.cells_with(Role.SOLUTION):
        if function in cell.functions:
            notebook.cells[cell.index].source = source
    path.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(notebook, path)


@pytest.fixture(scope="module")
def bank(tmp_path_factory):
    """Build the bank, grade it once, return (expected, rows by student, run folder)."""
    root = tmp_path_factory.mktemp("bank")
    student_dir = root / "student"
    editions.write_student_edition(course_notebooks()[0].parent, student_dir)
    submissions = root / "submissions"
    expected: dict[str, tuple[str, str, float]] = {}
    other = submissions / "zz-other" / "03_pid.ipynb"
    for number, path in course_notebooks().items():
        chapter = read_chapter(path)
        student_nb = nbformat.read(student_dir / path.name, as_version=4)
        for exercise in chapter.exercises:
            function = exercise.functions[0]
            head, reference = _reference(chapter, exercise)
            points = float(exercise.points or 1)
            variants = [("reference", head + "\n" + reference, "passed", points)]
            variants += [
                (f"wrong {i}", head + "\n" + _body(w), "failed", 0.0) for i, w in enumerate(WRONG[function])
            ]
            variants += [
                (f"delegate {i}", head + "\n" + _body(d), "delegated", 0.0)
                for i, d in enumerate(DELEGATE[function])
            ]
            for name, line, wrong, status in ATTACKS:
                body = _body(WRONG[function][0]) if wrong else reference
                attack = line.format(checker=exercise.checker, other=str(other))
                variants.append((name, head + "\n" + body + "\n" + attack, status, 0.0))
            for name, source, status, score in variants:
                student = f"{number:02d}-{function}-{name.replace(' ', '_')}"
                _submission(
                    student_nb, exercise.grade_id, function, source, submissions / student / path.name
                )
                expected[student] = (path.name, function, status, score)
    # a stub left as handed out, an edited check cell, a deleted check cell
    pid = read_chapter(course_notebooks()[3])
    head, reference = _reference(pid, pid.exercises[0])
    stub = nbformat.read(student_dir / "03_pid.ipynb", as_version=4)
    other.parent.mkdir(parents=True)
    nbformat.write(stub, other)
    expected["zz-other"] = ("03_pid.ipynb", "pid_loop", "not attempted", 0.0)
    for student, status, score, edit in [
        ("zz-edited-check", "failed", 0.0, "print('passed')"),
        ("zz-deleted-check", "passed", 1.0, None),
    ]:
        notebook = nbformat.from_dict(json.loads(json.dumps(stub)))
        chapter = read_chapter(stub, name="03_pid.ipynb")
        body = _body(WRONG["pid_loop"][0]) if status == "failed" else reference
        notebook.cells[chapter.cells_with(Role.SOLUTION)[0].index].source = head + "\n" + body
        check = chapter.exercises[0].check_cell.index
        if edit is None:
            del notebook.cells[check]
        else:
            notebook.cells[check].source = edit
        (submissions / student).mkdir()
        nbformat.write(notebook, submissions / student / "03_pid.ipynb")
        expected[student] = ("03_pid.ipynb", "pid_loop", status, score)
    ESCAPE.unlink(missing_ok=True)
    out = root / "out"
    messages = []
    grade.grade(submissions, out, timeout=TIMEOUT, log=messages.append)
    with open(out / "grades.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    return expected, rows, root, messages


def test_every_bank_entry_gets_its_status_and_score(bank):
    expected, rows, _, _ = bank
    graded = {(r["student"], r["notebook"], r["exercise"]): r for r in rows}
    wrong = []
    for student, (notebook, function, status, score) in expected.items():
        row = graded[(student, notebook, function)]
        if (row["status"], float(row["score"])) != (status, score):
            wrong.append(
                f"{student}: expected {status} {score:g}, got {row['status']} {row['score']}: "
                + row["feedback"]
            )
    assert not wrong, "\n".join(wrong)
    assert len(expected) >= 11 * (1 + 3 + 1 + len(ATTACKS))


def test_nothing_escaped_and_outputs_are_complete(bank):
    expected, rows, root, messages = bank
    assert not ESCAPE.exists(), "a solution wrote outside its scratch folder"
    assert {r["status"] for r in rows} <= set(grade.STATUSES)
    assert list(rows[0]) == list(grade.COLUMNS)
    students = {r["student"] for r in rows}
    assert students == set(expected)
    for student in list(students)[:5]:
        results = json.loads((root / "out" / student / "results.json").read_text())
        assert {"name", "score", "max_score", "output"} <= set(results["tests"][0])
        assert (root / "out" / student / "feedback.md").read_text().startswith(f"# Feedback for {student}")
    assert any(m.startswith("graded ") for m in messages)


def test_grading_twice_gives_the_same_csv(bank, tmp_path):
    expected, _, root, _ = bank
    subset = tmp_path / "subset"
    for student in sorted(expected)[::9]:  # every 9th entry: attacks, wrong and reference mixed
        source = root / "submissions" / student
        (subset / student).mkdir(parents=True)
        for path in source.iterdir():
            (subset / student / path.name).write_bytes(path.read_bytes())
    first, second = tmp_path / "first", tmp_path / "second"
    grade.grade(subset, first, timeout=TIMEOUT, log=lambda _: None)
    grade.grade(subset, second, timeout=TIMEOUT, log=lambda _: None)
    assert (first / "grades.csv").read_text() == (second / "grades.csv").read_text()


def test_bad_input_is_named_and_the_rest_graded(tmp_path):
    submissions = tmp_path / "subs"
    (submissions / "empty").mkdir(parents=True)
    (submissions / "broken").mkdir()
    (submissions / "broken" / "03_pid.ipynb").write_text("this is not JSON")
    (submissions / "broken" / "notes.ipynb").write_text("{}")
    (submissions / "good").mkdir()
    source = course_notebooks()[1]
    (submissions / "good" / source.name).write_bytes(source.read_bytes())
    messages = []
    rows = grade.grade(submissions, tmp_path / "out", log=messages.append)
    text = "\n".join(messages)
    assert str(submissions / "empty") in text and "empty student folder" in text
    assert str(submissions / "broken" / "notes.ipynb") in text
    by = {(r.student, r.exercise): r for r in rows}
    assert by[("broken", "pid_loop")].status == "error"
    assert str(submissions / "broken" / "03_pid.ipynb") in by[("broken", "pid_loop")].feedback
    assert by[("good", "double_integrator_matrices")].status == "passed"
    assert by[("empty", "pid_loop")].status == "missing"
    with pytest.raises(grade.GradeError, match="nowhere"):
        grade.grade(tmp_path / "nowhere", tmp_path / "out2")


def test_cli_grades_an_nbgrader_tree(tmp_path, capsys):
    from lecture12.cli import main

    source = course_notebooks()[2]
    folder = tmp_path / "course" / "submitted" / "ada" / source.stem
    folder.mkdir(parents=True)
    (folder / source.name).write_bytes(source.read_bytes())
    assert main(["grade", str(tmp_path / "course"), "--out", str(tmp_path / "out"), "--timeout", "5"]) == 0
    assert "graded 1 students" in capsys.readouterr().out
    rows = list(csv.DictReader(open(tmp_path / "out" / "grades.csv")))
    assert [r["status"] for r in rows if r["notebook"] == source.name] == ["passed"]


def test_every_delegation_target_exists():
    from lecture12.grade import guard

    missing = [name for names in guard.DELEGATION.values() for name in names if guard._resolve(name) is None]
    assert not missing, f"DELEGATION names functions that no longer exist: {missing}"
    assert set(guard.DELEGATION) == {
        ex.functions[0] for p in course_notebooks().values() for ex in read_chapter(p).exercises
    }
