"""What runs inside a grading sandbox: a preloaded zygote, a fresh box per student, a child per exercise.

Started by :mod:`lecture12.grade.sandbox` in a slot's bubblewrap sandbox, with this package and the
sandbox edition of lecture12 (:mod:`lecture12.grade.edition`) first on its path and one control socket
(its fd in ``L12_CONTROL_FD``). It imports numpy, scipy, control and lecture12 once, makes itself
non-dumpable and answers ``ready``. It is then the slot's zygote: for each student it is handed a socket
and forks that student's box (:mod:`l12sandbox.fresh`: new mount, IPC and PID namespaces, fresh tmpfs
folders, no privilege, the seccomp filter), whose worker answers ``ready`` on it. Then, per exercise,
it receives three fresh pipes over the socket and forks; the child (:mod:`l12sandbox.child`) reads its own
job from the first, so the worker never holds student data. When the child ends (or its wall-clock cap
passes) the worker kills every process left in the sandbox's PID namespace, removes every System V IPC
object and empties the writable tmpfs folders, and reports how the child ended (a
:class:`~l12sandbox.protocol.Report` carrying the exercise's id). The box ends with the student (or with
any exercise that did not end cleanly); with ``--no-sandbox`` the same loop runs in a process per student.
"""

from __future__ import annotations

import json
import os
import select
import signal
import socket
import time

from .protocol import DENIAL_FD, Report

#: the folders student code may write in, emptied after each exercise
SCRATCH = ("/tmp", "/dev/shm")


def isolated() -> bool:
    """Whether this worker is a student's box: PID 1 of a PID namespace of its own, in a sandbox.

    Only then may it signal every process it can see and empty its scratch folders: outside a sandbox
    (``--no-sandbox``) that would reach the whole machine.
    """
    return os.environ.get("L12_ISOLATED") == "1" and os.getpid() == 1


