"""A graded class under review: the grader's rows, the instructor's overrides, and writing both back.

The grader's side comes from what ``lecture12 grade`` wrote, as data: ``grades.csv`` (the rows, in its
order) and each student's ``results.json`` (the checker's whole message, and, once reviewed, the score
the grader gave). ``feedback.md`` is never read back. The instructor's side is one file in GRADED,
:data:`OVERRIDES_FILE`, mode 0600, replaced whole on every change (a temporary file in the same folder,
``fsync``, ``rename``), so a crash leaves the old file or the new one. After each change the gradebook
(``grades.csv``, every ``feedback.md`` and ``results.json``) is written again from those two.
"""

from __future__ import annotations

import json
import math
import os
import stat
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path

from lecture12.grade import Review, Row, write_reports
from lecture12.report import ReportError, read_grades, read_tests
from lecture12.untrusted import valid_utf8

__all__ = ["COMMENT_LIMIT", "OVERRIDES_FILE", "Gradebook", "Override", "ReviewError"]

#: the instructor's overrides in GRADED
OVERRIDES_FILE = "reviewed.json"
#: characters of one comment at most
COMMENT_LIMIT = 4_000
#: bytes of the overrides file at most (a class of 500 with a long comment on every exercise is under it)
OVERRIDES_LIMIT = 32 << 20
_FORMAT = "lecture12 review overrides"


class ReviewError(ValueError):
    """A graded class cannot be reviewed, or a change is refused; the message names what and why."""


@dataclass(frozen=True)
class Override:
    """The instructor's word on one exercise: a score (None keeps the grader's) and a comment."""

    score: float | None = None
    comment: str = ""


@dataclass(frozen=True)
class Exercise:
    """One exercise of one student as the review page shows it.

    ``row`` is the gradebook's row with the grader's score and the checker's whole message.
    """

    row: Row
    override: Override | None

    @property
    def score(self) -> float:
        """The score that counts: the instructor's if given, else the grader's."""
        given = self.override.score if self.override is not None else None
        return self.row.score if given is None else given


def parse_score(text: str, max_score: float) -> float | None:
    """Return the score typed in the form (None for an empty field), or raise naming the range."""
    text = text.strip()
    if not text:
        return None
    try:
        score = float(text)
    except ValueError:
        raise ReviewError(f"score must be a number from 0 to {max_score:g}, got {text[:40]!r}") from None
    if not math.isfinite(score) or not 0 <= score <= max_score:
        raise ReviewError(f"score must be from 0 to {max_score:g}, got {text[:40]!r}")
    return score


