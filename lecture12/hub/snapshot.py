"""One student's snapshot: their course folder copied as root, relative to open folder descriptors.

Everything is relative to open folder descriptors, the student's and ours: the home and every folder below
are opened relative to their parent with ``O_NOFOLLOW`` and listed, each file opened relative to its folder
with ``O_NOFOLLOW | O_NONBLOCK`` and checked with ``fstat`` on the open descriptor (a regular file, owned by
the student, on the home's file system); the copy is made in folders opened the same way. No path longer
than one name is ever given to the kernel, so a chain of long folder names never reaches ``PATH_MAX``, and
the walk keeps its own stack (no recursion), at most :data:`MAX_DEPTH` folders deep, so a thousand nested
folders cost one refusal.

Everything a student can make counts against the caps per student: every name looked at (files, folders,
links, FIFOs) against :data:`MAX_ENTRIES`, every byte copied and every folder entered (as
:data:`FOLDER_BYTES`) against the byte cap, every name listed against :data:`MAX_NAMES`. Past a cap the walk
stops with one summary entry ("N more names not read"); refusals past :data:`MAX_REFUSED` are one summary
entry too, so a folder of 30,000 names gives a manifest record of a hundred lines. Refusing is cheap: only
the names the entry cap has room for are sorted, a folder is opened without a ``stat``, and it is made in
the copy with its first file (empty folders cost no ``mkdir``, here or in ``OUT/submissions``).

A file is of the snapshot only if nothing changed it after the snapshot's moment: its inode change time
(ctime: the kernel sets it on every write, ``utime``, rename and link, and no student can set it back) must
be before the moment when it is opened, and its size, mtime and ctime must be the same in an ``fstat``
after the copy as before it. A student who writes into the file while root reads it (woken by inotify when
it is opened) changes its ctime, so the copy is refused, not kept with the late bytes in it; copying it
again would only copy bytes written after the moment. In a collection that starts after its moment
(``judge_folders``: the hub was down at the deadline), a folder is judged by its ctime too: a folder
renamed into place after the moment (prepared earlier, chosen later) keeps its files' old ctimes, but not
its own. An ``OSError`` on one name is recorded for that name and the walk goes on.
"""

from __future__ import annotations

import hashlib
import heapq
import itertools
import os
import pwd
import stat
import time
from dataclasses import dataclass, field
from datetime import datetime, timedelta, timezone

from lecture12.hub.course import COURSE_FOLDER

__all__ = [
    "FOLDER_BYTES",
    "MAX_DEPTH",
    "MAX_ENTRIES",
    "MAX_NAMES",
    "MAX_REFUSED",
    "SKIPPED",
    "Record",
    "iso",
    "take",
]

#: folders below the course folder a snapshot goes into at most
MAX_DEPTH = 32
#: names (files, folders, links, anything) looked at per student at most: a course folder holds ten
#: notebooks and a few files of the student's; 500 leaves room for scratch work and keeps a planted
#: tree cheap to refuse (benchmarks/RESULTS.md, the hostile class loop)
MAX_ENTRIES = 500
#: names listed per student at most (a listing past it is not read further, and not counted exactly)
MAX_NAMES = 10_000
#: bytes a folder costs against the byte cap (one block)
FOLDER_BYTES = 4096
#: refusals listed per student; the rest are counted in one entry
MAX_REFUSED = 100
#: folders that are not the student's work: nbgitpuller's clone, Jupyter's checkpoints, returned feedback
SKIPPED = frozenset({".git", ".ipynb_checkpoints", "feedback", "__pycache__"})
_CHUNK = 1 << 16
_CLOEXEC = getattr(os, "O_CLOEXEC", 0)
_FOLDER = os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW | _CLOEXEC
_FILE = os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_NOCTTY | _CLOEXEC
_NEW_FILE = os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | _CLOEXEC
_EPOCH = datetime(1970, 1, 1, tzinfo=timezone.utc)


