"""Each student's memory, CPU share and process count, held by the kernel's cgroups.

Every student's server, and with it each kernel, terminal and process the student starts, runs in cgroups of
their own: the kernel, not Python, stops a student who allocates past their memory (the OOM killer ends
that student's biggest process, their kernel, and Jupyter restarts it), spins a loop on every core (their
share is capped at ``cpus`` cores and weighed equally with every other student's), or forks without end
(``fork`` fails once they hold ``tasks`` threads). It is what The Littlest JupyterHub does through systemd;
with no systemd here, the hub writes the cgroups itself:

- cgroup v2 where it is the only hierarchy (``/sys/fs/cgroup/cgroup.controllers``): ``memory.max``,
  ``memory.swap.max = 0``, ``cpu.max``, ``pids.max`` in one group per student;
- else cgroup v1 (``/sys/fs/cgroup/{memory,cpu,pids}``): ``memory.limit_in_bytes`` (and
  ``memory.memsw.limit_in_bytes``, so no swap either, where the kernel accounts it),
  ``memory.swappiness = 0``, ``cpu.cfs_quota_us``, ``pids.max``.

The groups live under one folder per hub (``lecture12-hub-<port>``). A student's server joins its groups
in the spawner's ``preexec_fn`` (as root, after the fork and before it becomes the student), so nothing of
theirs starts outside them. When the hub stops, :meth:`Limits.remove` kills whatever is still in a student's
groups (a process that left its session and cleared its environment included) and removes the groups.
"""

from __future__ import annotations

import os
import signal
import time
from dataclasses import dataclass
from pathlib import Path

__all__ = ["CGROUP_ROOT", "Limits", "cgroup_version", "default_limits", "limited_spawner"]

CGROUP_ROOT = Path("/sys/fs/cgroup")
_V1 = ("memory", "cpu", "pids")
_PERIOD = 100_000  # microseconds, the CFS period for cpu.cfs_quota_us / cpu.max


def cgroup_version(root: Path = CGROUP_ROOT) -> int | None:
    """2 for a unified hierarchy with the controllers, 1 for v1 memory, cpu and pids, None if neither."""
    root = Path(root)
    controllers = root / "cgroup.controllers"
    if controllers.exists() and {"memory", "cpu", "pids"} <= set(controllers.read_text().split()):
        return 2
    if all((root / name / "cgroup.procs").exists() for name in _V1):
        return 1
    return None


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


