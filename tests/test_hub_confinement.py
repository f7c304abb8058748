"""One student on ``lecture12 hub`` cannot crowd out, read or reach a classmate: disk, files, /tmp, kernels.

A real hub on 127.0.0.1 with two demo students (root and ``make hub-env`` needed): student1 fills their
disk and opens files until refused while student2 saves a notebook and starts a kernel; a file left
world-readable in the machine's /tmp, /var/tmp or /dev/shm is not in a student's reach, nor one a classmate
left in theirs; and a student's kernel listens on no port of the shared loopback. One hub for the module.
"""

from __future__ import annotations

import asyncio
import json
import os
import pwd
import secrets
import stat
import subprocess
from pathlib import Path

import pytest
from support import hub_helpers

IS_ROOT = os.geteuid() == 0
DISK = 96 << 20
FILES = 256

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(
        not (IS_ROOT and hub_helpers.hub_env_ready()),
        reason="needs root (the students' Unix users, their disks and namespaces) and `make hub-env`",
    ),
]


def _unmount_under(folder: Path) -> None:
    """Unmount (lazily) whatever is still mounted under ``folder``: nothing of ours outlives a failed run."""
    points = [line.split()[4] for line in Path("/proc/self/mountinfo").read_text().splitlines()]
    for point in sorted((p for p in points if p.startswith(f"{folder}/")), key=len, reverse=True):
        subprocess.run(["umount", "--lazy", point], capture_output=True)


@pytest.fixture(scope="module")
def hub():
    extra = [f"--disk-limit={DISK}", f"--files-limit={FILES}", "--memory-limit=1G", "--tasks-limit=256"]
    running = hub_helpers.Hub(2, extra=extra)
    try:
        with running:
            yield running
    finally:
        if hasattr(running, "homes"):
            _unmount_under(running.homes)


async def _execute(hub, scripts: dict[str, list[str]]) -> dict[str, list[dict]]:
    """Start each student's server and a kernel; run their ``scripts`` in turn; the replies, by student."""
    replies = {}
    for name, codes in scripts.items():
        hub.start_server(name)
        kernel = await hub_helpers.Kernel.start(hub, name, hub.user_token(name))
        try:
            replies[name] = [await kernel.execute(code, timeout=240) for code in codes]
        finally:
            await kernel.close()
    return replies


def _run_in_kernels(hub, scripts: dict[str, list[str]]) -> dict[str, list[dict]]:
    return asyncio.run(_execute(hub, scripts))


FILL = """
import errno, os, resource
home = os.path.expanduser("~")
disk = os.statvfs(home)
fd, written, full = os.open(os.path.join(home, "filler"), os.O_WRONLY | os.O_CREAT, 0o600), 0, None
try:
    while written < 2 * LIMIT:  # never more: without a disk of its own this would fill the machine's
        written += os.write(fd, b"x" * (1 << 20))
except OSError as error:
    full = errno.errorcode[error.errno]
finally:
    os.close(fd)
opened = []
try:
    while True:
        opened.append(os.open("/dev/null", os.O_RDONLY))
except OSError as error:
    refused = errno.errorcode[error.errno]
finally:
    for number in opened:
        os.close(number)
try:
    resource.setrlimit(resource.RLIMIT_NOFILE, (4096, 4096))
    raised = "raised"
except (ValueError, OSError) as error:
    raised = type(error).__name__
limit = resource.getrlimit(resource.RLIMIT_NOFILE)
print(json.dumps({"size": disk.f_blocks * disk.f_frsize, "written": written, "full": full,
                  "opened": len(opened), "refused": refused, "limit": limit, "raise": raised}))
"""


def test_a_student_who_fills_their_disk_and_opens_files_until_refused_leaves_the_class_working(hub):
    filled = _run_in_kernels(hub, {"student1": [f"import json\nLIMIT = {DISK}", FILL]})["student1"][1]
    assert filled["status"] == "ok", filled
    result = json.loads(filled["stdout"])
    # their home is a disk of its own: writing stops at its size, with "no space left" in the notebook
    assert result["full"] == "ENOSPC" and result["written"] <= result["size"] <= DISK, result
    # open files stop at --files-limit, and the student's processes cannot raise it
    assert result["refused"] == "EMFILE" and result["opened"] < FILES and result["limit"] == [FILES, FILES]
    assert result["raise"] == "ValueError", result
    # the classmate, meanwhile: saves a notebook and runs a new kernel
    token = hub.user_token("student2")
    hub.start_server("student2")
    notebook = {"cells": [], "metadata": {}, "nbformat": 4, "nbformat_minor": 5}
    saved = hub.server_api(
        "student2",
        "contents/lecture12/saved.ipynb",
        token,
        method="PUT",
        body={"type": "notebook", "format": "json", "content": notebook},
    )
    assert saved["name"] == "saved.ipynb"
    home = Path(pwd.getpwnam("student2").pw_dir)
    assert json.loads((home / "lecture12" / "saved.ipynb").read_text())["nbformat"] == 4
    ran = _run_in_kernels(hub, {"student2": ["print(6 * 7)"]})["student2"][0]
    assert ran["stdout"] == "42\n", ran
    filler = Path(pwd.getpwnam("student1").pw_dir) / "filler"
    assert filler.stat().st_size == result["written"]
    filler.unlink()  # the next tests start student1's kernels again