def _kill_the_rest(child: int, sandboxed: bool) -> None:
    """SIGKILL what the exercise left running.

    In a sandbox: every process of its PID namespace but the worker and the namespace's init. Without
    one: only the child's own process group (a process that left it escapes: no isolation).
    """
    if not sandboxed:
        try:
            os.killpg(child, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        return
    me = os.getpid()
    for _ in range(1000):
        try:
            os.kill(-1, signal.SIGKILL)
        except ProcessLookupError:
            pass
        while True:
            try:
                pid, _ = os.waitpid(-1, os.WNOHANG)
            except ChildProcessError:
                break
            if pid == 0:
                break
        others = [p for p in os.listdir("/proc") if p.isdigit() and int(p) not in (1, me)]
        if not others:
            return
        time.sleep(0.001)


def _remove_ipc() -> None:
    """Remove every System V shared memory segment, message queue and semaphore set of this namespace.

    The sandbox has an IPC namespace of its own and every process in it is this worker's uid, so each
    object found is one a child made; the namespace itself goes with the student's sandbox.
    """
    import ctypes

    libc = ctypes.CDLL(None, use_errno=True)
    ipc_rmid = 0
    for kind, remove in (("shm", libc.shmctl), ("msg", libc.msgctl), ("sem", libc.semctl)):
        try:
            with open(f"/proc/sysvipc/{kind}") as table:
                lines = table.read().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            fields = line.split()
            if len(fields) > 1 and fields[1].lstrip("-").isdigit():
                ident = int(fields[1])
                if kind == "sem":
                    remove(ident, 0, ipc_rmid)
                else:
                    remove(ident, ipc_rmid, None)


def _wipe(folder: str) -> None:
    """Empty ``folder``, leaving the read-only mounts inside it alone (a venv under /tmp is one).

    A folder the student made unwritable or unreadable is made writable first (the worker is its owner).
    """
    try:
        os.chmod(folder, 0o700) if folder not in SCRATCH else None
        entries = list(os.scandir(folder))
    except OSError:
        return
    for entry in entries:
        try:
            if entry.is_dir(follow_symlinks=False):
                if os.path.ismount(entry.path):
                    continue
                _wipe(entry.path)
                os.rmdir(entry.path)  # fails, and stays, where a mount is inside
            else:
                os.unlink(entry.path)
        except OSError:
            pass


def _clean(child: int, sandboxed: bool, scratch: list[str]) -> None:
    _kill_the_rest(child, sandboxed)
    if sandboxed:
        _remove_ipc()
    for folder in scratch:
        _wipe(folder)


def _font_cache() -> None:
    """Start matplotlib's cache from the grader's font list (``L12_FONT_CACHE``), if there is one."""
    source, target = os.environ.get("L12_FONT_CACHE"), os.environ.get("MPLCONFIGDIR")
    if not source or not target or not os.path.isdir(source):
        return
    os.makedirs(target, mode=0o700, exist_ok=True)
    for name in os.listdir(source):
        if name.endswith(".json"):
            with open(os.path.join(source, name), "rb") as given:
                data = given.read()
            with open(os.path.join(target, name), "wb") as copy:
                copy.write(data)


def _preload() -> None:
    import control as _control  # noqa: F401 - preloaded for every child
    import numpy  # noqa: F401
    import scipy.integrate  # noqa: F401
    import scipy.linalg  # noqa: F401

    import lecture12  # the sandbox edition
    import lecture12._grading  # noqa: F401 - and what each child imports: the stand-ins, the stepping
    import lecture12._stepping  # noqa: F401
    from lecture12 import checks, quiz, widgets  # noqa: F401

    from . import ahead, child, plain  # noqa: F401

    for name in lecture12.__all__:  # the lazy public API, loaded once here rather than in every child
        getattr(lecture12, name)


def _serve(control: socket.socket, sandboxed: bool) -> None:
    """Answer one student's exercises on ``control`` (the loop of the module docstring)."""
    scratch = [folder for folder in SCRATCH if os.path.isdir(folder)] if sandboxed else []
    if not sandboxed:
        scratch = [os.environ["L12_SCRATCH"]]
        if not os.path.basename(scratch[0]).startswith("lecture12-no-sandbox-"):
            raise RuntimeError(f"refusing to empty {scratch[0]!r} outside a sandbox")
    for folder in scratch:
        _wipe(folder)
    if sandboxed:
        _font_cache()  # onto this student's own fresh /tmp
    control.sendall(b'{"ready": true}\n')
    from .child import child

    while True:
        try:
            message, fds, _, _ = socket.recv_fds(control, 1024, 3)
        except OSError:
            return
        if not message:
            return
        if message.startswith(b"kill"):  # late: its child had already ended
            for fd in fds:
                os.close(fd)
            continue
        request = json.loads(message)
        ident, wall = int(request["id"]), float(request["wall"])
        start = time.monotonic()
        pid = os.fork()
        if pid == 0:
            control.close()
            os.dup2(fds[0], 0)
            os.dup2(fds[1], 1)
            os.dup2(fds[2], DENIAL_FD)
            null = os.open(os.devnull, os.O_RDWR)
            os.dup2(null, 2)
            os.closerange(DENIAL_FD + 1, 1 << 16)
            os.setsid()
            os.chdir(scratch[0])
            child()
        for fd in fds:
            os.close(fd)
        pidfd = os.pidfd_open(pid)
        ready, _, _ = select.select([pidfd, control], [], [], wall)
        walled = not ready
        if walled or control in ready:  # the backstop passed, or the grader says the child ran out of time
            os.kill(pid, signal.SIGKILL)
            if control in ready:
                control.recv(64)
        _, status, usage = os.wait4(pid, 0)
        os.close(pidfd)
        _clean(pid, sandboxed, scratch)
        report = Report(
            id=ident,
            status=status,
            wall=walled,
            cpu=float(usage.ru_utime + usage.ru_stime),
            seconds=float(time.monotonic() - start),
        )
        control.sendall(report.to_line())


def _zygote(control: socket.socket) -> None:
    """Fork a fresh box (:mod:`l12sandbox.fresh`) for each ``student`` message; end it on ``end``.

    The zygote answers ``ended`` only once the box's forked process is reaped, that is once every process of
    the student's PID namespace is gone.
    """
    import ctypes

    from . import fresh

    with os.fdopen(int(os.environ["L12_SECCOMP_FD"]), "rb") as given:
        policy = given.read()
    tmpfs, uid = int(os.environ["L12_TMPFS"]), int(os.environ.get("L12_UID", "65534"))
    kept = [path for path in os.environ.get("L12_TMP_BINDS", "").split(":") if path]
    if ctypes.CDLL(None).prctl(4, 0, 0, 0, 0) != 0:  # PR_SET_DUMPABLE 0: no box may read the zygote
        raise OSError("prctl(PR_SET_DUMPABLE, 0) failed")
    control.sendall(b'{"ready": true}\n')
    box = None

    def end() -> None:
        # SIGKILL to the box's PID 1 ends its namespace: the kernel kills every process in it, and the
        # forked process that waits for PID 1 exits only once they are all gone (then it is reaped here)
        if box is not None:
            outer, inner = box
            try:
                os.kill(inner if inner > 0 else outer, signal.SIGKILL)
            except ProcessLookupError:
                pass
            os.waitpid(outer, 0)

    while True:
        try:
            message, fds, _, _ = socket.recv_fds(control, 64, 1)
        except OSError:
            message, fds = b"", []
        if not message:
            end()
            return
        end()
        box = None
        if message == b"student" and len(fds) == 1:
            theirs = socket.socket(fileno=fds[0])

            def serve(theirs=theirs) -> None:
                control.close()
                _serve(theirs, isolated())

            box = fresh.student(tmpfs, uid, policy, serve, kept)
            theirs.close()
        else:
            for fd in fds:
                os.close(fd)
            control.sendall(b'{"ended": true}\n')


def main() -> None:
    """Run the worker (see the module docstring): a zygote in a sandbox, else one student's loop."""
    import ctypes

    control = socket.socket(fileno=int(os.environ["L12_CONTROL_FD"]))
    if os.environ.get("L12_ISOLATED") == "1":
        _font_cache()  # python-control imports pyplot, which reads the font list once, here
        _preload()
        _zygote(control)
        return
    _preload()
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(4, 0, 0, 0, 0) != 0:  # PR_SET_DUMPABLE 0
        raise OSError(ctypes.get_errno(), "prctl(PR_SET_DUMPABLE, 0) failed")
    _serve(control, False)


if __name__ == "__main__":
    main()
