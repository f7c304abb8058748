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


def test_the_dockerfile_installs_the_package_with_those_pins_and_bakes_the_edition():
    text = (DEPLOY / "Dockerfile").read_text()
    instructions = [
        line.split()[0] for line in text.replace("\\\n", " ").splitlines() if line and line[0] != "#"
    ]
    known = {"FROM", "ENV", "RUN", "COPY", "USER", "WORKDIR", "EXPOSE", "ENTRYPOINT", "CMD", "ARG", "LABEL"}
    assert instructions[0] == "FROM" and set(instructions) <= known, instructions
    base = re.search(r"^FROM (\S+)", text, re.M)[1]
    assert re.fullmatch(r"python:\d+\.\d+\.\d+-slim-\w+", base), f"base image not pinned to a release: {base}"
    assert "pip install '/tmp/lecture12[hub]' -c /tmp/lecture12/deploy/constraints.txt" in text
    # the student edition, as a git repo, from the build context's instructor notebooks (deleted after)
    assert "lecture12 --notebooks /tmp/lecture12/notebooks hub --publish --state /srv/lecture12" in text
    assert "rm -rf /tmp/lecture12" in text
    assert "LECTURE12_COURSE_REPO=/srv/lecture12/course.git" in text
    assert 'CMD ["python", "-m", "lecture12.hub.course"]' in text


def test_the_values_use_only_keys_the_chart_knows():
    values = yaml.safe_load((DEPLOY / "values.yaml").read_text())
    keys = set(KEYS.read_text().split())
    unknown = [path for path in value_key_paths(values) if not allowed(path, keys)]
    assert unknown == []
    assert values["singleuser"]["cmd"] == ["python", "-m", "lecture12.hub.course"]
    jupyterhub = _pins()["jupyterhub"]
    assert f"appVersion, i.e. the hub's JupyterHub, {jupyterhub}" in (DEPLOY / "values.yaml").read_text()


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
