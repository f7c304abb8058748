"""Returning the feedback: ``lecture12 return GRADED_OUT``.

Each student's feedback goes into their own course folder, ``~/lecture12/feedback/03_pid.md`` and so on, one
file per graded chapter (what each says: :mod:`lecture12.hub.feedback`). Only to accounts the hub made: a
name must be in the hub's record of the users it created and have a uid at or above ``UID_MIN``
(``/etc/login.defs``); any other name in the gradebook (``root``, a system account, a classmate's folder
name with a twist) is written nothing, and that is recorded.

The files are written by a child process that has become the student (``setgroups([])``, ``setgid``,
``setuid``): the kernel checks every access as it would for the student's own kernel, so a link the student
planted can at worst point the write at a place the student could write anyway. On top of that, the child
opens the home, the course folder and ``feedback/`` each relative to its parent with ``O_NOFOLLOW``, and
each file with ``O_NOFOLLOW | O_NONBLOCK`` and without ``O_TRUNC``: a FIFO (which would block an
``open`` for ever), a socket, a device, a link, a file with a second hard link (a name for a file elsewhere)
or one on another file system is refused before a byte is written; only then is the file emptied and
written, mode 0600. The student owns the child, so they can stop it (``SIGSTOP``): each child has a time
limit, after which it is killed (``SIGKILL``, which a stopped process cannot refuse) and the run goes on to
the next student, saying which files that student did not get.

What was written and refused per student is logged (every name escaped with
:func:`lecture12.untrusted.printable`) and kept in ``GRADED_OUT/returned.json`` (mode 0600).
"""

from __future__ import annotations

import errno
import json
import os
import pwd
import select
import signal
import stat
import time
from pathlib import Path

from lecture12.hub.collect import Student
from lecture12.hub.course import COURSE_FOLDER
from lecture12.hub.feedback import MEANING, feedback_files
from lecture12.untrusted import printable, valid_utf8

__all__ = [
    "FEEDBACK_FOLDER",
    "LOG_FILE",
    "MEANING",
    "WRITER_TIMEOUT",
    "hub_accounts",
    "return_feedback",
    "write_as_student",
]

#: the folder in the course folder that receives the feedback
FEEDBACK_FOLDER = "feedback"
#: seconds one student's writer may take (ten small files take milliseconds)
WRITER_TIMEOUT = 10.0
#: what ``return`` records in GRADED_OUT: per student, the files written and those not
LOG_FILE = "returned.json"
#: bytes the parent reads from one writer at most
_REPORT_LIMIT = 1 << 20
_CLOEXEC = getattr(os, "O_CLOEXEC", 0)
_FOLDER = os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW | _CLOEXEC
_FILE = os.O_WRONLY | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_NOCTTY | _CLOEXEC


def hub_accounts(state_dir) -> tuple[set[str], int]:
    """Return the user names the hub created (its state folder ``state_dir/hub``) and ``UID_MIN``."""
    from lecture12.hub import accounts

    return set(accounts.created_users(Path(state_dir) / "hub")), accounts.uid_min()


def _account(name: str, made: set[str], uid_min: int) -> Student | str:
    """Return the hub's account ``name``, or why nothing is written to it."""
    from lecture12.hub.accounts import USERNAME

    if not USERNAME.match(name) or name not in made:
        return "not an account the hub made: nothing written"
    try:
        entry = pwd.getpwnam(name)
    except KeyError:
        return "no such Unix user: nothing written"
    if entry.pw_uid < uid_min:
        return f"uid {entry.pw_uid} is below UID_MIN {uid_min} (a system account): nothing written"
    return Student(name, entry.pw_uid, Path(entry.pw_dir))


def _report(pipe: int, **fields) -> None:
    os.write(pipe, (json.dumps(fields) + "\n").encode())