class Gradebook:
    """The graded class in ``folder`` with the instructor's overrides.

    Raises
    ------
    ReviewError
        If ``grades.csv`` is missing or malformed, or the overrides file is not one this command wrote.
    """

    def __init__(self, folder):
        self.folder = Path(folder)
        try:
            graded = read_grades(self.folder / "grades.csv")
        except ReportError as error:
            raise ReviewError(str(error)) from None
        if not graded:
            raise ReviewError(f"GRADED: {self.folder / 'grades.csv'} has no rows")
        self.problems: list[str] = []
        self.exercises: dict[tuple[str, str, str], Row] = {}
        students: dict[str, dict] = {}
        for row in graded:
            if row.student not in students:
                students[row.student] = self._results(row.student)
            found = students[row.student].get((row.notebook, row.exercise))
            feedback, score = row.feedback, row.score
            if found is not None and found[0] == row.status:
                feedback, score = found[1], found[2]
            key = (row.student, row.notebook, row.exercise)
            self.exercises[key] = replace(row, score=score, feedback=feedback)
        self.overrides = self._read_overrides()
        for key in self.overrides:
            if key not in self.exercises:
                self.problems.append(f"{OVERRIDES_FILE}: {key} is not in grades.csv (kept, not applied)")

    @property
    def students(self) -> list[str]:
        """The students in ``grades.csv``'s order."""
        return list(dict.fromkeys(key[0] for key in self.exercises))

    def of(self, student: str) -> list[Exercise]:
        """One student's exercises, in ``grades.csv``'s order."""
        return [
            Exercise(row, self.overrides.get(key)) for key, row in self.exercises.items() if key[0] == student
        ]

    def _results(self, student: str) -> dict[tuple[str, str], tuple[str, str, float]]:
        """``{(notebook, exercise): (status, feedback, graded score)}`` from the student's results.json."""
        tests, problems = read_tests(self.folder / student)
        self.problems += [f"{student}: {problem}" for problem in problems]
        found = {}
        for test in tests:
            extra = test.get("extra_data") if isinstance(test, dict) else None
            if not isinstance(extra, dict):
                continue
            fields = [extra.get(key) for key in ("notebook", "exercise", "status", "feedback")]
            graded = extra.get("graded_score", test.get("score"))
            if all(isinstance(field, str) for field in fields) and isinstance(graded, int | float):
                found[fields[0], fields[1]] = (fields[2], fields[3], float(graded))
        return found

    def _read_overrides(self) -> dict[tuple[str, str, str], Override]:
        path = self.folder / OVERRIDES_FILE
        try:
            fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
        except FileNotFoundError:
            return {}
        except OSError as error:
            raise ReviewError(f"{path}: cannot be read ({error.strerror})") from None
        with os.fdopen(fd, "rb") as handle:
            info = os.fstat(fd)
            if not stat.S_ISREG(info.st_mode) or info.st_size > OVERRIDES_LIMIT:
                raise ReviewError(f"{path}: not a regular file under {OVERRIDES_LIMIT} bytes")
            raw = handle.read(OVERRIDES_LIMIT + 1)
        try:
            data = json.loads(raw.decode("utf-8"))
            if data.get("format") != _FORMAT or not isinstance(data.get("overrides"), list):
                raise ValueError("not this command's overrides")
            overrides = {}
            for entry in data["overrides"]:
                key = tuple(entry[name] for name in ("student", "notebook", "exercise"))
                score, comment = entry["score"], entry["comment"]
                if not all(isinstance(part, str) for part in (*key, comment)):
                    raise ValueError("a name or comment is not text")
                if score is not None and (isinstance(score, bool) or not isinstance(score, int | float)):
                    raise ValueError(f"score {score!r} is not a number")
                overrides[key] = Override(None if score is None else float(score), comment)
        except (ValueError, TypeError, KeyError, AttributeError) as error:
            raise ReviewError(
                f"{path}: not the overrides `lecture12 review` writes ({type(error).__name__}: "
                f"{valid_utf8(str(error))[:200]}); move it away to start the review afresh"
            ) from None
        return overrides

    def change(self, student: str, notebook: str, exercise: str, score: str, comment: str) -> Override | None:
        """Set one exercise's override from the form's text, save it and write the gradebook again.

        An empty score keeps the grader's; an empty score and comment remove the override. Returns the
        override now in force.

        Raises
        ------
        ReviewError
            If the exercise is not in the gradebook, the score is out of its range or the comment too long
            (nothing is changed then), or a student's files could not be written (the override is kept).
        """
        key = (student, notebook, exercise)
        if key not in self.exercises:
            raise ReviewError("no such student and exercise in grades.csv")
        row = self.exercises[key]
        comment = valid_utf8(comment).replace("\r\n", "\n").strip()
        if len(comment) > COMMENT_LIMIT:
            raise ReviewError(f"comment has {len(comment)} characters, more than {COMMENT_LIMIT}")
        override = Override(parse_score(score, row.max_score), comment)
        overrides = dict(self.overrides)
        if override == Override():
            overrides.pop(key, None)
        else:
            overrides[key] = override
        self._save(overrides)
        self.overrides = overrides
        problems = self.write()
        if problems:
            raise ReviewError(f"saved in {OVERRIDES_FILE}, but not written: {'; '.join(problems)[:2000]}")
        return overrides.get(key)

    def _save(self, overrides: dict) -> None:
        entries = [
            {"student": s, "notebook": n, "exercise": e, "score": o.score, "comment": o.comment}
            for (s, n, e), o in overrides.items()
        ]
        text = json.dumps({"format": _FORMAT, "version": 1, "overrides": entries}, indent=1) + "\n"
        fd, temporary = tempfile.mkstemp(prefix=f".{OVERRIDES_FILE}.", dir=self.folder)  # mode 0600
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as handle:
                handle.write(text)
                handle.flush()
                os.fsync(handle.fileno())
            os.replace(temporary, self.folder / OVERRIDES_FILE)
        except BaseException:
            os.unlink(temporary)
            raise
        folder = os.open(self.folder, os.O_RDONLY | os.O_DIRECTORY)
        try:
            os.fsync(folder)
        finally:
            os.close(folder)

    def write(self) -> list[str]:
        """Write grades.csv, each feedback.md and results.json with the overrides; return what failed.

        When GRADED holds a class report (``report.html``), it and its Canvas and Moodle exports are
        written again too.
        """
        rows, reviews = [], {}
        for key, row in self.exercises.items():
            override = self.overrides.get(key)
            if override is None:
                rows.append(row)
                continue
            score = row.score if override.score is None else override.score
            rows.append(replace(row, score=score))
            reviews[key] = Review(row.score, override.comment)
        problems: list[str] = []
        write_reports(self.folder, rows, named=True, reviews=reviews, problems=problems)
        if (self.folder / "report.html").is_file():
            from lecture12.report import build_report

            build_report(self.folder)
        return problems
