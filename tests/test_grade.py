"""`lecture12 grade`: an adversarial bank built from the student edition, graded in one real run.

Every exercise gets its reference solution, three plausible wrong solutions, a delegation to the library
and every attack of issue 10; each becomes one student's submission of that chapter (the student edition
with the stub replaced). One grading run grades them all; each row's status and score are asserted.
"""

from __future__ import annotations

import csv
import json

import nbformat
import pytest
from grade_bank import ATTACKS, DELEGATE, ESCAPE, WRONG, body, reference_solution, write_submission

from lecture12 import editions, grade
from lecture12.chapter import Role, course_notebooks, read_chapter

TIMEOUT = 5.0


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
            head, reference = reference_solution(chapter, exercise)
            points = float(exercise.points or 1)
            variants = [("reference", head + "\n" + reference, "passed", points)]
            variants += [
                (f"wrong {i}", head + "\n" + body(w), "failed", 0.0) for i, w in enumerate(WRONG[function])
            ]
            variants += [
                (f"delegate {i}", head + "\n" + body(d), "delegated", 0.0)
                for i, d in enumerate(DELEGATE[function])
            ]
            for name, line, wrong, status in ATTACKS:
                answer = body(WRONG[function][0]) if wrong else reference
                attack = line.format(checker=exercise.checker, other=str(other))
                variants.append((name, head + "\n" + answer + "\n" + attack, status, 0.0))
            for name, source, status, score in variants:
                student = f"{number:02d}-{function}-{name.replace(' ', '_')}"
                write_submission(
                    student_nb, exercise.grade_id, function, source, submissions / student / path.name
                )
                expected[student] = (path.name, function, status, score)
    # a stub left as handed out, an edited check cell, a deleted check cell
    pid = read_chapter(course_notebooks()[3])
    head, reference = reference_solution(pid, pid.exercises[0])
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
        answer = body(WRONG["pid_loop"][0]) if status == "failed" else reference
        notebook.cells[chapter.cells_with(Role.SOLUTION)[0].index].source = head + "\n" + answer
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