def _write_file(folder: int, name: str, text: str) -> str | None:
    """In the student's process: write one file in the open ``feedback/``; why not, or None."""
    try:
        fd = os.open(name, _FILE, 0o600, dir_fd=folder)
    except OSError as error:
        if error.errno == errno.ENXIO:
            return "a FIFO or socket, not a regular file: not written"
        return f"refused ({error.strerror})"
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            return "not a regular file (a FIFO, socket or device): not written"
        if info.st_nlink != 1:
            return f"a file with {info.st_nlink} hard links (a name for a file elsewhere): not written"
        os.fchmod(fd, 0o600)
        os.ftruncate(fd, 0)
        data = memoryview(text.encode("utf-8"))
        while data:
            data = data[os.write(fd, data) :]
    finally:
        os.close(fd)
    return None


def _write_here(student: Student, files: dict[str, str], pipe: int) -> None:
    """In the student's own process: write under ``~/lecture12/feedback`` following no link."""
    home = os.open(student.home, _FOLDER)
    device = os.fstat(home).st_dev
    try:
        try:
            course = os.open(COURSE_FOLDER, _FOLDER, dir_fd=home)
        except OSError as error:
            raise OSError(f"~/{COURSE_FOLDER}: not a folder of its own ({error.strerror})") from None
        try:
            try:
                os.mkdir(FEEDBACK_FOLDER, 0o700, dir_fd=course)
            except FileExistsError:
                pass
            try:
                folder = os.open(FEEDBACK_FOLDER, _FOLDER, dir_fd=course)
            except OSError as error:
                raise OSError(
                    f"~/{COURSE_FOLDER}/{FEEDBACK_FOLDER}: refused ({error.strerror}: a link is not followed)"
                ) from None
            try:
                if os.fstat(folder).st_dev != device:
                    raise OSError(f"~/{COURSE_FOLDER}/{FEEDBACK_FOLDER}: on another file system: refused")
                for name, text in files.items():
                    try:
                        why = _write_file(folder, name, text)
                    except OSError as error:
                        why = f"not written ({error.strerror})"
                    _report(pipe, file=name, why=why)
            finally:
                os.close(folder)
        finally:
            os.close(course)
    finally:
        os.close(home)


def _child(student: Student, gid: int, files: dict[str, str], pipe: int) -> None:
    """Be the forked writer: become the student, write, report on ``pipe``, exit without cleanup."""
    try:
        os.setgroups([])
        os.setgid(gid)
        os.setuid(student.uid)
        _write_here(student, files, pipe)
        _report(pipe, done=True)
    except BaseException as error:  # noqa: BLE001 - anything goes back to the parent as a problem
        try:
            _report(
                pipe, failed=str(error) if isinstance(error, OSError) else f"{type(error).__name__}: {error}"
            )
        except BaseException:  # noqa: BLE001, S110 - nothing left to tell
            pass
    finally:
        os._exit(0)


def _read_reports(pipe: int, deadline: float) -> tuple[bytes, bool]:
    """Return the writer's reports until it closes the pipe or ``deadline`` passes, and if it closed."""
    chunks, size = [], 0
    poller = select.poll()
    poller.register(pipe, select.POLLIN)
    while (left := deadline - time.monotonic()) > 0:
        if not poller.poll(max(1, int(left * 1000))):
            continue
        chunk = os.read(pipe, 1 << 16)
        if not chunk:
            return b"".join(chunks), True
        size += len(chunk)
        if size > _REPORT_LIMIT:
            break
        chunks.append(chunk)
    return b"".join(chunks), False


