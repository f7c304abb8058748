"""``deploy/`` and ``binder/``: what can be checked without Kubernetes or a Docker daemon.

- The image's pins (``deploy/constraints.txt``) cover exactly pyproject's dependencies, each inside its range,
  and the Dockerfile installs the package with them.
- ``deploy/values.yaml`` uses only keys that the Zero to JupyterHub chart's ``values.schema.yaml`` allows.
  With the chart's source at hand (``Z2JH_CHART=/path/to/zero-to-jupyterhub-k8s/jupyterhub``) the values,
  merged into the chart's defaults, are validated against the schema itself, and the key list kept in
  ``deploy/z2jh-values-keys.txt`` is checked against it; otherwise the key list is used.
  Refresh the list with ``python tests/test_deploy.py CHART_DIR``.
"""

from __future__ import annotations

import importlib
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import tomllib
import yaml
from packaging.requirements import Requirement

ROOT = Path(__file__).resolve().parents[1]
DEPLOY = ROOT / "deploy"
KEYS = DEPLOY / "z2jh-values-keys.txt"
CHART = Path(os.environ.get("Z2JH_CHART", "/nonexistent"))


def schema_key_paths(schema: dict, prefix: str = "") -> list[str]:
    """Every key path the schema allows; ``a.b.*`` where anything may follow ``a.b``."""
    paths = []
    properties = schema.get("properties", {})
    for name, sub in properties.items():
        path = f"{prefix}{name}"
        paths.append(path)
        if isinstance(sub, dict):
            paths += schema_key_paths(sub, path + ".")
    types = schema.get("type", [])
    is_object = "object" in (types if isinstance(types, list) else [types]) or "properties" in schema
    open_ended = schema.get("additionalProperties", True) is not False or "patternProperties" in schema
    if prefix and is_object and open_ended:
        paths.append(prefix + "*")
    return paths


def value_key_paths(values: dict, prefix: str = "") -> list[str]:
    paths = []
    for name, sub in values.items():
        path = f"{prefix}{name}"
        paths.append(path)
        if isinstance(sub, dict):
            paths += value_key_paths(sub, path + ".")
    return paths


def allowed(path: str, keys: set[str]) -> bool:
    parts = path.split(".")
    return path in keys or any(".".join(parts[:i]) + ".*" in keys for i in range(1, len(parts)))


def _pyproject_requirements() -> dict[str, Requirement]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    requirements = [Requirement(r) for r in project["dependencies"] + project["optional-dependencies"]["hub"]]
    return {r.name.lower(): r for r in requirements}


def _pins() -> dict[str, str]:
    pins = {}
    for line in (DEPLOY / "constraints.txt").read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            name, version = line.split("==")
            assert name.lower() not in pins, f"{name} pinned twice"
            pins[name.lower()] = version
    return pins


def test_the_image_pins_every_dependency_of_pyproject_inside_its_range():
    requirements, pins = _pyproject_requirements(), _pins()
    assert set(pins) == set(requirements)
    for name, requirement in requirements.items():
        assert requirement.specifier.contains(pins[name], prereleases=False), (name, pins[name], requirement)


def dockerfile_stages(text: str) -> dict[str, list[tuple[str, str]]]:
    """A Dockerfile's stages by name, each a list of ``(INSTRUCTION, arguments)`` from its ``FROM`` on.

    Continuation lines are joined and comments dropped; the instructions before the first ``FROM`` (the
    global ``ARG`` lines) are under ``""``.
    """
    stages: dict[str, list[tuple[str, str]]] = {"": []}
    current = ""
    for line in re.sub(r"\\\n(\s*#.*\n)*", " ", text).splitlines():
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        instruction, _, arguments = line.strip().partition(" ")
        if instruction.upper() == "FROM":
            current = re.search(r"\bAS\s+(\S+)", arguments, re.I)[1]
            stages[current] = []
        stages[current].append((instruction.upper(), arguments.strip()))
    return stages


#: the one file of the build context a stage other than the builder may read: the pins, no course material
PINS = "deploy/constraints.txt"


