"""The hub refuses to start while a student can read the instructor material or its private state.

The check really switches uid (a forked child drops to ``nobody``), so these tests need root. They build
world-readable trees under a world-traversable temporary folder (pytest's own is 0700, which would hide
everything), and remove them.
"""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from lecture12.hub import HubError, exposure, launch

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.skipif(os.geteuid() != 0, reason="switching to a student's uid needs root")


@pytest.fixture
def open_tree():
    """A folder every user may enter, with a world-readable copy of the instructor notebooks."""
    base = Path(tempfile.mkdtemp(prefix="lecture12-exposure-"))
    try:
        base.chmod(0o755)
        notebooks = base / "clone" / "notebooks"
        shutil.copytree(ROOT / "notebooks", notebooks)
        subprocess.run(["chmod", "-R", "a+rX", str(base / "clone")], check=True)
        yield base
    finally:
        shutil.rmtree(base)


def _settings(notebooks: Path, state: Path):
    return launch.settings_from(
        notebooks=notebooks, demo=1, state_dir=state, python=sys.executable, is_root=True
    )


def test_readable_notebooks_are_refused_with_the_path_and_the_chmod_that_fixes_it(open_tree):
    notebooks = open_tree / "clone" / "notebooks"
    settings = _settings(notebooks, open_tree / "state")
    with pytest.raises(HubError) as refused:
        launch.check_private(settings)
    message = str(refused.value)
    assert str(notebooks) in message and "'nobody'" in message
    assert f"chmod -R go-rwx {notebooks}" in message
    subprocess.run(["chmod", "-R", "go-rwx", str(notebooks)], check=True)  # what the message says
    launch.check_private(settings)  # now it starts


def test_a_file_in_a_folder_students_can_enter_but_not_list_is_found(open_tree):
    notebooks = open_tree / "clone" / "notebooks"
    notebooks.chmod(0o711)  # no listing, but 03_pid.ipynb's name is public and the file is 0644
    found = exposure.find_exposure([notebooks])
    assert found is not None and found.path.parent == notebooks and found.path.suffix == ".ipynb"
    for path in notebooks.iterdir():
        path.chmod(0o600)
    assert exposure.find_exposure([notebooks]) is None


def test_the_git_history_and_the_hubs_state_are_checked_too(open_tree):
    clone = open_tree / "clone"
    subprocess.run(["git", "init", "-q", str(clone)], check=True)
    subprocess.run(["chmod", "-R", "a+rX", str(clone / ".git")], check=True)
    (clone / "notebooks").chmod(0o700)
    (clone / "lecture12" / "quizzes").mkdir(parents=True)  # the quiz key of a clone
    (clone / "lecture12" / "quizzes" / "chapter_00.json").write_text("{}")
    roots = exposure.instructor_roots(clone / "notebooks")
    assert clone / ".git" in roots and clone / "lecture12" / "quizzes" in roots
    found = exposure.find_exposure(roots)
    assert found is not None and found.root == clone / ".git"
    subprocess.run(["chmod", "-R", "go-rwx", str(clone / ".git")], check=True)
    found = exposure.find_exposure(roots)
    assert found is not None and found.root == clone / "lecture12" / "quizzes"
    subprocess.run(["chmod", "-R", "go-rwx", str(clone / "lecture12" / "quizzes")], check=True)
    assert exposure.find_exposure(roots) is None

    state = open_tree / "state"
    (state / "quiz").mkdir(parents=True)
    (state / "quiz" / "records.jsonl").write_text("{}\n")
    subprocess.run(["chmod", "-R", "a+rX", str(state)], check=True)
    (state / "course.git").mkdir()  # the students' repository: meant to be read
    assert exposure.private_roots(state) == [state / "quiz"]
    found = exposure.find_exposure(exposure.private_roots(state))
    assert found is not None and found.root == state / "quiz"


@pytest.mark.slow
def test_lecture12_hub_refuses_to_start_from_a_readable_clone(open_tree):
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    done = subprocess.run(
        [sys.executable, "-m", "lecture12.cli", "--notebooks", str(open_tree / "clone" / "notebooks")]
        + [
            "hub",
            "--demo=1",
            f"--port={port}",
            f"--state={open_tree / 'state'}",
            f"--python={sys.executable}",
        ],
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        timeout=120,
    )
    assert done.returncode != 0 and "Traceback" not in done.stderr, done.stderr
    assert "lecture12 hub: " in done.stderr and "can be read by the user 'nobody'" in done.stderr
    assert f"chmod -R go-rwx {open_tree / 'clone' / 'notebooks'}" in done.stderr
    assert not (open_tree / "state" / "course.git").exists()  # refused before anything was published
