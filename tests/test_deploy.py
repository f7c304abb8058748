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


def _stages() -> dict[str, str]:
    """The Dockerfile's stages by name: ``{name: text}``, each from its ``FROM`` line."""
    text = (DEPLOY / "Dockerfile").read_text()
    parts = re.split(r"^(?=FROM )", text, flags=re.M)[1:]
    return {re.match(r"FROM \S+ AS (\S+)", part)[1]: part for part in parts}


#: the students' image's install step, as tests/test_student_reach.py reproduces it
STUDENT_INSTALL = (
    "LECTURE12_QUIZ_KEY=service pip install '/tmp/lecture12[hub]' -c /tmp/lecture12/deploy/constraints.txt"
)


def test_the_dockerfile_installs_the_package_with_those_pins_and_bakes_the_edition():
    text = (DEPLOY / "Dockerfile").read_text()
    instructions = [
        line.split()[0] for line in text.replace("\\\n", " ").splitlines() if line and line[0] != "#"
    ]
    known = {"FROM", "ENV", "RUN", "COPY", "USER", "WORKDIR", "EXPOSE", "ENTRYPOINT", "CMD", "ARG", "LABEL"}
    assert instructions[0] == "FROM" and set(instructions) <= known, instructions
    stages = _stages()
    assert list(stages) == ["hub", "singleuser"]  # the students' image is the last: a plain build makes it
    student = stages["singleuser"]
    base = re.search(r"^FROM (\S+)", student, re.M)[1]
    assert re.fullmatch(r"python:\d+\.\d+\.\d+-slim-\w+", base), f"base image not pinned to a release: {base}"
    # the quiz bank without its key, as `make hub-env` builds the hub's venv: the service checks answers
    assert STUDENT_INSTALL in student
    # the student edition, as a git repo, from the build context's instructor notebooks (deleted after)
    assert "lecture12 --notebooks /tmp/lecture12/notebooks hub --publish --state /srv/lecture12" in student
    assert "rm -rf /tmp/lecture12" in student
    assert "LECTURE12_COURSE_REPO=/srv/lecture12/course.git" in student
    assert 'CMD ["python", "-m", "lecture12.hub.course"]' in student


def test_the_hub_image_is_the_charts_own_hub_with_the_quiz_key_for_the_service():
    hub = _stages()["hub"]
    base = re.search(r"^FROM (\S+)", hub, re.M)[1]
    assert re.fullmatch(r"quay\.io/jupyterhub/k8s-hub:\d+\.\d+\.\d+", base), base
    install = (
        "pip install --no-cache-dir --no-deps /tmp/lecture12 numpy -c /tmp/lecture12/deploy/constraints.txt"
    )
    assert "LECTURE12_QUIZ_KEY" not in hub and install in hub
    assert "rm -rf /tmp/lecture12" in hub
    # the chart's hub runs JupyterHub 5.5.0, the version the students' image pins too
    values = (DEPLOY / "values.yaml").read_text()
    assert f"appVersion, i.e. the hub's JupyterHub, {_pins()['jupyterhub']}" in values
    assert (
        base.endswith(":4.4.0") and "k8s-hub 4.4.0: JupyterHub 5.5.0" in (DEPLOY / "Dockerfile").read_text()
    )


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
    """Issue 18 §2: a real authenticator whose accounts a classmate who knows the name cannot take:
    NativeAuthenticator with the instructor's approval of every sign-up; never FirstUseAuthenticator (the
    first to log in with a roster name sets its password)."""
    config = _values()["hub"]["config"]
    assert config["JupyterHub"]["authenticator_class"] == "nativeauthenticator.NativeAuthenticator"
    assert config["NativeAuthenticator"]["open_signup"] is False
    assert "firstuse" not in (DEPLOY / "values.yaml").read_text().lower()
    # NativeAuthenticator authorizes every allowed_users name at sign-up, without the instructor
    assert "allowed_users" not in config["Authenticator"] and config["Authenticator"]["allow_all"] is True
    assert config["Authenticator"]["admin_users"]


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
