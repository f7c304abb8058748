"""Each student's memory, CPU share and process count on the hub, held by the kernel's cgroups.

Every student's server, and with it each kernel, terminal and process the student starts, runs in cgroups of
their own (:mod:`lecture12.cgroups` writes them): what The Littlest JupyterHub does through systemd. The
groups live under one folder per hub (``lecture12-hub-<port>``); a student's server joins them in the
spawner's ``preexec_fn`` (as root, after the fork and before it becomes the student), so nothing of theirs
starts outside them. When the hub stops, :meth:`~lecture12.cgroups.Limits.remove` kills whatever is still in
a student's groups and removes them.

Each student's processes also get a cap on open files (``RLIMIT_NOFILE``, soft and hard, set as root in
the same ``preexec_fn``, so no process of theirs can raise it) and private temporary folders: the server
starts in a mount namespace of its own (util-linux's ``unshare --mount --propagation slave``, what
systemd's ``PrivateTmp`` gives The Littlest JupyterHub's users), where ``/tmp``, ``/var/tmp`` and
``/dev/shm`` are fresh tmpfs mounts (``mount -t tmpfs``), before ``setpriv`` becomes the student (no
capabilities, ``no_new_privs``) and execs the server. Nothing another user left in the machine's ``/tmp`` is
in reach, nothing the student leaves there reaches anyone, and it all goes with the student's last process.
The kernels' ZeroMQ sockets are files in ``/tmp/jupyter-runtime`` there (``JUPYTER_RUNTIME_DIR``, with
``--KernelManager.transport=ipc``): no port on the shared loopback to race for or to connect to.
"""

from __future__ import annotations

import os
import pwd
import resource
import shutil
from pathlib import Path

from lecture12.cgroups import CGROUP_ROOT, Limits, cgroup_version, class_weight

__all__ = [
    "CGROUP_ROOT",
    "PRIVATE_FOLDERS",
    "RUNTIME_DIR",
    "Limits",
    "cgroup_version",
    "class_weight",
    "default_limits",
    "limited_spawner",
    "private_tmp_command",
]

#: the folders every user may write to, each a fresh tmpfs in a student's mount namespace
PRIVATE_FOLDERS = ("/tmp", "/var/tmp", "/dev/shm")
#: Jupyter's runtime folder in the student's private ``/tmp``: the kernels' connection files and their IPC
#: sockets, whose paths stay far below the 107 bytes of a Unix socket's name (a home's
#: ``~/.local/share/jupyter/runtime/kernel-<uuid>-ipc-1`` passes it under a long ``--home-root``)
RUNTIME_DIR = "/tmp/jupyter-runtime"
# run by /bin/sh as root in the new mount namespace: hold the student's home and the hub's state folder
# open, mount the tmpfs folders, bind back those two where a tmpfs covered them (a --home-root under /tmp,
# as in the tests: the kernel follows the open descriptor to the folder under the tmpfs; the folders above
# them enterable whatever the hub's umask), then exec the rest
_PRIVATE_TMP = (
    'set -e; size="$1"; home="$2"; state="$3"; shift 3; exec 3<"$home" 4<"$state"; '
    "for folder in " + " ".join(PRIVATE_FOLDERS) + "; do "
    '[ -d "$folder" ] && mount -t tmpfs -o "nosuid,nodev,mode=1777,size=$size" lecture12-tmp "$folder"; '
    "done; "
    'keep() { [ -d "$2" ] || { (umask 022; mkdir -p "$2"); mount --bind --no-canonicalize "$1" "$2"; }; }; '
    'keep /proc/self/fd/3 "$home"; keep /proc/self/fd/4 "$state"; '
    'exec 3<&- 4<&-; exec "$@"'
)


def _memory_total() -> int:
    for line in Path("/proc/meminfo").read_text().splitlines():
        if line.startswith("MemTotal:"):
            return int(line.split()[1]) * 1024
    raise OSError("MemTotal missing from /proc/meminfo")


