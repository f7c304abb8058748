"""One exercise's child in a grading sandbox: the limits, the student's cells, then the calls.

Forked by :mod:`l12sandbox.worker` for each exercise. Before any student code: only its job pipe (fd 0),
result pipe (fd 1) and denial pipe (fd 3) stay open (fd 2 is /dev/null), limits on CPU seconds, memory,
processes and file size are set, and ``print`` goes to a capped counter. It runs the course's import cell
and the solution cells, answers the job once, then each call the trusted grader sends (the arguments as
plain data, :mod:`l12sandbox.plain`) with the plain-data result, every reply carrying the job's id.
"""

from __future__ import annotations

import os
import signal
import sys

from . import plain
from .protocol import JOB_FD, RESULT_FD, Job, ProtocolError, read_message, write_message

#: bytes a solution may print before it is stopped
OUTPUT_LIMIT = 1 << 20


class OutputLimit(BaseException):
    """The solution printed more than :data:`OUTPUT_LIMIT` bytes."""


class _Capped:
    """A text stream that counts what the solution prints and stops it past the limit."""

    def __init__(self):
        self.written = 0

    def write(self, text) -> int:
        size = len(text) if isinstance(text, str | bytes) else 0
        self.written += size
        if self.written > OUTPUT_LIMIT:
            raise OutputLimit
        return size

    def flush(self) -> None:
        pass

    def isatty(self) -> bool:
        return False


def _text(error: BaseException) -> str:
    try:
        return str(error)[:2000]
    except BaseException:  # noqa: BLE001 - a student's __str__ may raise anything
        return "<unprintable>"


def _describe(error: BaseException) -> str:
    if isinstance(error, SystemExit):
        return "your code called sys.exit(), which ends the notebook's kernel"
    if isinstance(error, KeyboardInterrupt):
        return "your code raised KeyboardInterrupt"
    if isinstance(error, OutputLimit):
        return f"your code printed more than {OUTPUT_LIMIT // 1024} KiB"
    if isinstance(error, MemoryError):
        return "your code ran out of memory (the memory limit)"
    if isinstance(error, RecursionError):
        return "your code recursed too deep (RecursionError: maximum recursion depth exceeded)"
    return f"{type(error).__name__}: {_text(error)}"


def _student_line(error: BaseException, labels: set[str]) -> str:
    import traceback

    frames = [f for f in traceback.extract_tb(error.__traceback__) if f.filename in labels]
    return f" (line {frames[-1].lineno} of your solution cell)" if frames else ""


def _limits(job: Job) -> None:
    import resource

    with open("/proc/self/status") as status:
        size = next(int(line.split()[1]) * 1024 for line in status if line.startswith("VmSize:"))
    memory = size + job.memory
    resource.setrlimit(resource.RLIMIT_AS, (memory, memory))
    resource.setrlimit(resource.RLIMIT_CPU, (job.cpu, job.cpu + 1))
    resource.setrlimit(resource.RLIMIT_NPROC, (job.processes, job.processes))
    resource.setrlimit(resource.RLIMIT_FSIZE, (job.file_size, job.file_size))
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # an oversized write fails instead of killing


def child() -> None:
    """Run one exercise (see the module docstring); never returns."""
    status = 0
    try:
        _child(JOB_FD, RESULT_FD)
    except BaseException:  # noqa: BLE001 - the grader sees the pipe close and the exit status
        status = 70
    os._exit(status)


def _child(job_fd: int, result_fd: int) -> None:
    message = read_message(job_fd)
    if message is None:
        return
    job = Job.from_message(message)
    _limits(job)
    capped = _Capped()
    sys.stdout = sys.stderr = sys.__stdout__ = sys.__stderr__ = capped
    namespace = {"__name__": "__main__"}
    labels = {label for label, _ in job.cells}
    error = None
    try:
        exec(compile(job.setup, "<import cell>", "exec"), namespace)  # noqa: S102
        for label, source in job.cells:
            exec(compile(source, label, "exec"), namespace)  # noqa: S102 - the student's cell, sandboxed
    except SyntaxError as failure:
        error = f"your solution cell has a syntax error on line {failure.lineno}: {failure.msg}"
    except Exception as failure:  # noqa: BLE001 - the student's bug
        error = f"your solution cell raised {_describe(failure)}{_student_line(failure, labels)}"
    except BaseException as failure:  # noqa: BLE001 - sys.exit, KeyboardInterrupt, the output limit
        error = _describe(failure)
    fn = namespace.get(job.function)
    if error is None and job.function not in namespace:
        error = f"your solution cell does not define {job.function}()"
    answer = {"id": job.id, "error": error, "callable": callable(fn)}
    if error is None and not callable(fn):
        answer["value"] = plain.encode(fn)
    write_message(result_fd, answer)
    from .ahead import run_ahead

    while True:
        try:
            message = read_message(job_fd)
        except ProtocolError:
            return
        if type(message) is not dict or message.get("id") != job.id:
            return
        if "ahead" in message:
            reply = {"ahead": run_ahead(fn, plain.decode(message["ahead"]), labels)}
            last = reply["ahead"] and reply["ahead"]["last"]
            fatal = isinstance(last, dict) and last.get("fatal") is True
        elif "call" in message:
            reply = _answer(fn, plain.decode(message["call"]), plain.decode(message["kwargs"]), labels)
            fatal = reply.get("fatal") is True
        else:
            return
        reply["id"] = job.id
        reply["printed"] = capped.written
        write_message(result_fd, reply)
        if fatal:
            return


def _raised(failure: BaseException, labels: set[str]) -> dict:
    """Return what a call raised, as the grader reads it (``fatal``: the child ends, as a kernel would)."""
    message = _describe(failure) if not isinstance(failure, Exception) else _text(failure)
    return {
        "raised": type(failure).__name__[:80],
        "message": message + _student_line(failure, labels),
        "fatal": not isinstance(failure, Exception) or isinstance(failure, MemoryError | RecursionError),
    }


def _answer(fn, args, kwargs, labels: set[str]) -> dict:
    """One call of the student's function: ``{"returned": plain data}`` or what it raised."""
    try:
        return {"returned": plain.encode(fn(*args, **kwargs))}
    except BaseException as failure:  # noqa: BLE001 - reported to the checker as what was raised
        return _raised(failure, labels)
