"""The hub's settings, checked before anything starts: roster, address, TLS, ports, the class's Python.

:func:`settings_from` turns the command's options into a :class:`HubSettings` or raises :class:`HubError`
naming the option; :mod:`lecture12.hub.launch` runs the hub from them.
"""

from __future__ import annotations

import ipaddress
import os
import secrets
import shutil
import socket
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from lecture12.hub import accounts, exposure
from lecture12.hub.homes import Disks, default_disk_limit, disk_mechanism
from lecture12.hub.limits import Limits, default_limits

__all__ = [
    "HUB_HOME",
    "HubError",
    "HubSettings",
    "check_private",
    "check_student_python",
    "default_state",
    "find_proxy",
    "free_port",
    "is_loopback",
    "port_is_free",
    "read_roster",
    "settings_from",
]

HUB_HOME = Path(os.environ.get("LECTURE12_HUB_HOME", "/opt/lecture12-hub"))
_CHECKOUT = Path(__file__).resolve().parents[2]
_CHP = Path("node_modules") / ".bin" / "configurable-http-proxy"


class HubError(ValueError):
    """The hub cannot start with these settings; the message names the option to change."""


@dataclass(frozen=True)
class HubSettings:
    """Everything ``jupyterhub_config.py`` is filled in from (see :func:`settings_from`).

    Attributes
    ----------
    ip, port : str, int
        Where the proxy listens for the class.
    students : tuple of str
        Who may log in (the instructor included).
    instructor : str or None
        The admin.
    demo_password, admin_password : str or None
        For ``--demo``: the shared student password and the instructor's; None with a roster.
    notebooks : Path
        The course notebooks the student edition is made from.
    state_dir : Path
        The hub's files: ``hub/`` (config, database, secrets; mode 0700) and ``course.git``.
    home_root : Path
        Where the students' home directories are made.
    python : Path
        The interpreter of the students' environment; it must be usable by every student.
    proxy_command : Path
        configurable-http-proxy.
    cull_idle, cull_every : int
        Seconds of inactivity after which a server is stopped (0: never), and how often to look.
    isolated : bool
        Whether each student runs as their own Unix user (the hub runs as root).
    api_token_file : Path or None
        A file with an API token for scripts, or None.
    singleuser_args : tuple of str
        Extra options for every student's ``jupyterhub-singleuser``.
    ssl_cert, ssl_key : Path or None
        JupyterHub's own TLS (required for an ``ip`` other than loopback).
    limits : Limits or None
        Each student's memory, CPU and process limits (cgroups), when the students run as their own users.
    disks : Disks or None
        Each student's disk (:mod:`lecture12.hub.homes`), when the students run as their own users.
    files : int or None
        Each student's processes' cap on open files (``RLIMIT_NOFILE``), when they run as their own users.
    """

    ip: str
    port: int
    students: tuple[str, ...]
    instructor: str | None
    demo_password: str | None
    admin_password: str | None
    notebooks: Path
    state_dir: Path
    home_root: Path
    python: Path
    proxy_command: Path
    cull_idle: int = 3600
    cull_every: int = 300
    isolated: bool = True
    api_token_file: Path | None = None
    singleuser_args: tuple[str, ...] = ()
    ssl_cert: Path | None = None
    ssl_key: Path | None = None
    limits: Limits | None = None
    disks: Disks | None = None
    files: int | None = None

    @property
    def hub_state(self) -> Path:
        """The hub's private folder (config, database, cookie secret, passwords; mode 0700)."""
        return self.state_dir / "hub"

    @property
    def course_repo(self) -> Path:
        """The bare git repository of the student edition that every student pulls from."""
        return self.state_dir / "course.git"

    @property
    def url(self) -> str:
        """The address the class opens."""
        host = "127.0.0.1" if self.ip in ("", "0.0.0.0") else self.ip
        return f"{'https' if self.ssl_cert else 'http'}://{host}:{self.port}/"


def read_roster(path: Path) -> tuple[str, ...]:
    """User names from a roster file: one a line; blank lines and ``#`` comments are skipped."""
    path = Path(path)
    if not path.is_file():
        raise HubError(f"--roster: {str(path)!r} is not a file")
    names: list[str] = []
    for number, line in enumerate(path.read_text().splitlines(), 1):
        name = line.split("#", 1)[0].strip()
        if not name:
            continue
        try:
            accounts.validate_username(name, where=f"--roster {path}, line {number}")
        except ValueError as error:
            raise HubError(str(error)) from None
        if name in names:
            raise HubError(f"--roster {path}, line {number}: {name!r} is listed twice")
        names.append(name)
    if not names:
        raise HubError(f"--roster: {str(path)!r} lists no user names")
    return tuple(names)


