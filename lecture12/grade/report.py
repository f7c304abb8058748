"""What a grading run writes: ``grades.csv``, per student ``feedback.md`` and Gradescope ``results.json``.

Every string in a row may be a student's (a folder name, an exception's text, whatever their sandbox sent),
so each is made valid UTF-8 and capped before any writer sees it (:func:`safe_row`), and escaped for the
format it lands in with :mod:`lecture12.untrusted`: a ``grades.csv`` cell cannot start a formula, a
``feedback.md`` message is a fence no content can close, a name is inline text with every markup
character escaped. A row that cannot be made safe becomes an ``error`` row that says so, and one
student's files that cannot be written leave the others' written: the writer returns what failed. A row's
case groups (partial credit) are the grader's own data, checked too: a ``feedback.md`` section lists each
with its points above the message, and ``results.json`` has them in the test's ``extra_data``.

An exercise the instructor reviewed (``lecture12 review``, :mod:`lecture12.review`) carries a
:class:`Review`: its row holds the instructor's score, and the files say what the grader gave and the
instructor's comment (``results.json`` keeps both as data, so the gradebook can be written again from it).

The folder and its files are the instructor's alone: created 0700 and 0600, and an existing folder that
others can read or enter is refused unless the caller allows it.
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import os
import re
import stat
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from lecture12.grade.engine import Row
from lecture12.grade.exercises import GroupScore
from lecture12.grade.inputs import GradeError
from lecture12.grade.verdict import STATUSES
from lecture12.untrusted import MESSAGE_LIMIT, cap, csv_cell, markdown_block, markdown_inline, printable

__all__ = [
    "COLUMNS",
    "NAME_LIMIT",
    "Review",
    "check_outdir",
    "gradebook_names",
    "safe_row",
    "student_key",
    "summary",
    "write_reports",
]

COLUMNS = ("student", "notebook", "exercise", "score", "max_score", "status", "feedback", "grader_error")
#: characters of a student, notebook or exercise name in the gradebook (a file name has at most 255 bytes)
NAME_LIMIT = 120
#: case groups of one exercise kept in a row
GROUP_LIMIT = 16
#: memory addresses in a repr differ between runs; the gradebook must not
_ADDRESS = re.compile(r"0x[0-9a-fA-F]{6,}")


@dataclass(frozen=True)
class Review:
    """The instructor's review of one exercise: the score the grader gave and the instructor's comment.

    The reviewed score is the row's own ``score``; ``graded_score`` is what the grader gave.
    """

    graded_score: float
    comment: str = ""


def _clean(text: str) -> str:
    return _ADDRESS.sub("0x...", text)


def _first_line(text: str) -> str:
    return next((line.strip() for line in text.splitlines() if line.strip()), "")


def _number(value) -> float:
    number = float(value)
    if not math.isfinite(number):
        raise ValueError(f"a score must be finite, got {number!r}")
    return number


def student_key(row) -> str:
    """Return the student a row belongs to as an exact str (a student's str subclass is copied)."""
    try:
        student = row.student
        return str.__str__(student) if isinstance(student, str) else cap(student, 4 * NAME_LIMIT)
    except Exception:  # noqa: BLE001 - a row the grader cannot read is still some student's
        return "<unreadable>"


def safe_row(row, *, student: str | None = None) -> Row:
    """Return ``row`` with exact, valid and capped fields: names one line, the message capped.

    A status outside :data:`lecture12.grade.STATUSES` or a field that cannot be read (a student's str
    subclass, a lone surrogate, a score that is not a number) never reaches a writer: such a row becomes
    ``error`` with a message saying the grader could not write it. ``student`` replaces the row's name
    (the gradebook's name for that student, see :func:`gradebook_names`).
    """
    name = printable(student_key(row), NAME_LIMIT) if student is None else student
    try:
        status = cap(row.status, 40)
        if status not in STATUSES:
            raise ValueError(f"status {printable(status, 40)!r} is not one of {', '.join(STATUSES)}")
        return Row(
            name,
            printable(row.notebook, NAME_LIMIT),
            printable(row.exercise, NAME_LIMIT),
            _number(row.score),
            _number(row.max_score),
            status,
            _clean(cap(row.feedback, MESSAGE_LIMIT)),
            getattr(row, "grader_error", False) is True,
            _safe_groups(getattr(row, "groups", ())),
        )
    except Exception as error:  # noqa: BLE001 - whatever the row holds, the gradebook is written
        fields = []
        for attribute in ("notebook", "exercise"):
            try:
                fields.append(printable(getattr(row, attribute), NAME_LIMIT))
            except Exception:  # noqa: BLE001
                fields.append("?")
        try:
            max_score = _number(row.max_score)
        except Exception:  # noqa: BLE001
            max_score = 0.0
        return Row(
            name,
            *fields,
            0.0,
            max_score,
            "error",
            f"grader error: this result could not be written ({type(error).__name__})",
            True,
        )


def _safe_groups(groups) -> tuple[GroupScore, ...]:
    """Return a row's case groups as exact :class:`GroupScore` values (names one line, numbers finite)."""
    if not isinstance(groups, tuple | list) or len(groups) > GROUP_LIMIT:
        raise ValueError(f"a row's groups must be a tuple of at most {GROUP_LIMIT} GroupScore")
    safe = []
    for group in groups:
        if type(group) is not GroupScore:
            raise ValueError("a row's groups must be GroupScore values")
        score, max_score = _number(group.score), _number(group.max_score)
        name, what = printable(group.name, NAME_LIMIT), printable(group.what, NAME_LIMIT)
        safe.append(GroupScore(name, what, group.passed is True, score, max_score))
    return tuple(safe)


def gradebook_names(students) -> dict[str, str]:
    """Each student's name in the gradebook: one line, a safe ``grades.csv`` cell and file name, unique.

    The same name is the ``grades.csv`` cell, the folder in OUTDIR and the ``feedback.md`` title, so
    ``lecture12 report`` and ``lecture12 return`` find a student's files from the gradebook. A name with
    control characters or bytes that are not UTF-8 is shown escaped (:func:`lecture12.untrusted.printable`);
    one that is not a usable file name, or that two students would share, gets a digest of the original.
    """
    names: dict[str, str] = {}
    taken: set[str] = set()
    for student in dict.fromkeys(students):
        name = csv_cell(printable(student, NAME_LIMIT), 2 * NAME_LIMIT)
        if name in ("", ".", "..") or "/" in name or len(name.encode("utf-8")) > 200 or name in taken:
            digest = hashlib.sha256(student.encode("utf-8", "surrogatepass")).hexdigest()[:12]
            name = f"{name.replace('/', '_')[:60]}~{digest}"
        taken.add(name)
        names[student] = name
    return names


def check_outdir(outdir, *, allow_shared: bool = False) -> Path:
    """Return ``outdir`` as a path the gradebook may go to, or raise if others could read it there.

    Raises
    ------
    GradeError
        If ``outdir`` exists and is not a folder, or is a folder that its group or others can read or
        enter (``lecture12 grade --allow-shared-out`` allows that).
    """
    out = Path(outdir)
    try:
        info = out.lstat()
    except FileNotFoundError:
        return out
    if stat.S_ISLNK(info.st_mode) and out.is_dir():
        info = out.stat()
    if not stat.S_ISDIR(info.st_mode):
        raise GradeError(f"OUTDIR {str(outdir)!r} exists and is not a folder")
    if info.st_mode & 0o077 and not allow_shared:
        raise GradeError(
            f"OUTDIR {str(outdir)!r} is a folder others can read (mode {stat.S_IMODE(info.st_mode):04o}); "
            "the gradebook is the instructor's alone: use a new folder (it is made 0700), chmod 700 it, or "
            "pass --allow-shared-out"
        )
    return out


def _private_file(path: Path, text: str) -> None:
    """Write ``text`` to a new or existing regular file at ``path``, mode 0600, never through a link."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_NOFOLLOW | os.O_CLOEXEC, 0o600)
    with os.fdopen(fd, "w", encoding="utf-8", newline="") as handle:
        os.fchmod(fd, 0o600)
        handle.write(text)


def write_reports(
    outdir,
    rows,
    *,
    allow_shared: bool = False,
    problems: list | None = None,
    named: bool = False,
    reviews: dict | None = None,
) -> list[Path]:
    """Write the gradebook and the per-student files for ``rows`` into ``outdir``; return the paths.

    Parameters
    ----------
    outdir : path
        The folder (made 0700 with its parents if missing; see :func:`check_outdir`).
    rows : iterable of Row
        Each goes through :func:`safe_row` first.
    allow_shared : bool
        Write into an existing folder that others can read.
    problems : list, optional
        Receives a message for each student whose files could not be written (the rest are).
    named : bool
        The rows already carry their gradebook names (a gradebook written again, :mod:`lecture12.review`):
        they are kept as they are, not made gradebook names a second time.
    reviews : dict, optional
        ``reviews[student, notebook, exercise]`` (gradebook names) is that exercise's :class:`Review`.
    """
    out = check_outdir(outdir, allow_shared=allow_shared)
    problems = [] if problems is None else problems
    rows = list(rows)
    names = {key: key for key in map(student_key, rows)} if named else gradebook_names(map(student_key, rows))
    reviews = reviews or {}
    rows = [safe_row(row, student=names[student_key(row)]) for row in rows]
    previous = os.umask(0o077)
    try:
        out.mkdir(mode=0o700, parents=True, exist_ok=True)
        written = [out / "grades.csv"]
        _private_file(written[0], _grades_csv(rows, reviews))
        by_student: dict[str, list[Row]] = {}
        for row in rows:
            by_student.setdefault(row.student, []).append(row)
        for student, own in by_student.items():
            folder = out / student
            try:
                folder.mkdir(mode=0o700, exist_ok=True)
                if not stat.S_ISDIR(folder.lstat().st_mode):
                    raise OSError(f"{folder.name} is not a folder (a link?)")
                os.chmod(folder, 0o700)
                feedback, results = _feedback_md(student, own, reviews), _results(own, reviews)
                _private_file(folder / "feedback.md", feedback)
                _private_file(folder / "results.json", results)
            except (OSError, ValueError) as error:
                problems.append(f"{folder}: not written ({type(error).__name__}: {error})")
                continue
            written += [folder / "feedback.md", folder / "results.json"]
    finally:
        os.umask(previous)
    return written


def _review(reviews: dict, row: Row) -> Review | None:
    return reviews.get((row.student, row.notebook, row.exercise))


def _grades_csv(rows: list[Row], reviews: dict) -> str:
    """``grades.csv``: one row per exercise, every cell escaped, the feedback's first line only.

    A reviewed exercise's feedback cell is the instructor's comment (its first line), when there is one.
    """
    from io import StringIO

    buffer = StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(COLUMNS)
    for row in rows:
        review = _review(reviews, row)
        said = f"instructor: {_first_line(review.comment)}" if review and review.comment else None
        writer.writerow(
            [
                csv_cell(row.student, 2 * NAME_LIMIT),
                csv_cell(row.notebook, NAME_LIMIT),
                csv_cell(row.exercise, NAME_LIMIT),
                f"{row.score:g}",
                f"{row.max_score:g}",
                row.status,
                csv_cell(said or _first_line(row.feedback)),
                "1" if row.grader_error else "0",
            ]
        )
    return buffer.getvalue()


def _feedback_md(student: str, own: list[Row], reviews: dict) -> str:
    """One student's ``feedback.md``: headings the grader writes, each message in its own fence."""
    score, total = sum(r.score for r in own), sum(r.max_score for r in own)
    lines = [f"# Feedback for {markdown_inline(student)}", "", f"Score: {score:g} / {total:g}", ""]
    notebook = None
    for row in own:
        if row.notebook != notebook:
            notebook = row.notebook
            lines += [f"## {markdown_inline(notebook)}", ""]
        lines += [
            f"### {markdown_inline(row.exercise)}: {row.status} ({row.score:g} / {row.max_score:g})",
            "",
        ]
        if row.groups:
            lines += [f"- {_group_line(group, markdown_inline)}" for group in row.groups] + [""]
        lines += [markdown_block(row.feedback), ""]
        review = _review(reviews, row)
        if review is not None and review.graded_score != row.score:
            lines += [f"Reviewed by your instructor: the grader gave {review.graded_score:g}.", ""]
        if review is not None and review.comment:
            lines += ["Your instructor's comment:", "", markdown_block(review.comment), ""]
    return "\n".join(lines)


def _group_line(group: GroupScore, escape=str) -> str:
    """One case group's result: ``the notebook's check: passed (0.5 / 0.5)``."""
    verdict = "passed" if group.passed else "failed"
    return f"{escape(group.what)}: {verdict} ({group.score:g} / {group.max_score:g})"


def _results(own: list[Row], reviews: dict) -> str:
    """Gradescope's ``results.json``, each test with lecture12's own fields in ``extra_data``.

    A reviewed test's ``extra_data`` also holds ``graded_score`` (the grader's) and ``comment``.
    """
    tests = []
    for row in own:
        review = _review(reviews, row)
        extra = {
            "notebook": csv_cell(row.notebook, NAME_LIMIT),
            "exercise": csv_cell(row.exercise, NAME_LIMIT),
            "status": row.status,
            "feedback": row.feedback,
            "groups": [
                dict(name=group.name, passed=group.passed, score=group.score, max_score=group.max_score)
                for group in row.groups
            ],
        }
        output = "\n".join([row.status, *map(_group_line, row.groups), row.feedback])
        if review is not None:
            extra.update(graded_score=review.graded_score, comment=review.comment)
            output += f"\n\nYour instructor's comment:\n{review.comment}" if review.comment else ""
        tests.append(
            {
                "name": f"{row.notebook}: {row.exercise}",
                "score": row.score,
                "max_score": row.max_score,
                "status": "passed" if row.status == "passed" else "failed",
                "output": output,
                "extra_data": extra,
            }
        )
    return json.dumps({"score": sum(r.score for r in own), "tests": tests}, indent=1) + "\n"


def summary(rows, seconds: float) -> str:
    """Return the closing summary: students, exercises, time taken and a count per status."""
    students = len({student_key(row) for row in rows})
    rows = [safe_row(row) for row in rows]
    counts = Counter(row.status for row in rows)
    parts = ", ".join(f"{status} {counts[status]}" for status in STATUSES if counts[status])
    text = f"graded {students} students, {len(rows)} exercises in {seconds:.1f} s: {parts or 'nothing'}"
    broken = sum(1 for row in rows if row.grader_error)
    if broken:
        text += f"\n{broken} of the errors are GRADER ERRORS (a bug in a checker, not the students' doing)"
    return text
