"""What the class report is computed from: ``grades.csv``, the collection's manifest and the quiz records.

Everything here is plain data read and checked once; the page (:mod:`lecture12.report._page`) and the
exports (:mod:`lecture12.report.exports`) only format it.
"""

from __future__ import annotations

import csv
import json
import math
import os
import re
import stat
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from pathlib import Path

from lecture12.grade import COLUMNS, STATUSES, Row
from lecture12.quizrecords import RECORDS_FILE, QuizRecord, RevealRecord
from lecture12.report._quiz import STUDENT_FILE_LIMIT, parse_quiz_records, read_quiz_file
from lecture12.untrusted import printable

__all__ = [
    "QUIZ_FILE",
    "ClassData",
    "QuizRecord",
    "RESULTS_FILE",
    "RESULTS_LIMIT",
    "ReportError",
    "Reviewed",
    "RevealRecord",
    "load_class",
    "parse_quiz_records",
    "read_grades",
    "read_reviewed",
    "read_tests",
]

#: the file in a student's course folder (and so in the collected snapshot) that holds their quiz records
QUIZ_FILE = RECORDS_FILE
#: the grader's structured results in each student's folder of GRADED_OUT (Gradescope's results.json)
RESULTS_FILE = "results.json"
#: bytes of one results.json read at most
RESULTS_LIMIT = 32 << 20
#: the extra status the report counts from the collection's manifest (a late snapshot was graded)
LATE = "late"
_CHAPTER = re.compile(r"^(\d{2})_")


@dataclass(frozen=True)
class Reviewed:
    """An exercise the instructor reviewed (``lecture12 review``), from the student's ``results.json``."""

    student: str
    notebook: str
    exercise: str
    graded_score: float
    score: float
    max_score: float
    comment: str


class ReportError(ValueError):
    """The report cannot be made: a missing or malformed ``grades.csv``, manifest or quiz record."""


@dataclass
class ClassData:
    """A graded class: the gradebook rows, who was late, the quiz records, and what was skipped.

    Attributes
    ----------
    rows : list of Row
        ``grades.csv`` in file order.
    late : dict
        ``late[student]`` is the set of notebook names whose graded copy came from a late snapshot.
    quiz : list of QuizRecord
        The checks the hub's quiz service recorded (trusted: the student cannot edit them).
    self_checks : list of QuizRecord
        The checks from the students' own ``quiz-records.jsonl`` (the student can edit them).
    reveals : list of RevealRecord
        The answers the hub's service showed ("Show answer").
    reviewed : list of Reviewed
        The exercises the instructor reviewed, in the gradebook's order.
    problems : list of str
        Inputs that were skipped, each naming the file and line (a few per file, the rest counted).
    skipped : Counter
        Bad quiz-record lines skipped, ``hub`` and ``self-check``; ``unread`` bytes past the cap and
        ``unread lines`` after too many bad ones, in the students' files.
    """

    rows: list[Row]
    late: dict[str, set[str]] = field(default_factory=dict)
    quiz: list[QuizRecord] = field(default_factory=list)
    self_checks: list[QuizRecord] = field(default_factory=list)
    reveals: list[RevealRecord] = field(default_factory=list)
    reviewed: list[Reviewed] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)
    skipped: Counter = field(default_factory=Counter)

    @property
    def students(self) -> list[str]:
        """Every student in the gradebook, sorted."""
        return sorted({row.student for row in self.rows})

    @property
    def notebooks(self) -> list[str]:
        """Every notebook in the gradebook, sorted (chapter order)."""
        return sorted({row.notebook for row in self.rows})

    def exercises(self) -> list[tuple[str, str]]:
        """Every ``(notebook, exercise)`` in the gradebook's order."""
        return list(dict.fromkeys((row.notebook, row.exercise) for row in self.rows))

    def status_counts(self) -> dict[tuple[str, str], Counter]:
        """Per exercise, the number of students with each status, plus ``late`` from the manifest."""
        counts: dict[tuple[str, str], Counter] = {key: Counter() for key in self.exercises()}
        for row in self.rows:
            counts[row.notebook, row.exercise][row.status] += 1
            if row.notebook in self.late.get(row.student, ()):
                counts[row.notebook, row.exercise][LATE] += 1
        return counts

    def statuses(self) -> list[str]:
        """Return the statuses that occur, in :data:`lecture12.grade.STATUSES` order, ``late`` last."""
        seen = {status for counter in self.status_counts().values() for status in counter}
        return [status for status in (*STATUSES, LATE) if status in seen]

    def chapter_scores(self) -> dict[str, dict[str, tuple[float, float]]]:
        """``scores[notebook][student] = (score, max_score)``, summed over the notebook's exercises."""
        scores: dict[str, dict[str, list[float]]] = defaultdict(dict)
        for row in self.rows:
            got = scores[row.notebook].setdefault(row.student, [0.0, 0.0])
            got[0] += row.score
            got[1] += row.max_score
        return {nb: {s: (v[0], v[1]) for s, v in sorted(own.items())} for nb, own in sorted(scores.items())}

    def messages(self, *, top: int = 3) -> dict[tuple[str, str], list[tuple[str, int]]]:
        """Per exercise, the checker messages of the students who did not pass, most common first."""
        found: dict[tuple[str, str], Counter] = {key: Counter() for key in self.exercises()}
        for row in self.rows:
            if row.status != "passed" and row.feedback:
                found[row.notebook, row.exercise][row.feedback] += 1
        return {
            key: sorted(counter.items(), key=lambda item: (-item[1], item[0]))[:top]
            for key, counter in found.items()
        }

    def not_attempted(self) -> dict[str, list[str]]:
        """Per notebook, the students with no exercise attempted there (all ``not attempted``/``missing``)."""
        statuses: dict[tuple[str, str], set[str]] = defaultdict(set)
        for row in self.rows:
            statuses[row.notebook, row.student].add(row.status)
        out: dict[str, list[str]] = {notebook: [] for notebook in self.notebooks}
        for (notebook, student), seen in sorted(statuses.items()):
            if seen <= {"not attempted", "missing"}:
                out[notebook].append(student)
        return out


