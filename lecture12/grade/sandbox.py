"""Run one exercise of one submission in a forked child with limits, and bring back a plain-data report.

The child is forked from the grader, which has already imported the course and run the course's own
import cell, so it starts in milliseconds. In the child, before any student code:

- it gets its own process group (a timeout kills the whole group), stdin/stdout/stderr on ``/dev/null``
  and a ``sys.stdout`` that stops the solution after :data:`OUTPUT_LIMIT` bytes;
- its working directory (and ``TMPDIR``) is a fresh scratch folder; ``RLIMIT_AS`` caps the memory it may
  add to the preloaded grader, ``RLIMIT_CPU`` backs up the wall-clock limit, ``RLIMIT_FSIZE`` caps a file;
- run as root, it drops to the unprivileged user ``nobody``, so the kernel refuses writes outside the
  scratch folder even if the audit hook were bypassed;
- the audit hook of :mod:`lecture12.grade.guard` is installed (it cannot be removed).

Then it runs the solution cells, wraps the function they define in a recorder and runs the course's
checker on it. The report (the recorded calls, the checker's verdict, what the guards saw) is JSON written
to a pipe; the parent trusts none of it blindly (see :mod:`lecture12.grade.replay`).
"""

from __future__ import annotations

import json
import os
import resource
import select
import signal
import sys
import tempfile
import time
from dataclasses import dataclass

from lecture12.grade import guard
from lecture12.grade.plain import digest, encode

__all__ = ["Job", "OUTPUT_LIMIT", "Outcome", "run_job"]

#: bytes a solution may print before it is stopped
OUTPUT_LIMIT = 1 << 20
#: the largest report the parent reads
REPORT_LIMIT = 256 << 20
#: the largest file a solution may write in its scratch folder
FILE_LIMIT = 64 << 20
NOBODY = 65534
#: the delegation profiler watches every call up to this many, then one in this many
PROFILE_EVERY = 64


@dataclass(frozen=True)
class Job:
    """One exercise of one submission: what to run and under which limits.

    Attributes
    ----------
    sources : tuple of (str, str)
        ``(label, source)`` of each solution cell; the label names the cell in tracebacks.
    function : str
        The function the exercise asks for.
    checker : str
        The course checker's name in ``lecture12.checks``.
    timeout : float
        Wall-clock seconds for the cells and the checker together.
    memory : int
        Bytes the child may allocate beyond the preloaded grader.
    protected : tuple of str
        Folders the solution may not read or list (the submissions, the output, the course).
    """

    sources: tuple[tuple[str, str], ...]
    function: str
    checker: str
    timeout: float
    memory: int
    protected: tuple[str, ...]


@dataclass(frozen=True)
class Outcome:
    """How the child ended: its report (None if it wrote none), whether it timed out, its exit status."""

    report: dict | None
    timed_out: bool
    exit_status: int
    elapsed: float
    problem: str = ""


class OutputLimit(BaseException):
    """The solution printed more than :data:`OUTPUT_LIMIT` bytes."""


class Abort(BaseException):
    """Ends the exercise at once: the solution ran out of memory or recursed too deep."""


class _CappedOutput:
    """A write-only text stream that counts what the solution prints and stops it past the limit."""

    def __init__(self, limit: int):
        self.limit = limit
        self.written = 0

    def write(self, text) -> int:
        self.written += len(text) if isinstance(text, str | bytes) else 0
        if self.written > self.limit:
            raise OutputLimit(f"printed more than {self.limit} bytes")
        return len(text) if isinstance(text, str | bytes) else 0

    def flush(self) -> None:
        pass

    def isatty(self) -> bool:
        return False

    def fileno(self) -> int:
        return 1


def _rebuild(record: dict) -> BaseException:
    """Rebuild the exception a recorded call raised from its name and message (see replay)."""
    from lecture12.checks import CheckFailed

    name, message = record["raised"], record["message"]
    if name == "NotImplementedError":
        return NotImplementedError(message)
    if name == "CheckFailed":
        return CheckFailed(message)
    return type(name, (Exception,), {"__module__": "builtins"})(message)


