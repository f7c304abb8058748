"""The messages between the trusted grader and a grading sandbox, and the one error for a bad one.

Both sides import this module (and :mod:`l12sandbox.plain`), and nothing else of each other. A message is
length-prefixed JSON; every field the other side sent is checked here before it is used, and anything
malformed, oversized or out of turn raises :class:`ProtocolError`, which ends that exercise only.

- To the worker, over its control socket: ``{"id": n, "wall": seconds}`` with three fds (the child's job
  pipe, its result pipe, its denial pipe), or ``kill n``; it answers ``{"ready": true}`` once, then one
  :class:`Report` per exercise.
- To the child, on its job pipe: one :class:`Job`, then calls; on its result pipe it answers the job once
  (``error``/``callable``/``value``) and then each call, every reply carrying the job's ``id``.
- On the denial pipe, the child writes the name of each package function it was refused, at the moment
  of the refusal (a line each); the student's code cannot take back what it wrote there.
"""

from __future__ import annotations

import json
import os
import struct
from dataclasses import asdict, dataclass

__all__ = [
    "FAST_KINDS",
    "READ_LIMIT",
    "RESULT_LIMIT",
    "Job",
    "ProtocolError",
    "Report",
    "read_message",
    "write_message",
]

#: the largest message a child reads (the trusted grader sends its own arguments)
READ_LIMIT = 64 << 20
#: the largest message the trusted grader reads back from a sandbox
RESULT_LIMIT = 32 << 20
#: the answers a closed loop run ahead carries as one float each, by code
FAST_KINDS = ("float", "int", "float64", "array0", "array1", "array11")
#: the fds a child finds its pipes on
JOB_FD, RESULT_FD, DENIAL_FD = 0, 1, 3


class ProtocolError(ValueError):
    """What one side sent is not a valid message (malformed, too large, out of turn, or cut short)."""


def read_message(fd: int, limit: int = READ_LIMIT):
    """One length-prefixed JSON message from ``fd`` (None at end of file before it starts)."""
    head = _read_exactly(fd, 4)
    if head is None:
        return None
    (size,) = struct.unpack("<I", head)
    if size > limit:
        raise ProtocolError(f"a message of {size} bytes exceeds the limit of {limit}")
    body = _read_exactly(fd, size)
    if body is None:
        raise ProtocolError("the message ended before its length")
    try:
        return json.loads(body)
    except (ValueError, RecursionError) as error:
        raise ProtocolError(f"the message is not JSON ({str(error)[:100]})") from None


def _read_exactly(fd: int, size: int) -> bytes | None:
    chunks, left = [], size
    while left:
        chunk = os.read(fd, min(left, 1 << 20))
        if not chunk:
            return None
        chunks.append(chunk)
        left -= len(chunk)
    return b"".join(chunks)


def write_message(fd: int, message) -> None:
    """Write ``message`` as one length-prefixed JSON message."""
    data = json.dumps(message).encode()
    view = memoryview(struct.pack("<I", len(data)) + data)
    while view:
        view = view[os.write(fd, view) :]


def _field(message: dict, name: str, kind, where: str):
    value = message.get(name)
    if type(value) is not kind:
        raise ProtocolError(f"{where}: field {name!r} is not {kind.__name__}")
    return value


@dataclass(frozen=True)
class Job:
    """One exercise for a child: the course's import cell, the student's solution cells, the limits.

    Attributes
    ----------
    id : int
        The exercise's number in this sandbox; every reply carries it.
    setup : str
        The chapter's import cell.
    cells : list of [label, source]
        The student's solution cells, each with the label tracebacks show.
    function : str
        The function the exercise grades.
    cpu, memory, processes, file_size : int
        CPU seconds, bytes beyond the preloaded worker, processes of its uid, bytes of one file.
    """

    id: int
    setup: str
    cells: list
    function: str
    cpu: int
    memory: int
    processes: int
    file_size: int

    def to_message(self) -> dict:
        """Return the job as the child reads it."""
        return asdict(self)

    @classmethod
    def from_message(cls, message) -> Job:
        """Check and rebuild a job (raises :class:`ProtocolError`)."""
        if type(message) is not dict:
            raise ProtocolError("the job is not an object")
        where = "the job"
        cells = _field(message, "cells", list, where)
        if not all(type(c) is list and len(c) == 2 and all(type(p) is str for p in c) for c in cells):
            raise ProtocolError("the job: cells are not [label, source] pairs")
        return cls(
            id=_field(message, "id", int, where),
            setup=_field(message, "setup", str, where),
            cells=cells,
            function=_field(message, "function", str, where),
            **{
                name: _field(message, name, int, where)
                for name in ("cpu", "memory", "processes", "file_size")
            },
        )


@dataclass(frozen=True)
class Report:
    """How one exercise's child ended, as the worker saw it.

    Attributes
    ----------
    id : int
        The exercise it reports on.
    status : int
        ``wait4``'s status of the child.
    wall : bool
        Whether the worker's wall-clock backstop stopped it.
    cpu : float
        CPU seconds of the child (user + system).
    seconds : float
        Wall-clock seconds from the fork to the end.
    """

    id: int
    status: int
    wall: bool
    cpu: float
    seconds: float

    def to_line(self) -> bytes:
        """Return the report as one line of JSON."""
        return json.dumps(asdict(self)).encode() + b"\n"

    @classmethod
    def from_message(cls, message, expected_id: int) -> Report:
        """Check a report for exercise ``expected_id`` (raises :class:`ProtocolError`)."""
        if type(message) is not dict:
            raise ProtocolError("the report is not an object")
        where = "the report"
        report = cls(
            id=_field(message, "id", int, where),
            status=_field(message, "status", int, where),
            wall=_field(message, "wall", bool, where),
            cpu=float(_field(message, "cpu", float, where)),
            seconds=float(_field(message, "seconds", float, where)),
        )
        if report.id != expected_id:
            raise ProtocolError(f"the report is for exercise {report.id}, not {expected_id}")
        return report
