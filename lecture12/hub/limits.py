"""Each student's memory, CPU share and process count on the hub, held by the kernel's cgroups.

Every student's server, and with it each kernel, terminal and process the student starts, runs in cgroups of
their own (:mod:`lecture12.cgroups` writes them): what The Littlest JupyterHub does through systemd. The
groups live under one folder per hub (``lecture12-hub-<port>``); a student's server joins them in the
spawner's ``preexec_fn`` (as root, after the fork and before it becomes the student), so nothing of theirs
starts outside them. When the hub stops, :meth:`~lecture12.cgroups.Limits.remove` kills whatever is still in
a student's groups and removes them.
"""

from __future__ import annotations

import os
from pathlib import Path

from lecture12.cgroups import CGROUP_ROOT, Limits, cgroup_version, class_weight

__all__ = ["CGROUP_ROOT", "Limits", "cgroup_version", "class_weight", "default_limits", "limited_spawner"]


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


def limited_spawner(limits: Limits):
    """JupyterHub's LocalProcessSpawner, with each server started inside its student's cgroups.

    The only change is the ``preexec_fn``: it moves the forked process into the groups before JupyterHub's
    own ``preexec_fn`` drops to the student's uid.
    """
    from jupyterhub.spawner import LocalProcessSpawner

    class LimitedSpawner(LocalProcessSpawner):
        """LocalProcessSpawner whose servers start in the student's cgroups (:mod:`lecture12.hub.limits`)."""

        def make_preexec_fn(self, name):
            become_student = super().make_preexec_fn(name)

            def preexec() -> None:
                limits.join(name, os.getpid())
                become_student()

            return preexec

    return LimitedSpawner