def iso(moment: float | datetime) -> str:
    """Return ``moment`` (a POSIX time or an aware datetime) as ISO 8601 in UTC with microseconds."""
    if not isinstance(moment, datetime):
        moment = datetime.fromtimestamp(moment, timezone.utc)
    return moment.astimezone(timezone.utc).isoformat(timespec="microseconds").replace("+00:00", "Z")


def _nanoseconds(moment: datetime) -> int:
    return (moment - _EPOCH) // timedelta(microseconds=1) * 1000


@dataclass
class Record:
    """What one snapshot of one student holds: the files copied, what was refused, and a stopping error.

    ``files`` and ``refused`` use the names as the file system gave them (a name that is not UTF-8 keeps
    its surrogate escapes); :meth:`as_dict` makes them valid UTF-8 for the manifest.
    """

    taken: str
    files: dict[str, dict] = field(default_factory=dict)
    refused: list[dict] = field(default_factory=list)
    more_refused: int = 0
    error: str | None = None

    def refuse(self, path: str, reason: str) -> None:
        """Record ``path`` as not copied, for ``reason`` (past :data:`MAX_REFUSED`, only counted)."""
        if len(self.refused) < MAX_REFUSED:
            self.refused.append({"path": path, "reason": reason})
        else:
            self.more_refused += 1

    def as_dict(self) -> dict:
        """Return the manifest's record: ``taken``, ``files``, ``refused`` (summary last), ``error``."""
        from lecture12.untrusted import valid_utf8

        refused = [{"path": valid_utf8(r["path"]), "reason": valid_utf8(r["reason"])} for r in self.refused]
        if self.more_refused:
            refused.append({"path": "...", "reason": f"{self.more_refused} more names refused (not listed)"})
        return {
            "taken": self.taken,
            "files": {valid_utf8(path): item for path, item in self.files.items()},
            "refused": refused,
            "error": self.error,
        }


@dataclass
class _Budget:
    bytes_left: int
    entries: int = 0
    names: int = 0
    names_cut: bool = False


@dataclass
class _Level:
    """A folder being walked: descriptor, name, path, names left (``unread``: past the cap), our copy."""

    source: int
    target: int | None
    name: str
    prefix: str
    names: list[str]
    unread: int = 0


def _owner(uid: int) -> str:
    try:
        return pwd.getpwuid(uid).pw_name
    except KeyError:
        return f"uid {uid}"


def _listing(fd: int, budget: _Budget) -> tuple[list[str], int]:
    """Return the first names in ``fd`` that the entry cap has room for (reversed), and the rest's count."""
    allowed = MAX_NAMES - budget.names
    with os.scandir(fd) as entries:
        names = [entry.name for entry in itertools.islice(entries, allowed)]
        if len(names) == allowed and next(entries, None) is not None:
            budget.names_cut = True
    budget.names += len(names)
    for skipped in SKIPPED.intersection(names):
        names.remove(skipped)
    room = max(MAX_ENTRIES - budget.entries, 0)
    if len(names) <= room:
        names.sort(reverse=True)
        return names, 0
    kept = heapq.nsmallest(room, names)
    kept.reverse()
    return kept, len(names) - room