def read_grades(path) -> list[Row]:
    """Read ``grades.csv`` as ``lecture12 grade`` writes it; a bad line is a :class:`ReportError`."""
    path = Path(path)
    if not path.is_file():
        raise ReportError(
            f"GRADED_OUT: {path} is missing (run `lecture12 grade SUBMISSIONS --out DIR` first)"
        )
    rows = []
    # a name that is not UTF-8 keeps its bytes as \xNN escapes (untrusted.valid_utf8's form)
    with open(path, newline="", encoding="utf-8", errors="backslashreplace") as handle:
        reader = csv.reader(handle)
        header = next(reader, None)
        columns = tuple(header or ())
        if columns not in (COLUMNS, COLUMNS[:-1]):  # the last, grader_error, is new: older runs lack it
            raise ReportError(f"{path}: line 1 must be the header {','.join(COLUMNS)}, got {header!r}")
        for number, values in enumerate(reader, start=2):
            if len(values) != len(columns):
                raise ReportError(f"{path}: line {number} has {len(values)} fields, expected {len(columns)}")
            data = dict(zip(columns, values, strict=True))
            if data.setdefault("grader_error", "0") not in ("0", "1"):
                raise ReportError(f"{path}: line {number}: grader_error must be 0 or 1")
            data["grader_error"] = data["grader_error"] == "1"
            try:
                score, max_score = float(data["score"]), float(data["max_score"])
            except ValueError:
                raise ReportError(f"{path}: line {number}: score/max_score must be numbers") from None
            if data["status"] not in STATUSES:
                raise ReportError(
                    f"{path}: line {number}: status {data['status']!r} is not one of {', '.join(STATUSES)}"
                )
            rows.append(Row(**{**data, "score": score, "max_score": max_score}))
    return rows


def read_tests(folder: Path) -> tuple[list, list[str]]:
    """Read one student's ``results.json``: its list of tests (each as written) and the problems.

    The file is opened without following a link, its size checked against :data:`RESULTS_LIMIT` before
    it is read; a missing, oversized or unparsable file gives no tests and says so in the problems.
    """
    path = Path(folder) / RESULTS_FILE
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as error:
        return [], [f"{RESULTS_FILE}: cannot be read ({error.strerror})"]
    with os.fdopen(fd, "rb") as handle:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            return [], [f"{RESULTS_FILE}: not a regular file"]
        if info.st_size > RESULTS_LIMIT:
            return [], [f"{RESULTS_FILE}: {info.st_size} bytes, over the limit of {RESULTS_LIMIT}"]
        data = handle.read(RESULTS_LIMIT + 1)
    try:
        tests = json.loads(data.decode("utf-8"))["tests"]
        if not isinstance(tests, list):
            raise TypeError("'tests' is not a list")
    except (ValueError, KeyError, TypeError) as error:
        return [], [f"{RESULTS_FILE}: not the grader's results ({printable(error, 200)})"]
    return tests, []


