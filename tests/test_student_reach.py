"""Nothing in a student's environment gives a reference solution away.

The search (``tests/support/student_reach.py``) runs as a student's uid (``nobody`` here) over the file tree
of ``deploy/Dockerfile``'s install steps for the students' image, reproduced without Docker (the pinned
dependencies, then the package built with ``LECTURE12_QUIZ_KEY=service`` and installed without them) into a
fresh world-readable venv, then ``lecture12 hub --publish`` into its ``/srv/lecture12``. Every layer of the
real image is searched in ``tests/test_images.py``. It finds no reference-solution line and
no quiz answer key (the hub's quiz service checks the answers). The hub's own environment is searched in
``tests/test_hub.py``. What counts as a reference-solution line or the key is in
``tests/support/solution_lines.py``.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
import tomllib
from support import solution_lines, student_reach

pytestmark = pytest.mark.slow  # reproduces the students' image's install steps

ROOT = Path(__file__).resolve().parents[1]
#: the students' image's install steps (deploy/Dockerfile), reproduced below: the pinned dependencies, then
#: the wheel built from the sources with the bank's key left out, installed without its dependencies
INSTALL_STEPS = (
    "RUN pip install -r /tmp/constraints.txt",
    "LECTURE12_QUIZ_KEY=service pip wheel --no-deps --no-build-isolation -w /out/student .",
    "RUN pip install --no-deps /tmp/lecture12/lecture12-*.whl",
)


def test_the_lines_shared_with_the_package_are_exactly_the_pinned_ones():
    """A new solution line that the package also holds is not left out of the search silently."""
    lines = solution_lines.solution_lines()
    assert len(lines) >= 30
    assert solution_lines.package_coincidences(lines) == set(solution_lines.IN_THE_PACKAGE)
    assert solution_lines.library_coincidences(lines) == set(solution_lines.IN_THE_LIBRARIES)
    assert len(solution_lines.secret_lines()) >= 25


@pytest.mark.skipif(os.geteuid() != 0, reason="searching as a student's uid needs root")
def test_the_images_install_step_leaves_no_solution_and_no_quiz_key_in_a_students_reach():
    dockerfile = (ROOT / "deploy" / "Dockerfile").read_text()
    assert all(step in dockerfile for step in INSTALL_STEPS), INSTALL_STEPS
    base = Path(tempfile.mkdtemp(prefix="lecture12-image-"))
    try:
        base.chmod(0o755)
        source = base / "context"  # the build context, as `COPY . /tmp/lecture12` makes it
        junk = shutil.ignore_patterns(
            ".git", ".venv", "build", "dist", "*.egg-info", "node_modules", "test-*"
        )
        shutil.copytree(ROOT, source, ignore=junk)
        venv, srv = base / "venv", base / "srv" / "lecture12"
        # no pip of its own: this pip installs into it (--python), which saves ensurepip's seconds
        subprocess.run(["/usr/bin/python3", "-m", "venv", "--without-pip", str(venv)], check=True)
        pip = [sys.executable, "-m", "pip", "--python", str(venv / "bin" / "python"), "install", "--quiet"]
        env = {**os.environ, "PIP_DISABLE_PIP_VERSION_CHECK": "1", "LECTURE12_QUIZ_KEY": "service"}
        env.pop("PYTHONPATH", None)
        # The install step in two parts, with the same requirements and pins: first every dependency of
        # '.[hub]' and of the build, then the package itself, built without an isolated build environment
        # (the build's numpy, scipy, matplotlib and control are the ones just installed, not a second copy)
        project = tomllib.loads((source / "pyproject.toml").read_text())
        requirements = [
            *project["project"]["dependencies"],
            *project["project"]["optional-dependencies"]["hub"],
            *project["build-system"]["requires"],
        ]
        constraints = ["-c", str(source / "deploy" / "constraints.txt")]
        subprocess.run([*pip, *requirements, *constraints], check=True, env=env, timeout=1200)
        subprocess.run(
            [*pip, "--no-deps", "--no-build-isolation", str(source)], check=True, env=env, timeout=600
        )
        check = [sys.executable, "-m", "pip", "--python", str(venv / "bin" / "python"), "check"]
        subprocess.run(check, check=True, env=env, capture_output=True)  # what '.[hub]' would resolve to
        lecture12 = str(venv / "bin" / "lecture12")
        publish = [lecture12, "--notebooks", str(source / "notebooks"), "hub", "--publish", f"--state={srv}"]
        subprocess.run(publish, check=True, env=env, cwd=base, timeout=300, capture_output=True)
        shutil.rmtree(source)  # `rm -rf /tmp/lecture12`
        subprocess.run(["chmod", "-R", "a+rX", str(base)], check=True)  # the image's files are world-readable

        tools = subprocess.run(
            [
                str(venv / "bin" / "python"),
                "-c",
                "import importlib.util as u; "
                "print([m for m in ('nbgrader', 'playwright', 'pytest') if u.find_spec(m)])",
            ],
            capture_output=True,
            text=True,
            check=True,
        )
        assert tools.stdout.strip() == "[]"  # the image holds the course, not our tools
        secrets = solution_lines.secret_lines()
        key = solution_lines.quiz_key()  # every choice's feedback says whether it is right
        assert len(secrets) >= 25 and len(key) >= 150
        (bank,) = base.glob("venv/lib/python3*/site-packages/lecture12/quizzes")
        assert len(list(bank.glob("chapter_*.json"))) == 10  # the bank is there, without its key
        result = student_reach.search_as("nobody", [base], {**secrets, **key})
        assert result["found"] == [], result["found"]
        assert result["files"] > 10_000 and result["gits"] == 1, result  # the venv and course.git searched
    finally:
        shutil.rmtree(base)
