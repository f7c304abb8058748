"""Unix accounts for the students, made by the hub when it runs as root, and their first secrets.

Each student gets a Unix user of their own (``useradd``), with a home directory of mode 0700 under
``--home-root``, so that no other student's kernel can list, read or write it. The hub runs students only as
users it made itself: the names it created are recorded in the hub's state directory, a recorded user must
still have a uid at or above ``UID_MIN`` (``/etc/login.defs``) and its home under ``--home-root``, and a
name that already exists as any other account (``bin``, ``www-data``, the instructor's own login) is refused
with an error naming it, before anything is changed. ``lecture12 hub --remove-users`` removes the recorded
users, and only those.

For a roster, the hub makes every student's account before JupyterHub starts and gives it a random first
secret (set with ``chpasswd``; JupyterHub's own PAMAuthenticator checks it), written to a file only root can
read for the instructor to hand out. A classmate's user name alone logs nobody in.
"""

from __future__ import annotations

import os
import pwd
import re
import secrets
import socket
import subprocess
import time
from pathlib import Path

__all__ = [
    "HUB_USERNAME_PATTERN",
    "RESERVED",
    "SECRETS_FILE",
    "USERNAME",
    "AccountError",
    "check_names",
    "created_users",
    "ensure_user",
    "give_first_secrets",
    "pre_spawn_hook",
    "remove_created_users",
    "uid_min",
    "validate_username",
]

#: what a student name may look like: a portable Unix user name (also a valid JupyterHub name); ``\Z``,
#: not ``$``, which would let a trailing newline through
USERNAME = re.compile(r"\A[a-z_][a-z0-9_-]{0,30}\Z")
#: names that are folders of the class loop's layouts, so a student of that name would be mistaken for one:
#: ``lecture12 collect``'s OUT (``on-time``, ``late``, ``submissions``) and nbgrader's course folders
#: (``submitted``: ``lecture12 grade`` reads a folder holding it as nbgrader's tree, and would grade what
#: that student put inside as students)
RESERVED = frozenset(
    {"on-time", "late", "submissions", "submitted", "source", "release", "autograded", "feedback"}
)
#: :data:`USERNAME` less the :data:`RESERVED` names, as one expression for JupyterHub's
#: ``Authenticator.username_pattern``: where the authenticator takes any name at sign-up (Zero to
#: JupyterHub's NativeAuthenticator, ``deploy/values.yaml``), a name such as ``submitted``, ``ada\n`` or one
#: holding U+2028 cannot even be signed up
HUB_USERNAME_PATTERN = (
    r"\A(?!(?:" + "|".join(re.escape(name) for name in sorted(RESERVED)) + r")\Z)" + USERNAME.pattern[2:]
)
_RECORD = "created_users.txt"
#: the file in the hub's private folder with each student's first secret (mode 0600, for the instructor)
SECRETS_FILE = "first-secrets.txt"


class AccountError(ValueError):
    """A student name the hub will not run a student as; the message names the account and why."""


