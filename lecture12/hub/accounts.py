"""Unix accounts for the students, made by the hub when it runs as root.

Each student gets a system user of their own (``useradd``), with a home directory of mode 0700, so that no
other student's kernel can list, read or write it. The names the hub created are recorded in the hub's state
directory, so that ``lecture12 hub --remove-users`` removes those, and only those.
"""

from __future__ import annotations

import os
import pwd
import re
import subprocess
from pathlib import Path

__all__ = [
    "USERNAME",
    "created_users",
    "ensure_user",
    "pre_spawn_hook",
    "remove_created_users",
    "validate_username",
]

#: what a student name may look like: a portable Unix user name (also a valid JupyterHub name)
USERNAME = re.compile(r"^[a-z_][a-z0-9_-]{0,30}$")
_RECORD = "created_users.txt"


def validate_username(name: str, *, where: str = "username") -> str:
    """Return ``name`` if it can be a Unix user name, else raise ``ValueError`` saying where it came from.

    Examples
    --------
    >>> validate_username("student1")
    'student1'
    """
    if not isinstance(name, str) or not USERNAME.match(name):
        raise ValueError(
            f"{where}: expected a Unix user name (lower-case letters, digits, '_' or '-', starting with a "
            f"letter or '_', at most 31 characters), got {name!r}"
        )
    return name


def created_users(state_dir: Path) -> list[str]:
    """Return the user names this hub created, in the order it created them."""
    record = Path(state_dir) / _RECORD
    if not record.exists():
        return []
    return [line for line in record.read_text().split() if line]


def ensure_user(name: str, *, home_root: Path, state_dir: Path) -> pwd.struct_passwd:
    """Make the Unix user ``name`` if it does not exist; either way its home directory ends up mode 0700.

    Parameters
    ----------
    name : str
        The student's user name (checked with :func:`validate_username`).
    home_root : Path
        The folder the home directory is made in (``home_root / name``).
    state_dir : Path
        The hub's state directory, where the names it created are recorded.

    Returns
    -------
    pwd.struct_passwd
        The user's password-database entry.
    """
    validate_username(name)
    try:
        entry = pwd.getpwnam(name)
    except KeyError:
        if os.geteuid() != 0:
            raise PermissionError(
                f"cannot create the Unix user {name!r}: the hub is not running as root"
            ) from None
        home = Path(home_root) / name
        Path(home_root).mkdir(mode=0o755, parents=True, exist_ok=True)
        subprocess.run(
            [
                "useradd",
                "--create-home",
                "--home-dir",
                str(home),
                "--shell",
                "/usr/sbin/nologin",
                "--user-group",
                "--comment",
                "lecture12 student",
                name,
            ],
            check=True,
            capture_output=True,
            text=True,
        )
        with open(Path(state_dir) / _RECORD, "a") as record:
            record.write(name + "\n")
        entry = pwd.getpwnam(name)
    home = Path(entry.pw_dir)
    if os.geteuid() == 0:
        home.mkdir(mode=0o700, parents=True, exist_ok=True)
        os.chown(home, entry.pw_uid, entry.pw_gid)
        home.chmod(0o700)
    return entry


def remove_created_users(state_dir: Path) -> list[str]:
    """Delete the Unix users this hub created (``userdel --remove``) and forget them; returns their names."""
    removed = []
    for name in created_users(state_dir):
        try:
            pwd.getpwnam(name)
        except KeyError:
            continue
        subprocess.run(["userdel", "--remove", name], check=False, capture_output=True)
        removed.append(name)
    (Path(state_dir) / _RECORD).unlink(missing_ok=True)
    return removed


def pre_spawn_hook(home_root: str, state_dir: str):
    """Make a JupyterHub ``Spawner.pre_spawn_hook`` that creates the student's Unix user and private home.

    Parameters
    ----------
    home_root, state_dir : str
        As for :func:`ensure_user`; the generated ``jupyterhub_config.py`` passes them.
    """

    def hook(spawner) -> None:
        ensure_user(spawner.user.name, home_root=Path(home_root), state_dir=Path(state_dir))

    return hook
