"""A fresh box for each student, forked from the slot's preloaded worker: new namespaces made by the kernel.

Starting a new bubblewrap sandbox per student costs a new Python and its preload of numpy, scipy,
python-control and the edition (about 1.5 CPU s, see benchmarks/RESULTS.md). The slot's sandbox instead
keeps one preloaded process, the zygote, which runs no student code; for each student it forks a process
that asks the kernel for new mount, IPC and PID namespaces (``unshare``), mounts fresh tmpfs folders over
``/tmp`` and ``/dev/shm``, and forks the student's worker: PID 1 of the new PID namespace, with its own
``/proc``. That worker then drops every privilege (to the slot's uid as root, or every capability in the
slot's user namespace), sets ``no_new_privs``, makes itself non-dumpable and installs the grader's seccomp
filter before it runs anything of the student's. Nothing one student leaves meets the next: their files
were on a tmpfs the kernel frees with the mount namespace, their System V objects were in an IPC namespace
that goes with its last process, and their processes die with their PID namespace's init (the kernel kills
every process in it, and the zygote hears of the end only once they are gone). The zygote is the only
process that holds the capabilities to make namespaces; it reads nothing but the grader's messages.
"""

from __future__ import annotations

import ctypes
import os

_CLONE_NEWNS, _CLONE_NEWIPC, _CLONE_NEWPID = 0x00020000, 0x08000000, 0x20000000
_MS_RDONLY, _MS_NOSUID, _MS_NODEV, _MS_NOEXEC, _MS_REMOUNT, _MS_BIND = 1, 2, 4, 8, 32, 4096
_MS_REC, _MS_PRIVATE = 1 << 14, 1 << 18
_PR_SET_DUMPABLE, _PR_SET_SECCOMP, _PR_CAPBSET_DROP, _PR_SET_NO_NEW_PRIVS = 4, 22, 24, 38
_PR_CAP_AMBIENT, _PR_CAP_AMBIENT_CLEAR_ALL, _PR_SET_PDEATHSIG = 47, 4, 1
_SECCOMP_MODE_FILTER = 2
_CAPABILITY_VERSION_3 = 0x20080522

_libc = ctypes.CDLL(None, use_errno=True)


def _check(result: int, what: str) -> None:
    if result != 0:
        number = ctypes.get_errno()
        raise OSError(number, f"{what} failed: {os.strerror(number)}")


def _mount(source: str, target: str, kind: str | None, flags: int, data: str | None = None) -> None:
    encoded = [None if value is None else value.encode() for value in (source, target, kind, data)]
    result = _libc.mount(encoded[0], encoded[1], encoded[2], ctypes.c_ulong(flags), encoded[3])
    _check(result, f"mount {target}")


class _Program(ctypes.Structure):
    _fields_ = [("len", ctypes.c_ushort), ("filter", ctypes.c_void_p)]


