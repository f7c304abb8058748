"""Collecting the class's work at a deadline: ``lecture12 collect OUT --deadline ISO [--late-until ISO]``.

Each student's course folder (``~/lecture12``, :data:`lecture12.hub.course.COURSE_FOLDER`) is copied into an
instructor-only tree (mode 0700, owned by whoever runs the collection: root on the hub) in the layout that
``lecture12 grade`` reads, one folder per student::

    OUT/manifest.json
    OUT/on-time/<student>/03_pid.ipynb ...     the snapshot taken at the deadline
    OUT/late/<student>/...                     the snapshot taken at --late-until (if the course allows it)
    OUT/submissions/<student>/...              what `lecture12 grade OUT/submissions` grades: hard links
                                               to the late snapshot if it changed a notebook, else on-time

Time comes from the hub's side. The collection waits until the deadline by the hub's clock and then takes
the snapshot, so a notebook changed later is not in it, whatever mtime the student sets with ``os.utime``.
Each file's manifest entry has the hub's clock at the moment it was read (``taken``), its sha256 and size.
Should the collection run after the deadline (the hub was down), a file whose inode change time (ctime:
the kernel sets it on every write and on every ``utime``, and no student can set it back) is after the
deadline is left out of the on-time snapshot and recorded so. With ``--late-until``, a second snapshot is
taken then; a student whose notebooks differ from the on-time ones is graded from it, and the manifest lists
those notebooks under ``late``.

A snapshot (:mod:`lecture12.hub.snapshot`) reads only the student's own course folder, as root but never
through a link, relative to open folder descriptors on both sides, with caps per student on names, folders,
bytes and depth. A symbolic link, a device, a FIFO, a socket, a file someone else owns, a file changed while
it was copied, or anything past a cap is not copied and is recorded under ``refused`` with the reason. A
failure for one student is recorded for that student; every other student is collected and the manifest is
always written. A collection that starts more than :data:`LATE_GRACE` seconds after its moment (the hub was
down at the deadline) judges the folders' ctimes too. Every name a student chose is logged through
:func:`lecture12.untrusted.printable`: no control character reaches the instructor's terminal, under any
locale.
"""

from __future__ import annotations

import json
import os
import pwd
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

from lecture12.hub.accounts import RESERVED
from lecture12.hub.snapshot import Record, iso, take
from lecture12.untrusted import printable, valid_utf8

__all__ = [
    "DEFAULT_CAP",
    "GRADED",
    "LATE_GRACE",
    "CollectError",
    "Student",
    "class_students",
    "collect",
    "parse_time",
]

#: bytes copied per student at most (a course folder is ten notebooks and a few small files)
DEFAULT_CAP = 50 << 20
#: seconds after its moment past which a snapshot is a late collection (folders are judged by ctime)
LATE_GRACE = 2.0
#: the folder of OUT that ``lecture12 grade`` reads
GRADED = "submissions"
_FOLDER = os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW | getattr(os, "O_CLOEXEC", 0)


class CollectError(ValueError):
    """The collection cannot start: a bad deadline, an unusable OUT, an unknown student."""


@dataclass(frozen=True)
class Student:
    """A student whose course folder is collected: the Unix user name, uid and home directory."""

    name: str
    uid: int
    home: Path

    @classmethod
    def of(cls, name: str) -> Student:
        """Look the Unix user ``name`` up in the password database."""
        try:
            entry = pwd.getpwnam(name)
        except (KeyError, ValueError):
            raise CollectError(f"student {printable(name)!r}: no such Unix user") from None
        return cls(name, entry.pw_uid, Path(entry.pw_dir))


def class_students(state_dir) -> list[Student]:
    """Return the students the hub created (:func:`lecture12.hub.accounts.created_users`), from ``pwd``."""
    from lecture12.hub import accounts

    return [Student.of(name) for name in accounts.created_users(Path(state_dir))]


def parse_time(text: str, option: str) -> datetime:
    """Parse an ISO 8601 time with a time zone (``2026-12-17T14:00Z``, ``...+01:00``) as an aware datetime."""
    try:
        value = datetime.fromisoformat(text.strip().replace("Z", "+00:00").replace("z", "+00:00"))
    except ValueError:
        raise CollectError(
            f"{option}: expected an ISO 8601 time such as 2026-12-17T14:00Z, got {printable(text)!r}"
        ) from None
    if value.tzinfo is None:
        raise CollectError(f"{option}: {printable(text)!r} has no time zone (add Z for UTC, or +01:00)")
    return value


