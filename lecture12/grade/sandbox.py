"""The line of trust: student code runs only in a bubblewrap sandbox, and only plain data crosses back.

A :class:`Slot` starts a sandbox with ``bwrap`` (Debian package ``bubblewrap``) once, running
:mod:`l12sandbox.worker` as a preloaded zygote, and gives each student (and again after an exercise that
did not end cleanly) a fresh box forked from it (:mod:`l12sandbox.fresh`: new mount, IPC and PID
namespaces from the kernel, fresh tmpfs folders, the slot's uid, the full seccomp filter), so that the
preload of numpy, scipy and python-control is paid once per slot, not per student. The sandbox has its own
mount, PID, network, IPC and UTS namespaces, and a seccomp filter (:mod:`lecture12.grade.seccomp`); it sees
the system's ``/usr``, Python's prefix and the venv read-only, the sandbox edition of lecture12
(:mod:`lecture12.grade.edition`) where ``import lecture12`` looks, and fresh tmpfs folders ``/tmp`` and
``/dev/shm``, the only writable places. It does not see the submissions, the output folder, the instructor
notebooks or the repository. Nothing a student's code leaves (a file, a process, an IPC object) meets the
next student: that box is gone. The environment is cleared; it dies with the grader; the worker
imports nothing from a writable folder (cwd ``/``, no ``''`` on its path).

Run as root, each student's worker drops at once to a uid of its slot's own (:func:`slot_uids`: no
account, no other process): the kernel counts processes (``RLIMIT_NPROC``) per uid. Each slot's sandbox
runs in cgroups of its own (:mod:`lecture12.cgroups`): one memory limit for every process, tmpfs page and
shared memory segment of the exercise, and an equal CPU weight, so a student spinning on every core slows
the other slot by at most its share. Run as another user, bwrap uses an unprivileged user namespace per
slot, and the limits are the per-process ones.

:meth:`Slot.exercise` runs one exercise and returns a :class:`~lecture12.grade.session.Session`.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from lecture12 import cgroups
from lecture12.grade import seccomp
from lecture12.grade.bwrap import BOOT, BWRAP, NOBODY, available, command, environment
from lecture12.grade.inputs import GradeError
from lecture12.grade.session import Broken, Session, read_line

__all__ = ["Broken", "Limits", "Slot", "SlotGroups", "available", "read_line", "slot_uids"]

#: as root, the slots' uids are looked for from here up (far above any account's and container ranges')
SLOT_UID_BASE = 0x4C310000


@dataclass(frozen=True)
class Limits:
    """What one exercise may use.

    Attributes
    ----------
    cpu : int
        CPU seconds (the import cell, the solution cells and every call of the checker together).
    wall : float
        Wall-clock seconds, a generous cap only against sleeping.
    memory : int
        Bytes of memory beyond the preloaded worker.
    processes : int
        Processes (threads count too) the exercise's user may run.
    file_size : int
        Bytes of the largest file it may write in its tmpfs.
    tmpfs : int
        Bytes of the tmpfs.
    """

    cpu: int = 10
    wall: float = 60.0
    memory: int = 1 << 30
    processes: int = 64
    file_size: int = 16 << 20
    tmpfs: int = 64 << 20


def slot_uids(count: int) -> list[int]:
    """Return ``count`` distinct uids for the slots of one run, each used by no account and no process.

    Only root's sandboxes use them (the worker drops to its slot's uid); without root each slot has its own
    user namespace instead. The search starts at an offset of this process's id, so that two graders running
    at once pick apart.
    """
    import pwd

    taken = {entry.pw_uid for entry in pwd.getpwall()}
    for status in Path("/proc").glob("[0-9]*/status"):
        try:
            uid_line = next(line for line in status.read_text().splitlines() if line.startswith("Uid:"))
        except (OSError, StopIteration):
            continue
        taken.update(int(uid) for uid in uid_line.split()[1:])
    uids, uid = [], SLOT_UID_BASE + (os.getpid() % 4096) * 1024
    while len(uids) < count:
        if uid not in taken:
            uids.append(uid)
        uid += 1
    return uids


class SlotGroups:
    """The cgroups of one grading run's slots: each slot's memory, CPU weight and processes, as root.

    Every slot weighs the same; a slot's memory limit counts its worker, the exercise's processes, their
    tmpfs pages and their shared memory together. Removed (with anything left in them) by :meth:`remove`.
    """

    def __init__(self, limits: Limits, jobs: int):
        self.groups = cgroups.Limits(
            memory=limits.memory + WORKER_MEMORY + 2 * limits.tmpfs,
            cpus=float(os.cpu_count() or 1),
            tasks=limits.processes + 16,
            group=f"lecture12-grade-{os.getpid()}",
            class_size=jobs,
        )

    @staticmethod
    def usable() -> bool:
        """Whether this process can make cgroups (root, with v1 or v2 memory, cpu and pids)."""
        return os.geteuid() == 0 and cgroups.cgroup_version() is not None

    def prepare(self, slot: str) -> None:
        """Make slot ``slot``'s groups."""
        self.groups.prepare(slot)

    def join(self, slot: str, pid: int) -> None:
        """Move ``pid`` into slot ``slot``'s groups."""
        self.groups.join(slot, pid)

    def remove(self) -> None:
        """Kill what is left in the run's groups and remove them."""
        self.groups.remove()


