"""Quiz records: one JSON object per answer a student checks, appended to a JSON Lines file.

Every quiz writes one line per Check (with a choice picked)::

    {"student": "ada", "chapter": 3, "question": 0, "choice": 2, "correct": false, "first": true,
     "time": "2026-12-17T13:05:09.123456Z"}

- ``question`` is the 0-based index into the chapter file's ``"questions"`` (author order), ``choice`` the
  0-based index into that question's ``"choices"`` (author order, not the shuffled display order).
- ``first`` is true on the student's first answer to that question; ``time`` is UTC.
- The hub's quiz service also writes one line when it shows a student the answer (:class:`RevealRecord`:
  ``student``, ``chapter``, ``question``, ``"revealed": true``, ``time``): no later Check of that question
  is ``first``, and the report counts the answers shown.
- Every line is ASCII (``ensure_ascii``): a user name holding U+2028, NEL or any other line break stays on
  its line. Files are split on the line feed (LF) only, so a line written by an older version that holds
  such a character raw is still one record.
- Self-checks (a laptop, Binder, the hub's kernels): the kernel appends to :data:`RECORDS_FILE` in the
  notebook's folder (its cwd), with ``student`` the login name. The student can edit that file: report it
  for teaching, not for marks.

:func:`read_records` reads and validates a file and names the bad line; :func:`read_log` (the hub's
service) and the class report skip a bad line and say which it was.
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import asdict, dataclass
from datetime import datetime, timezone
from pathlib import Path

__all__ = [
    "RECORDS_FILE",
    "QuizRecord",
    "QuizRecordError",
    "RevealRecord",
    "append_record",
    "parse_line",
    "read_log",
    "read_records",
    "split_lines",
    "utc_now",
]

#: the self-check records' file name, in the notebook's folder
RECORDS_FILE = "quiz-records.jsonl"
_TIME = re.compile(r"^\d{4}-\d{2}-\d{2}T\d{2}:\d{2}:\d{2}(\.\d{1,6})?Z$")
_FIELDS = {
    "student": str,
    "chapter": int,
    "question": int,
    "choice": int,
    "correct": bool,
    "first": bool,
    "time": str,
}


_REVEAL_FIELDS = {"student": str, "chapter": int, "question": int, "revealed": bool, "time": str}


class QuizRecordError(ValueError):
    """A records file has a line that is not a valid record; the message names the file and the line."""


def utc_now() -> str:
    """Return the time now in the records' format, ``YYYY-MM-DDTHH:MM:SS.ffffffZ`` (UTC)."""
    return datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%S.%fZ")


@dataclass(frozen=True)
class QuizRecord:
    """One checked answer (see the module's docstring for the fields' meaning)."""

    student: str
    chapter: int
    question: int
    choice: int
    correct: bool
    first: bool
    time: str

    def __post_init__(self):  # noqa: D105 - the validation of every field
        _check_fields(self, _FIELDS)

    def to_json(self) -> str:
        """Return the record as one line of ASCII JSON (no newline)."""
        return _line(asdict(self))

    @classmethod
    def from_dict(cls, data) -> QuizRecord:
        """Build a record from a decoded JSON object, refusing a missing or unknown field.

        Raises
        ------
        QuizRecordError
            Naming the field that is missing, unknown or of the wrong type.
        """
        return cls(**_known_fields(data, _FIELDS))


@dataclass(frozen=True)
class RevealRecord:
    """The hub's quiz service showed ``student`` the answer to one question ("Show answer")."""

    student: str
    chapter: int
    question: int
    time: str

    def __post_init__(self):  # noqa: D105 - the validation of every field
        _check_fields(self, {name: kind for name, kind in _REVEAL_FIELDS.items() if name != "revealed"})

    def to_json(self) -> str:
        """Return the record as one line of ASCII JSON (no newline), marked ``"revealed": true``."""
        return _line({**asdict(self), "revealed": True})

    @classmethod
    def from_dict(cls, data) -> RevealRecord:
        """Build a reveal record from a decoded JSON object (``"revealed"`` must be ``true``).

        Raises
        ------
        QuizRecordError
            Naming the field that is missing, unknown or of the wrong type.
        """
        fields = _known_fields(data, _REVEAL_FIELDS)
        if fields.pop("revealed") is not True:
            raise QuizRecordError("field 'revealed' must be true")
        return cls(**fields)


