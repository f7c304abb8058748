"""The system calls a grading sandbox is refused, as a seccomp filter that bubblewrap installs.

A grader never needs the kernel's keyrings (``add_key``, ``keyctl``, ``request_key``: a key outlives the
sandbox, per uid, and would carry a note to the next student), new namespaces or mounts, tracing another
process or reading its memory, loading kernel code or eBPF, or ``userfaultfd`` and ``perf_event_open``
(used to widen kernel races). Each of these returns ``EPERM``; ``clone3`` returns ``ENOSYS`` so that
the C library falls back to ``clone``, whose namespace flags are refused too. The filter is compiled by
the system's libseccomp (Debian ``libseccomp2``, the library systemd and the container runtimes use) and
handed to ``bwrap --seccomp FD``.
"""

from __future__ import annotations

import ctypes
import errno
import os

__all__ = ["DENIED", "ZYGOTE_ALLOWED", "available", "filter_fd"]

#: refused with EPERM
DENIED = (
    "add_key",
    "keyctl",
    "request_key",
    "ptrace",
    "process_vm_readv",
    "process_vm_writev",
    "mount",
    "umount2",
    "pivot_root",
    "chroot",
    "unshare",
    "setns",
    "fsopen",
    "fsmount",
    "fspick",
    "open_tree",
    "move_mount",
    "bpf",
    "perf_event_open",
    "userfaultfd",
    "kexec_load",
    "kexec_file_load",
    "init_module",
    "finit_module",
    "delete_module",
    "open_by_handle_at",
    "name_to_handle_at",
    "iopl",
    "ioperm",
    "swapon",
    "swapoff",
    "reboot",
    "acct",
    "quotactl",
    "syslog",
    "vhangup",
    "lookup_dcookie",
    "io_uring_setup",
)
#: clone flags that make a namespace
_NAMESPACE_FLAGS = (0x00020000, 0x02000000, 0x04000000, 0x08000000, 0x10000000, 0x20000000, 0x40000000, 0x80)
_ALLOW = 0x7FFF0000
_CMP_MASKED_EQ = 7


class _ArgCmp(ctypes.Structure):
    _fields_ = [
        ("arg", ctypes.c_uint),
        ("op", ctypes.c_int),
        ("datum_a", ctypes.c_uint64),
        ("datum_b", ctypes.c_uint64),
    ]


def _errno_action(number: int) -> int:
    return 0x00050000 | (number & 0xFFFF)


def _library():
    try:
        lib = ctypes.CDLL("libseccomp.so.2", use_errno=True)
    except OSError:
        return None
    lib.seccomp_init.restype = ctypes.c_void_p
    lib.seccomp_init.argtypes = [ctypes.c_uint32]
    lib.seccomp_syscall_resolve_name.argtypes = [ctypes.c_char_p]
    lib.seccomp_rule_add_array.argtypes = [
        ctypes.c_void_p,
        ctypes.c_uint32,
        ctypes.c_int,
        ctypes.c_uint,
        ctypes.POINTER(_ArgCmp),
    ]
    lib.seccomp_export_bpf.argtypes = [ctypes.c_void_p, ctypes.c_int]
    lib.seccomp_release.argtypes = [ctypes.c_void_p]
    return lib


def available() -> str:
    """Return why no filter can be built here ('' when it can)."""
    if _library() is None:
        return "libseccomp.so.2 is missing (as root: apt-get install libseccomp2)"
    return ""


#: what the slot's zygote alone may still call (it makes each student's namespaces and mounts)
ZYGOTE_ALLOWED = ("mount", "unshare")


def filter_fd(*, zygote: bool = False) -> int:
    """Return a file descriptor, at offset 0, holding the compiled filter for ``bwrap --seccomp``.

    ``zygote=True`` builds the slot zygote's filter: the same but for :data:`ZYGOTE_ALLOWED`. Every
    student's worker then adds the full filter on top of it (:mod:`l12sandbox.fresh`).

    Raises
    ------
    OSError
        If libseccomp is missing or refuses a rule.
    """
    lib = _library()
    if lib is None:
        raise OSError(available())
    context = lib.seccomp_init(_ALLOW)
    if not context:
        raise OSError("seccomp_init failed")
    try:

        def rule(action: int, name: str, *conditions: _ArgCmp) -> None:
            number = lib.seccomp_syscall_resolve_name(name.encode())
            if number < 0:  # a call this kernel's architecture does not have
                return
            array = (_ArgCmp * max(1, len(conditions)))(*conditions)
            result = lib.seccomp_rule_add_array(context, action, number, len(conditions), array)
            if result != 0:
                raise OSError(-result, f"seccomp_rule_add({name}) failed: {os.strerror(-result)}")

        for name in DENIED:
            if zygote and name in ZYGOTE_ALLOWED:
                continue
            rule(_errno_action(errno.EPERM), name)
        rule(_errno_action(errno.ENOSYS), "clone3")
        for flag in _NAMESPACE_FLAGS:
            rule(_errno_action(errno.EPERM), "clone", _ArgCmp(0, _CMP_MASKED_EQ, flag, flag))
        fd = os.memfd_create("lecture12-seccomp", 0)
        result = lib.seccomp_export_bpf(context, fd)
        if result != 0:
            os.close(fd)
            raise OSError(-result, f"seccomp_export_bpf failed: {os.strerror(-result)}")
        os.lseek(fd, 0, os.SEEK_SET)
        return fd
    finally:
        lib.seccomp_release(context)
