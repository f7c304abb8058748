"""Grading a class: a preloaded grader that forks one process per student and one sandbox per exercise.

The grader imports the course once, reads the instructor notebooks through :mod:`lecture12.chapter`,
runs each chapter's own import cell, and takes the guards' snapshot. Then, for up to ``jobs`` students at
a time, it forks a student process. The student process never runs student code itself: for each exercise
it forks a sandbox (:mod:`lecture12.grade.sandbox`), replays the checker on the sandbox's transcript
(:mod:`lecture12.grade.replay`) and sends its rows back as JSON. A student process that dies is recorded
as errors for that student, and the class goes on.
"""

from __future__ import annotations

import json
import os
import pwd
import select
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

from lecture12.grade import guard
from lecture12.grade.inputs import GradeError, find_submissions
from lecture12.grade.replay import decide
from lecture12.grade.sandbox import NOBODY, Job, _write_all, run_job

__all__ = ["Course", "Row", "grade_class", "grade_student"]


@dataclass(frozen=True)
class Row:
    """One line of the gradebook: a student's result on one exercise."""

    student: str
    notebook: str
    exercise: str
    score: float
    max_score: float
    status: str
    feedback: str


class Course:
    """The instructor notebooks read once, their import cells run, and the guards prepared.

    Parameters
    ----------
    notebook_dir : path, optional
        The course's chapter notebooks (default: the bundled ones).
    """

    def __init__(self, notebook_dir=None):
        os.environ.setdefault("MPLBACKEND", "Agg")
        from lecture12 import checks
        from lecture12.chapter import course_notebooks, read_chapter

        paths = course_notebooks(notebook_dir)
        self.folder = Path(next(iter(paths.values()))).resolve().parent
        self.chapters = {path.name: read_chapter(path) for path in paths.values()}
        self.checkers, self.templates, self.delegations = {}, {}, {}
        for name, chapter in self.chapters.items():
            namespace = {"__name__": "__main__"}
            if chapter.setup is not None:
                exec(compile(chapter.setup.source, f"{name} (import cell)", "exec"), namespace)  # noqa: S102
            for exercise in chapter.exercises:
                self.checkers[exercise.checker] = getattr(checks, exercise.checker)
                self.templates[exercise.checker] = namespace
        for chapter in self.chapters.values():
            for exercise in chapter.exercises:
                function = exercise.functions[0] if exercise.functions else exercise.checker
                self.delegations[function] = guard.Delegation(function, self.checkers.values())
        self._warm_up()
        self.snapshot = guard.Snapshot(self.checkers.values())

    def _warm_up(self) -> None:
        """Run each checker once on the instructor's solution, before the snapshot.

        What checkers compute on first use (cached cases, lazy imports) then exists before the snapshot
        and is not mistaken for tampering.
        """
        from lecture12.checks import CheckFailed

        for name, chapter in self.chapters.items():
            for exercise in chapter.exercises:
                namespace = dict(self.templates[exercise.checker])
                try:
                    for cell in exercise.solution_cells:
                        exec(compile(cell.source, f"{name} cell {cell.index}", "exec"), namespace)  # noqa: S102
                    self.checkers[exercise.checker](namespace[_function(exercise)])
                except (CheckFailed, Exception):  # noqa: BLE001 - a broken reference fails its own tests
                    pass

    def exercises(self, notebook: str):
        """Return the exercises of one chapter notebook, in order."""
        return self.chapters[notebook].exercises


def _function(exercise) -> str:
    return exercise.functions[0] if exercise.functions else exercise.checker.removeprefix("check_")


def _points(exercise) -> float:
    return float(exercise.points) if exercise.points else 1.0


def _solution_sources(exercise, submission) -> tuple[tuple[str, str], ...]:
    """Return the submission's solution cells for ``exercise`` (same grade_id, else same functions)."""
    from lecture12.chapter import Role

    solutions = submission.cells_with(Role.SOLUTION)
    found = []
    for wanted in exercise.solution_cells:
        match = [cell for cell in solutions if cell.grade_id == wanted.grade_id]
        match = match or [cell for cell in solutions if set(cell.functions) & set(wanted.functions)]
        found += [cell for cell in match if cell not in found]
    name = submission.name
    return tuple((f"<{name} cell {cell.index}>", cell.source) for cell in found)


def _read_submission(path, read_chapter, chapter_error):
    """Read the submission through the chapter model.

    A malformed cell (an edited check cell, say) is dropped and the rest read again: only solution cells
    are graded.
    """
    import nbformat

    notebook = nbformat.read(path, as_version=4)
    for _ in range(len(notebook.cells) + 1):
        try:
            return read_chapter(notebook, name=path.name)
        except chapter_error as error:
            if error.cell is None or not 0 <= error.cell < len(notebook.cells):
                raise
            del notebook.cells[error.cell]
    raise chapter_error("too many malformed cells", notebook=str(path))


def _scratch() -> str:
    scratch = tempfile.mkdtemp(prefix=guard.SCRATCH_PREFIX)
    if os.geteuid() == 0:
        os.chown(scratch, NOBODY, NOBODY)
    return scratch


