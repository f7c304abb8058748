"""The chart's wiring (``deploy/values.yaml``) on one machine: JupyterHub, DockerSpawner and podman.

Zero to JupyterHub starts each student's pod from ``singleuser.image`` with ``singleuser.cmd``, the
student's own volume at ``singleuser.storage.homeMountPath``, ``singleuser.extraEnv`` (the quiz service's
URL at the host name ``hub``) and the server's token scopes of ``hub.config.Spawner``; the hub runs
``hub.services.quiz.command`` in its pod, from the hub image. :func:`configure` reads those values and
sets the same things on a JupyterHub whose spawner is DockerSpawner against podman's Docker-compatible
API (``podman system service``, reached through ``DOCKER_HOST``), so a class runs in the two images of
``deploy/Dockerfile`` on a machine without Kubernetes (``tests/test_class_in_containers.py``):

- each student's server is a container of the students' image on a podman network of its own, with a
  volume of its own (``lecture12-home-<name>``) as home, memory and CPU capped as the chart caps a pod,
  and open files and processes capped at or below this machine's hard limits (``runc`` refuses more);
- the quiz service is a container of the hub image, started by the hub as a managed service (podman
  passes it the hub's ``JUPYTERHUB_*`` variables), at a fixed address on that network that the students'
  containers know as ``hub``; its records go to the hub's state folder, mounted where the chart mounts the
  hub's volume (``/srv/jupyterhub``);
- the hub's API listens on the network's gateway, which the students' containers and the service reach.

What is not the chart's: the authenticator (a shared password here: NativeAuthenticator's sign-up and
approval are the chart's and tested by ``tests/test_deploy.py``), the ingress and TLS (the proxy listens on
127.0.0.1 only), the culler and the scheduling.
"""

from __future__ import annotations

from pathlib import Path
from urllib.parse import urlparse

__all__ = ["VALUES", "configure", "read_values"]

#: the chart's values, beside this file
VALUES = Path(__file__).resolve().parent / "values.yaml"
#: what runc lets a container have on a machine whose hard limits are lower than podman's defaults
ULIMITS = {"nofile": 1024, "nproc": 4096}


def read_values(path: Path = VALUES) -> dict:
    """The chart's values as a dictionary (``yaml.safe_load``)."""
    import yaml

    values = yaml.safe_load(Path(path).read_text())
    if not isinstance(values, dict) or "singleuser" not in values or "hub" not in values:
        raise ValueError(f"values: expected Zero to JupyterHub values with hub and singleuser, got {path}")
    return values


def _bytes(size: str) -> int:
    """A Kubernetes quantity such as ``1G`` or ``400M`` in bytes."""
    units = {"K": 10**3, "M": 10**6, "G": 10**9, "Ki": 2**10, "Mi": 2**20, "Gi": 2**30}
    for unit in sorted(units, key=len, reverse=True):
        if str(size).endswith(unit):
            return int(float(str(size)[: -len(unit)]) * units[unit])
    return int(size)


