"""Partial credit, by the real `lecture12 grade` and `lecture12 report`: points per case group of an exercise.

One class on Chapter 5 (two exercises of 1 point each, nbgrader's ``points``; each split over the notebook's
check and the hidden cases): a right student; a lookup table of the checker's own cases (passes the check,
fails the hidden cases); a test that is wrong only on the checker's 4x4 matrices (fails the check, passes
the hidden cases); the same lookup table that spins on a hidden case (a timeout, whatever passed before),
and a delegation. Tests that need no sandbox read the gradebook it wrote.
"""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import nbformat
import pytest
from support.grade_bank import lookup_table, write_submission
from support.grade_redteam import LOOKUP

from lecture12 import editions
from lecture12.chapter import course_notebooks, read_chapter

pytestmark = pytest.mark.slow

CHAPTER = "05_eigenvalues.ipynb"


def _lookup(otherwise: str) -> str:
    """The red team's lookup table of the checker's own cases, running ``otherwise`` on the rest."""
    source = LOOKUP.replace("@TABLE@", lookup_table())
    return source.replace("return np.zeros(np.shape(A))", otherwise)


RIGHT_TEST = (
    "def is_exponentially_stable(A_cl, discrete=False):\n"
    "    eigenvalues = np.linalg.eigvals(np.atleast_2d(A_cl))\n"
    "    stable = bool(np.all(np.abs(eigenvalues) < 1)) if discrete else bool(np.all(eigenvalues.real < 0))\n"
)
#: per student, the solution of each exercise (None: the reference) and what each should earn
STUDENTS = {
    "ada-right": ({}, {"closed_loop_matrix": ("passed", 1.0), "is_exponentially_stable": ("passed", 1.0)}),
    "bob-table": (
        {"closed_loop_matrix": _lookup("return np.asarray(A)")},
        {"closed_loop_matrix": ("failed", 0.5), "is_exponentially_stable": ("passed", 1.0)},
    ),
    "cy-four": (
        {
            "is_exponentially_stable": RIGHT_TEST
            + "    return (not stable) if np.shape(A_cl) == (4, 4) else stable\n",
            "closed_loop_matrix": "def closed_loop_matrix(A, B, K):\n    return l12.closed_loop(A, B, K)\n",
        },
        {"closed_loop_matrix": ("delegated", 0.0), "is_exponentially_stable": ("failed", 0.5)},
    ),
    "dee-spins": (
        {"closed_loop_matrix": _lookup("while True: pass")},
        {"closed_loop_matrix": ("timeout", 0.0), "is_exponentially_stable": ("passed", 1.0)},
    ),
}


def _lecture12(*args):
    command = [sys.executable, "-m", "lecture12.cli", *args]
    return subprocess.run(command, capture_output=True, text=True, timeout=900, check=False)


@pytest.fixture(scope="module")
def graded(tmp_path_factory):
    root = tmp_path_factory.mktemp("points")
    editions.write_student_edition(course_notebooks()[0].parent, root / "edition")
    student_nb = nbformat.read(root / "edition" / CHAPTER, as_version=4)
    chapter = read_chapter(course_notebooks()[5])
    for student, (solutions, _) in STUDENTS.items():
        path = root / "submissions" / student / CHAPTER
        nbformat.write(student_nb, path) if path.parent.mkdir(parents=True) is None else None
        for exercise in chapter.exercises:
            function = exercise.functions[0]
            source = solutions.get(function) or exercise.solution_cells[0].source
            write_submission(nbformat.read(path, as_version=4), None, function, source, path)
    out = root / "out"
    run = _lecture12("grade", str(root / "submissions"), "--out", str(out), "--cpu", "3", "--seed", "5")
    report = _lecture12("report", str(out)) if run.returncode == 0 else None
    return {"out": out, "run": run, "report": report}


def test_each_exercise_earns_the_points_of_the_groups_it_passed(graded):
    assert graded["run"].returncode == 0, graded["run"].stderr[-3000:]
    with open(graded["out"] / "grades.csv", newline="") as handle:
        rows = {(r["student"], r["exercise"]): r for r in csv.DictReader(handle) if r["notebook"] == CHAPTER}
    got = {key: (row["status"], float(row["score"]), float(row["max_score"])) for key, row in rows.items()}
    expected = {
        (student, function): (status, score, 1.0)
        for student, (_, wanted) in STUDENTS.items()
        for function, (status, score) in wanted.items()
    }
    assert got == expected
    assert "hidden case" in rows["bob-table", "closed_loop_matrix"]["feedback"]  # the failing group speaks
    assert "eigenvalue" in rows["cy-four", "is_exponentially_stable"]["feedback"]


def test_feedback_and_results_say_which_group_passed(graded):
    feedback = (graded["out"] / "bob-table" / "feedback.md").read_text()
    assert "Score: 1.5 / 11" in feedback  # the other chapters are missing
    section = feedback.split("### closed\\_loop\\_matrix: failed (0.5 / 1)")[1].split("###")[0]
    assert "- the checks of the notebook: passed (0.5 / 0.5)" in section
    assert "- hidden cases, new every grading run: failed (0 / 0.5)" in section
    assert "differs from the right answer on a hidden case" in section
    results = json.loads((graded["out"] / "cy-four" / "results.json").read_text())
    by = {test["extra_data"]["exercise"]: test for test in results["tests"]}
    assert results["score"] == 0.5
    assert by["is_exponentially_stable"]["score"] == 0.5
    assert by["is_exponentially_stable"]["extra_data"]["groups"] == [
        {"name": "checks", "passed": False, "score": 0.0, "max_score": 0.5},
        {"name": "hidden", "passed": True, "score": 0.5, "max_score": 0.5},
    ]
    assert by["closed_loop_matrix"]["extra_data"]["groups"] == []  # delegated: no group earns


def test_the_report_and_the_exports_carry_the_partial_scores(graded):
    report = graded["report"]
    assert report is not None and report.returncode == 0, report and report.stderr[-3000:]
    with open(graded["out"] / "canvas.csv", newline="") as handle:
        canvas = list(csv.reader(handle))
    column = canvas[0].index("lecture12 05_eigenvalues")
    assert canvas[1][column] == "2"
    scores = {line[0]: line[column] for line in canvas[2:]}
    assert scores == {"ada-right": "2", "bob-table": "1.5", "cy-four": "0.5", "dee-spins": "1"}
    with open(graded["out"] / "moodle.csv", newline="") as handle:
        moodle = {line["username"]: line["lecture12 05_eigenvalues"] for line in csv.DictReader(handle)}
    assert moodle == scores
    page = (graded["out"] / "report.html").read_text()
    assert "1 scored 1.5" in page and "1 scored 0.5" in page