#: memory a preloaded worker holds before any exercise (numpy, scipy, python-control, the edition)
WORKER_MEMORY = 384 << 20


class Slot:
    """One slot's sandbox: started fresh for each student, one exercise at a time (as ``uid``, when root).

    Parameters
    ----------
    edition : Path
        The sandbox edition (:func:`lecture12.grade.edition.build`).
    limits : Limits
        What each exercise may use.
    isolated : bool
        False only for ``--no-sandbox``.
    uid : int
        The slot's own uid (root only).
    groups : SlotGroups, optional
        The run's cgroups (root only); the sandbox joins slot ``name``'s before it runs anything.
    name : str
        The slot's name in ``groups``.
    """

    def __init__(self, edition: Path, limits: Limits, *, isolated=True, uid=NOBODY, groups=None, name="0"):
        self.edition, self.limits, self.isolated, self.uid = edition, limits, isolated, uid
        self.groups, self.name = groups, name
        self.process: subprocess.Popen | None = None  # the slot's sandbox (or the --no-sandbox worker)
        self.zygote: socket.socket | None = None  # its zygote's socket
        self.control: socket.socket | None = None  # the current student's worker
        self.scratch: str | None = None
        self.count = 0

    def start(self) -> None:
        """Give the slot a fresh box for a new student and wait until its worker answers.

        In a sandbox: the slot's sandbox starts once (its zygote preloads the course's modules) and forks
        each student's box (:mod:`l12sandbox.fresh`); without one, a new worker process per student.
        """
        self.stop()
        if not self.isolated:
            self._launch()
            self.control, self.zygote = self.zygote, None
            return
        for attempt in (1, 2):
            if self.zygote is None:
                self._launch()
            ours, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)
            try:
                socket.send_fds(self.zygote, [b"student"], [theirs.fileno()])
            except OSError:
                ours.close()
                self.close()  # the zygote is gone: a new sandbox
                continue
            finally:
                theirs.close()
            ready = read_line(ours, time.monotonic() + 120)
            if ready and ready.get("ready") is True:
                self.control = ours
                return
            ours.close()
            error = self._error()
            self.close()
            if attempt == 2:
                raise GradeError(f"the grading sandbox did not start a student's box: {error}")

    def _error(self) -> str:
        if self.process is None:
            return "no answer"
        self._errors.seek(0)
        return self._errors.read().decode(errors="replace")[-2000:] or "no answer"

    def _launch(self) -> None:
        """Start the slot's sandbox (its zygote), or the --no-sandbox worker; wait for its ``ready``."""
        self._errors = tempfile.TemporaryFile()
        ours, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)  # one message per send
        os.set_inheritable(theirs.fileno(), True)
        passed = [theirs.fileno()]
        if self.isolated:
            # bwrap itself gets no environment of the grader's either: without root, its pid 1 inside the
            # sandbox is the student's own uid, and /proc/1/environ would show it
            filter_fd, student_fd = seccomp.filter_fd(zygote=True), seccomp.filter_fd()
            os.set_inheritable(student_fd, True)
            full = command(self.edition, self.limits.tmpfs, theirs.fileno(), filter_fd, self.uid, student_fd)
            split = full.index("--chdir")  # the options go through a file: /proc/1/cmdline shows no mount
            args_fd = os.memfd_create("lecture12-bwrap-args", 0)
            os.write(args_fd, b"".join(arg.encode() + b"\0" for arg in full[1:split]))
            os.lseek(args_fd, 0, os.SEEK_SET)
            passed += [filter_fd, student_fd, args_fd]
            argv = [BWRAP, "--args", str(args_fd), *full[split:]]
            env = {"PATH": "/usr/bin:/bin"}
        else:  # --no-sandbox: the same worker, without namespaces, as the grader's own user
            python = str(Path(sys.prefix) / "bin" / "python")
            argv = [python, "-s", "-B", "-c", BOOT.format(inside=str(self.edition))]
            env = environment(theirs.fileno(), uid=os.getuid(), isolated=False)
            self.scratch = tempfile.mkdtemp(prefix="lecture12-no-sandbox-")
            env["L12_SCRATCH"] = env["HOME"] = env["TMPDIR"] = self.scratch
            env["MPLCONFIGDIR"] = os.path.join(self.scratch, ".matplotlib")
        groups, name = self.groups, self.name

        def join_groups() -> None:  # in the child, before bwrap runs: everything it starts is inside
            if groups is not None:
                groups.join(name, os.getpid())

        try:
            self.process = subprocess.Popen(
                argv,
                env=env,
                cwd=self.scratch if not self.isolated else "/",
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=self._errors,  # a file, not a pipe: a worker that writes a lot must never block
                pass_fds=tuple(passed),
                start_new_session=True,
                preexec_fn=join_groups if groups is not None else None,
            )
        finally:
            theirs.close()
            for fd in passed[1:]:
                os.close(fd)
        self.zygote = ours
        ready = read_line(ours, time.monotonic() + 300)
        if not ready or ready.get("ready") is not True:
            error = self._error()
            self.close()
            raise GradeError(f"the grading sandbox did not start: {error}")

    def stop(self) -> None:
        """End the current student's box and everything in it (returns once all of it is gone)."""
        if self.control is not None:
            self.control.close()
            self.control = None
            if not self.isolated:
                self.close()
                return
            try:
                self.zygote.sendall(b"end")
                ended = read_line(self.zygote, time.monotonic() + 60)
            except (OSError, AttributeError):
                ended = None
            if not ended or ended.get("ended") is not True:
                self.close()  # the zygote cannot vouch for the end: the whole sandbox goes

    def close(self) -> None:
        """Stop the slot's sandbox and everything in it."""
        for end in (self.control, self.zygote):
            if end is not None:
                end.close()
        self.control = self.zygote = None
        if self.process is not None:
            try:
                os.killpg(self.process.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
            self.process.wait()
            self.process = None
            self._errors.close()
        if self.scratch is not None:
            shutil.rmtree(self.scratch, ignore_errors=True)
            self.scratch = None

    def running(self) -> bool:
        """Whether a student's box is up."""
        return self.control is not None and self.process is not None and self.process.poll() is None

    def exercise(self, job: dict):
        """Start one exercise in a fresh child of the worker; ``job`` goes to the child only.

        ``job`` holds :class:`l12sandbox.protocol.Job`'s fields but its ``id``, which this slot gives.
        """
        from l12sandbox.protocol import Job

        if not self.running():
            self.start()
        self.count += 1
        full = Job(id=self.count, **job)
        pipes = [os.pipe() for _ in range(3)]  # job, result, denials: (read, write) each
        theirs = [pipes[0][0], pipes[1][1], pipes[2][1]]
        os.set_blocking(pipes[2][1], False)  # a student who floods it cannot hang their own exercise on it
        try:
            socket.send_fds(
                self.control, [json.dumps({"id": full.id, "wall": self.limits.wall}).encode()], theirs
            )
        except OSError:
            for read, write in pipes:
                os.close(read)
                os.close(write)
            self.start()
            return self.exercise(job)
        for fd in theirs:
            os.close(fd)
        return Session(self, full, job_w=pipes[0][1], result_r=pipes[1][0], denial_r=pipes[2][0])


def cleanup(edition: Path) -> None:
    """Remove the sandbox edition's folder."""
    shutil.rmtree(edition, ignore_errors=True)
