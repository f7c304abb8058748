"""Check the settings, write ``jupyterhub_config.py``, run JupyterHub until Ctrl-C, leave nothing behind."""

from __future__ import annotations

import ipaddress
import os
import secrets
import shutil
import signal
import socket
import ssl
import subprocess
import sys
import time
import urllib.request
from dataclasses import dataclass
from pathlib import Path

from lecture12.hub import accounts, course, exposure
from lecture12.hub.config import Secrets, render_config
from lecture12.hub.limits import Limits, default_limits

__all__ = ["HUB_HOME", "HubError", "HubSettings", "find_proxy", "render_config", "run_hub", "settings_from"]

#: the hub's world-readable environment (``make hub-env``): a venv from the system's python3, and node tools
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
    with socket.socket() as sock:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind((ip, port))
        except OSError:
            return False
    return True


def free_port() -> int:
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
    limits = None
    if is_root:
        memory, cpus, tasks = default_limits(len(learners))
        limits = Limits(
            memory=memory if memory_limit is None else memory_limit,
            cpus=cpus if cpu_limit is None else cpu_limit,
            tasks=tasks if tasks_limit is None else tasks_limit,
            group=f"lecture12-hub-{port}",
            class_size=len(learners),
        )
        try:
            limits.check()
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


def _marked(hub_id: str) -> list[int]:
    """Find the processes whose environment carries the hub's marker (the hub's, and their children)."""
    needle = f"LECTURE12_HUB_ID={hub_id}".encode()
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            if needle in (entry / "environ").read_bytes().split(b"\0"):
                found.append(int(entry.name))
        except OSError:
            continue
    return found


def _stop(pids: list[int], grace: float = 5.0) -> None:
    for sig in (signal.SIGTERM, signal.SIGKILL):
        for pid in pids:
            try:
                os.kill(pid, sig)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + grace
        while time.monotonic() < deadline and any(Path(f"/proc/{pid}").exists() for pid in pids):
            time.sleep(0.1)


def _wait_until_up(settings: HubSettings, process: subprocess.Popen, timeout: float = 120.0) -> bool:
    deadline = time.monotonic() + timeout
    probe = ssl.create_default_context()
    probe.check_hostname, probe.verify_mode = False, ssl.CERT_NONE  # is it up? (the class checks the cert)
    while time.monotonic() < deadline and process.poll() is None:
        try:
            with urllib.request.urlopen(f"{settings.url}hub/api/", timeout=2, context=probe):
                return True
        except OSError:
            time.sleep(0.3)
    return False