def _wait_until(moment: datetime, log) -> None:
    left = moment.timestamp() - time.time()
    if left > 0:
        log(f"lecture12 collect: waiting {left:.0f} s for {iso(moment)} (hub clock)")
    while (left := moment.timestamp() - time.time()) > 0:
        time.sleep(min(left, 30.0))


def _link_tree(source: int, parent: int, name: str) -> None:
    """Hard-link our snapshot in folder ``source`` as the new folder ``name`` in ``parent``.

    The snapshot is ours (folders and regular files only, at most the snapshot's depth), walked with its
    own stack relative to descriptors like the copy itself, so a long chain of names never reaches
    ``PATH_MAX``.
    """
    os.mkdir(name, 0o700, dir_fd=parent)
    stack = [(os.dup(source), os.open(name, _FOLDER, dir_fd=parent))]
    pending = [sorted(os.listdir(stack[0][0]), reverse=True)]
    try:
        while stack:
            here, there = stack[-1]
            if not pending[-1]:
                os.close(here)
                os.close(there)
                stack.pop()
                pending.pop()
                continue
            entry = pending[-1].pop()
            if os.stat(entry, dir_fd=here, follow_symlinks=False).st_mode & 0o170000 == 0o040000:
                os.mkdir(entry, 0o700, dir_fd=there)
                below = os.open(entry, _FOLDER, dir_fd=here)
                stack.append((below, os.open(entry, _FOLDER, dir_fd=there)))
                pending.append(sorted(os.listdir(below), reverse=True))
            else:
                os.link(entry, entry, src_dir_fd=here, dst_dir_fd=there, follow_symlinks=False)
    finally:
        for here, there in stack:
            os.close(here)
            os.close(there)


def _make_out(out: Path) -> int:
    """Make ``out`` (new or empty, ours, mode 0700) and return a descriptor of it."""
    if out.is_symlink() or (out.exists() and (not out.is_dir() or any(out.iterdir()))):
        raise CollectError(f"OUT {printable(out)!r} exists and is not an empty folder")
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        out.mkdir(mode=0o700)
    except FileExistsError:
        pass
    fd = os.open(out, _FOLDER)
    info = os.fstat(fd)
    if info.st_uid != os.geteuid():
        os.close(fd)
        raise CollectError(f"OUT {printable(out)!r} belongs to uid {info.st_uid}, not to this collection")
    os.fchmod(fd, 0o700)
    return fd


def _write_manifest(out: int, manifest: dict) -> None:
    fd = os.open("manifest.json", os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o600, dir_fd=out)
    with os.fdopen(fd, "w", encoding="utf-8") as handle:
        json.dump(manifest, handle, indent=1)
        handle.write("\n")


def _entry(manifest: dict, student: Student) -> dict:
    return manifest["students"].setdefault(
        student.name, {"home": str(student.home), "snapshots": {}, "late": [], "graded_folder": None}
    )


def _collect_one(kind_fd: int, student: Student, moment: datetime, cap: int, judge_folders: bool) -> dict:
    try:
        record = take(student, kind_fd, moment=moment, cap=cap, judge_folders=judge_folders)
    except Exception as error:  # noqa: BLE001 - one student's failure is recorded for that student
        record = Record(taken=iso(time.time()))
        record.error = f"not collected: {type(error).__name__}: {error}"
    return record


def _log_record(log, name: str, record: Record) -> None:
    summary = (
        [{"path": "...", "reason": f"{record.more_refused} more names refused"}]
        if record.more_refused
        else []
    )
    for refused in record.refused + summary:  # as the file system gave them: printable escapes them once
        log(
            f"lecture12 collect: {printable(name)}: {printable(refused['path'])}: refused, "
            f"{printable(refused['reason'])}"
        )
    if record.error:
        log(f"lecture12 collect: {printable(name)}: {printable(record.error)}")