@dataclass(frozen=True)
class Limits:
    """One student's limits, and where their cgroups go.

    Attributes
    ----------
    memory : int
        Bytes of RAM (no swap) for all of a student's processes together.
    cpus : float
        Cores' worth of CPU time a student's processes may use together.
    tasks : int
        Threads and processes a student may hold at once.
    group : str
        The folder, under each hierarchy, of this hub's groups (one per student inside it).
    class_size : int
        The number of students. The class's parent group weighs as much as this many processes at the
        top of the hierarchy: with the default weight, the whole class would count as one process against
        the hub, the proxy and everything else on the machine, and starve when they are busy (a login
        storm).
    root : Path
        Where the cgroup hierarchies are mounted.
    """

    memory: int
    cpus: float
    tasks: int
    group: str = "lecture12-hub"
    class_size: int = 1
    root: Path = CGROUP_ROOT

    def check(self) -> None:
        """Raise ``ValueError`` naming the option for a limit out of range, ``OSError`` with no cgroups."""
        if self.memory < 64 << 20:
            raise ValueError(f"--memory-limit: expected at least 64M, got {self.memory} bytes")
        if not 0.01 <= self.cpus <= (os.cpu_count() or 1):
            raise ValueError(f"--cpu-limit: expected 0.01..{os.cpu_count()} cores, got {self.cpus}")
        if self.tasks < 32:
            raise ValueError(f"--tasks-limit: expected at least 32 (a server and a kernel), got {self.tasks}")
        if cgroup_version(self.root) is None:
            raise OSError(
                f"no cgroup v2 with memory, cpu and pids, nor v1 memory, cpu and pids hierarchies under "
                f"{self.root}: the hub cannot hold a student to a memory, CPU or process limit"
            )

    def folders(self, name: str) -> list[Path]:
        """Return the cgroup folders of student ``name`` (one for v2, one per controller for v1)."""
        if cgroup_version(self.root) == 2:
            return [self.root / self.group / name]
        return [self.root / controller / self.group / name for controller in _V1]

    def prepare(self, name: str) -> None:
        """Make student ``name``'s groups (again) and write their limits, before their server starts."""
        quota = max(1000, int(self.cpus * _PERIOD))
        if cgroup_version(self.root) == 2:
            parent = self.root / self.group
            parent.mkdir(exist_ok=True)
            for folder in (self.root, parent):
                (folder / "cgroup.subtree_control").write_text("+memory +cpu +pids")
            name_, weight = class_weight(2, self.class_size)
            _write(parent / name_, weight)
            folder = parent / name
            folder.mkdir(exist_ok=True)
            _write(folder / "memory.max", self.memory)
            _write(folder / "memory.swap.max", 0, optional=True)
            _write(folder / "cpu.max", f"{quota} {_PERIOD}")
            _write(folder / "pids.max", self.tasks)
            return
        memory, cpu, pids = self.folders(name)
        for folder in (memory, cpu, pids):
            folder.mkdir(parents=True, exist_ok=True)
        name_, weight = class_weight(1, self.class_size)
        _write(cpu.parent / name_, weight)
        _write(memory / "memory.limit_in_bytes", self.memory)
        _write(memory / "memory.memsw.limit_in_bytes", self.memory, optional=True)  # RAM + swap: no swap
        _write(memory / "memory.swappiness", 0, optional=True)
        _write(cpu / "cpu.cfs_period_us", _PERIOD)
        _write(cpu / "cpu.cfs_quota_us", quota)
        _write(cpu / "cpu.shares", 1024)
        _write(pids / "pids.max", self.tasks)

    def service_folders(self) -> list[Path]:
        """Return the folders of the hub's own group: JupyterHub, its proxy and its services."""
        if cgroup_version(self.root) == 2:
            return [self.root / f"{self.group}-service"]
        return [self.root / "cpu" / f"{self.group}-service"]

    def prepare_service(self) -> None:
        """Make the hub's own group, weighing as the class.

        Every message of every student goes through the proxy, one process: at the default weight of one
        process, against the class's group (its students' weight), it would wait its turn behind all of
        them whenever the box is busy.
        """
        version = cgroup_version(self.root)
        if version == 2:
            (self.root / "cgroup.subtree_control").write_text("+memory +cpu +pids")
        name, weight = class_weight(version, self.class_size)
        for folder in self.service_folders():
            folder.mkdir(exist_ok=True)
            _write(folder / name, weight)

    def join_service(self, pid: int) -> None:
        """Move process ``pid`` (JupyterHub, before it starts the proxy) into the hub's own group."""
        for folder in self.service_folders():
            (folder / "cgroup.procs").write_text(f"{pid}\n")

    def join(self, name: str, pid: int) -> None:
        """Move process ``pid`` into student ``name``'s groups (its children are born there)."""
        for folder in self.folders(name):
            (folder / "cgroup.procs").write_text(f"{pid}\n")

    def processes(self, name: str) -> set[int]:
        """Return the processes in student ``name``'s groups now."""
        found: set[int] = set()
        for folder in self.folders(name):
            try:
                found |= {int(p) for p in (folder / "cgroup.procs").read_text().split()}
            except OSError:
                continue
        return found

    def students(self) -> list[str]:
        """Return the students who have groups under this hub's folder."""
        names: set[str] = set()
        for parent in {folder.parent for folder in self.folders("x")}:
            if parent.is_dir():
                names |= {child.name for child in parent.iterdir() if child.is_dir()}
        return sorted(names)

    def remove(self, timeout: float = 10.0) -> int:
        """Kill every process left in a student's groups, remove the groups; returns how many were killed."""
        killed: set[int] = set()
        for name in self.students():
            deadline = time.monotonic() + timeout
            while (left := self.processes(name)) and time.monotonic() < deadline:
                for pid in left:
                    try:
                        os.kill(pid, signal.SIGKILL)
                        killed.add(pid)
                    except ProcessLookupError:
                        pass
                time.sleep(0.05)
            for folder in self.folders(name):
                _rmdir(folder)
        for parent in {folder.parent for folder in self.folders("x")}:
            _rmdir(parent)
        for folder in self.service_folders():  # what outlived JupyterHub goes back; the launcher stops it
            if not folder.is_dir():
                continue
            for pid in (folder / "cgroup.procs").read_text().split():
                try:
                    (folder.parent / "cgroup.procs").write_text(f"{pid}\n")
                except OSError:
                    pass  # gone meanwhile
            _rmdir(folder)
        return len(killed)


def class_weight(version: int, processes: int) -> tuple[str, int]:
    """Return the CPU weight file and value of a group that weighs as ``processes`` processes (v2 or v1)."""
    if version == 2:
        return "cpu.weight", min(10_000, 100 * max(1, processes))
    return "cpu.shares", min(262_144, 1024 * max(1, processes))


def _write(path: Path, value, *, optional: bool = False) -> None:
    try:
        path.write_text(f"{value}\n")
    except OSError:
        if not optional:  # a file this kernel does not have (memory.memsw without swap accounting)
            raise


def _rmdir(folder: Path) -> None:
    for _ in range(50):  # the kernel empties a group a moment after its last process is reaped
        try:
            folder.rmdir()
            return
        except FileNotFoundError:
            return
        except OSError:
            time.sleep(0.1)
    folder.rmdir()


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