def run_hub(settings: HubSettings, *, out=sys.stdout) -> int:
    """Start JupyterHub with ``settings`` and wait; Ctrl-C (or SIGTERM) stops it and everything it started.

    Returns JupyterHub's exit status. After the hub exits, any process it started that is still running
    (found by a marker in its environment) is reported on stderr and stopped.
    """
    if not port_is_free(settings.ip, settings.port):
        raise HubError(
            f"--port: {settings.ip}:{settings.port} is already in use (another hub or server?); "
            "pass a free --port, or stop what is listening there"
        )
    if settings.isolated:
        try:  # before anything changes: only accounts this hub made may run a student
            accounts.check_names(
                settings.students, home_root=settings.home_root, state_dir=settings.hub_state
            )
        except accounts.AccountError as error:
            raise HubError(f"{'--demo' if settings.demo_password else '--roster'}: {error}") from None
        check_student_python(settings.python)
    settings.state_dir.mkdir(parents=True, exist_ok=True)
    settings.state_dir.chmod(0o711)  # students reach course.git through it, but cannot list it
    settings.hub_state.mkdir(mode=0o700, exist_ok=True)
    settings.hub_state.chmod(0o700)
    if settings.isolated:
        check_private(settings)
    secrets_file = None
    if settings.isolated and settings.demo_password is None:
        try:
            secrets_file = accounts.give_first_secrets(
                settings.students, home_root=settings.home_root, state_dir=settings.hub_state
            )
        except accounts.AccountError as error:
            raise HubError(f"--roster: {error}") from None
    if settings.limits is not None:
        settings.limits.remove()  # a group a crashed hub on this port left behind
    commit = course.publish(settings.notebooks, settings.course_repo)
    print(
        f"student edition: {'published ' + commit[:10] if commit else 'unchanged'} in {settings.course_repo}",
        file=out,
    )

    scripts_token = None
    if settings.api_token_file:
        scripts_token = settings.api_token_file.read_text().strip()
        if len(scripts_token) < 16:
            raise HubError(
                f"--api-token-file: expected a token of 16 or more characters in {settings.api_token_file}"
            )
    hub_secrets = Secrets(secrets.token_hex(32), secrets.token_hex(16), scripts_token)
    config = settings.hub_state / "jupyterhub_config.py"
    config.touch(mode=0o600)
    quiz = settings.state_dir / "quiz"  # the full bank for the quiz service, out of the students' reach
    quiz.mkdir(mode=0o700, exist_ok=True)
    quiz.chmod(0o700)
    shutil.rmtree(quiz / "bank", ignore_errors=True)
    from lecture12._quizbank import QUIZ_DIR  # here, not at the top: a student's server imports this package

    shutil.copytree(QUIZ_DIR, quiz / "bank")
    config.write_text(
        render_config(
            settings, hub_secrets, hub_port=free_port(), proxy_api_port=free_port(), quiz_port=free_port()
        )
    )
    env = {**os.environ, "LECTURE12_HUB_ID": hub_secrets.hub_id}
    env.pop("JUPYTERHUB_API_TOKEN", None)
    limits = settings.limits
    if limits is not None:
        limits.prepare_service()

    def start_hub() -> None:
        os.umask(0o077)
        if limits is not None:  # JupyterHub, and the proxy and services it starts, weigh as the class
            limits.join_service(os.getpid())

    log = open(settings.hub_state / "jupyterhub.log", "a")  # noqa: SIM115 - closed below
    process = subprocess.Popen(
        [sys.executable, "-m", "jupyterhub", "-f", str(config)],
        cwd=settings.hub_state,
        env=env,
        stdout=log,
        stderr=subprocess.STDOUT,
        start_new_session=True,  # signals reach it only through us, so the shutdown below is the only path
        preexec_fn=start_hub,
    )

    def forward(signum, frame):
        if process.poll() is None:
            process.send_signal(signal.SIGTERM)

    previous = {sig: signal.signal(sig, forward) for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    try:
        if _wait_until_up(settings, process):
            print(f"lecture12 hub: the class logs in at {settings.url}  (Ctrl-C stops it)", file=out)
            print(f"log: {log.name}", file=out)
            if settings.demo_password:
                print(
                    f"password for {', '.join(s for s in settings.students if s != settings.instructor)}: "
                    f"{settings.demo_password}",
                    file=out,
                )
                if settings.admin_password:
                    print(f"password for {settings.instructor} (admin): {settings.admin_password}", file=out)
            if secrets_file:
                print(
                    f"first secrets to hand out, one per student (only root can read it): {secrets_file}",
                    file=out,
                )
            if settings.limits:
                limits = settings.limits
                print(
                    f"limits per student: {limits.memory / 2**30:.2f} GiB memory, {limits.cpus:g} CPUs, "
                    f"{limits.tasks} tasks",
                    file=out,
                )
            out.flush()
        while process.poll() is None:
            try:
                process.wait(timeout=1.0)
            except subprocess.TimeoutExpired:
                continue
        status = process.returncode
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        if process.poll() is None:
            process.terminate()
            try:
                process.wait(60)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        log.close()
        if settings.limits is not None:  # first: a student's process that shed the marker is still in them
            caught = settings.limits.remove()
            if caught:
                print(f"lecture12 hub: stopped {caught} processes left in the students' cgroups", file=out)
        leftovers = _marked(hub_secrets.hub_id)
        if leftovers:
            print(
                f"lecture12 hub: {len(leftovers)} processes outlived the hub; stopping them: {leftovers}",
                file=sys.stderr,
            )
            _stop(leftovers)
    if status and status not in (-signal.SIGTERM, 128 + signal.SIGTERM):
        tail = (settings.hub_state / "jupyterhub.log").read_text()[-3000:]
        print(f"lecture12 hub: JupyterHub exited with status {status}:\n{tail}", file=sys.stderr)
        return status
    return 0