def is_loopback(ip: str) -> bool:
    """Tell whether ``ip`` is this machine only (``127.0.0.0/8``, ``::1``, ``localhost``; ``""`` is all)."""
    if ip == "localhost":
        return True
    try:
        return ipaddress.ip_address(ip).is_loopback
    except ValueError:
        return False


def find_proxy(explicit: str | None = None) -> Path:
    """configurable-http-proxy: ``explicit``, else in the checkout's or the hub home's ``node_modules``."""
    candidates = [Path(explicit)] if explicit else [_CHECKOUT / _CHP, HUB_HOME / _CHP]
    if not explicit and shutil.which("configurable-http-proxy"):
        candidates.append(Path(shutil.which("configurable-http-proxy")))
    for candidate in candidates:
        if candidate.is_file() and os.access(candidate, os.X_OK):
            return candidate
    where = explicit or " or ".join(str(c) for c in candidates[:2])
    raise HubError(
        f"--proxy: configurable-http-proxy not found at {where} (run `make install` or `make hub-env`)"
    )


def default_state(is_root: bool | None = None) -> Path:
    """Return the hub's state folder: under the hub home as root, else in the user's data folder."""
    is_root = (os.geteuid() == 0) if is_root is None else is_root
    return HUB_HOME / "state" if is_root else Path.home() / ".local" / "share" / "lecture12-hub"


def port_is_free(ip: str, port: int) -> bool:
    """Whether ``port`` on ``ip`` can be bound now (the hub's and the proxy's ports are checked first)."""
    with socket.socket() as sock:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind((ip, port))
        except OSError:
            return False
    return True