def validate_username(name: str, *, where: str = "username") -> str:
    """Return ``name`` if it can be a student's user name, else raise ``ValueError`` saying where it is from.

    A name must match :data:`USERNAME` and not be one of :data:`RESERVED`.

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
    if name in RESERVED:
        raise ValueError(
            f"{where}: {name!r} is reserved (a folder of the class loop's layouts: "
            f"{', '.join(sorted(RESERVED))}); give this student another user name"
        )
    return name


def uid_min(login_defs: Path = Path("/etc/login.defs")) -> int:
    """Return the first uid of a regular (not system) account: ``UID_MIN`` in ``login.defs``, else 1000."""
    try:
        for line in Path(login_defs).read_text().splitlines():
            fields = line.split()
            if len(fields) >= 2 and fields[0] == "UID_MIN":
                return int(fields[1])
    except (OSError, ValueError):
        pass
    return 1000


def created_users(state_dir: Path) -> list[str]:
    """Return the user names this hub created, in the order it created them."""
    record = Path(state_dir) / _RECORD
    if not record.exists():
        return []
    return [line for line in record.read_text().split() if line]


def _check_existing(entry: pwd.struct_passwd, *, home_root: Path, state_dir: Path) -> None:
    name = entry.pw_name
    if name not in created_users(state_dir):
        raise AccountError(
            f"{name!r} is already an account on this machine (uid {entry.pw_uid}, home {entry.pw_dir}) that "
            "this hub did not create: the hub runs students only as users it makes itself. Rename the "
            f"student (for example 'jupyter-{name}'), or remove that account if it is a leftover"
        )
    if entry.pw_uid < uid_min():
        raise AccountError(
            f"{name!r} has uid {entry.pw_uid}, below UID_MIN {uid_min()} (a system account); refusing to run "
            "a student as it"
        )
    root = os.path.realpath(home_root)
    if os.path.commonpath([os.path.realpath(entry.pw_dir), root]) != root:
        raise AccountError(
            f"{name!r} has its home at {entry.pw_dir}, outside --home-root {home_root}; refusing to run a "
            "student as it"
        )


def check_names(names, *, home_root: Path, state_dir: Path) -> None:
    """Raise :class:`AccountError` naming the first of ``names`` that exists but is not the hub's own user.

    Nothing is changed on the system; the hub calls this before it starts.
    """
    for name in names:
        try:
            entry = pwd.getpwnam(name)
        except KeyError:
            continue
        _check_existing(entry, home_root=Path(home_root), state_dir=Path(state_dir))


def ensure_user(name: str, *, home_root: Path, state_dir: Path) -> tuple[pwd.struct_passwd, bool]:
    """Make the Unix user ``name`` if it does not exist; its home directory ends up the user's, mode 0700.

    Parameters
    ----------
    name : str
        The student's user name (checked with :func:`validate_username`).
    home_root : Path
        The folder the home directory is made in (``home_root / name``).
    state_dir : Path
        The hub's private state directory, where the names it created are recorded.

    Returns
    -------
    (pwd.struct_passwd, bool)
        The user's password-database entry, and whether it was made now.

    Raises
    ------
    AccountError
        ``name`` exists but is not a user this hub made (see :func:`check_names`); nothing was changed.
    """
    validate_username(name)
    made = False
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
        made = True
    _check_existing(entry, home_root=Path(home_root), state_dir=Path(state_dir))
    home = Path(entry.pw_dir)
    if os.geteuid() == 0:
        home.mkdir(mode=0o700, parents=True, exist_ok=True)
        os.chown(home, entry.pw_uid, entry.pw_gid)
        home.chmod(0o700)
    return entry, made


def give_first_secrets(names, *, home_root: Path, state_dir: Path) -> Path:
    """Make each student's account, give each new one a random password, and list them for the instructor.

    The passwords are set with ``chpasswd`` (the system's shadow file; PAM checks them at login) and
    appended to :data:`SECRETS_FILE` in ``state_dir`` (mode 0600), one ``name<TAB>secret`` a line. An
    account made by an earlier start keeps its password (the student may have changed it).

    Returns
    -------
    Path
        The secrets file.
    """
    check_names(names, home_root=home_root, state_dir=state_dir)  # all of them, before any is made
    path = Path(state_dir) / SECRETS_FILE
    path.touch(mode=0o600)
    path.chmod(0o600)
    fresh = []
    for name in names:
        _, made = ensure_user(name, home_root=home_root, state_dir=state_dir)
        if made or name not in _listed(path):
            fresh.append((name, secrets.token_urlsafe(9)))
    if fresh:
        subprocess.run(
            ["chpasswd"],
            input="".join(f"{name}:{secret}\n" for name, secret in fresh),
            check=True,
            capture_output=True,
            text=True,
        )
        with open(path, "a") as listing:
            listing.writelines(f"{name}\t{secret}\n" for name, secret in fresh)
    return path


def _listed(path: Path) -> set[str]:
    return {line.split("\t", 1)[0] for line in path.read_text().splitlines() if "\t" in line}


def remove_created_users(state_dir: Path) -> list[str]:
    """Delete the Unix users this hub created (``userdel --remove``) and forget them; returns their names.

    A student's own disk (:mod:`lecture12.hub.homes`) is unmounted and deleted first.
    """
    from lecture12.hub.homes import release_all

    release_all(state_dir, created_users(state_dir))
    removed = []
    for name in created_users(state_dir):
        try:
            pwd.getpwnam(name)
        except KeyError:
            continue
        for _ in range(60):  # 10: /etc/passwd locked by another useradd or userdel (a busy box): again
            if subprocess.run(["userdel", "--remove", name], capture_output=True).returncode != 10:
                break
            time.sleep(0.5)
        removed.append(name)
    (Path(state_dir) / _RECORD).unlink(missing_ok=True)
    (Path(state_dir) / SECRETS_FILE).unlink(missing_ok=True)
    return removed


def server_port() -> int:
    """Return a free port on 127.0.0.1 below the ephemeral range for a student's server (0: JupyterHub picks).

    A kernel binds its five ZeroMQ sockets to port 0, so the system gives them ports from its ephemeral range
    (``net.ipv4.ip_local_port_range``). JupyterHub picks a server's port from the same range and the server
    binds it only when it has started, seconds later: in a login storm another student's kernel may take it
    first, and the hub then waits for a server that answers in ZeroMQ until it gives up. No kernel takes a
    port below that range.
    """
    try:
        low = int(Path("/proc/sys/net/ipv4/ip_local_port_range").read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return 0
    if low <= 11_000:
        return 0
    for _ in range(200):
        port = 10_000 + secrets.randbelow(low - 10_000)
        with socket.socket() as probe:
            try:
                probe.bind(("127.0.0.1", port))
            except OSError:
                continue
        return port
    return 0


def pre_spawn_hook(home_root: str, state_dir: str, limits=None, disks=None):
    """Make a JupyterHub ``Spawner.pre_spawn_hook``: the student's Unix user, home, disk, cgroups and port.

    Parameters
    ----------
    home_root, state_dir : str
        As for :func:`ensure_user`; the generated ``jupyterhub_config.py`` passes them.
    limits : lecture12.hub.limits.Limits or None
        The student's memory, CPU and process limits (made as cgroups before the server starts).
    disks : lecture12.hub.homes.Disks or None
        The student's disk (a quota, or a file system of their own mounted on the home before it starts).
    """

    def hook(spawner) -> None:
        ensure_user(spawner.user.name, home_root=Path(home_root), state_dir=Path(state_dir))
        if disks is not None:
            disks.prepare(spawner.user.name)
        if limits is not None:
            limits.prepare(spawner.user.name)
        spawner.port = server_port()

    return hook