def configure(
    c,
    *,
    podman: list[str],
    singleuser_image: str,
    hub_image: str,
    network: str,
    gateway: str,
    quiz_ip: str,
    state: Path,
    port: int,
    hub_port: int,
    proxy_api_port: int,
    password: str,
    scripts_token: str,
    proxy: str,
    args: tuple[str, ...] = (),
    values: Path = VALUES,
) -> None:
    """Set JupyterHub's config ``c`` for a class in containers, with the chart's wiring from ``values``.

    Parameters
    ----------
    c : traitlets.config.Config
        The hub's configuration (``get_config()`` in a ``jupyterhub_config.py``).
    podman : list of str
        The ``podman`` command with its global options (the store that holds both images), which the
        hub runs to start the quiz service.
    singleuser_image, hub_image : str
        The two images of ``deploy/Dockerfile`` in that store (the chart's ``singleuser.image`` and
        ``hub.image``, by their local tags).
    network, gateway, quiz_ip : str
        A podman network, its gateway's address (where the hub's API listens) and a free address on it for
        the quiz service (the host ``hub`` of the chart's ``LECTURE12_QUIZ_URL``).
    state : Path
        The hub's state folder (database, cookie secret, ``quiz/records.jsonl``); the quiz service runs as
        the hub image's user (1000), who must be able to write it.
    port : int
        The proxy's port on 127.0.0.1.
    hub_port, proxy_api_port : int
        Free ports for the hub's API (on the gateway) and the proxy's REST API (on 127.0.0.1).
    password : str
        The shared password of the students (SharedPasswordAuthenticator; 8 characters or more).
    scripts_token : str
        An API token for scripts (the tests), with the admin scopes the scripts of ``lecture12 hub`` get.
    proxy : str
        The ``configurable-http-proxy`` command.
    args : tuple of str
        More options for each student's jupyterhub-singleuser (``Spawner.args``).
    values : Path
        The chart's values (``deploy/values.yaml``).
    """
    import docker.types

    chart = read_values(values)
    singleuser, hub = chart["singleuser"], chart["hub"]
    quiz = hub["services"]["quiz"]
    quiz_port = urlparse(quiz["url"]).port
    state = Path(state)

    c.JupyterHub.ip = "127.0.0.1"
    c.JupyterHub.port = port
    c.JupyterHub.hub_ip = gateway
    c.JupyterHub.hub_port = hub_port
    c.JupyterHub.db_url = f"sqlite:///{state / 'jupyterhub.sqlite'}"
    c.JupyterHub.cookie_secret_file = str(state / "jupyterhub_cookie_secret")
    c.JupyterHub.pid_file = str(state / "jupyterhub.pid")
    c.JupyterHub.cleanup_servers = True
    c.ConfigurableHTTPProxy.command = [proxy]
    c.ConfigurableHTTPProxy.api_url = f"http://127.0.0.1:{proxy_api_port}"
    c.ConfigurableHTTPProxy.pid_file = str(state / "proxy.pid")

    c.JupyterHub.authenticator_class = "shared-password"
    c.SharedPasswordAuthenticator.user_password = password
    c.Authenticator.allow_all = True
    c.Authenticator.username_pattern = hub["config"]["Authenticator"]["username_pattern"]

    # the pod: image, start command, home volume, environment, token scopes and limits of the chart
    c.JupyterHub.spawner_class = "docker"
    c.DockerSpawner.image = singleuser_image
    c.DockerSpawner.cmd = list(singleuser["cmd"])
    c.DockerSpawner.name_template = "jupyter-{username}"
    c.DockerSpawner.volumes = {"lecture12-home-{username}": singleuser["storage"]["homeMountPath"]}
    c.DockerSpawner.remove = True
    c.DockerSpawner.network_name = network
    c.DockerSpawner.use_internal_ip = True
    c.DockerSpawner.mem_limit = _bytes(singleuser["memory"]["limit"])
    c.DockerSpawner.cpu_limit = float(singleuser["cpu"]["limit"])
    c.DockerSpawner.extra_host_config = {
        "extra_hosts": {urlparse(singleuser["extraEnv"]["LECTURE12_QUIZ_URL"]).hostname: quiz_ip},
        "ulimits": [docker.types.Ulimit(name=n, soft=v, hard=v) for n, v in ULIMITS.items()],
    }
    c.Spawner.default_url = singleuser["defaultUrl"]
    c.Spawner.environment = dict(singleuser["extraEnv"])
    c.Spawner.server_token_scopes = list(hub["config"]["Spawner"]["server_token_scopes"])
    c.Spawner.args = list(args)
    c.Spawner.start_timeout = 240
    c.Spawner.http_timeout = 240

    # the quiz service, from the hub image with the chart's command, where the students' `hub` points
    service = [
        *podman,
        "run",
        "--rm",
        "--name=lecture12-quiz",
        f"--network={network}",
        f"--ip={quiz_ip}",
        "--env=JUPYTERHUB_*",
        *(f"--ulimit={name}={value}:{value}" for name, value in ULIMITS.items()),
        f"--volume={state}:/srv/jupyterhub",
        hub_image,
        *quiz["command"],
    ]
    c.JupyterHub.services = [
        {"name": "quiz", "url": f"http://{quiz_ip}:{quiz_port}", "command": service},
        {"name": "lecture12-scripts", "api_token": scripts_token},
    ]
    roles = [{"name": name, **role} for name, role in hub["loadRoles"].items()]
    roles.append(
        {
            "name": "lecture12-scripts",
            "scopes": ["admin:users", "admin:servers", "tokens", "access:servers", "read:hub"],
            "services": ["lecture12-scripts"],
        }
    )
    c.JupyterHub.load_roles = roles