def read_reviewed(graded_out, rows) -> list[Reviewed]:
    """Return the reviewed exercises of ``rows``: their ``results.json`` test holds a ``graded_score``.

    Only an entry that matches its ``grades.csv`` row (same score, status) and is well formed counts.
    """
    by_student: dict[str, list[Row]] = defaultdict(list)
    for row in rows:
        by_student[row.student].append(row)
    reviewed = []
    for student, own in by_student.items():
        tests, _ = read_tests(Path(graded_out) / student)
        found = {}
        for test in tests:
            extra = test.get("extra_data") if isinstance(test, dict) else None
            if isinstance(extra, dict) and isinstance(extra.get("graded_score"), int | float):
                found[extra.get("notebook"), extra.get("exercise")] = (extra, test.get("score"))
        for row in own:
            extra, score = found.get((row.notebook, row.exercise), ({}, None))
            comment = extra.get("comment", "")
            same = isinstance(score, int | float) and math.isclose(score, row.score, rel_tol=1e-5)
            if same and extra.get("status") == row.status and isinstance(comment, str):
                graded = float(extra["graded_score"])
                reviewed.append(
                    Reviewed(student, row.notebook, row.exercise, graded, row.score, row.max_score, comment)
                )
    return reviewed


def _read_manifest(collection: Path) -> dict:
    path = collection / "manifest.json"
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ReportError(f"--collection: {path} is missing (made by `lecture12 collect`)") from None
    except json.JSONDecodeError as error:
        raise ReportError(f"--collection: {path} is not JSON: {error}") from None


def load_class(graded_out, *, collection=None, quiz_records=()) -> ClassData:
    """Read a graded class for the report.

    Parameters
    ----------
    graded_out : path
        The folder ``lecture12 grade`` wrote (``grades.csv``).
    collection : path, optional
        The folder ``lecture12 collect`` wrote: its manifest says who was late, and each student's
        snapshot may hold a ``quiz-records.jsonl`` (self-checks, read up to
        :data:`lecture12.report._quiz.STUDENT_FILE_LIMIT` bytes).
    quiz_records : iterable of path
        Quiz-record files kept by the hub's service (trusted). For a student named in them, the copy in
        the student's own folder is not read.

    A bad quiz-record line is skipped, named in :attr:`ClassData.problems` and counted in
    :attr:`ClassData.skipped`.

    Raises
    ------
    ReportError
        If ``grades.csv`` or the manifest is missing or malformed, or a hub records file cannot be read.
    """
    data = ClassData(read_grades(Path(graded_out) / "grades.csv"))
    data.reviewed = read_reviewed(graded_out, data.rows)
    for path in quiz_records:
        try:
            log = read_quiz_file(path)
        except OSError as error:
            raise ReportError(f"--quiz-records: cannot read {path}: {error.strerror or error}") from None
        data.quiz += log.checks
        data.reveals += log.reveals
        data.problems += log.problems
        data.skipped["hub"] += log.skipped
    trusted_students = {record.student for record in (*data.quiz, *data.reveals)}
    if collection is not None:
        collection = Path(collection)
        manifest = _read_manifest(collection)
        for student, entry in sorted(manifest.get("students", {}).items()):
            late = {Path(name).name for name in entry.get("late", ()) if name.endswith(".ipynb")}
            if late:
                data.late[student] = late
            folder = entry.get("graded_folder")
            if student in trusted_students or not folder:
                continue
            path = collection / folder / QUIZ_FILE
            try:
                log = read_quiz_file(path, student=student, limit=STUDENT_FILE_LIMIT)
            except FileNotFoundError:
                continue
            except OSError as error:
                data.problems.append(f"{path}: not read ({error.strerror or error})")
                continue
            data.self_checks += log.checks
            data.problems += log.problems
            data.skipped["self-check"] += log.skipped
            data.skipped["unread"] += log.unread
            data.skipped["unread lines"] += log.unread_lines
    return data