def _check_fields(record, fields: dict) -> None:
    for name, kind in fields.items():
        value = getattr(record, name)
        # bool is an int in Python: a count field must not take True, a flag must be a real bool
        if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
            raise QuizRecordError(f"field {name!r} must be {kind.__name__}, got {value!r}")
    if not record.student:
        raise QuizRecordError("field 'student' must not be empty")
    for name in ("chapter", "question", "choice"):
        if name in fields and getattr(record, name) < 0:
            raise QuizRecordError(f"field {name!r} must be >= 0, got {getattr(record, name)}")
    if not _TIME.match(record.time):
        raise QuizRecordError(
            f"field 'time' must be UTC as YYYY-MM-DDTHH:MM:SS[.ffffff]Z, got {record.time!r}"
        )


def _known_fields(data, fields: dict) -> dict:
    if not isinstance(data, dict):
        raise QuizRecordError(f"a record must be a JSON object, got {type(data).__name__}")
    missing = [name for name in fields if name not in data]
    if missing:
        raise QuizRecordError(f"missing field {missing[0]!r}")
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise QuizRecordError(f"unknown field {unknown[0]!r}")
    return dict(data)


def _line(data: dict) -> str:
    return json.dumps(data, ensure_ascii=True, separators=(", ", ": "))


def parse_line(line) -> QuizRecord | RevealRecord:
    """Return the record one line of a records file holds (str, or bytes that must be UTF-8).

    Raises
    ------
    QuizRecordError
        If the line is not UTF-8, not JSON or not a valid record, saying what is wrong.
    """
    if isinstance(line, bytes | bytearray):
        try:
            line = bytes(line).decode("utf-8")
        except UnicodeDecodeError as error:
            raise QuizRecordError(f"not UTF-8 (byte {error.start})") from None
    try:
        data = json.loads(line)
    except json.JSONDecodeError as error:
        raise QuizRecordError(f"not JSON ({error.msg})") from None
    except RecursionError:
        raise QuizRecordError("not JSON (nested too deeply)") from None
    try:
        if isinstance(data, dict) and "revealed" in data:
            return RevealRecord.from_dict(data)
        return QuizRecord.from_dict(data)
    except TypeError as error:
        raise QuizRecordError(str(error)) from None


def split_lines(data: bytes):
    """Yield ``(number, line)`` for each non-blank line of a records file's bytes, split on LF only."""
    for number, line in enumerate(data.split(b"\n"), 1):
        if line.strip():
            yield number, line


def append_record(path, record: QuizRecord | RevealRecord) -> None:
    """Append ``record`` as one line to the JSON Lines file ``path`` (made if missing, mode 0600).

    The line goes out in one ``write`` to a file opened ``O_APPEND``, so two writers never interleave.
    """
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o600)
    try:
        os.write(fd, (record.to_json() + "\n").encode("ascii"))
    finally:
        os.close(fd)


def read_log(path):
    """Read a records file, skipping what is bad; return ``(checks, reveals, problems)``.

    ``problems`` holds one ``(line number, message)`` per line that is not a valid record; the caller says
    where (the hub's service logs them, the report lists them), so one bad line never stops either.

    Raises
    ------
    OSError
        If ``path`` cannot be read.
    """
    checks, reveals, problems = [], [], []
    for number, line in split_lines(Path(path).read_bytes()):
        try:
            record = parse_line(line)
        except QuizRecordError as error:
            problems.append((number, str(error)))
            continue
        (reveals if isinstance(record, RevealRecord) else checks).append(record)
    return checks, reveals, problems


def read_records(path) -> list[QuizRecord]:
    """Read and validate a records file; return its checks (blank lines and reveals are skipped).

    Raises
    ------
    QuizRecordError
        If a line is not JSON or not a valid record, naming ``path:line`` and what is wrong.
    FileNotFoundError
        If ``path`` does not exist.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / RECORDS_FILE
    >>> append_record(path, QuizRecord("ada", 3, 0, 2, False, True, "2026-12-17T13:05:09.123456Z"))
    >>> read_records(path)[0].choice
    2
    """
    records = []
    for number, line in split_lines(Path(path).read_bytes()):
        try:
            record = parse_line(line)
        except QuizRecordError as error:
            raise QuizRecordError(f"{path}:{number}: {error}") from None
        if isinstance(record, QuizRecord):
            records.append(record)
    return records