def _drop_privileges(uid: int, policy: bytes) -> None:
    """Become ``uid`` (as root) or keep this uid with no capability, then no_new_privs and ``policy``."""
    for cap in range(64):  # the bounding set: no later execve can gain any capability back
        dropped = _libc.prctl(_PR_CAPBSET_DROP, cap, 0, 0, 0) == 0
        if not dropped and ctypes.get_errno() != 22:  # EINVAL: no such capability on this kernel
            raise OSError(ctypes.get_errno(), "prctl(PR_CAPBSET_DROP) failed")
    _check(_libc.prctl(_PR_CAP_AMBIENT, _PR_CAP_AMBIENT_CLEAR_ALL, 0, 0, 0), "clearing ambient capabilities")
    if os.getuid() == 0:
        os.setgroups([])
        os.setgid(uid)
        os.setuid(uid)  # from root to another uid: the kernel clears every capability set
    header = (ctypes.c_uint32 * 2)(_CAPABILITY_VERSION_3, 0)
    data = (ctypes.c_uint32 * 6)()  # effective, permitted, inheritable (x2 words): all empty
    _check(_libc.capset(header, data), "capset")
    with open("/proc/self/status") as status:
        held = {line.split(":")[0]: line.split()[1] for line in status if line.startswith("Cap")}
    if any(int(held[name], 16) for name in ("CapEff", "CapPrm", "CapInh", "CapAmb", "CapBnd")):
        raise OSError(f"a student's worker still holds capabilities: {held}")
    _check(_libc.prctl(_PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0), "prctl(PR_SET_NO_NEW_PRIVS)")
    _check(_libc.prctl(_PR_SET_DUMPABLE, 0, 0, 0, 0), "prctl(PR_SET_DUMPABLE, 0)")
    if not policy or len(policy) % 8:
        raise OSError("the seccomp filter is missing or malformed")
    code = ctypes.create_string_buffer(policy, len(policy))
    program = _Program(len(policy) // 8, ctypes.cast(code, ctypes.c_void_p))
    _check(_libc.prctl(_PR_SET_SECCOMP, _SECCOMP_MODE_FILTER, ctypes.byref(program), 0, 0), "seccomp filter")


def _fresh_tmp(tmpfs: int, kept: list[str]) -> None:
    """Mount fresh tmpfs folders over ``/tmp`` and ``/dev/shm``; bind the read-only trees ``kept`` again.

    ``kept`` are the sandbox's read-only binds under ``/tmp`` (a venv in a checkout there): reached through
    file descriptors opened before the new tmpfs hides them, and bound read-only at the same paths.
    """
    handles = [os.open(path, os.O_PATH) for path in kept]
    for folder in ("/tmp", "/dev/shm"):
        _mount("tmpfs", folder, "tmpfs", _MS_NOSUID | _MS_NODEV, f"size={tmpfs},mode=1777")
    for path, handle in zip(kept, handles, strict=True):
        if os.path.isdir(f"/proc/self/fd/{handle}"):
            os.makedirs(path, mode=0o755, exist_ok=True)
        else:
            os.makedirs(os.path.dirname(path), mode=0o755, exist_ok=True)
            os.close(os.open(path, os.O_CREAT | os.O_WRONLY, 0o644))
        _mount(f"/proc/self/fd/{handle}", path, None, _MS_BIND | _MS_REC)
        _mount("none", path, None, _MS_REMOUNT | _MS_BIND | _MS_RDONLY | _MS_NOSUID | _MS_NODEV)
        os.close(handle)


def student(tmpfs: int, uid: int, policy: bytes, serve, kept: list[str] = ()) -> tuple[int, int]:
    """Fork a student's box; return (the forked process, its worker's pid as this process sees it).

    The worker runs ``serve()`` (as PID 1 of its namespace, unprivileged, filtered) and the box ends when it
    returns; the forked process waits for it, so reaping the forked process means the box is gone.
    """
    told, tell = os.pipe()
    outer = os.fork()
    if outer:
        os.close(tell)
        with os.fdopen(told, "rb") as pipe:
            inner = pipe.read(16)
        return outer, int(inner or b"0")
    try:
        os.close(told)
        _check(_libc.unshare(_CLONE_NEWNS | _CLONE_NEWIPC | _CLONE_NEWPID), "unshare")
        _mount("none", "/", None, _MS_REC | _MS_PRIVATE)  # nothing mounted here reaches another box
        _fresh_tmp(tmpfs, list(kept))
        inner = os.fork()
        if inner == 0:
            os.close(tell)
            _check(_libc.prctl(_PR_SET_PDEATHSIG, 9, 0, 0, 0), "prctl(PR_SET_PDEATHSIG)")
            _mount("proc", "/proc", "proc", _MS_NOSUID | _MS_NODEV | _MS_NOEXEC)  # this namespace's only
            _drop_privileges(uid, policy)
            serve()
            os._exit(0)
        os.write(tell, str(inner).encode())
        os.close(tell)
        _, status = os.waitpid(inner, 0)
        os._exit(os.waitstatus_to_exitcode(status) & 0xFF)
    except BaseException:
        import traceback

        traceback.print_exc()  # to the sandbox's stderr, which the grader shows when a box does not start
        os._exit(70)
