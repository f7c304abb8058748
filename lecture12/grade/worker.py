"""What runs inside a grading sandbox: a preloaded worker that forks one child per exercise.

Started by :mod:`lecture12.grade.sandbox` as ``python -m l12sandbox.worker`` inside bubblewrap, with the
sandbox edition of lecture12 (:mod:`lecture12.grade.edition`) on its path and one control socket (its fd in
``L12_CONTROL_FD``). It imports numpy, scipy, control and lecture12 once, makes itself non-dumpable (no
child may ptrace it or read its memory) and answers ``ready``. Then, per exercise, it receives two fresh
pipes over the socket and forks; the child reads its own job from the first pipe, so the worker never holds
student data. When the child ends (or its wall-clock cap passes) the worker kills every process left in the
sandbox's PID namespace, empties the writable tmpfs, and reports how the child ended.

The child, before student code: only its two pipes stay open (as fds 0 and 1; fd 2 is /dev/null),
limits on CPU seconds, memory, processes and file size are set, and ``print`` goes to a capped buffer.
It runs the course's import cell and the solution cells, then answers each call the trusted grader sends
(the arguments as plain data, :mod:`.plain`) with the plain-data result. Only stdlib, numpy and the
sandbox edition are imported here: this file is copied into the sandbox.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import struct
import sys
import time

from . import plain

#: the largest message a child reads (the trusted grader sends its own arguments)
READ_LIMIT = 64 << 20
#: bytes a solution may print before it is stopped
OUTPUT_LIMIT = 1 << 20


def read_message(fd: int, limit: int = READ_LIMIT):
    """One length-prefixed JSON message from ``fd`` (None at end of file)."""
    head = _read_exactly(fd, 4)
    if head is None:
        return None
    (size,) = struct.unpack("<I", head)
    if size > limit:
        raise ValueError(f"message of {size} bytes exceeds {limit}")
    body = _read_exactly(fd, size)
    if body is None:
        return None
    return json.loads(body)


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


def _limits(job: dict) -> None:
    import resource

    with open("/proc/self/status") as status:
        size = next(int(line.split()[1]) * 1024 for line in status if line.startswith("VmSize:"))
    memory = size + int(job["memory"])
    resource.setrlimit(resource.RLIMIT_AS, (memory, memory))
    cpu = int(job["cpu"])
    resource.setrlimit(resource.RLIMIT_CPU, (cpu, cpu + 1))
    resource.setrlimit(resource.RLIMIT_NPROC, (int(job["processes"]), int(job["processes"])))
    resource.setrlimit(resource.RLIMIT_FSIZE, (int(job["file_size"]), int(job["file_size"])))
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # an oversized write fails instead of killing


def child(job_fd: int, result_fd: int) -> None:
    """Run one exercise (see the module docstring); never returns."""
    status = 0
    try:
        _child(job_fd, result_fd)
    except BaseException:  # noqa: BLE001 - the grader sees the pipe close and the exit status
        status = 70
    os._exit(status)


def _child(job_fd: int, result_fd: int) -> None:
    job = read_message(job_fd)
    if job is None:
        return
    _limits(job)
    capped = _Capped()
    sys.stdout = sys.stderr = sys.__stdout__ = sys.__stderr__ = capped
    import lecture12._grading as grading

    denied = grading.DENIED  # the list itself: student code may rebind the module's names
    namespace = {"__name__": "__main__"}
    labels = {label for label, _ in job["cells"]}
    error = None
    try:
        exec(compile(job["setup"], "<import cell>", "exec"), namespace)  # noqa: S102
        for label, source in job["cells"]:
            exec(compile(source, label, "exec"), namespace)  # noqa: S102 - the student's cell, sandboxed
    except SyntaxError as failure:
        error = f"your solution cell has a syntax error on line {failure.lineno}: {failure.msg}"
    except Exception as failure:  # noqa: BLE001 - the student's bug
        error = f"your solution cell raised {_describe(failure)}{_student_line(failure, labels)}"
    except BaseException as failure:  # noqa: BLE001 - sys.exit, KeyboardInterrupt, the output limit
        error = _describe(failure)
    fn = namespace.get(job["function"])
    if error is None and job["function"] not in namespace:
        error = f"your solution cell does not define {job['function']}()"
    answer = {"error": error, "callable": callable(fn), "denied": list(denied)}
    if error is None and not callable(fn):
        answer["value"] = plain.encode(fn)
    write_message(result_fd, answer)
    while True:
        message = read_message(job_fd)
        if message is None:
            return
        if "ahead" in message:
            reply = {"ahead": _run_ahead(fn, plain.decode(message["ahead"]), labels)}
            last = reply["ahead"] and reply["ahead"]["last"]
            fatal = isinstance(last, dict) and last.get("fatal") is True
        elif "call" in message:
            reply = _answer(fn, plain.decode(message["call"]), plain.decode(message["kwargs"]), labels)
            fatal = reply.get("fatal") is True
        else:
            return
        reply["denied"] = list(denied)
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


#: the answers a closed loop run ahead carries as one float each (see :func:`_run_ahead`), by code
FAST_KINDS = ("float", "int", "float64", "array0", "array1", "array11")
_ARRAY_KINDS = {(): 3, (1,): 4, (1, 1): 5}


def _fast_kind(value) -> int | None:
    """Return the code of ``value`` in :data:`FAST_KINDS`, or None when it must travel as plain data."""
    import numpy as np

    kind = type(value)
    if kind is float:
        return 0
    if kind is int:
        return 1 if abs(value) <= 2**53 else None
    if kind is np.float64:
        return 2
    if kind is np.ndarray and value.dtype.str == "<f8":
        return _ARRAY_KINDS.get(value.shape)
    return None


class _FloatingPoint:
    """numpy's floating-point settings (``np.errstate``): the student's around each call, the loop's between.

    In a ``with`` block it swaps them per call in one step (numpy's context variable, where it has one),
    so that the student's function sees its own settings, as in a call from the grader, and changes to
    them carry from one call to the next; leaving the block puts the student's back.
    """

    def __init__(self):
        try:
            from numpy._core.umath import _extobj_contextvar as var
        except ImportError:  # another numpy: the slower public calls
            var = None
        self.var = var
        self.saved = self._get()

    def _get(self):
        import numpy as np

        return self.var.get() if self.var is not None else np.geterr()

    def _set(self, value) -> None:
        import numpy as np

        if self.var is not None:
            self.var.set(value)
        else:
            np.seterr(**value)

    def __enter__(self):
        return self

    def student(self) -> None:
        self.outer = self._get()
        self._set(self.saved)

    def loop(self) -> None:
        self.saved = self._get()
        self._set(self.outer)

    def __exit__(self, *exc) -> None:
        self._set(self.saved)


class _Stop(BaseException):
    """Ends a closed loop run ahead (an answer the loop cannot step on, or a raise)."""


def _run_ahead(fn, plan: dict, labels: set[str]) -> dict | None:
    """Run a checker's closed loop here, the student's function called once per sample (see below).

    ``plan`` is the loop (:class:`lecture12._stepping.HeldLoop`'s arrays, from the trusted grader) and
    how each call's arguments are read off the sample. The loop is the sandbox edition's own copy of the
    one the grader runs, so an honest run reaches the very states the grader's will; the grader answers
    its calls from this run only where their arguments agree bit for bit, and calls again otherwise.
    The run stops at the first answer that is not one finite number (it travels as plain data in
    ``last``) or that raised. Returns the states and answers, or None if the loop cannot run here.
    """
    import math

    import numpy as np

    try:
        from lecture12._stepping import HeldLoop

        arrays = [plan[key] for key in ("t", "x0", "Phi", "gamma_u", "drive")]
        loop = HeldLoop(*arrays, float(plan["bound"]))
        columns, types = plan["columns"], plan["column_types"]
        template = plan["arguments"]
    except Exception:  # noqa: BLE001 - student code may have broken the edition: the grader calls instead
        return None
    states, values, kinds = [], [], []
    last = None
    settings = _FloatingPoint()  # the student's floating-point settings, swapped in around each call

    def arguments(k, time, x):
        out = []
        for item in template:
            part = item[0]
            if part == "time":
                out.append(time)
            elif part == "state":
                out.append(x.copy())
            elif part == "entry":
                out.append(x[item[1]])
            elif part == "signal":
                value = columns[k, item[1]]
                out.append(float(value) if types[item[1]] == "float" else value)
            else:
                out.append(item[1])
        return out

    def policy(time, x):
        nonlocal last
        k = len(states)
        args = arguments(k, time, x)
        state = x.copy()
        settings.student()
        try:
            result = fn(*args)
            kind = _fast_kind(result)
            if kind is None:
                last = {"returned": plain.encode(result)}
        except BaseException as failure:  # noqa: BLE001 - what the student's function raised
            last = _raised(failure, labels)
        finally:
            settings.loop()
        states.append(state)
        if last is not None:
            raise _Stop
        value = float(result) if kind < 3 else float(result.reshape(()))
        values.append(value)
        kinds.append(kind)
        if not math.isfinite(value):
            raise _Stop
        return value

    try:
        with settings:
            loop.run(policy)
    except _Stop:
        pass
    except Exception:  # noqa: BLE001 - the loop's own code failed (patched by student code): stop here
        pass
    if not states:
        return None
    n = len(states[0])
    return {
        "states": plain.encode(np.array(states, dtype=float).reshape(len(states), n)),
        "values": plain.encode(np.array(values, dtype=float)),
        "kinds": plain.encode(np.array(kinds, dtype=np.uint8)),
        "last": last,
    }


def isolated() -> bool:
    """Whether this worker runs in a sandbox's own PID namespace (its init is bwrap, not the system's).

    Only then may it signal every process it can see and empty ``/tmp``: outside a sandbox
    (``--no-sandbox``) that would reach the whole machine.
    """
    try:
        with open("/proc/1/cmdline", "rb") as handle:
            init = handle.read().split(b"\0")[0]
    except OSError:
        return False
    return os.environ.get("L12_ISOLATED") == "1" and os.path.basename(init) == b"bwrap" and os.getpid() != 1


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


def _wipe(folder: str) -> None:
    """Empty ``folder``, leaving the read-only mounts inside it alone (a venv under /tmp is one)."""
    with os.scandir(folder) as entries:
        for entry in entries:
            if entry.is_dir(follow_symlinks=False):
                if os.path.ismount(entry.path):
                    continue
                _wipe(entry.path)
                remove = os.rmdir  # fails, and stays, where a mount is inside
            else:
                remove = os.unlink
            try:
                remove(entry.path)
            except OSError:
                pass


def main() -> None:
    """Run the worker's loop (see the module docstring)."""
    import ctypes

    if os.getuid() == 0:  # bwrap ran as root: drop to the unprivileged user before anything else
        uid = int(os.environ.get("L12_UID", "65534"))
        os.setgroups([])
        os.setgid(uid)
        os.setuid(uid)
    control = socket.socket(fileno=int(os.environ["L12_CONTROL_FD"]))
    import control as _control  # noqa: F401 - preloaded for every child
    import numpy  # noqa: F401
    import scipy.integrate  # noqa: F401
    import scipy.linalg  # noqa: F401

    import lecture12  # the sandbox edition
    import lecture12._grading  # noqa: F401 - and what each child imports: the stand-ins, the stepping
    import lecture12._stepping  # noqa: F401
    from lecture12 import checks, quiz, widgets  # noqa: F401

    for name in lecture12.__all__:  # the lazy public API, loaded once here rather than in every child
        getattr(lecture12, name)

    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(4, 0, 0, 0, 0) != 0:  # PR_SET_DUMPABLE 0
        raise OSError(ctypes.get_errno(), "prctl(PR_SET_DUMPABLE, 0) failed")
    sandboxed = isolated()
    scratch = "/tmp" if sandboxed else os.environ["L12_SCRATCH"]
    if not sandboxed and not os.path.basename(scratch).startswith("lecture12-no-sandbox-"):
        raise RuntimeError(f"refusing to empty {scratch!r} outside a sandbox")
    _wipe(scratch)
    control.sendall(b'{"ready": true}\n')
    while True:
        try:
            message, fds, _, _ = socket.recv_fds(control, 1024, 2)
        except OSError:
            return
        if not message:
            return
        if message == b"kill\n":  # late: its child had already ended
            continue
        wall = float(json.loads(message)["wall"])
        start = time.monotonic()
        pid = os.fork()
        if pid == 0:
            control.close()
            os.dup2(fds[0], 0)
            os.dup2(fds[1], 1)
            null = os.open(os.devnull, os.O_RDWR)
            os.dup2(null, 2)
            os.closerange(3, 1 << 16)
            os.setsid()
            os.chdir(scratch)
            child(0, 1)
        for fd in fds:
            os.close(fd)
        pidfd = os.pidfd_open(pid)
        import select

        ready, _, _ = select.select([pidfd, control], [], [], wall)
        walled = not ready
        if walled or control in ready:  # the backstop passed, or the grader says the child ran out of time
            os.kill(pid, signal.SIGKILL)
            if control in ready:
                control.recv(64)
        _, status, usage = os.wait4(pid, 0)
        os.close(pidfd)
        _kill_the_rest(pid, sandboxed)
        _wipe(scratch)
        report = {
            "status": status,
            "wall": walled,
            "cpu": usage.ru_utime + usage.ru_stime,
            "seconds": time.monotonic() - start,
        }
        control.sendall(json.dumps(report).encode() + b"\n")


if __name__ == "__main__":
    main()