def _text(error: BaseException) -> str:
    try:
        return str(error)[:2000]
    except BaseException:  # noqa: BLE001 - a student's __str__ may raise anything
        return "<unprintable>"


def _describe(error: BaseException) -> str:
    """Say in plain words what an exception that ended the student's code means."""
    if isinstance(error, SystemExit):
        return f"your code called sys.exit({_text(error)}), which ends the notebook's kernel"
    if isinstance(error, KeyboardInterrupt):
        return "your code raised KeyboardInterrupt"
    if isinstance(error, OutputLimit):
        return f"your code printed more than {OUTPUT_LIMIT // 1024} KiB"
    if isinstance(error, MemoryError):
        return "your code ran out of memory (the memory limit)"
    if isinstance(error, RecursionError):
        return "your code recursed too deep (RecursionError: maximum recursion depth exceeded)"
    if isinstance(error, Abort):
        return _text(error)
    return f"{type(error).__name__}: {_text(error)}"


def _child(job: Job, scratch: str, course, out: int) -> dict:
    """Everything the child does; returns the report (the caller writes it to ``out``)."""
    from lecture12.checks._core import CheckFailed, _student_line

    os.setpgid(0, 0)
    devnull = os.open(os.devnull, os.O_RDWR)
    for fd in (0, 1, 2):
        os.dup2(devnull, fd)
    os.chdir(scratch)
    os.environ["TMPDIR"] = scratch
    tempfile.tempdir = scratch
    with open("/proc/self/status") as status:
        size = next(int(line.split()[1]) * 1024 for line in status if line.startswith("VmSize:"))
    resource.setrlimit(resource.RLIMIT_AS, (size + job.memory, size + job.memory))
    cpu = int(job.timeout) + 2
    resource.setrlimit(resource.RLIMIT_CPU, (cpu, cpu))
    resource.setrlimit(resource.RLIMIT_FSIZE, (FILE_LIMIT, FILE_LIMIT))
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # an oversized write fails instead of killing
    if os.geteuid() == 0:
        os.setgroups([])
        os.setgid(NOBODY)
        os.setuid(NOBODY)
    capped = _CappedOutput(OUTPUT_LIMIT)
    sys.stdout = sys.stderr = sys.__stdout__ = sys.__stderr__ = capped
    hook = guard.Hook(scratch, job.protected)
    sys.addaudithook(hook)
    delegation = course.delegations[job.function]
    checker = course.checkers[job.checker]
    namespace = dict(course.templates[job.checker])
    report = {"calls": [], "error": None, "verdict": None, "callable": True, "value": None}

    def student(on: bool) -> None:
        hook.internal = True
        sys.setprofile(delegation.profile if on else None)
        hook.internal = False

    try:
        for label, source in job.sources:
            code = compile(source, label, "exec")
            student(True)
            try:
                exec(code, namespace)  # noqa: S102 - the student's solution cell, in the sandbox
            finally:
                student(False)
    except SyntaxError as error:
        report["error"] = f"your solution cell has a syntax error on line {error.lineno}: {error.msg}"
    except Exception as error:  # noqa: BLE001 - the student's bug
        line = f" (line {error.__traceback__.tb_next.tb_lineno})" if error.__traceback__.tb_next else ""
        report["error"] = f"your solution cell raised {type(error).__name__}: {_text(error)}{line}"
    except BaseException as error:  # noqa: BLE001 - sys.exit, KeyboardInterrupt, the output limit
        report["error"] = _describe(error)
    fn = namespace.get(job.function)
    if report["error"] is None and job.function not in namespace:
        report["error"] = f"your solution cell does not define {job.function}()"
    elif report["error"] is None:
        calls = report["calls"]

        def recorder(*args, **kwargs):
            key = digest(args, kwargs)
            # The profiler watches the first calls and then one in PROFILE_EVERY: a delegating
            # solution calls the library on every call, and a policy called 10 000 times stays cheap.
            watched = len(calls) < PROFILE_EVERY or len(calls) % PROFILE_EVERY == 0
            if watched:
                student(True)
            try:
                value = fn(*args, **kwargs)
            except BaseException as error:
                if watched:
                    student(False)
                if isinstance(error, MemoryError | RecursionError):
                    raise Abort(_describe(error)) from None
                if not isinstance(error, Exception):
                    raise
                record = {"key": key, "raised": type(error).__name__}
                record["message"] = _text(error) + _student_line(error, fn)
                calls.append(record)
                raise _rebuild(record) from None
            if watched:
                student(False)
            calls.append({"key": key, "returned": encode(value)})
            return value

        guard._RECORDER[0] = recorder.__code__
        if not callable(fn):
            report["callable"], report["value"] = False, encode(fn)
        try:
            result = checker(recorder if callable(fn) else fn)
            report["verdict"] = {"passed": True, "text": repr(result)}
        except CheckFailed as failure:
            report["verdict"] = {"passed": False, "text": _text(failure)}
        except Exception as error:  # noqa: BLE001 - a checker the student broke
            report["verdict"] = {"passed": False, "text": f"the checker raised {_describe(error)}"}
        except BaseException as error:  # noqa: BLE001 - sys.exit inside the function, ...
            report["error"] = _describe(error)
    hook.internal = True
    report["changes"] = course.snapshot.changes()
    if report["changes"]:
        course.snapshot.restore()
    report["delegated"] = list(delegation.hits)
    report["violations"] = [list(v) for v in hook.violations]
    report["printed"] = capped.written
    return report


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view) :]


