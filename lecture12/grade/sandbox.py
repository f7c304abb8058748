"""The line of trust: student code runs only in a bubblewrap sandbox, and only plain data crosses back.

A :class:`Slot` starts one sandbox with ``bwrap`` (Debian package ``bubblewrap``) that runs the worker of
:mod:`lecture12.grade.worker`. The sandbox has its own mount, PID, network, IPC and UTS namespaces; it
sees the system's ``/usr``, Python's prefix and the venv read-only, the sandbox edition of lecture12
(:mod:`lecture12.grade.edition`) where ``import lecture12`` looks, and a fresh tmpfs as ``/tmp``, the only
writable place. It does not see the submissions, the output folder, the instructor notebooks or the
repository. The environment is cleared; it dies with the grader. Run as root, the worker drops at once to a
uid of its slot's own (:func:`slot_uids`: no account, no other process): the kernel counts processes
(``RLIMIT_NPROC``) per uid, so a student who holds every process one slot may have leaves the student of
another slot theirs. Run as another user, bwrap uses an unprivileged user namespace per slot, in which the
kernel counts the slot's processes apart from every other.

:meth:`Slot.exercise` runs one exercise: it hands the worker two fresh pipes, sends the job (the import
cell, the solution cells, the limits) and returns a :class:`Session` whose :meth:`Session.call` sends one
call's arguments and reads back the result. Every message read back is capped in size and checked
against its schema; a bad one raises :class:`Broken`, which ends that exercise only.
"""

from __future__ import annotations

import json
import os
import select
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lecture12.grade import plain
from lecture12.grade.inputs import GradeError

__all__ = ["Broken", "Limits", "Session", "Slot", "available", "slot_uids"]

#: the largest message read back from a sandbox
RESULT_LIMIT = 32 << 20
NOBODY = 65534
#: as root, the slots' uids are looked for from here up (far above any account's and container ranges')
SLOT_UID_BASE = 0x4C310000
BWRAP = "/usr/bin/bwrap"
HOW_TO_FIX = (
    "install bubblewrap (as root: apt-get install bubblewrap) and, when not root, allow unprivileged user "
    "namespaces (sysctl kernel.unprivileged_userns_clone=1 or kernel.apparmor_restrict_unprivileged_userns=0)"
)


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


class Broken(Exception):
    """What a sandbox sent back is not a valid answer (too large, malformed, or it ended)."""


def available() -> str:
    """Return why sandboxes cannot run here ('' when they can)."""
    if not Path(BWRAP).is_file():
        return f"{BWRAP} is missing"
    result = subprocess.run(
        [BWRAP, *_namespaces(), "--ro-bind", "/", "/", "--proc", "/proc", "--dev", "/dev", "true"],
        capture_output=True,
        text=True,
        check=False,
    )
    if result.returncode != 0:
        return f"bwrap cannot create namespaces here: {result.stderr.strip()[:300]}"
    return ""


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


def _namespaces() -> list[str]:
    flags = ["--unshare-pid", "--unshare-net", "--unshare-ipc", "--unshare-uts", "--unshare-cgroup-try"]
    if os.geteuid() == 0:
        return [*flags, "--cap-add", "CAP_SETUID,CAP_SETGID"]  # the worker drops to its slot's uid at once
    return [*flags, "--unshare-user"]


def _mounts(edition: Path, limits: Limits) -> list[str]:
    """Return the sandbox's mounts: system and Python read-only, the edition, a tmpfs; nothing else."""
    import lecture12

    # The tmpfs first: a checkout (and so its venv) may itself live under /tmp, and a bind made before
    # the tmpfs would be hidden by it; binds under /tmp then land inside the tmpfs.
    made = {"/", "/tmp"}
    args: list[str] = ["--perms", "01777", "--size", str(limits.tmpfs), "--tmpfs", "/tmp"]

    def parents(path: str) -> None:
        parts = Path(path).parts
        for i in range(2, len(parts)):
            folder = str(Path(*parts[:i]))
            if folder not in made:
                made.add(folder)
                args.extend(["--perms", "0755", "--dir", folder])

    def bind(source: str, target: str | None = None) -> None:
        target = target or source
        parents(target)
        args.extend(["--ro-bind", source, target])
        made.add(target)

    bind("/usr")
    for name in ("bin", "lib", "lib64", "sbin"):
        path = Path("/") / name
        if path.is_symlink():
            args.extend(["--symlink", os.readlink(path), str(path)])
        elif path.is_dir():
            bind(str(path))
    for name in ("/etc/ld.so.cache", "/etc/localtime"):
        if Path(name).exists():
            bind(name)
    prefixes = {str(Path(p).resolve()) for p in (sys.base_prefix, sys.prefix)}
    for prefix in sorted(prefixes):
        if not prefix.startswith("/usr"):
            bind(prefix)
    package = str(Path(lecture12.__file__).resolve().parent)
    bind(str(edition / "lecture12"), package)  # over the real package, wherever Python would look
    # and over any other copy on the path (a checkout on PYTHONPATH beside an installed one): the sandbox's
    # Python imports the first it finds, and a student could read or import each of them
    for entry in sys.path:
        other = Path(entry or os.getcwd()) / "lecture12"
        if (other / "__init__.py").is_file() and str(other.resolve()) not in made:
            bind(str(edition / "lecture12"), str(other.resolve()))
    bind(str(edition / "l12sandbox"), "/opt/l12sandbox/l12sandbox")
    args += ["--proc", "/proc", "--dev", "/dev"]
    return args