def default_limits(students: int) -> tuple[int, float, int]:
    """Each student's share of this box: ``(memory bytes, cpus, tasks)`` for a class of ``students``.

    Memory: nine tenths of the RAM split among the class, between 512 MiB and 4 GiB. CPUs: a quarter of the
    cores, at least half a core (the shares weigh every student equally below that cap), so that one
    student's loops leave three quarters of the box to the class. Tasks (threads and processes):
    the kernel's ``threads-max`` split four ways more than the class, between 128 and 512 (a server and
    a kernel use about 40).
    """
    students = max(1, int(students))
    memory = min(4 << 30, max(512 << 20, int(_memory_total() * 0.9 / students)))
    cpus = max(0.5, (os.cpu_count() or 1) / 4)
    threads_max = int(Path("/proc/sys/kernel/threads-max").read_text())
    tasks = min(512, max(128, threads_max // (4 * students)))
    return memory, cpus, tasks


def private_tmp_command(name: str, tmp_size: int, state_dir: str) -> list[str]:
    """Return the command that starts ``name``'s server in a mount namespace with private temporary folders.

    ``unshare`` makes the namespace (as root), ``sh`` mounts a tmpfs of ``tmp_size`` bytes on each of
    :data:`PRIVATE_FOLDERS` that exists (the student's home and ``state_dir``, the hub's state folder with
    the course repository, stay in view), and ``setpriv`` becomes the student (their groups, no
    capabilities, ``no_new_privs``) and execs the server's command, which follows this one. Each step
    ``exec``s the next: the spawner's pid is the server's.
    """
    entry = pwd.getpwnam(name)
    tools = {tool: shutil.which(tool) for tool in ("unshare", "setpriv", "mount")}
    missing = [tool for tool, path in tools.items() if path is None]
    if missing:
        raise OSError(f"a private /tmp needs {', '.join(missing)} (util-linux)")
    return [
        tools["unshare"], "--mount", "--propagation", "slave", "--",
        "/bin/sh", "-c", _PRIVATE_TMP, "lecture12-private-tmp", str(tmp_size), entry.pw_dir, state_dir,
        tools["setpriv"], f"--reuid={entry.pw_uid}", f"--regid={entry.pw_gid}", "--init-groups",
        "--inh-caps=-all", "--bounding-set=-all", "--no-new-privs", "--",
    ]  # fmt: skip


def limited_spawner(limits: Limits, *, files: int | None = None, private_tmp: str | None = None):
    """JupyterHub's LocalProcessSpawner, with each server started inside its student's cgroups.

    The ``preexec_fn`` moves the forked process into the groups and caps its open files at ``files``
    (soft and hard; None: unchanged) before it becomes the student. With ``private_tmp`` (the hub's state
    folder), the server's command is wrapped in :func:`private_tmp_command` (tmpfs mounts of a quarter of
    the memory limit each), which becomes the student itself; otherwise JupyterHub's own ``preexec_fn``
    drops to the student's uid.
    """
    from jupyterhub.spawner import LocalProcessSpawner

    class LimitedSpawner(LocalProcessSpawner):
        """LocalProcessSpawner whose servers start in the student's cgroups (:mod:`lecture12.hub.limits`)."""

        def make_preexec_fn(self, name):
            become_student = super().make_preexec_fn(name)
            home = pwd.getpwnam(name).pw_dir

            def preexec() -> None:
                limits.join(name, os.getpid())
                if files is not None:
                    resource.setrlimit(resource.RLIMIT_NOFILE, (files, files))
                if private_tmp:
                    os.chdir(home)  # setpriv, in the command, becomes the student
                else:
                    become_student()

            return preexec

        async def start(self):
            if not private_tmp:
                return await super().start()
            command = list(self.cmd)
            self.cmd = private_tmp_command(self.user.name, limits.memory // 4, private_tmp) + command
            try:
                return await super().start()
            finally:
                self.cmd = command

    return LimitedSpawner