def context_reads(text: str, *, builder: str = "builder") -> list[str]:
    """What reads the build context (but :data:`PINS`), or any image but ``builder``, outside ``builder``.

    Any other stage may take files only with ``COPY --from=builder`` (or ``COPY`` of the pins alone): a
    plain ``COPY``/``ADD`` puts the context (the instructor notebooks) in a layer, where a later ``rm``
    leaves it (it only adds a whiteout), and ``RUN --mount`` without ``from=builder`` binds the context
    into the step. A stage ``FROM builder`` would inherit the context's layer.
    """
    problems = []
    for name, instructions in dockerfile_stages(text).items():
        if name in ("", builder):
            continue
        for instruction, arguments in instructions:
            if instruction == "FROM" and arguments.split()[0] == builder:
                problems.append(f"{name}: FROM {arguments}")
            elif instruction == "ADD":
                problems.append(f"{name}: ADD {arguments}")
            elif instruction == "COPY" and not (
                re.match(rf"--from={builder}\s", arguments) or arguments.split()[:-1] == [PINS]
            ):
                problems.append(f"{name}: COPY {arguments}")
            elif instruction == "RUN":
                for mount in re.findall(r"--mount=(\S+)", arguments):
                    options = dict(o.partition("=")[::2] for o in mount.split(","))
                    if options.get("type", "bind") == "bind" and options.get("from") != builder:
                        problems.append(f"{name}: RUN --mount={mount}")
    return problems


def _dockerfile() -> str:
    return (DEPLOY / "Dockerfile").read_text()


#: the students' wheel, as tests/test_student_reach.py reproduces it: the quiz bank without its key
STUDENT_WHEEL = "LECTURE12_QUIZ_KEY=service pip wheel --no-deps --no-build-isolation -w /out/student ."


def test_only_the_builder_reads_the_build_context():
    """No layer of either image can hold an instructor notebook: the final stages take the builder's
    wheels and course repository, never the context."""
    assert context_reads(_dockerfile()) == []
    stages = dockerfile_stages(_dockerfile())
    # a plain build makes the students' image
    assert list(stages) == ["", "runtime", "builder", "hub", "singleuser"]
    copies = {
        name: [arguments.split() for instruction, arguments in stages[name] if instruction == "COPY"]
        for name in ("runtime", "hub", "singleuser")
    }
    assert copies["runtime"] == [[PINS, "/tmp/constraints.txt"]]
    assert copies["hub"] == [["--from=builder", "/out/hub", "/tmp/lecture12"]]
    assert copies["singleuser"] == [
        ["--from=builder", "/out/student", "/tmp/lecture12"],
        ["--from=builder", "/srv/lecture12", "/srv/lecture12"],
    ]


def test_the_context_check_catches_a_final_stage_that_reads_the_context():
    leaky = (
        "FROM a AS builder\nCOPY . /src\nFROM b AS hub\nCOPY . /tmp/lecture12\nRUN rm -rf /tmp/lecture12\n"
        "ADD notebooks /n\nRUN --mount=type=bind,target=/m true\nRUN --mount=type=cache,target=/c true\n"
        "COPY --from=python:3.11 /x /x\nCOPY --from=builder /out/hub \\\n  /tmp/ok\n"
        "COPY deploy/constraints.txt /tmp/ok\nCOPY deploy/constraints.txt notebooks /tmp/n\n"
        "FROM builder AS singleuser\n"
    )
    assert context_reads(leaky) == [
        "hub: COPY . /tmp/lecture12",
        "hub: ADD notebooks /n",
        "hub: RUN --mount=type=bind,target=/m",
        "hub: COPY --from=python:3.11 /x /x",
        "hub: COPY deploy/constraints.txt notebooks /tmp/n",
        "singleuser: FROM builder AS singleuser",
    ]


