"""Grading a class: trusted slot processes, each driving one sandbox, grade the students in turn.

:class:`Course` holds what only the trusted side may hold: the instructor notebooks (through
:mod:`lecture12.chapter`), each exercise's checker and the instructor's reference solution. The grader
builds the sandbox edition (:mod:`lecture12.grade.edition`) once, then forks ``jobs`` slot processes.
Each starts a sandbox (:class:`lecture12.grade.sandbox.Slot`) and grades whole students, one exercise at
a time (:func:`lecture12.grade.verdict.decide`); the rows come back to the grader. A submission is read
by :func:`lecture12.grade.submission.read_submission` (caps, no links, malformed cells dropped in one
pass), the trusted side's own CPU per student chapter has a budget (:data:`TRUSTED_SECONDS`, past it that
chapter is ``error`` with the reason), and every message is capped before its row leaves the slot.
"""

from __future__ import annotations

import os
import signal
import tempfile
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path

from lecture12.grade import edition, exercises, hidden, verdict
from lecture12.grade.copied import copied_from_package
from lecture12.grade.inputs import GradeError, find_submissions
from lecture12.grade.sandbox import Limits, Slot, SlotGroups, available, cleanup, slot_uids
from lecture12.grade.submission import read_submission
from lecture12.untrusted import MESSAGE_LIMIT, cap

__all__ = ["TRUSTED_SECONDS", "Course", "Row", "grade_class", "graded_function", "solution_sources"]

#: CPU seconds the trusted side may spend on one student's chapter (reading it, checking its exercises)
TRUSTED_SECONDS = 20.0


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
    #: the grader failed (a checker's bug, an unwritable result), not the student: not the student's doing
    grader_error: bool = False
    #: what each case group earned (:class:`lecture12.grade.exercises.GroupScore`), for a passed or
    #: failed exercise; empty for every other status (those score 0)
    groups: tuple = ()


def graded_function(exercise) -> str:
    """Return the function an exercise grades (the one rule): the first its solution cell defines."""
    return exercise.functions[0] if exercise.functions else exercise.checker.removeprefix("check_")


class Course:
    """The instructor notebooks read once, with each exercise's checker and reference solution.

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
        self.chapters = {path.name: read_chapter(path) for path in paths.values()}
        self.checkers, self.references = {}, {}
        for name, chapter in self.chapters.items():
            for exercise in chapter.exercises:
                if graded_function(exercise) not in exercises.EXERCISES:
                    raise GradeError(
                        f"{name}: exercise {graded_function(exercise)}() has no entry in "
                        "lecture12/grade/exercises.py (what would delegate it, its case groups)"
                    )
                self.checkers[exercise.checker] = getattr(checks, exercise.checker)
                self.references[exercise.checker] = _reference(name, chapter, exercise)

    def exercises(self, notebook: str):
        """Return the exercises of one chapter notebook, in order."""
        return self.chapters[notebook].exercises


def _reference(name, chapter, exercise):
    """Return the instructor's solution function, defined in this trusted process (None if it fails)."""
    namespace = {"__name__": "__main__"}
    try:
        if chapter.setup is not None:
            exec(compile(chapter.setup.source, f"{name} (import cell)", "exec"), namespace)  # noqa: S102
        for cell in exercise.solution_cells:
            exec(compile(cell.source, f"{name} cell {cell.index}", "exec"), namespace)  # noqa: S102
    except Exception:  # noqa: BLE001 - a broken reference fails its own tests; no hidden cases then
        return None
    return namespace.get(graded_function(exercise))


def _points(exercise) -> float:
    return float(exercise.points) if exercise.points else 1.0


def solution_sources(exercise, submission) -> list[list[str]]:
    """Return the submission's solution cells for ``exercise`` (same grade_id, else same functions)."""
    from lecture12.chapter import Role

    solutions = submission.cells_with(Role.SOLUTION)
    found = []
    for wanted in exercise.solution_cells:
        match = [cell for cell in solutions if cell.grade_id == wanted.grade_id]
        match = match or [cell for cell in solutions if set(cell.functions) & set(wanted.functions)]
        found += [cell for cell in match if cell not in found]
    return [[f"<{submission.name} cell {cell.index}>", cell.source] for cell in found]