class _Walk:
    """The walk of one student's course folder into our copy of it (one instance per snapshot)."""

    def __init__(self, uid: int, name: str, device: int, moment: datetime, judge_folders: bool, cap: int):
        self.uid, self.name, self.device = uid, name, device
        self.moment, self.moment_ns, self.judge_folders = moment, _nanoseconds(moment), judge_folders
        self.budget, self.cap = _Budget(cap), cap
        self.stack: list[_Level] = []

    def run(self, source: int, target: int, record: Record) -> None:
        stack = self.stack
        stack.append(_Level(source, target, "", "", *_listing(source, self.budget)))
        budget = self.budget
        try:
            while stack:
                level = stack[-1]
                if not level.names and not level.unread:
                    stack.pop()
                    if stack:  # the course folder's descriptors are the caller's
                        self._close(level)
                    continue
                if budget.entries >= MAX_ENTRIES:  # always so when names are left unread
                    left = sum(len(level.names) + level.unread for level in stack)
                    why = f"past the cap of {MAX_ENTRIES} files and folders per student"
                    record.refuse("...", f"{left} more names not read ({why})")
                    break
                name = level.names.pop()
                budget.entries += 1
                path = level.prefix + name
                try:
                    below = self._entry(level, name, path, len(stack), record)
                except OSError as error:
                    record.refuse(path, f"could not be read ({error.strerror or error})")
                    continue
                if below is not None:
                    stack.append(below)
        finally:
            for level in stack[1:]:
                self._close(level)
        if budget.names_cut:
            record.refuse("...", f"names past {MAX_NAMES} per student not read")

    @staticmethod
    def _close(level: _Level) -> None:
        os.close(level.source)
        if level.target is not None:
            os.close(level.target)

    def _target(self) -> int:
        """Our copy of the folder being walked, made (with the folders above it) when first needed."""
        if self.stack[-1].target is None:
            for parent, level in zip(self.stack, self.stack[1:], strict=False):
                if level.target is None:
                    os.mkdir(level.name, 0o700, dir_fd=parent.target)
                    level.target = os.open(level.name, _FOLDER, dir_fd=parent.target)
        return self.stack[-1].target

    def _entry(self, level: _Level, name: str, path: str, depth: int, record: Record) -> _Level | None:
        try:  # a folder, as the names past a cap mostly are: no stat first (O_DIRECTORY opens nothing else)
            fd, folder = os.open(name, _FOLDER, dir_fd=level.source), True
        except OSError as error:
            fd = self._open_other(level, name, path, error, record)
            if fd is None:
                return None
            folder = False
        if folder and depth > MAX_DEPTH:
            os.close(fd)
            record.refuse(path + "/", f"deeper than {MAX_DEPTH} folders: not read")
            return None
        keep = False
        try:
            opened = os.fstat(fd)
            why = self._judge(opened, folder)
            if why:
                record.refuse(path, why)
            elif folder:
                if self.budget.bytes_left < FOLDER_BYTES:
                    record.refuse(path + "/", f"over the size cap per student ({self.cap} bytes)")
                    return None
                self.budget.bytes_left -= FOLDER_BYTES
                below = _Level(fd, None, name, path + "/", *_listing(fd, self.budget))
                keep = True
                return below
            else:
                self._copy(fd, opened, name, path, record)
        finally:
            if not keep:
                os.close(fd)
        return None

    def _open_other(self, level: _Level, name: str, path: str, error: OSError, record: Record) -> int | None:
        """Open ``name``, which did not open as a folder, if it is a regular file; else record why not."""
        try:
            info = os.stat(name, dir_fd=level.source, follow_symlinks=False)
        except FileNotFoundError:
            return None  # deleted while we looked
        if stat.S_ISDIR(info.st_mode):
            raise error  # a folder that did not open (or a file swapped for one): recorded by the walk
        if stat.S_ISLNK(info.st_mode):
            try:
                where = os.readlink(name, dir_fd=level.source)
            except OSError:
                where = "?"
            record.refuse(path, f"a symbolic link (to {where}): not followed")
            return None
        if not stat.S_ISREG(info.st_mode):
            record.refuse(path, "not a regular file or folder (device, FIFO, socket)")
            return None
        try:
            return os.open(name, _FILE, dir_fd=level.source)
        except OSError as error:  # ELOOP: swapped for a link since the stat
            record.refuse(path, f"changed while collected ({error.strerror})")
            return None

    def _judge(self, opened: os.stat_result, folder: bool) -> str | None:
        """Why the open entry is not of the snapshot, or None."""
        if opened.st_uid != self.uid:
            return f"owned by {_owner(opened.st_uid)}, not by {self.name}"
        if opened.st_dev != self.device:
            return "on another file system (a mount point)"
        if folder != stat.S_ISDIR(opened.st_mode) or not (folder or stat.S_ISREG(opened.st_mode)):
            return "not a regular file (changed while collected)"
        if opened.st_ctime_ns > self.moment_ns and (self.judge_folders or not folder):
            return f"changed at {iso(opened.st_ctime_ns / 1e9)}, after {iso(self.moment)}"
        return None

    def _copy(self, fd: int, opened: os.stat_result, name: str, path: str, record: Record):
        if opened.st_size > self.budget.bytes_left:
            left = max(self.budget.bytes_left, 0)
            record.refuse(path, f"over the size cap per student ({opened.st_size} bytes, {left} left)")
            return
        digest, copied, target = hashlib.sha256(), 0, self._target()
        out = os.open(name, _NEW_FILE, 0o600, dir_fd=target)
        try:
            while copied <= opened.st_size and (chunk := os.read(fd, _CHUNK)):
                copied += len(chunk)
                digest.update(chunk)
                os.write(out, chunk)
        except BaseException:
            os.unlink(name, dir_fd=target)
            raise
        finally:
            os.close(out)
        after = os.fstat(fd)
        same = (after.st_size, after.st_mtime_ns, after.st_ctime_ns) == (
            opened.st_size,
            opened.st_mtime_ns,
            opened.st_ctime_ns,
        )
        if not same or copied != opened.st_size:
            os.unlink(name, dir_fd=target)
            record.refuse(
                path,
                f"changed while it was copied (at {iso(after.st_ctime_ns / 1e9)}, after "
                f"{iso(self.moment)}): not kept",
            )
            return
        self.budget.bytes_left -= copied
        record.files[path] = {
            "sha256": digest.hexdigest(),
            "size": copied,
            "taken": iso(time.time()),
            "mtime": iso(opened.st_mtime_ns / 1e9),
            "ctime": iso(opened.st_ctime_ns / 1e9),
        }