def _environment(control_fd: int, path: str, uid: int = NOBODY, isolated: bool = True) -> dict[str, str]:
    return {
        "L12_ISOLATED": "1" if isolated else "0",
        "PATH": "/usr/bin:/bin",
        "HOME": "/tmp",
        "PYTHONPATH": path,
        "PYTHONDONTWRITEBYTECODE": "1",
        "PYTHONHASHSEED": "0",
        "MPLBACKEND": "Agg",
        "MPLCONFIGDIR": "/tmp/.matplotlib",
        "OPENBLAS_NUM_THREADS": "1",
        "OMP_NUM_THREADS": "1",
        "MKL_NUM_THREADS": "1",
        "L12_UID": str(uid),
        "L12_CONTROL_FD": str(control_fd),
    }


def command(edition: Path, limits: Limits, control_fd: int, uid: int = NOBODY) -> list[str]:
    """Return the bwrap command line of one sandbox running the worker (as ``uid``, when root)."""
    env = _environment(control_fd, "/opt/l12sandbox", uid)
    setenv = [item for key, value in env.items() for item in ("--setenv", key, value)]
    python = str(Path(sys.prefix) / "bin" / "python")
    return [
        BWRAP,
        *_namespaces(),
        "--die-with-parent",
        "--new-session",
        "--clearenv",
        *setenv,
        *_mounts(edition, limits),
        "--chdir",
        "/tmp",
        python,
        "-s",
        "-m",
        "l12sandbox.worker",
    ]


def _read_line(sock: socket.socket, deadline: float, limit: int = 4096) -> dict | None:
    data = b""
    while not data.endswith(b"\n"):
        left = deadline - time.monotonic()
        if left <= 0:
            return None
        ready, _, _ = select.select([sock], [], [], left)
        if not ready:
            return None
        chunk = sock.recv(limit)
        if not chunk or len(data) + len(chunk) > limit:
            return None
        data += chunk
    return json.loads(data)


class Slot:
    """One sandbox, restarted when it dies; runs one exercise at a time (as ``uid``, when root)."""

    def __init__(self, edition: Path, limits: Limits, *, isolated: bool = True, uid: int = NOBODY):
        self.edition, self.limits, self.isolated, self.uid = edition, limits, isolated, uid
        self.process: subprocess.Popen | None = None
        self.control: socket.socket | None = None
        self.scratch: str | None = None

    def start(self) -> None:
        """Start the sandbox and wait until its worker has preloaded the course's modules."""
        self.stop()
        self._errors = tempfile.TemporaryFile()
        ours, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)  # one message per send
        os.set_inheritable(theirs.fileno(), True)
        if self.isolated:
            # bwrap itself gets no environment of the grader's either: without root, its pid 1 inside the
            # sandbox is the student's own uid, and /proc/1/environ would show it
            argv = command(self.edition, self.limits, theirs.fileno(), self.uid)
            env = {"PATH": "/usr/bin:/bin"}
        else:  # --no-sandbox: the same worker, without namespaces, as the grader's own user
            argv = [str(Path(sys.prefix) / "bin" / "python"), "-s", "-m", "l12sandbox.worker"]
            env = _environment(theirs.fileno(), str(self.edition), uid=os.getuid(), isolated=False)
            self.scratch = tempfile.mkdtemp(prefix="lecture12-no-sandbox-")
            env["L12_SCRATCH"] = env["HOME"] = env["TMPDIR"] = self.scratch
            env["MPLCONFIGDIR"] = os.path.join(self.scratch, ".matplotlib")
        self.process = subprocess.Popen(
            argv,
            env=env,
            cwd=None if self.isolated else self.scratch,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=self._errors,  # a file, not a pipe: a worker that writes a lot must never block
            pass_fds=(theirs.fileno(),),
            start_new_session=True,
        )
        theirs.close()
        self.control = ours
        ready = _read_line(ours, time.monotonic() + 300)
        if not ready or ready.get("ready") is not True:
            self._errors.seek(0)
            error = self._errors.read().decode(errors="replace")[-2000:] if self.process.poll() else ""
            self.stop()
            raise GradeError(f"the grading sandbox did not start: {error or 'no answer'}")

    def stop(self) -> None:
        """Stop the sandbox and everything in it."""
        if self.control is not None:
            self.control.close()
            self.control = None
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

    def exercise(self, job: dict) -> Session:
        """Start one exercise in a fresh child of the worker; ``job`` goes to the child only."""
        if self.process is None or self.process.poll() is not None:
            self.start()
        job_r, job_w = os.pipe()
        result_r, result_w = os.pipe()
        try:
            socket.send_fds(
                self.control, [json.dumps({"wall": self.limits.wall}).encode()], [job_r, result_w]
            )
        except OSError:
            for fd in (job_r, job_w, result_r, result_w):
                os.close(fd)
            self.start()
            return self.exercise(job)
        os.close(job_r)
        os.close(result_w)
        return Session(self, job_w, result_r, job)