def _pasted(function: str, sources: list[list[str]]) -> str:
    """Say why the solution is a pasted copy of a package function that does the exercise, or "".

    Calling such a function inside the sandbox is refused there; pasting its source (``inspect.getsource``)
    is caught here, on the trusted side, by comparing syntax trees (:mod:`lecture12.grade.copied`).
    """
    if not exercises.entry(function).delegated:
        return ""
    for _, source in sources:
        found = copied_from_package(source, function)
        if found:
            return (
                f"your solution copies the source of {found}, which already computes the answer: the "
                "exercise asks you to write it yourself (from the lecture's equations), so it scores 0."
            )
    return ""


#: what a slot process holds (set in the grader before the fork)
_STATE: dict = {}


def _start_slot() -> None:
    from multiprocessing.util import Finalize

    uid, name = _STATE["uids"].get()  # this slot's own (see sandbox.slot_uids) and its cgroups' name
    slot = _STATE["slot"] = Slot(
        _STATE["edition"],
        _STATE["limits"],
        isolated=_STATE["isolated"],
        uid=uid,
        groups=_STATE["groups"],
        name=name,
    )
    Finalize(slot, slot.close, exitpriority=10)  # when the slot process ends: the sandbox and its scratch


def _grade_student(student: str, notebooks: dict) -> list[Row]:
    """Every exercise of the course for one student (runs in a slot process)."""
    slot = _STATE["slot"]
    slot.stop()  # a fresh sandbox for each student: nothing of the one before meets them
    try:
        return _grade_exercises(student, notebooks)
    finally:
        slot.stop()


class OverBudget(BaseException):
    """The trusted side's CPU budget for one chapter ran out (a BaseException: no checker catches it)."""


@contextmanager
def _trusted_budget(seconds: float):
    """Raise :class:`OverBudget` once this process has spent ``seconds`` of CPU inside the block.

    ``ITIMER_PROF`` counts this process's own CPU only: the sandbox is another process, and the time
    spent waiting for it counts nothing, so the budget is the grader's own work, whatever the load.
    """

    def expired(signum, frame):
        raise OverBudget

    previous = signal.signal(signal.SIGPROF, expired)
    signal.setitimer(signal.ITIMER_PROF, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_PROF, 0)
        signal.signal(signal.SIGPROF, previous)


def _grade_exercises(student: str, notebooks: dict) -> list[Row]:
    course, slot, budget = _STATE["course"], _STATE["slot"], _STATE["trusted_cpu"]
    rows = []
    for name, chapter in course.chapters.items():
        try:
            with _trusted_budget(budget):
                rows += _grade_chapter(student, name, chapter, notebooks.get(name))
        except OverBudget:
            slot.stop()  # it may have stopped anywhere in an exercise: the next one gets a fresh sandbox
            reason = (
                f"the grader spent more than its budget of {budget:g} CPU seconds on {name} (reading the "
                "notebook and checking its exercises), so this notebook was not graded; ask your instructor"
            )
            rows += [
                Row(student, name, graded_function(ex), 0.0, _points(ex), "error", reason, True)
                for ex in chapter.exercises
            ]
    return rows


def _grade_chapter(student: str, name: str, chapter, path) -> list[Row]:
    """One chapter's rows for one student; every message capped here, before it leaves the slot."""
    from lecture12.chapter import ChapterError

    course, limits, slot, cases = _STATE["course"], _STATE["limits"], _STATE["slot"], _STATE["hidden"]
    submission, unreadable = None, ""
    if path is not None:
        try:
            submission = read_submission(path)
        except (ChapterError, OSError, ValueError) as error:
            unreadable = f"{path}: cannot be graded: {error}"
    rows = []
    for exercise in chapter.exercises:
        function, points = graded_function(exercise), _points(exercise)

        def row(status, feedback, score=0.0, grader_error=False, groups=(), function=function, points=points):
            text = cap(feedback, MESSAGE_LIMIT)
            return Row(student, name, function, score, points, str(status), text, grader_error, groups)

        if path is None:
            rows.append(row("missing", f"{name} was not submitted"))
            continue
        if submission is None:
            rows.append(row("error", unreadable))
            continue
        sources = solution_sources(exercise, submission)
        if not sources:
            rows.append(row("missing", f"{name} has no solution cell for {function}()"))
            continue
        pasted = _pasted(function, sources)
        if pasted:
            rows.append(row("delegated", pasted))
            continue
        job = {
            "setup": chapter.setup.source if chapter.setup is not None else "",
            "cells": sources,
            "function": function,
            "cpu": limits.cpu,
            "memory": limits.memory,
            "processes": limits.processes,
            "file_size": limits.file_size,
        }
        decision = verdict.decide(
            slot,
            job,
            course.checkers[exercise.checker],
            limits,
            hidden=cases.get(function),
            reference=course.references[exercise.checker],
        )
        groups = exercises.score(function, points, dict(decision.passed)) if decision.passed else ()
        score = points if decision.status == "passed" else sum(group.score for group in groups)
        rows.append(row(decision.status, decision.feedback, score, decision.grader_error, groups))
    return rows


