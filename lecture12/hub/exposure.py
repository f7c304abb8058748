"""Before the hub starts, check that no student can read the instructor material or the hub's state.

The hub is usually started from the instructor's clone of the repository, and many systems leave a clone
readable by every user (a 0755 home, ``/srv``, ``/opt``). The instructor notebooks hold every solution and
the clone's git history holds every past version of them, so a class must not start while a student can
read them. The check is made the way a student would meet the files: in a forked child that has dropped to
a student's uid, gid and groups (``nobody``, and each existing student account with a different set of
groups), which tries to list every folder and open every file of the material. Root enumerates the paths
(so a file in a folder the student may traverse but not list is tried too); the child only tries them.
"""

from __future__ import annotations

import grp
import json
import os
import pwd
import subprocess
from dataclasses import dataclass
from pathlib import Path

__all__ = ["Exposure", "find_exposure", "instructor_roots", "private_roots"]

#: stop enumerating a root after this many paths (a big git history); the first ones are the telling ones
MAX_PATHS = 50_000
#: report at most this many readable paths
MAX_FOUND = 10


@dataclass(frozen=True)
class Exposure:
    """A path of the instructor material or the hub's state that a student can read.

    Attributes
    ----------
    path : Path
        What the student could list (a folder) or open (a file).
    root : Path
        The folder it belongs to, the one to ``chmod``.
    user : str
        The account the check ran as.
    """

    path: Path
    root: Path
    user: str

    def advice(self) -> str:
        """Say what can be read, by whom, and the ``chmod`` that fixes it."""
        return (
            f"{self.path} can be read by the user {self.user!r}, as by every student: the instructor "
            f"material and the hub's state must be private to root. Fix: chmod -R go-rwx {self.root}"
        )


def _git_dirs(folder: Path) -> list[Path]:
    """Find the git directories of the repository holding ``folder`` (its history: every past solution)."""
    try:
        done = subprocess.run(
            ["git", "-C", str(folder), "rev-parse", "--absolute-git-dir", "--git-common-dir"],
            capture_output=True,
            text=True,
            timeout=30,
        )
    except (OSError, subprocess.TimeoutExpired):
        return []
    if done.returncode:
        return []
    found = []
    for line in done.stdout.split():
        path = Path(line) if Path(line).is_absolute() else folder / line
        path = path.resolve()
        if path.is_dir() and path not in found:
            found.append(path)
    return found


def instructor_roots(notebooks: Path) -> list[Path]:
    """List the instructor material the hub starts from: the notebooks and the git repository holding them.

    In a clone of this repository that is also its quiz bank with the key (``lecture12/quizzes``).
    """
    notebooks = Path(notebooks).resolve()
    roots = [notebooks, *(git for git in _git_dirs(notebooks) if git != notebooks)]
    try:
        done = subprocess.run(
            ["git", "-C", str(notebooks), "rev-parse", "--show-toplevel"], capture_output=True, text=True
        )
    except OSError:
        return roots
    quizzes = Path(done.stdout.strip()) / "lecture12" / "quizzes"
    if done.returncode == 0 and quizzes.is_dir():
        roots.append(quizzes)
    return roots


def private_roots(state_dir: Path, *, shared=("course.git", "gitconfig")) -> list[Path]:
    """List the hub's state only root may read: everything in ``state_dir`` but the students' course repo."""
    state_dir = Path(state_dir)
    if not state_dir.is_dir():
        return []
    return sorted(p for p in state_dir.iterdir() if p.name not in shared)


def _enumerate(root: Path) -> list[str]:
    """Every folder and file under ``root`` (symlinks not followed), at most :data:`MAX_PATHS`."""
    paths = [str(root)]
    if not root.is_dir() or root.is_symlink():
        return paths
    for folder, dirs, files in os.walk(root):
        for name in (*dirs, *files):
            paths.append(os.path.join(folder, name))
            if len(paths) >= MAX_PATHS:
                return paths
    return paths


def _try_as(user: pwd.struct_passwd, groups: list[int], paths: list[str]) -> list[str]:
    """In a child dropped to ``user``, list each folder and open each file; return those that worked."""
    read_end, write_end = os.pipe()
    child = os.fork()
    if child == 0:  # the child: drop privileges for good, try, report, exit without cleanup
        status = 0
        try:
            os.close(read_end)
            os.setgroups(groups)
            os.setgid(user.pw_gid)
            os.setuid(user.pw_uid)
            found = []
            for path in paths:
                try:
                    if os.path.isdir(path) and not os.path.islink(path):
                        os.listdir(path)
                    elif os.path.isfile(path):
                        with open(path, "rb") as handle:
                            handle.read(1)
                    else:
                        continue
                except OSError:
                    continue
                found.append(path)
                if len(found) >= MAX_FOUND:
                    break
            os.write(write_end, json.dumps(found).encode())
        except BaseException:
            status = 1
        finally:
            os._exit(status)
    os.close(write_end)
    chunks = []
    while chunk := os.read(read_end, 65536):
        chunks.append(chunk)
    os.close(read_end)
    _, status = os.waitpid(child, 0)
    if os.waitstatus_to_exitcode(status) != 0:
        raise RuntimeError(f"could not check the files as the user {user.pw_name!r}")
    return json.loads(b"".join(chunks) or b"[]")


def _accounts(students) -> list[tuple[pwd.struct_passwd, list[int]]]:
    """``nobody``, and each existing student account whose groups differ from those already checked."""
    chosen, seen = [], set()
    for name in ["nobody", *students]:
        try:
            entry = pwd.getpwnam(name)
        except KeyError:
            continue
        if entry.pw_uid == 0:
            continue
        groups = sorted(set(os.getgrouplist(name, entry.pw_gid)))
        own = entry.pw_gid if _is_private_group(entry) else None
        key = frozenset(g for g in groups if g != own)  # a user's own private group grants nothing more
        if key in seen:
            continue
        seen.add(key)
        chosen.append((entry, groups))
    return chosen


def _is_private_group(entry: pwd.struct_passwd) -> bool:
    """Whether the user's primary group is its own (``useradd --user-group``), named after it."""
    try:
        return grp.getgrgid(entry.pw_gid).gr_name == entry.pw_name
    except KeyError:
        return False


def find_exposure(roots, *, students=()) -> Exposure | None:
    """As root: the first path under ``roots`` that a student can read, or None if none can be.

    Parameters
    ----------
    roots : iterable of path
        The folders (or files) to check, e.g. :func:`instructor_roots` and :func:`private_roots`.
    students : iterable of str
        Student account names; those that exist are checked too (their groups may grant more than
        ``nobody`` has).

    Raises
    ------
    PermissionError
        If not run as root (only root can take another user's uid).
    """
    if os.geteuid() != 0:
        raise PermissionError("find_exposure: only root can check the files as a student's uid")
    roots = [Path(root).resolve() for root in roots]
    plan = [(root, _enumerate(root)) for root in roots if root.exists()]
    for user, groups in _accounts(students):
        for root, paths in plan:
            found = _try_as(user, groups, paths)
            if found:
                return Exposure(Path(found[0]), root, user.pw_name)
    return None