def free_port() -> int:
    """Return a port on 127.0.0.1 that was free a moment ago (for the hub's internal endpoints)."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def settings_from(
    *,
    notebooks: Path,
    ip: str = "127.0.0.1",
    port: int = 8000,
    roster: Path | None = None,
    instructor: str | None = None,
    demo: int | None = None,
    state_dir: Path | None = None,
    home_root: Path = Path("/home"),
    python: Path | None = None,
    proxy: str | None = None,
    cull_idle: int = 3600,
    cull_every: int = 300,
    api_token_file: Path | None = None,
    singleuser_args: tuple[str, ...] = (),
    ssl_cert: Path | None = None,
    ssl_key: Path | None = None,
    memory_limit: int | None = None,
    cpu_limit: float | None = None,
    tasks_limit: int | None = None,
    disk_limit: int | None = None,
    files_limit: int = 1024,
    is_root: bool | None = None,
) -> HubSettings:
    """Check the command line's options and make the hub's settings.

    Raises :class:`HubError`, naming the option, for anything the hub cannot start with.
    """
    is_root = (os.geteuid() == 0) if is_root is None else is_root
    if (roster is None) == (demo is None):
        raise HubError("--roster FILE or --demo N: give exactly one (who may log in)")
    if not 0 < port < 65536:
        raise HubError(f"--port: expected 1..65535, got {port}")
    if (ssl_cert is None) != (ssl_key is None):
        raise HubError("--ssl-cert and --ssl-key: give both (JupyterHub's TLS) or neither")
    for option, path in (("--ssl-cert", ssl_cert), ("--ssl-key", ssl_key)):
        if path is not None and not Path(path).is_file():
            raise HubError(f"{option}: {str(path)!r} is not a file")
    if not is_loopback(ip):
        if demo is not None:
            raise HubError(
                f"--demo with --ip {ip or '(every address)'}: the shared demo password is for a quick try on "
                "this machine only (--ip 127.0.0.1); for a class on the network give --roster FILE"
            )
        if ssl_cert is None:
            raise HubError(
                f"--ip {ip or '(every address)'} reaches beyond this machine: give --ssl-cert FILE and "
                "--ssl-key FILE (JupyterHub's own TLS), so that no password crosses the network in clear text"
            )
    if roster is not None and not is_root:
        raise HubError(
            "--roster: the hub makes each student's Unix account and first secret, which needs root (sudo); "
            "without root, try it with --demo 1"
        )
    if cull_idle < 0 or cull_every <= 0:
        raise HubError(
            f"--cull-idle/--cull-every: expected >= 0 and > 0 seconds, got {cull_idle}, {cull_every}"
        )
    if instructor is not None:
        try:
            accounts.validate_username(instructor, where="--instructor")
        except ValueError as error:
            raise HubError(str(error)) from None
    demo_password = admin_password = None
    if demo is not None:
        if not 1 <= demo <= 500:
            raise HubError(f"--demo: expected 1..500 students, got {demo}")
        students = tuple(f"student{i}" for i in range(1, demo + 1))
        demo_password = secrets.token_urlsafe(9)
        admin_password = secrets.token_urlsafe(24) if instructor else None
    else:
        students = read_roster(roster)
    if instructor and instructor not in students:
        students = (*students, instructor)
    learners = [name for name in students if name != instructor]
    if not is_root and len(learners) > 1:
        raise HubError(
            f"{len(learners)} students, but the hub is not running as root: each student's server must run "
            "as their own Unix user so that no student can read another's work, and only root can start "
            "processes as other users. Run it as root (sudo), or give one student."
        )
    state = Path(state_dir or default_state(is_root)).resolve()
    home_root = Path(home_root)
    limits = disks = None
    if is_root:
        memory, cpus, tasks = default_limits(len(learners))
        limits = Limits(
            memory=memory if memory_limit is None else memory_limit,
            cpus=cpus if cpu_limit is None else cpu_limit,
            tasks=tasks if tasks_limit is None else tasks_limit,
            group=f"lecture12-hub-{port}",
            class_size=len(learners),
        )
        if not 64 <= files_limit <= 1 << 20:
            raise HubError(f"--files-limit: expected 64..1048576 open files per process, got {files_limit}")
        try:
            limits.check()
            disks = Disks(
                limit=default_disk_limit(len(learners), state) if disk_limit is None else disk_limit,
                folder=state / "hub" / "disks",
                mechanism=disk_mechanism(home_root),
            )
            disks.check()
        except (ValueError, OSError) as error:
            raise HubError(str(error)) from None
    python = (
        Path(python)
        if python
        else (HUB_HOME / "venv" / "bin" / "python" if is_root else Path(sys.executable))
    )
    if not python.exists():
        raise HubError(
            f"--python: {str(python)!r} does not exist (run `make hub-env` to build the students' venv)"
        )
    return HubSettings(
        ip=ip,
        port=port,
        students=students,
        instructor=instructor,
        demo_password=demo_password,
        admin_password=admin_password,
        notebooks=Path(notebooks).resolve(),
        state_dir=state,
        home_root=Path(home_root),
        python=python,
        proxy_command=find_proxy(proxy),
        cull_idle=cull_idle,
        cull_every=cull_every,
        isolated=is_root,
        api_token_file=Path(api_token_file) if api_token_file else None,
        singleuser_args=tuple(singleuser_args),
        ssl_cert=Path(ssl_cert).resolve() if ssl_cert else None,
        ssl_key=Path(ssl_key).resolve() if ssl_key else None,
        limits=limits,
        disks=disks,
        files=files_limit if is_root else None,
    )


def check_student_python(python: Path) -> None:
    """As root: the students' interpreter must import the course as an unprivileged user (``nobody``)."""
    probe = "import lecture12.hub.course, jupyterhub.singleuser, nbgitpuller, ipykernel, lecture12.widgets"
    done = subprocess.run(
        ["setpriv", "--reuid=nobody", "--regid=nogroup", "--clear-groups", str(python), "-c", probe],
        capture_output=True,
        text=True,
        cwd="/",
        env={"PATH": "/usr/bin:/bin", "HOME": "/nonexistent", "MPLBACKEND": "Agg", "MPLCONFIGDIR": "/tmp"},
    )
    if done.returncode:
        raise HubError(
            f"--python: {python} cannot load the course as another user (students run as their own users):\n"
            f"{done.stderr.strip()[-800:]}\nBuild a world-readable environment with `make hub-env`."
        )


def check_private(settings: HubSettings) -> None:
    """As root: refuse to start while a student's uid can read the instructor material or the hub's state.

    See :mod:`lecture12.hub.exposure`: the notebooks the hub was started from (and the git repository
    holding them), and everything in the state folder but the students' course repository.
    """
    roots = [*exposure.instructor_roots(settings.notebooks), *exposure.private_roots(settings.state_dir)]
    found = exposure.find_exposure(roots, students=settings.students)
    if found is not None:
        raise HubError(found.advice())