def test_the_builder_makes_both_wheels_and_the_course_repository():
    builder = " ".join(arguments for _, arguments in dockerfile_stages(_dockerfile())["builder"])
    # the students' wheel without the quiz key (the service checks answers), the hub's with it, each from
    # a fresh copy of the sources
    assert f"cd /tmp/student && {STUDENT_WHEEL}" in builder
    assert "cd /tmp/hub && pip wheel --no-deps --no-build-isolation -w /out/hub ." in builder
    assert builder.count("LECTURE12_QUIZ_KEY") == 1
    # the student edition, as a git repository, from the context's instructor notebooks
    assert "lecture12.cli --notebooks /src/notebooks hub --publish --state /srv/lecture12" in builder
    assert "cp /src/deploy/constraints.txt /out/student/" in builder
    student = dict(dockerfile_stages(_dockerfile())["singleuser"])
    assert "LECTURE12_COURSE_REPO=/srv/lecture12/course.git" in student["ENV"]
    assert student["CMD"] == '["python", "-m", "lecture12.hub.course"]'
    # the students' image and the builder start from `runtime`: exactly pyproject's dependencies, pinned
    runtime = [a for i, a in dockerfile_stages(_dockerfile())["runtime"] if i == "RUN"]
    assert "pip install -r /tmp/constraints.txt && rm /tmp/constraints.txt" in runtime
    runs = [a for i, a in dockerfile_stages(_dockerfile())["singleuser"] if i == "RUN"]
    assert any("pip install --no-deps /tmp/lecture12/lecture12-*.whl" in r and "pip check" in r for r in runs)


def test_the_base_images_are_build_arguments_pinned_to_releases():
    stages = dockerfile_stages(_dockerfile())
    arguments = dict(a.split("=", 1) for i, a in stages[""] if i == "ARG")
    assert re.fullmatch(r"python:\d+\.\d+\.\d+-slim-\w+", arguments["PYTHON_BASE"]), arguments
    assert arguments["HUB_BASE"] == "quay.io/jupyterhub/k8s-hub:4.4.0", arguments
    bases = {name: instructions[0][1].split()[0] for name, instructions in stages.items() if name}
    assert bases == {
        "runtime": "${PYTHON_BASE}",
        "builder": "runtime",
        "hub": "${HUB_BASE}",
        "singleuser": "runtime",
    }
    # the chart's hub runs JupyterHub 5.5.0, the version the students' image pins too
    assert (
        f"appVersion, i.e. the hub's JupyterHub, {_pins()['jupyterhub']}"
        in (DEPLOY / "values.yaml").read_text()
    )
    assert "k8s-hub 4.4.0: JupyterHub 5.5.0" in _dockerfile()


def test_the_build_context_is_only_what_the_builder_reads():
    """``.dockerignore`` leaves out everything (``*``) but the package, the notebooks and the build's
    files: no tests, benchmarks, git history or venv is sent to the builder."""
    patterns = [
        line.strip()
        for line in (ROOT / ".dockerignore").read_text().splitlines()
        if line.strip() and not line.startswith("#")
    ]
    assert patterns[0] == "*"
    allowed = {p[1:] for p in patterns if p.startswith("!")}
    wanted = {
        "pyproject.toml",
        "setup.py",
        "README.md",
        "lecture12",
        "notebooks/*.ipynb",
        "deploy/constraints.txt",
    }
    assert allowed == wanted
    assert all(list(ROOT.glob(p)) for p in allowed)  # each names something that is there
    stages = dockerfile_stages(_dockerfile())
    assert [a.split()[0] for i, a in stages["builder"] if i == "COPY"] == ["."]
    assert [a.split()[0] for i, a in stages["runtime"] if i == "COPY"] == [PINS]


def test_the_hub_image_is_the_charts_own_hub_with_the_quiz_key_for_the_service():
    hub = dockerfile_stages(_dockerfile())["hub"]
    install = (
        "pip install --no-cache-dir --no-deps /tmp/lecture12/lecture12-*.whl numpy "
        "-c /tmp/lecture12/constraints.txt"
    )
    assert any(i == "RUN" and install in a for i, a in hub)
    assert ("USER", "1000") == hub[-1]


@pytest.mark.slow
def test_the_quiz_service_needs_nothing_the_hub_image_lacks():
    """The hub image installs lecture12 and numpy with ``--no-deps``: the service imports only the standard
    library, JupyterHub and what JupyterHub itself imports, and numpy."""
    probe = (
        "import sys; before = set(sys.modules); import jupyterhub.services.auth, tornado.web; "
        "hub = set(sys.modules); import lecture12.hub.quizservice; "
        "print(sorted({m.split('.')[0] for m in set(sys.modules) - hub} - set(sys.stdlib_module_names)))"
    )
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "['lecture12', 'numpy']", done.stdout


