"""The quiz records the class report reads: the hub's service's (trusted) and each student's own file.

A line that is not a valid record is skipped and counted, never fatal: the first few of a file are named
(file, line, what is wrong, capped), the rest counted in one line. A student's own file is read up to
:data:`STUDENT_FILE_LIMIT` bytes and :data:`BAD_LINES_READ` bad lines: what is past either is counted, not
read, so a file of junk costs the report a bounded amount of time, memory and page.
"""

from __future__ import annotations

import json
import os
import stat
from dataclasses import dataclass, field
from datetime import datetime

from lecture12 import _quizbank, untrusted
from lecture12.quizrecords import QuizRecord, QuizRecordError, RevealRecord, parse_line, split_lines

__all__ = [
    "BAD_LINES_READ",
    "PROBLEMS_PER_FILE",
    "STUDENT_FILE_LIMIT",
    "QuizLog",
    "file_question",
    "parse_quiz_records",
    "read_quiz_file",
]

#: bytes read of one student's own quiz-records.jsonl (a whole course of honest checks is about 40 kB)
STUDENT_FILE_LIMIT = 1 << 20
#: bad lines of one file named one by one on the page; the rest are counted in one line
PROBLEMS_PER_FILE = 10
#: bad lines after which the rest of a student's file is counted, not read (an honest file has none)
BAD_LINES_READ = 100
#: characters of one problem's message kept
_MESSAGE = 300


@dataclass
class QuizLog:
    """What one quiz-records file gave: its records, and what was skipped.

    Attributes
    ----------
    checks : list of QuizRecord
        The valid checks.
    reveals : list of RevealRecord
        The answers the hub's service showed (only its own file may hold them).
    problems : list of str
        At most :data:`PROBLEMS_PER_FILE` bad lines named, then one line counting the rest, and one
        saying how many bytes were not read.
    skipped : int
        Every bad line, named or not.
    unread : int
        Bytes past the cap, not read.
    unread_lines : int
        Lines after the last bad line a student's file may have, not read.
    """

    checks: list[QuizRecord] = field(default_factory=list)
    reveals: list[RevealRecord] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)
    skipped: int = 0
    unread: int = 0
    unread_lines: int = 0


_QUESTIONS: dict[int, list[dict]] = {}


def _file_questions(chapter: int) -> list[dict]:
    """Return the chapter's questions in file order (the quiz bank validates the file first)."""
    if chapter not in _QUESTIONS:
        _quizbank.load(chapter)  # validates the file
        path = _quizbank.QUIZ_DIR / f"chapter_{chapter:02d}.json"
        _QUESTIONS[chapter] = json.loads(path.read_text(encoding="utf-8"))["questions"]
    return _QUESTIONS[chapter]


def file_question(chapter: int, question: int) -> dict:
    """One question of a chapter's quiz file, choices in file order: ``question``, ``choices``, ``answer``."""
    return _file_questions(chapter)[question]


def _check_record(record):
    """Return ``record`` if its time is real and its indices exist in the quiz bank, else raise."""
    try:
        datetime.fromisoformat(record.time.replace("Z", "+00:00"))
    except ValueError:
        raise ValueError(f"field 'time' is not a real date and time: {record.time!r}") from None
    if record.chapter not in _quizbank.CHAPTERS:
        raise ValueError(f"field 'chapter' must be 0..9, got {record.chapter}")
    questions = _file_questions(record.chapter)
    if not 0 <= record.question < len(questions):
        raise ValueError(
            f"field 'question' must be 0..{len(questions) - 1} for chapter {record.chapter}, "
            f"got {record.question}"
        )
    if isinstance(record, RevealRecord):
        return record
    if not 0 <= record.choice < _quizbank.N_CHOICES:
        raise ValueError(f"field 'choice' must be 0..{_quizbank.N_CHOICES - 1}, got {record.choice}")
    right = questions[record.question]["answer"]
    if record.correct != (record.choice == right):
        raise ValueError(
            f"field 'correct' is {record.correct} but choice {record.choice} is "
            f"{'not ' * (record.choice != right)}the answer"
        )
    return record


def _parse(data: bytes, source: str, student: str | None, give_up: int | None = None) -> QuizLog:
    log = QuizLog()
    lines = list(split_lines(data))
    for index, (number, line) in enumerate(lines):
        try:
            record = _check_record(parse_line(line))
            if student is not None and isinstance(record, RevealRecord):
                raise ValueError(
                    "a reveal record in a student's own file (only the hub's service writes them)"
                )
            if student is not None and record.student != student:
                raise ValueError(f"names student {record.student!r} in {student!r}'s own folder")
        except (QuizRecordError, ValueError) as error:
            log.skipped += 1
            if log.skipped <= PROBLEMS_PER_FILE:
                log.problems.append(f"{source}: line {number}: {untrusted.cap(error, _MESSAGE)}")
            if log.skipped == give_up and index + 1 < len(lines):
                log.unread_lines = len(lines) - index - 1
                break
            continue
        (log.reveals if isinstance(record, RevealRecord) else log.checks).append(record)
    if log.skipped > PROBLEMS_PER_FILE:
        log.problems.append(f"{source}: {log.skipped - PROBLEMS_PER_FILE} more bad lines skipped, not listed")
    if log.unread_lines:
        log.problems.append(
            f"{source}: the {log.unread_lines} lines after bad line {give_up} not read (a student's file is "
            f"read until {give_up} bad lines)"
        )
    return log


def parse_quiz_records(text, source: str, *, student: str | None = None):
    """Check every line of a quiz-records file; return ``(records, problems)``.

    Parameters
    ----------
    text : str or bytes
        The file's content, one JSON object a line (blank lines are skipped), split on LF only.
    source : str
        The file's name, for the messages.
    student : str, optional
        When the file comes from a student's own folder: the only student its records may name.

    Returns
    -------
    records : list of QuizRecord
        The checks (a reveal record of the hub's service is left out).
    problems : list of str
        The first :data:`PROBLEMS_PER_FILE` bad lines, each naming ``source``, the line and what is wrong,
        then one line counting the rest.
    """
    data = text.encode("utf-8", "surrogateescape") if isinstance(text, str) else bytes(text)
    log = _parse(data, source, student)
    return log.checks, log.problems


def read_quiz_file(path, *, student: str | None = None, limit: int | None = None) -> QuizLog:
    """Read one quiz-records file, at most ``limit`` bytes of it (whole lines), never through a link.

    Parameters
    ----------
    path : path
        The file.
    student : str, optional
        A student's own file: the only student its records may name (and it holds no reveal).
    limit : int, optional
        Bytes read at most (None: all); what is past the last whole line within it is counted.

    A student's file is read until :data:`BAD_LINES_READ` bad lines; the lines after are counted.

    Raises
    ------
    OSError
        If the file cannot be opened or is not a regular file (a FIFO, a device, a link).
    """
    source = untrusted.printable(path)
    fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
    with open(fd, "rb") as handle:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise OSError(f"{source} is not a regular file")
        data = handle.read() if limit is None else handle.read(limit + 1)
    unread = 0
    if limit is not None and len(data) > limit:
        data = data[: data.rfind(b"\n", 0, limit) + 1]
        unread = max(info.st_size, limit + 1) - len(data)
    log = _parse(data, source, student, BAD_LINES_READ if student is not None else None)
    if unread:
        log.unread = unread
        log.problems.append(
            f"{source}: {unread} bytes past the first {len(data)} not read (at most {limit} bytes are read "
            "of a student's file)"
        )
    return log