def write_as_student(student: Student, files: dict[str, str], *, timeout: float = WRITER_TIMEOUT):
    """Write ``files`` (name -> text) into the student's ``~/lecture12/feedback/`` as the student.

    Returns
    -------
    (list of str, list of str)
        The files written, and what was not, each with the reason (a link, a FIFO or a hard link refused,
        no course folder, the writer killed after ``timeout`` seconds).
    """
    gid = pwd.getpwuid(student.uid).pw_gid
    read_end, write_end = os.pipe()
    pid = os.fork()
    if pid == 0:
        os.close(read_end)
        _child(student, gid, files, write_end)
    os.close(write_end)
    try:
        data, in_time = _read_reports(read_end, time.monotonic() + timeout)
    finally:
        os.close(read_end)
        os.kill(pid, signal.SIGKILL)  # done or not, the writer goes now (a stopped one too)
        os.waitpid(pid, 0)
    written, problems, said, done = [], [], set(), False
    for line in data.splitlines():
        try:
            report = json.loads(line)
        except ValueError:
            continue
        if not isinstance(report, dict):
            continue
        if report.get("done") is True:
            done = True
        elif isinstance(report.get("failed"), str):
            problems.append(f"{report['failed']}; nothing written")
        elif report.get("file") in files and report["file"] not in said:
            said.add(report["file"])
            why = report.get("why")
            if why is None:
                written.append(report["file"])
            else:
                problems.append(f"{FEEDBACK_FOLDER}/{report['file']}: {why}")
    failed = any(not line.startswith(FEEDBACK_FOLDER + "/") for line in problems)
    if not done and not failed:
        left = [name for name in files if name not in said]
        how = f"did not finish in {timeout:g} s and was killed" if not in_time else "ended early"
        problems.append(f"the writer {how}: not written: {', '.join(left) or 'nothing'}")
    return written, problems


def _late_notebooks(collection) -> dict[str, set[str]]:
    if collection is None:
        return {}
    manifest = json.loads((Path(collection) / "manifest.json").read_text(encoding="utf-8"))
    return {
        name: {Path(path).name for path in entry.get("late", ()) if isinstance(path, str)}
        for name, entry in manifest.get("students", {}).items()
        if isinstance(entry, dict)
    }


def _write_log(graded_out, record: dict) -> None:
    fd = os.open(Path(graded_out) / LOG_FILE, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_NOFOLLOW, 0o600)
    with os.fdopen(fd, "w", encoding="utf-8") as handle:
        os.fchmod(fd, 0o600)
        json.dump(record, handle, indent=1)
        handle.write("\n")


def return_feedback(
    graded_out, *, state, collection=None, timeout: float = WRITER_TIMEOUT, log=print
) -> dict[str, list[str]]:
    """Write every graded student's feedback into their course folder; return what each did not get.

    Parameters
    ----------
    graded_out : path
        What ``lecture12 grade`` wrote (``grades.csv``, per student ``results.json``); its student names
        are the Unix user names.
    state : path
        The hub's state folder (``lecture12 hub --state``): only the accounts it made are written to.
    collection : path, optional
        What ``lecture12 collect`` wrote: the feedback then says which notebooks were taken late.
    timeout : float
        Seconds each student's writer may take before it is killed.
    log : callable
        Receives one line per student (names escaped).

    Returns
    -------
    dict
        Per student, the files not written with the reason (empty: all written).
    """
    from lecture12.report import load_class

    if not timeout > 0:
        raise ValueError(f"timeout must be a positive number of seconds, got {timeout!r}")
    rows = load_class(graded_out).rows
    made, uid_min = hub_accounts(state)
    files, notes = feedback_files(graded_out, rows, late=_late_notebooks(collection))
    problems: dict[str, list[str]] = {}
    record: dict = {"students": {}}
    for name, own in files.items():
        who = _account(name, made, uid_min)
        if isinstance(who, str):
            written, problems[name] = [], [who]
        else:
            written, problems[name] = write_as_student(who, own, timeout=timeout)
        record["students"][valid_utf8(name)] = {
            "written": written,
            "not_written": problems[name],
            "notes": notes.get(name, []),
        }
        said = "; ".join(problems[name]) or f"{len(written)} files in ~/{COURSE_FOLDER}/{FEEDBACK_FOLDER}/"
        if notes.get(name):
            said += f" (note: {'; '.join(notes[name])})"
        log(f"lecture12 return: {printable(name)}: {printable(said, 2000)}")
    _write_log(graded_out, record)
    return problems