def test_the_values_use_only_keys_the_chart_knows():
    values = yaml.safe_load((DEPLOY / "values.yaml").read_text())
    keys = set(KEYS.read_text().split())
    unknown = [path for path in value_key_paths(values) if not allowed(path, keys)]
    assert unknown == []
    assert values["singleuser"]["cmd"] == ["python", "-m", "lecture12.hub.course"]
    jupyterhub = _pins()["jupyterhub"]
    assert f"appVersion, i.e. the hub's JupyterHub, {jupyterhub}" in (DEPLOY / "values.yaml").read_text()


def _values() -> dict:
    return yaml.safe_load((DEPLOY / "values.yaml").read_text())


def test_no_classmate_can_claim_an_account():
    """A real authenticator whose accounts a classmate who knows the name cannot take:
    NativeAuthenticator with the instructor's approval of every sign-up; never FirstUseAuthenticator (the
    first to log in with a roster name sets its password)."""
    config = _values()["hub"]["config"]
    assert config["JupyterHub"]["authenticator_class"] == "nativeauthenticator.NativeAuthenticator"
    assert config["NativeAuthenticator"]["open_signup"] is False
    assert "firstuse" not in (DEPLOY / "values.yaml").read_text().lower()
    # NativeAuthenticator authorizes every allowed_users name at sign-up, without the instructor
    assert "allowed_users" not in config["Authenticator"] and config["Authenticator"]["allow_all"] is True
    assert config["Authenticator"]["admin_users"]


@pytest.mark.slow
def test_a_sign_up_under_a_classmates_name_logs_in_only_once_the_instructor_approves():
    """The real NativeAuthenticator with the values' options and a database of its own: whoever signs up
    first under ``student1`` cannot log in until the instructor approves; with a roster (``allowed_users``)
    it could at once, which is why the values set none."""
    import asyncio

    from jupyterhub import orm
    from nativeauthenticator import NativeAuthenticator
    from nativeauthenticator.orm import UserInfo
    from traitlets.config import Config

    options = _values()["hub"]["config"]

    def sign_up_and_log_in(extra: dict, approve: bool = False):
        config = Config({k: options[k] for k in ("Authenticator", "NativeAuthenticator")})
        config.merge(Config(extra))
        db = orm.new_session_factory("sqlite://")()
        authenticator = NativeAuthenticator(config=config, db=db)
        password = "a-classmates-guess-9271"
        assert authenticator.create_user("student1", password) is not None
        if approve:
            UserInfo.change_authorization(db, "student1")
        data = {"username": "student1", "password": password}
        return asyncio.run(authenticator.authenticate(None, data))

    assert sign_up_and_log_in({}) is None  # waits at /hub/authorize
    assert sign_up_and_log_in({}, approve=True) == "student1"
    assert sign_up_and_log_in({"Authenticator": {"allowed_users": {"student1"}}}) == "student1"


def plain_http(values: dict) -> list[str]:
    """How the values would let a password cross the network unencrypted (empty: they would not).

    Either the chart's own proxy serves HTTPS (``proxy.https``, with Let's Encrypt or a certificate), or an
    ingress terminates TLS for every host it serves and the proxy's Service is not exposed by itself (the
    chart's default LoadBalancer serves its plain HTTP port to the world).
    """
    https, ingress = values.get("proxy", {}).get("https", {}), values.get("ingress", {})
    if https.get("enabled"):
        kind = https.get("type", "letsencrypt")
        if kind == "letsencrypt" and https.get("hosts") and https.get("letsencrypt", {}).get("contactEmail"):
            return []
        if kind == "secret" and https.get("secret", {}).get("name"):
            return []
        if kind == "manual" and https.get("manual", {}).get("cert"):
            return []
        return [f"proxy.https of type {kind!r} lacks its hosts, contact or certificate"]
    if not ingress.get("enabled"):
        return ["neither proxy.https nor an ingress with TLS: the chart serves port 80"]
    problems = []
    covered = {host for entry in ingress.get("tls", []) if entry.get("secretName") for host in entry["hosts"]}
    if not ingress.get("hosts") or set(ingress["hosts"]) - covered:
        problems.append(f"ingress hosts without TLS: {sorted(set(ingress.get('hosts', [])) - covered)}")
    if values.get("proxy", {}).get("service", {}).get("type", "LoadBalancer") != "ClusterIP":
        problems.append("proxy.service is exposed beside the ingress (type ClusterIP keeps it inside)")
    return problems