def grade_class(
    submissions,
    *,
    course: Course | None = None,
    notebooks=None,
    limits: Limits | None = None,
    jobs=None,
    seed=None,
    sandbox=True,
    layout="auto",
    trusted_cpu=TRUSTED_SECONDS,
):
    """Grade every student under ``submissions``; returns ``(rows, problems)``.

    Parameters
    ----------
    submissions : path
        See :func:`lecture12.grade.inputs.find_submissions`.
    course : Course, optional
        The course (default: ``Course(notebooks)``, built after the isolation check).
    notebooks : path, optional
        The instructor notebooks, when ``course`` is not given.
    limits : Limits, optional
        What each exercise may use (default: :class:`Limits`'s defaults).
    jobs : int, optional
        Sandboxes run at once (default: the number of CPUs).
    seed : int
        The hidden cases' seed.
    sandbox : bool
        False only for ``--no-sandbox``: the sandbox runs without namespaces (student code can see and
        touch everything the grader's user can).
    layout : {'auto', 'folders', 'nbgrader'}
        How ``submissions`` is laid out (see :func:`lecture12.grade.inputs.students_folder`).
    trusted_cpu : float
        CPU seconds the grader itself may spend on one student's chapter; past them that chapter's
        exercises are ``error``, with the reason.

    Raises
    ------
    GradeError
        If ``submissions`` is not a folder, ``jobs`` is not positive or isolation is not available.
    """
    limits = limits or Limits()
    jobs = jobs or os.cpu_count() or 1
    if jobs < 1:
        raise GradeError(f"jobs must be at least 1, got {jobs!r}")
    if isinstance(trusted_cpu, bool) or not isinstance(trusted_cpu, int | float) or not trusted_cpu > 0:
        raise GradeError(f"trusted_cpu must be a positive number of seconds, got {trusted_cpu!r}")
    if sandbox:
        why = available()
        if why:
            raise GradeError(f"cannot isolate student code: {why}. Fix: {edition_fix()}")
    course = course or Course(notebooks)
    found = find_submissions(submissions, course.chapters, layout=layout)
    folder = Path(tempfile.mkdtemp(prefix="lecture12-edition-"))
    os.chmod(folder, 0o755)
    groups = None
    try:
        built = edition.build(folder / "edition")
        context = get_context("fork")
        uids = context.SimpleQueue()
        if sandbox and SlotGroups.usable():
            groups = SlotGroups(limits, jobs)
        for number, uid in enumerate(slot_uids(jobs)):
            uids.put((uid, f"slot{number}"))
            if groups is not None:
                groups.prepare(f"slot{number}")
        _STATE.update(
            course=course,
            limits=limits,
            edition=built,
            hidden=hidden.make(seed),
            isolated=sandbox,
            uids=uids,
            groups=groups,
            trusted_cpu=float(trusted_cpu),
        )
        results: dict[str, list[Row]] = {}
        students = list(found.students.items())
        with ProcessPoolExecutor(max_workers=jobs, mp_context=context, initializer=_start_slot) as pool:
            futures = {
                pool.submit(_grade_student, student, notebooks): student for student, notebooks in students
            }
            for future, student in futures.items():
                try:
                    results[student] = future.result()
                except Exception as error:  # noqa: BLE001 - the grader's own failure, for this student
                    results[student] = _failed(student, course, f"{type(error).__name__}: {error}")
    finally:
        _STATE.clear()
        cleanup(folder)
        if groups is not None:
            groups.remove()
    rows = [row for student in sorted(results) for row in results[student]]
    return rows, found.problems


def edition_fix() -> str:
    """How to make isolation available (shown when it is not)."""
    from lecture12.grade.bwrap import HOW_TO_FIX

    return HOW_TO_FIX + "; or pass --no-sandbox to grade without isolation (only for code you trust)"


def _failed(student: str, course: Course, problem: str) -> list[Row]:
    return [
        Row(
            student,
            name,
            graded_function(ex),
            0.0,
            _points(ex),
            "error",
            f"grader error on this student: {problem}",
            True,
        )
        for name, chapter in course.chapters.items()
        for ex in chapter.exercises
    ]