class Session:
    """One exercise's conversation with its child: the first answer, then one result per call."""

    def __init__(self, slot: Slot, job_w: int, result_r: int, job: dict):
        self.slot, self.job_w, self.result_r = slot, job_w, result_r
        self.busy = 0.0  # seconds the child took to answer: the wall-clock cap counts only these
        self.walled = False
        self.ended = False
        self.denied: list[str] = []
        self.printed = 0
        try:
            _send(job_w, job)
            self.answer = self._read(("error", "callable", "denied"))
        except Broken:
            self.answer = None
            self.ended = True

    def _read(self, fields) -> dict:
        from lecture12.grade.worker import read_message

        start = time.monotonic()
        self.deadline = start + max(0.0, self.slot.limits.wall - self.busy)
        ready, _, _ = select.select([self.result_r], [], [], self.deadline - start)
        try:
            if not ready:
                raise Broken("no answer within the wall-clock cap")
            message = _with_deadline(lambda: read_message(self.result_r, RESULT_LIMIT), self)
        except Broken:
            self.walled = True
            raise
        except (ValueError, UnicodeDecodeError, OSError, RecursionError) as error:
            raise Broken(f"the sandbox sent a malformed result ({str(error)[:200]})") from None
        finally:
            self.busy += time.monotonic() - start
        if message is None:
            raise Broken("the sandbox ended before it answered")
        if not isinstance(message, dict) or not any(key in message for key in fields):
            raise Broken("the sandbox sent a result that is not an answer")
        denied = message.get("denied", [])
        if not isinstance(denied, list) or not all(isinstance(name, str) for name in denied):
            raise Broken("the sandbox sent a malformed result (denied)")
        self.denied = [name[:200] for name in denied[:20]]
        printed = message.get("printed", 0)
        self.printed = printed if type(printed) is int else 0
        return message

    def call(self, args: tuple, kwargs: dict) -> dict:
        """Send one call and return its checked reply: ``{"returned": value}`` or ``{"raised": ...}``."""
        if self.ended:
            raise Broken("the exercise already ended")
        try:
            _send(self.job_w, {"call": plain.encode(args), "kwargs": plain.encode(kwargs)})
        except OSError:
            self.ended = True
            raise Broken("the sandbox ended before it answered") from None
        try:
            reply = self._read(("returned", "raised"))
        except Broken:
            self.ended = True
            raise
        if "returned" in reply:
            try:
                return {"returned": plain.decode(reply["returned"])}
            except (ValueError, TypeError, KeyError, AttributeError, OverflowError, RecursionError) as error:
                self.ended = True
                raise Broken(f"the sandbox sent a malformed result ({str(error)[:200]})") from None
        raised, message = reply.get("raised"), reply.get("message", "")
        if type(raised) is not str or type(message) is not str:
            self.ended = True
            raise Broken("the sandbox sent a malformed result (raised)")
        if reply.get("fatal") is True:
            self.ended = True
        return {"raised": raised[:80], "message": message[:4000], "fatal": reply.get("fatal") is True}

    def ahead(self, plan: dict, states: int, size: int) -> dict | None:
        """Have the child run a closed loop in one go (see :func:`lecture12.grade.worker._run_ahead`).

        ``plan`` holds the loop's arrays and how each call's arguments are read off the sample; the loop
        has ``size`` samples of ``states`` states. Returns the checked run: ``states`` (S, n) float64,
        ``answers`` (what each of the first S calls returned, or raised), or None when the child could
        not run it. A reply of the wrong shape, type or size raises :class:`Broken`.
        """
        if self.ended:
            raise Broken("the exercise already ended")
        try:
            _send(self.job_w, {"ahead": plain.encode(plan)})
        except OSError:
            self.ended = True
            raise Broken("the sandbox ended before it answered") from None
        try:
            reply = self._read(("ahead",))
            run = _checked_run(reply["ahead"], states, size)
        except Broken:
            self.ended = True
            raise
        if run is not None and run["answers"] and run["answers"][-1].get("fatal"):
            self.ended = True
        return run

    def finish(self) -> dict:
        """End the exercise; return how the child ended (``status``, ``cpu``, ``wall``), or ``lost``."""
        for fd in (self.job_w, self.result_r):
            try:
                os.close(fd)
            except OSError:
                pass
        slot = self.slot
        report = None
        try:
            if self.walled:
                slot.control.sendall(b"kill\n")  # the worker kills the child now
            report = _read_line(slot.control, time.monotonic() + slot.limits.wall + 30)
        except (OSError, ValueError):
            report = None
        if not isinstance(report, dict) or type(report.get("status")) is not int:
            slot.start()  # the worker died (a child killed it) or hung: a fresh sandbox
            return {"lost": True}
        return {**report, "wall": self.walled or report.get("wall") is True}