def grade_student(course: Course, student: str, notebooks: dict, *, timeout: float, memory: int, protected):
    """Every exercise of the course for one student: a list of :class:`Row` (runs in the student process)."""
    from lecture12.chapter import ChapterError, read_chapter

    rows = []
    for name, chapter in course.chapters.items():
        path = notebooks.get(name)
        submission, unreadable = None, ""
        if path is not None:
            try:
                submission = _read_submission(path, read_chapter, ChapterError)
            except (ChapterError, OSError, ValueError) as error:
                unreadable = f"{path}: cannot be graded: {error}"
        for exercise in chapter.exercises:
            function, points = _function(exercise), _points(exercise)

            def row(status, feedback, score=0.0, name=name, function=function, points=points):
                return Row(student, name, function, score, points, status, feedback)

            if path is None:
                rows.append(row("missing", f"{name} was not submitted"))
                continue
            if submission is None:
                rows.append(row("error", unreadable))
                continue
            sources = _solution_sources(exercise, submission)
            if not sources:
                rows.append(row("missing", f"{name} has no solution cell for {function}()"))
                continue
            static = guard.static_delegation([source for _, source in sources], function)
            job = Job(sources, function, exercise.checker, timeout, memory, protected)
            scratch = _scratch()
            try:
                outcome = run_job(job, course, scratch)
            finally:
                shutil.rmtree(scratch, ignore_errors=True)
            decision = decide(outcome, course.checkers[exercise.checker], static, timeout=timeout)
            score = points if decision.status == "passed" else 0.0
            rows.append(row(decision.status, decision.feedback, score))
    return rows


def _student_process(course, student, notebooks, options, write_end) -> None:
    try:
        rows = grade_student(course, student, notebooks, **options)
        payload = {"rows": [row.__dict__ for row in rows]}
    except BaseException as error:  # noqa: BLE001 - reported as this student's errors
        payload = {"crash": f"{type(error).__name__}: {error}"}
    _write_all(write_end, json.dumps(payload).encode())


def grade_class(
    submissions, *, course: Course | None = None, timeout=10.0, memory=1 << 30, jobs=None, outdir=None
):
    """Grade every student under ``submissions``; returns ``(rows, problems)``.

    Parameters
    ----------
    submissions : path
        See :func:`lecture12.grade.inputs.find_submissions`.
    course : Course, optional
        The preloaded course (default: the bundled notebooks).
    timeout : float
        Wall-clock seconds per exercise.
    memory : int
        Bytes each exercise may allocate on top of the preloaded grader.
    jobs : int, optional
        Students graded at once (default: the number of CPUs).
    outdir : path, optional
        The output folder, which solutions may not read.

    Raises
    ------
    GradeError
        If ``submissions`` is not a folder, or ``timeout``/``memory``/``jobs`` is not positive.
    """
    if not timeout or timeout <= 0:
        raise GradeError(f"timeout must be a positive number of seconds, got {timeout!r}")
    if not memory or memory <= 0:
        raise GradeError(f"memory must be a positive number of bytes, got {memory!r}")
    jobs = jobs or os.cpu_count() or 1
    if jobs < 1:
        raise GradeError(f"jobs must be at least 1, got {jobs!r}")
    course = course or Course()
    found = find_submissions(submissions, course.chapters)
    protected = tuple(str(p) for p in (found.root.resolve(), course.folder, outdir) if p is not None)
    options = {"timeout": float(timeout), "memory": int(memory), "protected": protected}
    if os.geteuid() == 0:
        pwd.getpwuid(NOBODY)  # the unprivileged user the sandboxes run as must exist
    results: dict[str, list] = {}
    pending = list(found.students.items())
    running: dict[int, tuple[int, str, list]] = {}
    while pending or running:
        while pending and len(running) < jobs:
            student, notebooks = pending.pop(0)
            read_end, write_end = os.pipe()
            pid = os.fork()
            if pid == 0:
                try:
                    os.close(read_end)
                    _student_process(course, student, notebooks, options, write_end)
                finally:
                    os._exit(0)
            os.close(write_end)
            running[read_end] = (pid, student, [])
        ready, _, _ = select.select(list(running), [], [])
        for fd in ready:
            chunk = os.read(fd, 1 << 20)
            pid, student, chunks = running[fd]
            if chunk:
                chunks.append(chunk)
                continue
            os.close(fd)
            os.waitpid(pid, 0)
            del running[fd]
            results[student] = _rows(student, chunks, found.students[student], course)
    rows = [row for student in sorted(results) for row in results[student]]
    return rows, found.problems


def _rows(student, chunks, notebooks, course) -> list[Row]:
    try:
        payload = json.loads(b"".join(chunks))
        if "rows" in payload:
            return [Row(**row) for row in payload["rows"]]
        problem = payload.get("crash", "no result")
    except (ValueError, TypeError) as error:
        problem = f"unreadable result ({error})"
    return [
        Row(
            student,
            name,
            _function(ex),
            0.0,
            _points(ex),
            "error",
            f"the grader failed on this student: {problem}",
        )
        for name, chapter in course.chapters.items()
        for ex in chapter.exercises
    ]