def test_passwords_cross_the_network_only_over_tls():
    values = _values()
    assert plain_http(values) == []
    assert plain_http({}) and plain_http({"hub": values["hub"], "singleuser": values["singleuser"]})
    assert plain_http({**values, "proxy": {}})  # the ingress's TLS, and the proxy's port 80 beside it
    assert plain_http({**values, "ingress": {**values["ingress"], "tls": []}})
    assert not plain_http(
        {"proxy": {"https": {"enabled": True, "hosts": ["h"], "letsencrypt": {"contactEmail": "a@h"}}}}
    )
    assert values["ingress"]["annotations"]["nginx.ingress.kubernetes.io/force-ssl-redirect"] == "true"


def _native_authenticator(extra: dict | None = None):
    """The real NativeAuthenticator with the values' options (and ``extra``), on a database of its own."""
    from jupyterhub import orm
    from nativeauthenticator import NativeAuthenticator
    from traitlets.config import Config

    options = _values()["hub"]["config"]
    config = Config({k: options[k] for k in ("Authenticator", "NativeAuthenticator")})
    config.merge(Config(extra or {}))
    return NativeAuthenticator(config=config, db=orm.new_session_factory("sqlite://")())


def _log_in(authenticator, name: str, password: str):
    import asyncio

    return asyncio.run(authenticator.authenticate(None, {"username": name, "password": password}))


@pytest.mark.slow
def test_no_one_can_lock_a_classmate_out_by_failing_their_logins():
    """NativeAuthenticator counts failures per name from any client and, past ``allowed_failed_logins``,
    refuses even the right password: the values set none, so six wrong tries under a classmate's name
    leave the classmate able to log in (the ingress limits the rate per address instead)."""
    from nativeauthenticator.orm import UserInfo

    def after_attackers(extra: dict | None = None):
        authenticator = _native_authenticator(extra)
        assert authenticator.create_user("student1", "the-real-password-4415") is not None
        UserInfo.change_authorization(authenticator.db, "student1")
        for _ in range(6):  # one more than the lockout of the values before
            assert _log_in(authenticator, "student1", "a-wrong-guess-0000") is None
        return _log_in(authenticator, "student1", "the-real-password-4415")

    assert after_attackers() == "student1"
    assert after_attackers({"NativeAuthenticator": {"allowed_failed_logins": 5}}) is None  # locked out


@pytest.mark.slow
def test_a_user_name_is_a_plain_name():
    """No line separator, control character, capital or punctuation in a name: the name is a path in URLs
    and a field of the quiz records and the reports. The real NativeAuthenticator refuses the sign-up."""
    authenticator = _native_authenticator()
    password = "a-long-enough-password-93"
    for name in ("a\u2028b", "a\x85b", "x\ny", "tab\there", "=hyperlink()", "émile", "a" * 40, "1abc", "a.b"):
        assert authenticator.create_user(name, password) is None, repr(name)
    for name in ("student1", "ada_l", "m-jones", "Grace"):  # Grace signs up as grace (normalized)
        assert authenticator.create_user(name, password) is not None, name
    unrestricted = _native_authenticator({"Authenticator": {"username_pattern": ""}})
    assert unrestricted.create_user("a\u2028b", password) is not None  # what the pattern stops


def _start_checks(admins) -> str | None:
    """Run the values' ``hub.extraConfig`` as the chart's jupyterhub_config.py does (after ``hub.config``,
    with ``c`` the hub's configuration); the hub's exit message, or None when it would start."""
    from traitlets.config import Config

    hub = _values()["hub"]
    c = Config()
    for section, options in hub["config"].items():
        c[section].update(options)
    if admins is not None:
        c.Authenticator.admin_users = admins
    try:
        for _, source in sorted(hub["extraConfig"].items()):
            exec(source, {"c": c})
    except SystemExit as stop:
        return str(stop)
    return None


