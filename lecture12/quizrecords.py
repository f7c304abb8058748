"""Quiz records: one JSON object per answer a student checks, appended to a JSON Lines file.

Every quiz writes one line per Check (with a choice picked)::

    {"student": "ada", "chapter": 3, "question": 0, "choice": 2, "correct": false, "first": true,
     "time": "2026-12-17T13:05:09.123456Z"}

- ``question`` is the 0-based index into the chapter file's ``"questions"`` (author order), ``choice`` the
  0-based index into that question's ``"choices"`` (author order, not the shuffled display order).
- ``first`` is true on the student's first answer to that question; ``time`` is UTC.
- Self-checks (a laptop, Binder, the hub's kernels): the kernel appends to :data:`RECORDS_FILE` in the
  notebook's folder (its cwd), with ``student`` the login name. The student can edit that file: report it
  for teaching, not for marks.

:func:`read_records` reads and validates a file and names the bad line; the class report imports it.
"""

from __future__ import annotations

import json
import re
from dataclasses import asdict, dataclass
from datetime import datetime, timezone
from pathlib import Path

__all__ = ["RECORDS_FILE", "QuizRecord", "QuizRecordError", "append_record", "read_records", "utc_now"]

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
        for name, kind in _FIELDS.items():
            value = getattr(self, name)
            # bool is an int in Python: a count field must not take True, a flag must be a real bool
            if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
                raise QuizRecordError(f"field {name!r} must be {kind.__name__}, got {value!r}")
        if not self.student:
            raise QuizRecordError("field 'student' must not be empty")
        for name in ("chapter", "question", "choice"):
            if getattr(self, name) < 0:
                raise QuizRecordError(f"field {name!r} must be >= 0, got {getattr(self, name)}")
        if not _TIME.match(self.time):
            raise QuizRecordError(
                f"field 'time' must be UTC as YYYY-MM-DDTHH:MM:SS[.ffffff]Z, got {self.time!r}"
            )

    def to_json(self) -> str:
        """Return the record as one line of JSON (no newline)."""
        return json.dumps(asdict(self), ensure_ascii=False, separators=(", ", ": "))

    @classmethod
    def from_dict(cls, data) -> QuizRecord:
        """Build a record from a decoded JSON object, refusing a missing or unknown field.

        Raises
        ------
        QuizRecordError
            Naming the field that is missing, unknown or of the wrong type.
        """
        if not isinstance(data, dict):
            raise QuizRecordError(f"a record must be a JSON object, got {type(data).__name__}")
        missing = [name for name in _FIELDS if name not in data]
        if missing:
            raise QuizRecordError(f"missing field {missing[0]!r}")
        unknown = sorted(set(data) - set(_FIELDS))
        if unknown:
            raise QuizRecordError(f"unknown field {unknown[0]!r}")
        return cls(**data)


def append_record(path, record: QuizRecord) -> None:
    """Append ``record`` as one line to the JSON Lines file ``path`` (made if missing)."""
    with open(path, "a", encoding="utf-8") as handle:
        handle.write(record.to_json() + "\n")


def read_records(path) -> list[QuizRecord]:
    """Read and validate a records file; blank lines are skipped.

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
    for number, line in enumerate(Path(path).read_text(encoding="utf-8").splitlines(), 1):
        if not line.strip():
            continue
        try:
            records.append(QuizRecord.from_dict(json.loads(line)))
        except json.JSONDecodeError as error:
            raise QuizRecordError(f"{path}:{number}: not JSON ({error.msg})") from None
        except (QuizRecordError, TypeError) as error:
            raise QuizRecordError(f"{path}:{number}: {error}") from None
    return records
