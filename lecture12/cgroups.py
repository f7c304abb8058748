"""Groups of processes held to a memory, CPU and process limit by the kernel's cgroups (v2 or v1).

The one place the package writes cgroups: each student's server on the hub (:mod:`lecture12.hub.limits`)
and each grading slot (:mod:`lecture12.grade.sandbox`) run in groups of their own, made here. A group
holds every process born in it, children and shared memory included: the kernel, not Python, stops one
that allocates past its memory (the OOM killer ends its biggest process), spins on every core (its share
is capped at ``cpus`` cores and weighed equally with its siblings), or forks without end (``fork`` fails
once it holds ``tasks`` threads).

- cgroup v2 where it is the only hierarchy (``/sys/fs/cgroup/cgroup.controllers``): ``memory.max``,
  ``memory.swap.max = 0``, ``cpu.max``, ``pids.max`` in one group per member;
- else cgroup v1 (``/sys/fs/cgroup/{memory,cpu,pids}``): ``memory.limit_in_bytes`` (and
  ``memory.memsw.limit_in_bytes``, so no swap either, where the kernel accounts it),
  ``memory.swappiness = 0``, ``cpu.cfs_quota_us``, ``pids.max``.

The groups live under one folder per owner (``lecture12-hub-<port>``, ``lecture12-grade-<pid>``); a process
joins its groups before it runs anything (a ``preexec_fn``). :meth:`Limits.remove` kills whatever is still
in a group and removes the groups.
"""

from __future__ import annotations

import os
import signal
import time
from dataclasses import dataclass
from pathlib import Path

__all__ = ["CGROUP_ROOT", "Limits", "cgroup_version", "class_weight"]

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


@dataclass(frozen=True)
class Limits:
    """One member's limits (a student's server, a grading slot), and where the groups go.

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