def test_the_admin_is_named_at_deploy_time_and_not_guessable():
    """NativeAuthenticator authorizes an admin's sign-up by itself, so whoever signs up first under that
    name is the admin: the hub refuses to start with the values' placeholder, with no admin, or with a role
    name a student would try first (``instructor``); it starts with a name given at deploy time."""
    (placeholder,) = _values()["hub"]["config"]["Authenticator"]["admin_users"]
    refused = _start_checks(None)  # as written: the placeholder left in place
    assert refused and "admin_users" in refused and "deploy time" in refused
    for names in (
        [],
        ["instructor"],
        ["Instructor"],
        ["admin"],
        ["instructor2"],
        ["prof-1"],
        ["ok-name", "ta"],
    ):
        assert _start_checks(names), names
    assert _start_checks(["mlopez-7f3c"]) is None
    assert _start_checks(["mlopez-7f3c", "rkhan-ctl"]) is None
    # and even without the check, no one could sign up under the placeholder and become the admin
    assert _native_authenticator().create_user(placeholder, "a-long-enough-password-93") is None


def test_the_login_limit_covers_the_values_host_with_the_same_tls():
    """deploy/login-limit.yaml routes the sign-in and sign-up pages through an ingress-nginx rate limit,
    for the host, certificate and ingress class that the values' ingress serves, to the chart's proxy."""
    limit = yaml.safe_load((DEPLOY / "login-limit.yaml").read_text())
    ingress = _values()["ingress"]
    assert limit["kind"] == "Ingress" and limit["spec"]["ingressClassName"] == ingress["ingressClassName"]
    assert limit["spec"]["tls"] == ingress["tls"]
    (rule,) = limit["spec"]["rules"]
    assert [rule["host"]] == ingress["hosts"]
    paths = {path["path"]: path for path in rule["http"]["paths"]}
    assert set(paths) == {"/hub/login", "/hub/signup"}
    for path in paths.values():
        assert path["pathType"] == "Exact"
        assert path["backend"] == {"service": {"name": "proxy-public", "port": {"name": "http"}}}
    annotations = limit["metadata"]["annotations"]
    assert int(annotations["nginx.ingress.kubernetes.io/limit-rpm"]) <= 60
    burst = int(annotations["nginx.ingress.kubernetes.io/limit-rpm"]) * int(
        annotations["nginx.ingress.kubernetes.io/limit-burst-multiplier"]
    )
    assert burst >= 120  # a class of 60 behind one address: a sign-in page and a POST each


def test_every_hub_config_entry_is_a_trait_of_its_class():
    """``hub.config.<Class>.<name>`` becomes ``c.<Class>.<name>``: a misspelt name would be ignored with a
    warning, so an option like ``open_signup`` must be a real configurable trait of the installed class."""
    from jupyterhub.app import JupyterHub
    from jupyterhub.auth import Authenticator
    from jupyterhub.spawner import Spawner
    from nativeauthenticator import NativeAuthenticator

    classes = {c.__name__: c for c in (JupyterHub, Authenticator, Spawner, NativeAuthenticator)}
    config = _values()["hub"]["config"]
    assert set(config) <= set(classes), set(config) - set(classes)
    for name, options in config.items():
        traits = classes[name].class_traits(config=True)
        assert set(options) <= set(traits), (name, set(options) - set(traits))
    assert not {"open_singup"} <= set(NativeAuthenticator.class_traits(config=True))


