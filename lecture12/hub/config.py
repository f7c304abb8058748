"""The ``jupyterhub_config.py`` that ``lecture12 hub`` fills in: every value written out, nothing hidden."""

from __future__ import annotations

import time
from dataclasses import dataclass

from lecture12.hub.limits import RUNTIME_DIR

__all__ = ["Secrets", "render_config"]


@dataclass(frozen=True)
class Secrets:
    """What the generated config holds that no student may read (the file is mode 0600).

    Attributes
    ----------
    proxy_token : str
        The token the hub uses on configurable-http-proxy's REST API.
    hub_id : str
        A random marker set in the environment of every process the hub starts, so that the launcher
        can tell, after the hub stopped, whether any of them outlived it.
    scripts_token : str or None
        The API token of the ``lecture12-scripts`` service (``--api-token-file``), or None.
    """

    proxy_token: str
    hub_id: str
    scripts_token: str | None = None


def _assign(lines: list[str], name: str, value) -> None:
    lines.append(f"c.{name} = {value!r}")


def render_config(
    settings, secrets: Secrets, *, hub_port: int, proxy_api_port: int, quiz_port: int | None = None
) -> str:
    """Write out ``jupyterhub_config.py`` for ``settings`` (a :class:`lecture12.hub.HubSettings`).

    Parameters
    ----------
    settings : HubSettings
        The checked settings.
    secrets : Secrets
        Tokens the config needs.
    hub_port, proxy_api_port : int
        Free ports on 127.0.0.1 for the hub's internal API and the proxy's REST API.
    quiz_port : int, optional
        A free port for the quiz service (:mod:`lecture12.hub.quizservice`), which then checks the
        students' quiz answers with the full bank in ``<state>/quiz/bank``; None: no service.

    Returns
    -------
    str
        Python source for JupyterHub's ``-f`` option.
    """
    state = settings.hub_state
    marker = {"LECTURE12_HUB_ID": secrets.hub_id}
    lines = [
        f"# jupyterhub_config.py, written by `lecture12 hub` at {time.strftime('%Y-%m-%d %H:%M:%S %Z')}.",
        "# It is written again on every start: change the command line, not this file.",
        "import sys",
        "",
        "c = get_config()  # noqa: F821 - JupyterHub's config loader provides get_config",
        "",
        "# where the hub listens (through configurable-http-proxy) and its internal API",
    ]
    _assign(lines, "JupyterHub.ip", settings.ip)
    _assign(lines, "JupyterHub.port", settings.port)
    _assign(lines, "JupyterHub.hub_ip", "127.0.0.1")
    _assign(lines, "JupyterHub.hub_port", hub_port)
    _assign(lines, "JupyterHub.db_url", f"sqlite:///{state / 'jupyterhub.sqlite'}")
    _assign(lines, "JupyterHub.cookie_secret_file", str(state / "jupyterhub_cookie_secret"))
    _assign(lines, "JupyterHub.pid_file", str(state / "jupyterhub.pid"))
    lines.append("# Ctrl-C stops the proxy and every student's server with the hub")
    _assign(lines, "JupyterHub.cleanup_servers", True)
    _assign(lines, "JupyterHub.cleanup_proxy", True)
    lines += ["", "# the proxy: configurable-http-proxy from the course's package-lock.json"]
    _assign(lines, "ConfigurableHTTPProxy.command", [str(settings.proxy_command)])
    _assign(lines, "ConfigurableHTTPProxy.api_url", f"http://127.0.0.1:{proxy_api_port}")
    _assign(lines, "ConfigurableHTTPProxy.auth_token", secrets.proxy_token)
    _assign(lines, "ConfigurableHTTPProxy.pid_file", str(state / "proxy.pid"))

    if settings.ssl_cert:
        lines += ["", "# JupyterHub's own TLS: passwords never cross the network in clear text"]
        _assign(lines, "JupyterHub.ssl_cert", str(settings.ssl_cert))
        _assign(lines, "JupyterHub.ssl_key", str(settings.ssl_key))

    lines += ["", "# who may log in"]
    if settings.demo_password is not None:
        lines.append("# --demo: one shared password, for a quick try on this machine only (loopback)")
        _assign(lines, "JupyterHub.authenticator_class", "shared-password")
        _assign(lines, "SharedPasswordAuthenticator.user_password", settings.demo_password)
        if settings.instructor:
            _assign(lines, "SharedPasswordAuthenticator.admin_password", settings.admin_password)
    else:
        lines.append(
            "# a roster: the Unix accounts the hub made, each with a first secret it wrote for the instructor"
        )
        _assign(lines, "JupyterHub.authenticator_class", "pam")
        _assign(lines, "PAMAuthenticator.open_sessions", False)
        _assign(lines, "PAMAuthenticator.check_account", True)
    _assign(lines, "Authenticator.allowed_users", set(settings.students))
    _assign(lines, "Authenticator.admin_users", {settings.instructor} if settings.instructor else set())

    lines += ["", "# each student's server and kernels"]
    if settings.isolated:
        limits = settings.limits
        lines.append(
            "# as the student's own Unix user, made by the hub with a private (0700) home, in cgroups that"
        )
        lines.append("# hold all of the student's processes to a memory, CPU and process limit")
        lines.append(
            "# and to a disk of their own, a cap on open files, private /tmp, /var/tmp and /dev/shm (a"
        )
        lines.append(
            "# mount namespace each) and kernels whose ZeroMQ sockets are files in that /tmp (no ports)"
        )
        lines.append("from pathlib import Path")
        lines.append("from lecture12.hub.accounts import pre_spawn_hook")
        lines.append("from lecture12.hub.homes import Disks")
        lines.append("from lecture12.hub.limits import Limits, limited_spawner")
        lines.append(
            f"limits = Limits(memory={limits.memory!r}, cpus={limits.cpus!r}, tasks={limits.tasks!r}, "
            f"group={limits.group!r}, class_size={limits.class_size!r})"
        )
        disks = settings.disks
        lines.append(
            f"disks = Disks(limit={disks.limit!r}, folder=Path({str(disks.folder)!r}), "
            f"mechanism={disks.mechanism!r})"
        )
        lines.append(
            f"c.JupyterHub.spawner_class = limited_spawner(limits, files={settings.files!r}, "
            f"private_tmp={str(settings.state_dir)!r})"
        )
        lines.append(
            f"c.Spawner.pre_spawn_hook = pre_spawn_hook({str(settings.home_root)!r}, {str(state)!r}, limits, "
            "disks)"
        )
    else:
        lines.append("# not root: one student, as the hub's own user, in a home under the state folder")
        _assign(lines, "JupyterHub.spawner_class", "simple")
        _assign(lines, "SimpleLocalProcessSpawner.home_dir_template", str(state / "home" / "{username}"))
    _assign(lines, "Spawner.cmd", [str(settings.python), "-m", "lecture12.hub.course"])
    # not the hub's PYTHONPATH (LocalProcessSpawner keeps it by default): the students' kernels would import
    # the instructor's checkout, with its quiz key, instead of the students' venv
    _assign(lines, "Spawner.env_keep", ["JUPYTERHUB_SINGLEUSER_APP", "LANG", "LC_ALL", "PATH"])
    server_args = ["--KernelManager.transport=ipc"] if settings.isolated else []
    if server_args or settings.singleuser_args:
        _assign(lines, "Spawner.args", [*server_args, *settings.singleuser_args])
    _assign(lines, "Spawner.default_url", "/lab/tree/lecture12")
    _assign(lines, "Spawner.notebook_dir", "~")
    _assign(lines, "Spawner.start_timeout", 240)
    _assign(lines, "Spawner.http_timeout", 240)
    environment = {
        "LECTURE12_COURSE_REPO": str(settings.course_repo),
        # git refuses a repository another user owns unless a system or global config marks it safe: a
        # system config that marks this one (read-only to the students) and includes /etc/gitconfig
        "GIT_CONFIG_SYSTEM": str(settings.state_dir / "gitconfig"),
        # tiny matrices: one BLAS thread (see `lecture12 lab`)
        "OPENBLAS_NUM_THREADS": "1",
        "OMP_NUM_THREADS": "1",
        "MKL_NUM_THREADS": "1",
        **marker,
    }
    if settings.isolated:  # in the student's private /tmp: short socket paths, out of everyone else's reach
        environment["JUPYTER_RUNTIME_DIR"] = RUNTIME_DIR
    services, roles = [], []
    if quiz_port is not None:
        quiz = settings.state_dir / "quiz"
        url = f"http://127.0.0.1:{quiz_port}"
        environment["LECTURE12_QUIZ_URL"] = f"{url}/services/quiz/"
        services.append(
            {
                "name": "quiz",
                "url": url,
                "command": ["@PYTHON@", "-m", "lecture12.hub.quizservice"]
                + ["--bank", str(quiz / "bank"), "--records", str(quiz / "records.jsonl")],
                "environment": marker,
            }
        )
        # each server's JUPYTERHUB_API_TOKEN (its kernels inherit it) may call the quiz service, and no more
        roles.append({"name": "user", "scopes": ["self", "access:services!service=quiz"]})
    _assign(lines, "Spawner.environment", environment)
    if quiz_port is not None:
        lines.append(
            "# the students' kernels check quiz answers with the quiz service (the key is not theirs)"
        )
        _assign(
            lines,
            "Spawner.server_token_scopes",
            ["users:activity!user", "access:servers!server", "access:services!service=quiz"],
        )

    if settings.cull_idle:
        lines += ["", "# stop servers idle for longer than --cull-idle seconds (jupyterhub-idle-culler)"]
        services.append(
            {
                "name": "idle-culler",
                "command": [
                    "@PYTHON@",
                    "-m",
                    "jupyterhub_idle_culler",
                    f"--timeout={settings.cull_idle}",
                    f"--cull-every={settings.cull_every}",
                ],
                "environment": marker,
            }
        )
        roles.append(
            {
                "name": "idle-culler",
                "scopes": ["list:users", "read:users:activity", "read:servers", "delete:servers"],
                "services": ["idle-culler"],
            }
        )
    if secrets.scripts_token:
        lines += ["", "# a token for scripts (the tests and the class-load benchmark): --api-token-file"]
        services.append({"name": "lecture12-scripts", "api_token": secrets.scripts_token})
        roles.append(
            {
                "name": "lecture12-scripts",
                "scopes": ["admin:users", "admin:servers", "tokens", "access:servers", "read:hub"],
                "services": ["lecture12-scripts"],
            }
        )
    if services:
        text = repr(services).replace("'@PYTHON@'", "sys.executable")
        lines.append(f"c.JupyterHub.services = {text}")
        _assign(lines, "JupyterHub.load_roles", roles)
    return "\n".join(lines) + "\n"