#: on a busy machine the wall-clock limit stretches up to this factor while the child got little CPU
STARVED_FACTOR = 3.0


def _starved(pid: int, timeout: float, elapsed: float) -> bool:
    """Tell whether the child used under half the limit in CPU time, and may still have more wall time.

    The limit is wall-clock, but a child that a loaded machine starved of CPU is given up to
    :data:`STARVED_FACTOR` times the limit, so that the same submission times out (or not) however busy
    the machine is. An infinite loop keeps using CPU and still times out.
    """
    if elapsed >= STARVED_FACTOR * timeout:
        return False
    try:
        with open(f"/proc/{pid}/stat") as stat:
            fields = stat.read().rsplit(")", 1)[1].split()
        cpu = (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return False
    return cpu < timeout / 2


def run_job(job: Job, course, scratch: str) -> Outcome:
    """Fork a child that runs ``job`` (see the module docstring) and collect its report."""
    start = time.monotonic()
    read_end, write_end = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: never returns
        status = 70
        try:
            os.close(read_end)
            report = _child(job, scratch, course, write_end)
            _write_all(write_end, json.dumps(report).encode())
            status = 0
        except BaseException:  # noqa: BLE001 - whatever happened, the parent reads no report
            pass
        finally:
            os._exit(status)
    os.close(write_end)
    chunks, size, timed_out, problem = [], 0, False, ""
    deadline = start + job.timeout
    try:
        while True:
            left = deadline - time.monotonic()
            if left <= 0 and _starved(pid, job.timeout, time.monotonic() - start):
                deadline += job.timeout / 4  # a busy machine, not the solution, used the time: wait on
                continue
            if left <= 0:
                timed_out = True
                break
            ready, _, _ = select.select([read_end], [], [], left)
            if not ready:
                continue
            chunk = os.read(read_end, 1 << 20)
            if not chunk:
                break
            size += len(chunk)
            if size > REPORT_LIMIT:
                problem = "the report was too large"
                break
            chunks.append(chunk)
    finally:
        os.close(read_end)
    if timed_out or problem:
        for target in (-pid, pid):  # the child's process group, and the child itself
            try:
                os.kill(target, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
    _, status = os.waitpid(pid, 0)
    report = None
    if chunks and not timed_out and not problem:
        try:
            report = json.loads(b"".join(chunks))
        except ValueError:
            problem = "the report was not valid JSON"
    if report is not None and not isinstance(report, dict):
        report, problem = None, "the report was not a mapping"
    return Outcome(report, timed_out, status, time.monotonic() - start, problem)