def test_the_values_run_the_quiz_service_and_the_students_pods_reach_it():
    """The students' image has no quiz key (``LECTURE12_QUIZ_KEY=service``): the hub runs the quiz service,
    its port is open from the students' pods to the hub's, their kernels are told where it is, and their
    server token may call it. (What Kubernetes does with these is not run here.)"""
    from urllib.parse import urlparse

    from lecture12.hub import quizservice

    values = _values()
    hub, singleuser = values["hub"], values["singleuser"]
    service = hub["services"][quizservice.NAME]
    url = urlparse(service["url"])
    assert url.hostname == "hub" and url.port  # the hub's Kubernetes Service (fullnameOverride unset)
    assert service["command"][:3] == ["python3", "-m", "lecture12.hub.quizservice"]
    assert "--records=/srv/jupyterhub/quiz/records.jsonl" in service["command"]  # the hub's volume
    assert {"name": "quiz", "port": url.port, "targetPort": url.port} in hub["service"]["extraPorts"]
    assert url.port in hub["networkPolicy"]["allowedIngressPorts"]
    (egress,) = singleuser["networkPolicy"]["egress"]
    assert egress["ports"] == [{"port": url.port}]
    assert egress["to"] == [{"podSelector": {"matchLabels": {"app.kubernetes.io/component": "hub"}}}]
    assert singleuser["extraEnv"]["LECTURE12_QUIZ_URL"] == f"{service['url']}/services/{quizservice.NAME}/"
    scope = f"access:services!service={quizservice.NAME}"
    assert scope in hub["config"]["Spawner"]["server_token_scopes"]
    assert scope in hub["loadRoles"]["user"]["scopes"] and "self" in hub["loadRoles"]["user"]["scopes"]