def _checked_raise(raised, message, fatal) -> dict:
    if type(raised) is not str or type(message) is not str or type(fatal) is not bool:
        raise Broken("the sandbox sent a malformed result (raised)")
    return {"raised": raised[:80], "message": message[:4000], "fatal": fatal}


def _checked_run(run, states: int, size: int) -> dict | None:
    """Check a closed loop's run as the sandbox sent it (exact types and shapes); rebuild each answer."""
    from lecture12.grade.worker import FAST_KINDS

    if run is None:
        return None
    if type(run) is not dict or set(run) != {"states", "values", "kinds", "last"}:
        raise Broken("the sandbox sent a malformed closed-loop run")
    try:
        x, values, kinds = (plain.decode(run[key]) for key in ("states", "values", "kinds"))
    except (ValueError, TypeError, KeyError, AttributeError, OverflowError, RecursionError) as error:
        raise Broken(f"the sandbox sent a malformed closed-loop run ({str(error)[:200]})") from None
    last = run["last"]
    if not (
        type(x) is np.ndarray
        and x.dtype == np.float64
        and x.ndim == 2
        and 1 <= x.shape[0] <= size
        and x.shape[1] == states
        and type(values) is np.ndarray
        and values.dtype == np.float64
        and values.shape in ((x.shape[0],), (x.shape[0] - 1,))
        and type(kinds) is np.ndarray
        and kinds.dtype == np.uint8
        and kinds.shape == values.shape
        and (last is None) == (values.size == x.shape[0])
        and bool(np.all(kinds < len(FAST_KINDS)))
    ):
        raise Broken("the sandbox sent a closed-loop run of the wrong shape or type")
    answers = []
    for value, kind in zip(values.tolist(), kinds.tolist(), strict=True):
        name = FAST_KINDS[kind]
        if name == "int" and not (value == int(value) and abs(value) <= 2**53):
            raise Broken("the sandbox sent a closed-loop run with a malformed int")
        answers.append({"returned": _FAST[name](value)})
    if last is not None:
        if type(last) is not dict:
            raise Broken("the sandbox sent a malformed closed-loop run (last)")
        if "returned" in last:
            try:
                answers.append({"returned": plain.decode(last["returned"])})
            except (ValueError, TypeError, KeyError, AttributeError, OverflowError, RecursionError) as error:
                raise Broken(f"the sandbox sent a malformed result ({str(error)[:200]})") from None
        else:
            answers.append(_checked_raise(last.get("raised"), last.get("message", ""), last.get("fatal")))
    return {"states": x, "answers": answers}


#: how each fast kind of answer is rebuilt from its float
_FAST = {
    "float": float,
    "int": lambda value: int(value),
    "float64": np.float64,
    "array0": lambda value: np.array(value),
    "array1": lambda value: np.array([value]),
    "array11": lambda value: np.array([[value]]),
}


def _send(fd: int, message) -> None:
    from lecture12.grade.worker import write_message

    write_message(fd, message)


def _with_deadline(read, session: Session):
    """Run ``read`` with the session's deadline as an alarm (a child that sends half a message)."""

    def expire(signum, frame):
        raise Broken("the sandbox stopped in the middle of a result")

    left = session.deadline - time.monotonic()
    if left <= 0:
        raise Broken("no answer before the wall-clock limit")
    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, left)
    try:
        return read()
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def cleanup(edition: Path) -> None:
    """Remove the sandbox edition's folder."""
    shutil.rmtree(edition, ignore_errors=True)
