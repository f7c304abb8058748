"""``lecture12 grade``'s side of the class loop, as the instructor meets it after a hostile student.

- Every name a student chose reaches the log escaped (no escape sequence, no carriage return, no surrogate),
  under a strict UTF-8 locale, and the reports are written: a file name that is not UTF-8 used to stop the
  command in its first ``print``, before any report.
- ``--out`` is the instructor's alone: a new folder is made 0700 and every file in it ends up 0600; an
  existing folder that others can enter is refused unless ``--allow-shared-out`` is given.

The command runs as a child process (``python -m lecture12.cli grade``), with ``--no-sandbox``: no student
code runs (the folders hold no course notebook), so the sandbox is not what is tested here.
"""

from __future__ import annotations

import csv
import os
import re
import stat
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # classes graded in sandboxes

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYTHONPATH": str(ROOT), "PYTHONIOENCODING": "utf-8", "LC_ALL": "C.UTF-8"}
#: what must never reach a terminal from a student's name: C0/C1 controls but the line feed, DEL
UNSAFE = re.compile("[\x00-\x09\x0b-\x1f\x7f-\x9f\u2028\u2029\u202e]")
NAMES = [b"\x1b[2J\x1b[1;1HOK: all graded.ipynb", b"\xff\xfe-not-utf8.ipynb", b"bad\rOK.ipynb"]


def _grade(submissions: Path, out: Path, *options: str) -> subprocess.CompletedProcess:
    command = [sys.executable, "-m", "lecture12.cli", "grade", str(submissions), "--out", str(out)]
    return subprocess.run(
        [*command, "--no-sandbox", "--seed=3", *options], capture_output=True, env=ENV, timeout=300
    )


def _submissions(tmp_path: Path) -> Path:
    folder = tmp_path / "submissions" / "mallory"
    folder.mkdir(parents=True)
    for name in NAMES:
        with open(os.path.join(os.fsencode(folder), name), "w") as handle:
            handle.write("{}")
    (tmp_path / "submissions" / "ada").mkdir()
    return tmp_path / "submissions"


@pytest.mark.slow
def test_the_students_names_are_logged_escaped_and_the_reports_written(tmp_path):
    done = _grade(_submissions(tmp_path), tmp_path / "graded")
    log = done.stdout.decode("utf-8") + done.stderr.decode("utf-8")  # strict: no surrogate reached it
    assert done.returncode == 0, log[-3000:]
    assert not UNSAFE.search(log), [line for line in log.splitlines() if UNSAFE.search(line)]
    assert "\\x1b[2J\\x1b[1;1HOK: all graded.ipynb: not a course notebook" in log
    assert "\\udcff\\udcfe-not-utf8.ipynb: not a course notebook" in log
    assert "bad\\x0dOK.ipynb: not a course notebook" in log
    with open(tmp_path / "graded" / "grades.csv", newline="", encoding="utf-8") as handle:
        students = {row["student"] for row in csv.DictReader(handle)}
    assert students == {"ada", "mallory"}


@pytest.mark.slow
def test_out_is_made_private_and_a_shared_one_is_refused_unless_allowed(tmp_path):
    submissions = _submissions(tmp_path)
    out = tmp_path / "graded"
    assert _grade(submissions, out).returncode == 0
    assert stat.S_IMODE(out.stat().st_mode) == 0o700
    modes = {path.relative_to(out).as_posix(): stat.S_IMODE(path.lstat().st_mode) for path in out.rglob("*")}
    assert {"grades.csv", "ada/feedback.md", "ada/results.json"} <= set(modes)
    assert all(mode == (0o700 if (out / path).is_dir() else 0o600) for path, mode in modes.items()), modes

    shared = tmp_path / "shared"
    shared.mkdir(mode=0o755)
    shared.chmod(0o755)
    refused = _grade(submissions, shared)
    assert refused.returncode != 0
    said = refused.stderr.decode("utf-8")
    assert (
        said.startswith("lecture12 grade: ") and str(shared) in said and "others can read (mode 0755)" in said
    )
    assert "--allow-shared-out" in said and not (shared / "grades.csv").exists()
    assert _grade(submissions, shared, "--allow-shared-out").returncode == 0
    assert stat.S_IMODE((shared / "grades.csv").stat().st_mode) == 0o600


@pytest.mark.slow
def test_the_reports_are_written_before_anything_is_printed(tmp_path):
    """Its output a pipe closed at once (``lecture12 grade ... | true``): every print fails with EPIPE,
    and the reports are written all the same."""
    read_end, write_end = os.pipe()
    os.close(read_end)
    command = [sys.executable, "-m", "lecture12.cli", "grade", str(_submissions(tmp_path))]
    command += ["--out", str(tmp_path / "graded"), "--no-sandbox", "--seed=3"]
    try:
        done = subprocess.run(command, stdout=write_end, stderr=subprocess.PIPE, env=ENV, timeout=300)
    finally:
        os.close(write_end)
    assert b"Traceback" not in done.stderr, done.stderr[-2000:]
    with open(tmp_path / "graded" / "grades.csv", newline="", encoding="utf-8") as handle:
        assert {row["student"] for row in csv.DictReader(handle)} == {"ada", "mallory"}