@pytest.mark.slow
def test_the_quiz_services_command_starts_with_the_installed_bank_and_makes_its_folder(tmp_path):
    """The command of ``hub.services.quiz``, run here with this checkout's bank (which carries the key, as
    the hub image's does): it makes the records' folder and answers; a request without a hub token is
    refused. With a bank without its key it exits with a message naming ``--bank``."""
    import socket
    import time
    import urllib.error
    import urllib.request

    command = _values()["hub"]["services"]["quiz"]["command"]
    records = tmp_path / "volume" / "quiz" / "records.jsonl"
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    argv = [sys.executable, *command[1:], f"--records={records}", "--ip=127.0.0.1"]
    env = {
        **os.environ,
        "JUPYTERHUB_SERVICE_URL": f"http://hub:{port}",
        "JUPYTERHUB_SERVICE_PREFIX": "/services/quiz/",
        "JUPYTERHUB_API_TOKEN": "not-a-real-token",
        "JUPYTERHUB_API_URL": "http://127.0.0.1:9/hub/api",
    }
    service = subprocess.Popen(argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        for _ in range(100):
            try:
                request = urllib.request.Request(f"http://127.0.0.1:{port}/services/quiz/check", b"{}")
                urllib.request.urlopen(request, timeout=5)
            except urllib.error.HTTPError as error:
                status = error.code
                break
            except OSError:
                assert service.poll() is None, service.stdout.read().decode()[-2000:]
                time.sleep(0.2)
        else:
            raise AssertionError("the quiz service did not answer")
        assert status == 403  # no token: HubAuth refuses before the bank is asked
        assert records.parent.is_dir() and (records.parent.stat().st_mode & 0o777) == 0o700
    finally:
        service.kill()
        service.wait()
        service.stdout.close()
    keyless = tmp_path / "keyless"
    keyless.mkdir()
    from lecture12 import _quizbank

    for path in sorted(_quizbank.QUIZ_DIR.glob("chapter_*.json")):
        (keyless / path.name).write_text(json.dumps(_quizbank.strip_key(json.loads(path.read_text()))))
    refused = subprocess.run(
        [*argv, f"--bank={keyless}"], env=env, capture_output=True, text=True, timeout=60
    )
    assert refused.returncode == 2 and "--bank:" in refused.stderr and "no key" in refused.stderr
    assert "Traceback" not in refused.stderr


def test_a_misspelled_key_is_caught():
    keys = set(KEYS.read_text().split())
    assert allowed("singleuser.memory.limit", keys) and allowed("hub.config.JupyterHub.anything", keys)
    assert not allowed("singleuser.memory.limt", keys) and not allowed("cull.timout", keys)


def _deep_merge(base: dict, extra: dict) -> dict:
    merged = dict(base)
    for key, value in extra.items():
        merged[key] = (
            _deep_merge(base[key], value)
            if isinstance(value, dict) and isinstance(base.get(key), dict)
            else value
        )
    return merged


@pytest.mark.skipif(not (CHART / "values.schema.yaml").exists(), reason="the chart's source is not here")
def test_the_values_validate_against_the_chart_schema_itself():
    jsonschema = pytest.importorskip("jsonschema")
    schema = yaml.safe_load((CHART / "values.schema.yaml").read_text())
    defaults = yaml.safe_load((CHART / "values.yaml").read_text())
    values = yaml.safe_load((DEPLOY / "values.yaml").read_text())
    jsonschema.validate(_deep_merge(defaults, values), schema)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(_deep_merge(defaults, {"cull": {"timout": 5}}), schema)
    assert sorted(set(schema_key_paths(schema))) == KEYS.read_text().split()
    chart = yaml.safe_load((CHART / "Chart.yaml").read_text())
    assert chart["appVersion"] == _pins()["jupyterhub"]


def test_binder_installs_the_course_from_this_repository():
    assert (ROOT / "binder" / "requirements.txt").read_text().split("\n")[-2].strip() == "."
    assert re.fullmatch(r"python-3\.\d+\n", (ROOT / "binder" / "runtime.txt").read_text())
    post_build = ROOT / "binder" / "postBuild"
    assert (
        os.access(post_build, os.X_OK) and "lecture12 --notebooks notebooks student" in post_build.read_text()
    )


@pytest.mark.slow
def test_binder_leaves_the_student_edition_and_no_solution_and_the_courses_websocket(tmp_path):
    """postBuild, run as repo2docker runs it (cwd = REPO_DIR, a copy of the repository with its git
    history), leaves the student edition, no line of a solution, and a server config with lecture12.wire."""
    from traitlets.config.loader import PyFileConfigLoader

    from lecture12.chapter import course_notebooks, read_chapter
    from lecture12.environment import NO_DELAY_SERVER_OPTION

    home, work = tmp_path / "home", tmp_path / "repo"
    home.mkdir()
    junk = shutil.ignore_patterns(".git", ".venv", "build", "dist", "*.egg-info", "node_modules", "test-*")
    shutil.copytree(ROOT, work, ignore=junk)
    subprocess.run(["git", "init", "-q", str(work)], check=True)
    env = {
        **os.environ,
        "HOME": str(home),
        "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}",
    }
    post_build = ["bash", str(ROOT / "binder" / "postBuild")]
    refused = subprocess.run(post_build, cwd=work, env=env, capture_output=True, text=True, timeout=60)
    assert refused.returncode == 1 and "REPO_DIR" in refused.stderr  # never wipes a checkout by mistake
    assert (work / "notebooks").is_dir()
    env["REPO_DIR"] = str(work)
    subprocess.run(post_build, cwd=work, env=env, check=True, timeout=600)
    assert sorted(p.name for p in work.iterdir()) == ["README.md", "student-edition"]
    assert (work / "student-edition" / "03_pid.ipynb").exists()
    solutions = {
        line.strip()
        for path in course_notebooks(ROOT / "notebooks").values()
        for cell in read_chapter(path).cells
        for region in cell.regions
        for line in cell.source.splitlines()[region.start + 1 : region.end]
        if len(line.strip()) > 12
    }
    left = {p.read_text(errors="replace") for p in work.rglob("*") if p.is_file()}
    assert solutions and not [line for line in solutions if any(line in text for text in left)]
    config = PyFileConfigLoader("jupyter_server_config.py", path=str(home / ".jupyter")).load_config()
    expected = NO_DELAY_SERVER_OPTION.split("=", 1)[1]
    assert config.ServerApp.kernel_websocket_connection_class == expected
    module, name = expected.rsplit(".", 1)
    assert getattr(importlib.import_module(module), name).__name__ == name


if __name__ == "__main__":  # python tests/test_deploy.py CHART_DIR: refresh deploy/z2jh-values-keys.txt
    chart_schema = yaml.safe_load((Path(sys.argv[1]) / "values.schema.yaml").read_text())
    KEYS.write_text("\n".join(sorted(set(schema_key_paths(chart_schema)))) + "\n")
