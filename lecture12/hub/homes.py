"""Each student's disk: a quota on ``--home-root``'s file system, or a file system of their own per home.

One student must not fill ``--home-root`` (and with it every classmate's saves and, on the same file
system, the hub's database and the quiz records). Where the file system holding ``--home-root`` is mounted
with user quotas (``usrquota``, ``usrjquota=``, ``quota``), the hub sets each student's hard block limit
with ``setquota`` (Debian's ``quota``). Elsewhere (this box: ext4 without quotas) each home is an ext4 file
system of its own: a sparse file in the hub's private folder (``<state>/hub/disks/<name>.ext4``, only the
blocks written take room), made with ``mkfs.ext4`` and loop-mounted (``mount -o loop,nosuid,nodev``) on
the student's home. Whatever the home held before (``useradd``'s skeleton, work from a hub run without
disks) is copied in first. :meth:`Disks.prepare` makes and mounts it before the student's server starts,
:meth:`Disks.mount_all` mounts every one the hub made at its next start (after a reboot, say), and
:meth:`Disks.release` unmounts and deletes it when ``lecture12 hub --remove-users`` removes the student.
A home stays mounted while the hub is stopped, so ``lecture12 collect`` reads it as before.

A disk is made once with the limit of that start: a later ``--disk-limit`` applies to new students only.
"""

from __future__ import annotations

import os
import pwd
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

__all__ = ["QUOTA_OPTIONS", "Disks", "default_disk_limit", "disk_mechanism", "mount_of", "release_all"]

#: mount options that say a file system keeps user quotas (``usrjquota=`` is a prefix: it takes a file)
QUOTA_OPTIONS = ("usrquota", "usrjquota=", "quota")
_LOOP_TOOLS = ("mkfs.ext4", "mount", "umount", "losetup")


def mount_of(path: Path) -> tuple[Path, set[str]]:
    """Return the mount point holding ``path`` and its options (the mount's and the super block's)."""
    target = os.path.realpath(path)
    best, options = Path("/"), set()
    for line in Path("/proc/self/mountinfo").read_text().splitlines():
        fields = line.split()
        point = fields[4].replace("\\040", " ")
        after = fields[fields.index("-") + 1 :]  # fstype, source, super options
        inside = target == point or target.startswith(point.rstrip("/") + "/")
        if inside and len(point) >= len(str(best)):
            best, options = Path(point), set(fields[5].split(",")) | set(after[2].split(","))
    return best, options


def disk_mechanism(home_root: Path) -> str:
    """``"quota"`` where ``home_root``'s file system keeps user quotas, else ``"loop"`` (a disk per home).

    Raises ``ValueError`` naming ``--disk-limit`` when the tools of that way are missing.
    """
    _, options = mount_of(Path(home_root))
    if any(option.startswith(QUOTA_OPTIONS) for option in options):
        if shutil.which("setquota") is None:
            raise ValueError(
                f"--disk-limit: {home_root} is on a file system with user quotas, but `setquota` is missing "
                "(apt-get install quota)"
            )
        return "quota"
    missing = [tool for tool in _LOOP_TOOLS if shutil.which(tool) is None]
    if missing:
        raise ValueError(
            f"--disk-limit: {home_root} has no user quotas, and the hub's disk per home needs "
            f"{', '.join(missing)} (apt-get install e2fsprogs mount)"
        )
    return "loop"