def _graded(out_fd: int, manifest: dict, records: dict, log) -> None:
    """Choose each student's graded snapshot and hard-link it into ``OUT/submissions/<student>``."""
    os.mkdir(GRADED, 0o700, dir_fd=out_fd)
    graded = os.open(GRADED, _FOLDER, dir_fd=out_fd)
    try:
        for name, entry in manifest["students"].items():
            on_time = records[name]["on-time"].files
            late = records[name]["late"].files if "late" in records[name] else {}
            changed = sorted(
                path
                for path, item in late.items()
                if path.endswith(".ipynb") and on_time.get(path, {}).get("sha256") != item["sha256"]
            )
            entry["late"] = [valid_utf8(path) for path in changed]
            entry["graded_from"] = "late" if changed else "on-time"
            try:
                source = os.open(f"{entry['graded_from']}/{name}", _FOLDER, dir_fd=out_fd)
                try:
                    _link_tree(source, graded, name)
                finally:
                    os.close(source)
                entry["graded_folder"] = f"{GRADED}/{name}"
            except OSError as error:
                entry["graded_folder"] = None
                entry["error"] = f"not linked for grading: {error}"
                log(f"lecture12 collect: {printable(name)}: {printable(entry['error'])}")
    finally:
        os.close(graded)


def collect(out, students, *, deadline=None, late_until=None, cap: int = DEFAULT_CAP, log=print) -> dict:
    """Collect every student's course folder at ``deadline`` (and again at ``late_until``) into ``out``.

    Parameters
    ----------
    out : path
        A new or empty folder; it is made mode 0700.
    students : iterable of Student
        Whose folders to collect (:func:`class_students` gives the hub's).
    deadline : datetime, optional
        When the on-time snapshot is taken, by the hub's clock (default: now). The call waits until then.
    late_until : datetime, optional
        If the course allows late work: when the late snapshot is taken (it waits until then too).
    cap : int
        Bytes copied per student, per snapshot.
    log : callable
        Receives progress and every refused path, escaped (:func:`lecture12.untrusted.printable`).

    Returns
    -------
    dict
        The manifest, also written to ``out/manifest.json`` (mode 0600), whatever happened to a student.

    Raises
    ------
    CollectError
        If ``out`` is not new or empty, or ``late_until`` is not after ``deadline``.
    """
    out = Path(out)
    students = list({student.name: student for student in students}.values())
    now = datetime.now(timezone.utc)
    deadline = deadline or now
    if late_until is not None and late_until <= deadline:
        raise CollectError(f"--late-until {iso(late_until)} must be after --deadline {iso(deadline)}")
    if cap <= 0:
        raise CollectError(f"--cap must be a positive number of bytes, got {cap}")
    for student in students:
        if "/" in student.name or student.name in ("", ".", ".."):
            raise CollectError(f"student {printable(student.name)!r}: not a name a folder can have")
        if student.name in RESERVED:  # OUT/submissions/submitted/ would make `grade` read nbgrader's tree
            raise CollectError(
                f"student {printable(student.name)!r}: a reserved name (a folder of the class loop's "
                f"layouts: {', '.join(sorted(RESERVED))}); nothing collected"
            )
    out_fd = _make_out(out)
    manifest: dict = {
        "deadline": iso(deadline),
        "late_until": iso(late_until) if late_until else None,
        "cap": cap,
        "collected_late": {},
        "students": {},
    }
    records: dict[str, dict[str, Record]] = {student.name: {} for student in students}
    try:
        snapshots = [("on-time", deadline)] + ([("late", late_until)] if late_until else [])
        for kind, moment in snapshots:
            _wait_until(moment, log)
            judge_folders = time.time() > moment.timestamp() + LATE_GRACE
            manifest["collected_late"][kind] = judge_folders
            if judge_folders:
                log(f"lecture12 collect: {kind} snapshot taken late, folders changed after {iso(moment)} too")
            os.mkdir(kind, 0o700, dir_fd=out_fd)
            kind_fd = os.open(kind, _FOLDER, dir_fd=out_fd)
            try:
                for student in students:
                    record = _collect_one(kind_fd, student, moment, cap, judge_folders)
                    records[student.name][kind] = record
                    _entry(manifest, student)["snapshots"][kind] = record.as_dict()
                    _log_record(log, student.name, record)
            finally:
                os.close(kind_fd)
        _graded(out_fd, manifest, records, log)
    finally:
        _write_manifest(out_fd, manifest)
        os.close(out_fd)
    late = [printable(name) for name, entry in manifest["students"].items() if entry["late"]]
    said = ", ".join(late) or "nobody"
    log(f"lecture12 collect: {len(students)} students into {printable(out)}; late: {said}")
    return manifest
