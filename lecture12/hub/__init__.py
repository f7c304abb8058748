"""``lecture12 hub``: the course for a class, on a real JupyterHub on this machine.

Nothing here is a server of its own. The CLI fills in a ``jupyterhub_config.py`` for the field's engines:

- JupyterHub (PyPI) with configurable-http-proxy, installed from the repository's ``package-lock.json``;
- JupyterHub's PAMAuthenticator for a roster: the hub makes each student's Unix account with a random first
  secret, listed for the instructor in a file only root can read (:mod:`lecture12.hub.accounts`); or
  SharedPasswordAuthenticator for ``--demo N`` (one random password, printed once, loopback only);
- JupyterHub's own TLS (``--ssl-cert``/``--ssl-key``), required for any ``--ip`` beyond loopback;
- LocalProcessSpawner, so that each student's server and kernels run as that student's own Unix user, made
  by the hub with a home directory only that user can enter, inside cgroups that hold the student to a
  memory, CPU and process limit (:mod:`lecture12.hub.limits`);
- nbgitpuller to hand out the student edition from a git repository the hub keeps
  (:mod:`lecture12.hub.course`): the first start clones it, a later start merges an update and keeps what the
  student wrote;
- jupyterhub-idle-culler, as a hub service, to stop idle servers.
- a quiz service of the course's own (:mod:`lecture12.hub.quizservice`, authenticated by JupyterHub's
  ``HubAuth``): the students' venv holds the quiz bank without its key, the service checks each answer.

Before it starts, :mod:`lecture12.hub.exposure` checks as a student's uid that the instructor material and
the hub's state cannot be read.

:mod:`lecture12.hub.launch` checks the settings, writes the config and runs the hub until Ctrl-C.
"""

from lecture12.hub.launch import HubError, HubSettings, render_config, run_hub

__all__ = ["HubError", "HubSettings", "render_config", "run_hub"]