def test_nothing_left_world_readable_in_the_machines_tmp_or_a_classmates_is_in_reach(hub):
    left = [
        Path(folder) / f"lecture12-left-{secrets.token_hex(6)}" for folder in ("/tmp", "/var/tmp", "/dev/shm")
    ]
    mine = f"/tmp/lecture12-classmate-{secrets.token_hex(6)}"
    try:
        for path in left:  # an instructor's scratch file, readable by all
            path.write_text("the instructor's scratch\n")
            path.chmod(0o644)
        paths = [str(p) for p in left]
        look = f"import os\nprint([os.path.exists(p) for p in {paths!r}], len(os.listdir('/tmp')))"
        leave = (
            f"open({mine!r}, 'w').write('mine'); os.chmod({mine!r}, 0o644); print(os.path.exists({mine!r}))"
        )
        replies = _run_in_kernels(
            hub, {"student1": [look, leave], "student2": [look, f"print(os.path.exists({mine!r}))"]}
        )
        for name in ("student1", "student2"):
            assert replies[name][0]["stdout"].startswith("[False, False, False]"), (name, replies[name])
        assert replies["student1"][1]["stdout"] == "True\n"  # student1 sees their own file...
        assert replies["student2"][1]["stdout"] == "False\n"  # ...their classmate does not
        assert not Path(mine).exists()  # nor is it in the machine's /tmp
    finally:
        for path in left:
            path.unlink(missing_ok=True)


def _kernels_of(uid: int) -> list[int]:
    found = []
    for entry in Path("/proc").iterdir():
        try:
            if entry.name.isdigit() and entry.stat().st_uid == uid:
                if b"ipykernel_launcher" in (entry / "cmdline").read_bytes():
                    found.append(int(entry.name))
        except OSError:
            continue
    return found


def _listening_ports(uid: int, table: str) -> set[int]:
    """Ports in LISTEN (state 0A) that ``uid`` holds, from a ``/proc/net/tcp``-style table as text."""
    ports = set()
    for line in table.splitlines():
        fields = line.split()
        if len(fields) > 7 and fields[0] != "sl" and fields[3] == "0A" and int(fields[7]) == uid:
            ports.add(int(fields[1].rsplit(":", 1)[1], 16))
    return ports


def test_a_students_kernel_has_no_port_a_classmate_could_connect_to(hub):
    hub.start_server("student2")
    token = hub.user_token("student2")
    uid = pwd.getpwnam("student2").pw_uid

    async def hold_kernel_and_look():
        kernel = await hub_helpers.Kernel.start(hub, "student2", token)
        try:
            await kernel.execute("x = 1")
            pid = _kernels_of(uid)[0]
            argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
            connection_file = argv[argv.index(b"-f") + 1].decode()
            # root reads it in the kernel's own mount namespace (its private /tmp)
            info = json.loads(Path(f"/proc/{pid}/root{connection_file}").read_text())
            runtime = Path(f"/proc/{pid}/root{os.path.dirname(connection_file)}").stat()
            # what a classmate sees: every listening TCP socket on the box, with its owner's uid
            look = "print(open('/proc/net/tcp').read() + open('/proc/net/tcp6').read().split('\\n', 1)[1])"
            seen = (await _execute(hub, {"student1": [look]}))["student1"][0]["stdout"]
            reach = (
                await _execute(
                    hub,
                    {
                        "student1": [
                            "import socket\ns = socket.socket(socket.AF_UNIX)\ntry:\n"
                            f"    s.connect({info['ip'] + '-' + str(info['shell_port'])!r})\n"
                            "    print('connected')\n"
                            "except OSError as error:\n    print(type(error).__name__)"
                        ]
                    },
                )
            )["student1"][0]["stdout"]
            return info, runtime, seen, reach
        finally:
            await kernel.close()

    info, runtime, seen, reach = asyncio.run(hold_kernel_and_look())
    assert info["transport"] == "ipc" and info["ip"].startswith("/tmp/jupyter-runtime/"), info
    assert runtime.st_uid == uid and stat.S_IMODE(runtime.st_mode) & 0o777 == 0o700  # jupyter_core's 1700
    assert len(info["ip"]) + 3 < 107  # a Unix socket's name (sun_path) holds 107 bytes
    # student2 listens on their server's port (the proxy reaches it, with a token) and on ipykernel's pipe
    # for the output of forked children (bound to a free port at once, it takes only messages carrying a
    # random key, and nothing can be read from it): none of the kernel's five channels is a TCP port
    assert len(_listening_ports(uid, seen)) <= 2, _listening_ports(uid, seen)
    assert reach.strip() == "FileNotFoundError", reach  # the kernel's socket is not in student1's /tmp