def default_disk_limit(students: int, where: Path) -> int:
    """Each student's disk: half the free space at ``where`` split among the class, between 256M and 2G."""
    where = Path(where).resolve()
    while not where.exists():  # the state folder is made later
        where = where.parent
    free = shutil.disk_usage(where).free
    return min(2 << 30, max(256 << 20, free // (2 * max(1, int(students)))))


def _run(*command: str) -> None:
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode:
        raise OSError(f"{' '.join(command)} failed ({done.returncode}): {done.stderr.strip()[-500:]}")


@dataclass(frozen=True)
class Disks:
    """Every student's disk of one hub.

    Attributes
    ----------
    limit : int
        Bytes a student may hold in their home (a disk's size, or a quota's hard block limit).
    folder : Path
        Where the disk files go (the hub's private folder: ``<state>/hub/disks``, mode 0700).
    mechanism : str
        ``"loop"`` (a file system per home) or ``"quota"`` (see :func:`disk_mechanism`).
    """

    limit: int
    folder: Path
    mechanism: str = "loop"

    def check(self) -> None:
        """Raise ``ValueError`` naming ``--disk-limit`` for a limit out of range or an unknown mechanism."""
        if self.limit < 64 << 20:
            raise ValueError(f"--disk-limit: expected at least 64M, got {self.limit} bytes")
        if self.mechanism not in ("loop", "quota"):
            raise ValueError(f"--disk-limit: mechanism must be 'loop' or 'quota', got {self.mechanism!r}")

    def image(self, name: str) -> Path:
        """Return the file holding ``name``'s home (``loop`` only)."""
        return self.folder / f"{name}.ext4"

    def prepare(self, name: str) -> None:
        """Hold ``name`` (an existing account) to :attr:`limit`: set its quota, or make and mount its disk."""
        entry = pwd.getpwnam(name)
        home = Path(entry.pw_dir)
        if self.mechanism == "quota":
            point, _ = mount_of(home)
            _run("setquota", "-u", name, "0", str(self.limit // 1024), "0", "0", str(point))
            return
        if os.path.ismount(home):
            return
        self.folder.mkdir(mode=0o700, parents=True, exist_ok=True)
        image = self.image(name)
        if not image.exists():
            with open(image, "wb") as disk:  # sparse: only what the student writes takes room
                disk.truncate(self.limit)
            image.chmod(0o600)
            _run(
                "mkfs.ext4",
                "-q",
                "-F",
                "-m",
                "0",
                "-E",
                f"root_owner={entry.pw_uid}:{entry.pw_gid}",
                str(image),
            )
            with tempfile.TemporaryDirectory(dir=self.folder) as staging:
                _run("mount", "-o", "loop,nosuid,nodev", str(image), staging)
                try:
                    (
                        Path(staging) / "lost+found"
                    ).rmdir()  # not the student's; e2fsck makes it again if needed
                    if home.is_dir():  # the skeleton useradd made, or work from a hub run without disks
                        _run("cp", "-a", f"{home}/.", staging)
                finally:
                    _run("umount", staging)
        home.mkdir(mode=0o700, parents=True, exist_ok=True)
        _run("mount", "-o", "loop,nosuid,nodev", str(image), str(home))
        os.chown(home, entry.pw_uid, entry.pw_gid)
        home.chmod(0o700)

    def mount_all(self, names) -> list[str]:
        """Mount the disk of each of ``names`` that has one and is not mounted; returns those mounted now."""
        mounted = []
        if self.mechanism != "loop":
            return mounted
        for name in names:
            try:
                home = Path(pwd.getpwnam(name).pw_dir)
            except KeyError:
                continue
            if self.image(name).exists() and not os.path.ismount(home):
                self.prepare(name)
                mounted.append(name)
        return mounted

    def release(self, name: str, home: Path) -> None:
        """Unmount ``name``'s disk from ``home`` and delete it (its loop device is freed on unmount)."""
        if self.mechanism == "quota":
            return  # the account's removal takes its quota with it
        if os.path.ismount(home):
            subprocess.run(["umount", str(home)], capture_output=True)
            if os.path.ismount(home):  # busy: a process still in it; detach now, freed when it exits
                subprocess.run(["umount", "--lazy", str(home)], capture_output=True)
        self.image(name).unlink(missing_ok=True)


def release_all(state_dir: Path, names) -> None:
    """Unmount and delete every disk of ``names`` in ``state_dir`` (the hub's private folder)."""
    disks = Disks(limit=64 << 20, folder=Path(state_dir) / "disks")
    for name in names:
        try:
            home = Path(pwd.getpwnam(name).pw_dir)
        except KeyError:
            continue
        disks.release(name, home)