def take(student, target_parent: int, *, moment: datetime, cap: int, judge_folders: bool) -> Record:
    """Copy ``student``'s course folder into the new folder ``<student.name>`` in ``target_parent``.

    Parameters
    ----------
    student : lecture12.hub.collect.Student
        Whose folder (name, uid, home).
    target_parent : int
        An open folder of ours (``OUT/on-time``); the copy is made in ``<student.name>`` there, mode 0700.
    moment : datetime
        The snapshot's moment: a file (and, with ``judge_folders``, a folder) changed after it is refused.
    cap : int
        Bytes copied per student.
    judge_folders : bool
        Whether folders are judged by their ctime too (a collection that started after ``moment``).

    Returns
    -------
    Record
        Every file copied and everything refused; ``error`` says why nothing (or not all) was read. An
        exception on the way is recorded there, never raised.
    """
    record = Record(taken=iso(time.time()))
    os.mkdir(student.name, 0o700, dir_fd=target_parent)
    target = os.open(student.name, _FOLDER, dir_fd=target_parent)
    try:
        _take_into(student, target, record, moment=moment, cap=cap, judge_folders=judge_folders)
    except Exception as error:  # noqa: BLE001 - one student's failure is recorded for that student
        record.error = f"the collection of this student stopped: {type(error).__name__}: {error}"
    finally:
        os.close(target)
    return record


def _take_into(student, target: int, record: Record, *, moment, cap, judge_folders) -> None:
    try:
        home = os.open(student.home, _FOLDER)
    except OSError as error:
        record.error = f"cannot open the home {student.home} ({error.strerror}; a link is not followed)"
        return
    try:
        info = os.fstat(home)
        if info.st_uid != student.uid:
            record.error = f"the home {student.home} is owned by {_owner(info.st_uid)}, not by {student.name}"
            return
        try:
            folder = os.open(COURSE_FOLDER, _FOLDER, dir_fd=home)
        except FileNotFoundError:
            record.error = f"no course folder ~/{COURSE_FOLDER}"
            return
        except OSError as error:
            record.refuse(".", f"~/{COURSE_FOLDER} is not a folder of its own ({error.strerror})")
            return
        try:
            walk = _Walk(student.uid, student.name, info.st_dev, moment, judge_folders, cap)
            why = walk._judge(os.fstat(folder), True)
            if why:
                record.refuse(".", why)
            else:
                walk.run(folder, target, record)
        finally:
            os.close(folder)
    finally:
        os.close(home)
