"""Check the settings, write ``jupyterhub_config.py``, run JupyterHub until Ctrl-C, leave nothing behind."""

from __future__ import annotations

import os
import secrets
import shutil
import signal
import ssl
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

from lecture12.hub import accounts, course
from lecture12.hub.config import Secrets, render_config
from lecture12.hub.settings import (
    HUB_HOME,
    HubError,
    HubSettings,
    check_private,
    check_student_python,
    default_state,
    find_proxy,
    free_port,
    port_is_free,
    read_roster,
    settings_from,
)

__all__ = [
    "HUB_HOME",
    "HubError",
    "HubSettings",
    "check_private",
    "default_state",
    "find_proxy",
    "free_port",
    "read_roster",
    "render_config",
    "run_hub",
    "settings_from",
]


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
    if settings.disks is not None:  # each student's disk: a roster's now, and any a stopped hub made
        try:
            for name in accounts.created_users(settings.hub_state):
                if secrets_file is not None or settings.disks.image(name).exists():
                    settings.disks.prepare(name)
        except OSError as error:
            raise HubError(f"--disk-limit: {error}") from None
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
                    f"{limits.tasks} tasks, {settings.files} open files a process, "
                    f"{settings.disks.limit / 2**30:.2f} GiB disk ({settings.disks.mechanism}), "
                    "a private /tmp",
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
