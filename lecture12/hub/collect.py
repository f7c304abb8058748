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

A snapshot reads only the student's own course folder, as root but never through a link: the home and every
folder below are opened relative to their parent's file descriptor with ``O_NOFOLLOW``, listed with
``os.scandir`` on that descriptor without following anything, and each file is opened with ``O_NOFOLLOW``
and checked with ``fstat`` on the open descriptor: it must be a regular file, owned by the student, on the
home's file system. A symbolic link (to ``/etc/shadow``, to another student's home), a device, a FIFO, a
socket, a file someone else owns (a hard link to another's file), or anything past the size cap per student
is not copied and is recorded under ``refused`` with the reason.
"""

from __future__ import annotations

import hashlib
import json
import os
import pwd
import stat
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

from lecture12.hub.course import COURSE_FOLDER

__all__ = [
    "DEFAULT_CAP",
    "CollectError",
    "Student",
    "class_students",
    "collect",
    "parse_time",
    "snapshot",
]

#: bytes copied per student at most (a course folder is ten notebooks and a few small files)
DEFAULT_CAP = 50 << 20
#: files per student at most
MAX_FILES = 2000
#: folders that are not the student's work: nbgitpuller's clone, Jupyter's checkpoints, returned feedback
SKIPPED = frozenset({".git", ".ipynb_checkpoints", "feedback", "__pycache__"})
_CHUNK = 1 << 16
#: the folder of OUT that ``lecture12 grade`` reads
GRADED = "submissions"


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
        except KeyError:
            raise CollectError(f"student {name!r}: no such Unix user") from None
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
            f"{option}: expected an ISO 8601 time such as 2026-12-17T14:00Z, got {text!r}"
        ) from None
    if value.tzinfo is None:
        raise CollectError(f"{option}: {text!r} has no time zone (add Z for UTC, or +01:00)")
    return value


def _iso(moment: float | datetime) -> str:
    if not isinstance(moment, datetime):
        moment = datetime.fromtimestamp(moment, timezone.utc)
    return moment.astimezone(timezone.utc).isoformat(timespec="microseconds").replace("+00:00", "Z")


class _Budget:
    def __init__(self, cap: int):
        self.left, self.files = cap, 0


def _copy_file(fd: int, target: Path, budget: _Budget) -> tuple[str, int] | str:
    """Copy an open regular file to ``target`` (0600); its sha256 and size, or why it was not copied."""
    size = os.fstat(fd).st_size
    if size > budget.left:
        return f"over the size cap per student ({size} bytes, {max(budget.left, 0)} left)"
    digest, copied = hashlib.sha256(), 0
    out = os.open(target, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o600)
    try:
        while chunk := os.read(fd, _CHUNK):
            copied += len(chunk)
            if copied > budget.left:  # it grew while we read
                break
            digest.update(chunk)
            os.write(out, chunk)
    finally:
        os.close(out)
    if copied > budget.left:
        target.unlink()
        return f"over the size cap per student (grew past {budget.left} bytes while read)"
    budget.left -= copied
    return digest.hexdigest(), copied


def _walk(dir_fd: int, relative: str, target: Path, student: Student, device: int, budget: _Budget, record):
    with os.scandir(dir_fd) as entries:
        names = sorted(entry.name for entry in entries)
    for name in names:
        path = f"{relative}{name}"
        if name in SKIPPED:
            continue
        if budget.files >= MAX_FILES:
            record["refused"].append({"path": path, "reason": f"over {MAX_FILES} files per student"})
            continue
        try:
            info = os.stat(name, dir_fd=dir_fd, follow_symlinks=False)
        except FileNotFoundError:
            continue  # deleted while we looked
        if stat.S_ISLNK(info.st_mode):
            try:
                where = os.readlink(name, dir_fd=dir_fd)
            except OSError:
                where = "?"
            record["refused"].append({"path": path, "reason": f"a symbolic link (to {where}): not followed"})
            continue
        if not (stat.S_ISREG(info.st_mode) or stat.S_ISDIR(info.st_mode)):
            record["refused"].append(
                {"path": path, "reason": "not a regular file or folder (device, FIFO, socket)"}
            )
            continue
        flags = os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_NOCTTY | getattr(os, "O_CLOEXEC", 0)
        if stat.S_ISDIR(info.st_mode):
            flags |= os.O_DIRECTORY
        try:
            fd = os.open(name, flags, dir_fd=dir_fd)
        except OSError as error:  # ELOOP: swapped for a link since the stat; ENOTDIR: for a file
            record["refused"].append({"path": path, "reason": f"changed while collected ({error.strerror})"})
            continue
        try:
            opened = os.fstat(fd)
            if opened.st_uid != student.uid:
                owner = _owner(opened.st_uid)
                record["refused"].append({"path": path, "reason": f"owned by {owner}, not by {student.name}"})
            elif opened.st_dev != device:
                record["refused"].append({"path": path, "reason": "on another file system (a mount point)"})
            elif stat.S_ISDIR(opened.st_mode):
                (target / name).mkdir(mode=0o700)
                _walk(fd, f"{path}/", target / name, student, device, budget, record)
            elif stat.S_ISREG(opened.st_mode):
                budget.files += 1
                copied = _copy_file(fd, target / name, budget)
                if isinstance(copied, str):
                    record["refused"].append({"path": path, "reason": copied})
                else:
                    record["files"][path] = {
                        "sha256": copied[0],
                        "size": copied[1],
                        "taken": _iso(time.time()),
                        "mtime": _iso(opened.st_mtime),
                        "ctime": _iso(opened.st_ctime),
                    }
            else:
                record["refused"].append(
                    {"path": path, "reason": "not a regular file (changed while collected)"}
                )
        finally:
            os.close(fd)


def _owner(uid: int) -> str:
    try:
        return pwd.getpwuid(uid).pw_name
    except KeyError:
        return f"uid {uid}"


def snapshot(student: Student, target: Path, *, cap: int = DEFAULT_CAP) -> dict:
    """Copy ``student``'s course folder into ``target`` (made, mode 0700); return its manifest record.

    Returns
    -------
    dict
        ``{"taken": ISO time, "files": {path: {"sha256", "size", "taken", "mtime", "ctime"}},
        "refused": [{"path", "reason"}], "error": str or None}``; paths are relative to the course folder.
    """
    record: dict = {"taken": _iso(time.time()), "files": {}, "refused": [], "error": None}
    target.mkdir(mode=0o700)
    try:
        home = os.open(student.home, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW)
    except OSError as error:
        record["error"] = f"cannot open the home {student.home} ({error.strerror}; a link is not followed)"
        return record
    try:
        info = os.fstat(home)
        if info.st_uid != student.uid:
            record["error"] = (
                f"the home {student.home} is owned by {_owner(info.st_uid)}, not by {student.name}"
            )
            return record
        try:
            folder = os.open(COURSE_FOLDER, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW, dir_fd=home)
        except FileNotFoundError:
            record["error"] = f"no course folder ~/{COURSE_FOLDER}"
            return record
        except OSError as error:
            record["refused"].append(
                {"path": ".", "reason": f"~/{COURSE_FOLDER} is not a folder of its own ({error.strerror})"}
            )
            return record
        try:
            opened = os.fstat(folder)
            if opened.st_uid != student.uid:
                record["refused"].append({"path": ".", "reason": f"owned by {_owner(opened.st_uid)}"})
            else:
                _walk(folder, "", target, student, info.st_dev, _Budget(cap), record)
        finally:
            os.close(folder)
    finally:
        os.close(home)
    return record


def _wait_until(moment: datetime, log) -> None:
    left = moment.timestamp() - time.time()
    if left > 0:
        log(f"lecture12 collect: waiting {left:.0f} s for {_iso(moment)} (hub clock)")
    while (left := moment.timestamp() - time.time()) > 0:
        time.sleep(min(left, 30.0))


def _link_tree(source: Path, target: Path) -> None:
    """Hard-link the snapshot ``source`` (our own tree: no links in it) as ``target``."""
    for folder, _, files in os.walk(source):
        here = target / Path(folder).relative_to(source)
        here.mkdir(mode=0o700, parents=True, exist_ok=True)
        for name in files:
            os.link(Path(folder) / name, here / name)


def _make_out(out: Path) -> None:
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise CollectError(f"OUT {str(out)!r} exists and is not an empty folder")
    out.mkdir(mode=0o700, parents=True, exist_ok=True)
    os.chmod(out, 0o700)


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
        Receives progress and every refused path.

    Returns
    -------
    dict
        The manifest, also written to ``out/manifest.json`` (mode 0600).

    Raises
    ------
    CollectError
        If ``out`` is not new or empty, or ``late_until`` is not after ``deadline``.
    """
    out = Path(out)
    students = list(students)
    now = datetime.now(timezone.utc)
    deadline = deadline or now
    if late_until is not None and late_until <= deadline:
        raise CollectError(f"--late-until {_iso(late_until)} must be after --deadline {_iso(deadline)}")
    if cap <= 0:
        raise CollectError(f"--cap must be a positive number of bytes, got {cap}")
    _make_out(out)
    manifest: dict = {
        "deadline": _iso(deadline),
        "late_until": _iso(late_until) if late_until else None,
        "cap": cap,
        "students": {},
    }
    snapshots = [("on-time", deadline)] + ([("late", late_until)] if late_until else [])
    for kind, moment in snapshots:
        _wait_until(moment, log)
        (out / kind).mkdir(mode=0o700)
        for student in students:
            record = snapshot(student, out / kind / student.name, cap=cap)
            entry = manifest["students"].setdefault(
                student.name, {"home": str(student.home), "snapshots": {}, "late": [], "graded_folder": None}
            )
            # a file changed after this snapshot's moment (the collection ran late) is not of this snapshot
            for path, item in list(record["files"].items()):
                if datetime.fromisoformat(item["ctime"].replace("Z", "+00:00")) > moment:
                    (out / kind / student.name / path).unlink()
                    del record["files"][path]
                    record["refused"].append(
                        {"path": path, "reason": f"changed at {item['ctime']}, after {_iso(moment)}"}
                    )
            entry["snapshots"][kind] = record
            for refused in record["refused"]:
                log(f"lecture12 collect: {student.name}: {refused['path']}: refused, {refused['reason']}")
            if record["error"]:
                log(f"lecture12 collect: {student.name}: {record['error']}")
    (out / GRADED).mkdir(mode=0o700)
    for name, entry in manifest["students"].items():
        on_time = entry["snapshots"]["on-time"]["files"]
        late = entry["snapshots"].get("late", {"files": {}})["files"]
        changed = sorted(
            path
            for path, item in late.items()
            if path.endswith(".ipynb") and on_time.get(path, {}).get("sha256") != item["sha256"]
        )
        entry["late"] = changed
        entry["graded_from"] = "late" if changed else "on-time"
        entry["graded_folder"] = f"{GRADED}/{name}"
        _link_tree(out / entry["graded_from"] / name, out / GRADED / name)
    path = out / "manifest.json"
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o600)
    with os.fdopen(fd, "w", encoding="utf-8") as handle:
        json.dump(manifest, handle, indent=1)
        handle.write("\n")
    log(
        f"lecture12 collect: {len(students)} students into {out}; late: "
        + (", ".join(n for n, e in manifest["students"].items() if e["late"]) or "nobody")
    )
    return manifest
