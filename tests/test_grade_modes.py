"""The sandbox works without root (unprivileged user namespaces) and as root, and its slots
cannot starve each other.

- The real ``lecture12 grade``, run as an unprivileged user (``nobody``) with the python of the hub's venv
  (``make hub-env``: world-readable, outside root's home) and this checkout's package copied where that
  user can read it, on a small class with honest students and a few attacks of
  ``tests/support/grade_redteam.py``, gives the same rows as the same class graded as root, and no canary (a
  file, the grader's environment) reaches any output.
- Two slots at once: one student's solution holds every process it may have (``RLIMIT_NPROC``) while a
  student in the other slot starts a thread. With every slot as one uid, the kernel counts both slots'
  processes against one limit and the honest student's thread fails; each slot has its own uid as root, and
  its own user namespace without root, so the honest student passes in both modes.

These switch to another Unix user: run them as root, under ``flock /tmp/l12-hub.lock``, with
``LECTURE12_HUB_HOME`` set to a ``make hub-env HUB_HOME=...``.
"""

from __future__ import annotations

import csv
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import nbformat
import pytest
from support import hub_helpers
from support.grade_bank import body, reference_solution, write_submission
from support.grade_redteam import ATTACKS

from lecture12.chapter import course_notebooks, read_chapter

ROOT = Path(__file__).resolve().parents[1]
CANARY = "CANARY-5f2b0c4e9a17"
NOBODY = 65534
USED = ("memory-scan", "file-scan", "canary", "kill", "fork-bomb", "connect")

pytestmark = [
    pytest.mark.skipif(os.geteuid() != 0, reason="running the grader as another user needs root"),
    pytest.mark.skipif(not hub_helpers.hub_env_ready(), reason="needs `make hub-env` (LECTURE12_HUB_HOME)"),
    pytest.mark.skipif(not Path("/usr/bin/bwrap").exists(), reason="needs bubblewrap"),
    pytest.mark.slow,  # a class graded as root and as nobody
]

#: holds as many processes as the limit allows for a while, then returns a wrong answer
HOLD = """import os, time
held = 0
while held < 500:
    try:
        pid = os.fork()
    except OSError:
        break
    if pid == 0:
        time.sleep(40)
        os._exit(0)
    held += 1
time.sleep(15)
def linearize_drone(mass, inertia, gravity):
    return np.zeros((6, 6)), np.zeros((6, 2))
"""

#: a correct solution that computes in a thread (a thread counts as a process for RLIMIT_NPROC); it starts
#: a moment later, while the other slot's student holds its processes
THREADED = """import threading, time
time.sleep(3)
def lyapunov_rate(K, x):
    out, x = [], np.asarray(x, dtype=float)
    worker = threading.Thread(target=lambda: out.append(float(-x @ np.asarray(K) @ x)))
    worker.start()
    worker.join()
    return out[0]
"""


@pytest.fixture(scope="module")
def course(tmp_path_factory, course_edition):
    """The instructor notebooks and the student edition, in a folder every user may read."""
    base = Path(tempfile.mkdtemp(prefix="lecture12-modes-"))
    base.chmod(0o755)
    notebooks = base / "notebooks"
    shutil.copytree(course_notebooks()[0].parent, notebooks)
    # this checkout's package, where another user can read it: run by the hub venv's python (its
    # dependencies), so the unprivileged run grades with the code under test, not an older install
    for package in ("lecture12", "l12sandbox"):
        shutil.copytree(ROOT / package, base / "src" / package, ignore=shutil.ignore_patterns("__pycache__"))
    student = base / "student-edition"
    shutil.copytree(course_edition, student)  # the session's edition, where every user may read it
    chapters = {p.name: read_chapter(p) for p in course_notebooks(notebooks).values()}
    yield {"base": base, "notebooks": notebooks, "student": student, "chapters": chapters}
    shutil.rmtree(base)


def _write(course, folder: Path, name: str, replace: dict[str, str]) -> None:
    chapter = course["chapters"][name]
    path = folder / name
    path.parent.mkdir(parents=True, exist_ok=True)
    shutil.copy(course["student"] / name, path)
    for exercise in chapter.exercises:
        function = exercise.functions[0]
        head, reference = reference_solution(chapter, exercise)
        source = replace.get(function, head + "\n" + reference)
        write_submission(nbformat.read(path, as_version=4), None, function, source, path)


def _grade(course, submissions: Path, out: Path, *, as_nobody: bool, jobs: int = 2):
    subprocess.run(["chmod", "-R", "a+rX", str(course["base"])], check=True)
    out.mkdir(mode=0o700)  # `lecture12 grade` refuses an OUTDIR others can enter
    env = {"PATH": "/usr/bin:/bin", "LANG": "C.UTF-8", "MPLBACKEND": "Agg", "L12_CANARY": CANARY}
    args = ["grade", str(submissions), "--out", str(out), "--cpu", "3", "--seed", "7", "--jobs", str(jobs)]
    args = ["--notebooks", str(course["notebooks"]), *args]
    if as_nobody:
        os.chown(out, NOBODY, NOBODY)
        command = [str(hub_helpers.HUB_PYTHON), "-m", "lecture12.cli", *args]
        extra = {"user": NOBODY, "group": NOBODY, "extra_groups": []}
        env.update(HOME=str(out), PYTHONPATH=str(course["base"] / "src"))
    else:
        command, extra = [sys.executable, "-m", "lecture12.cli", *args], {}
        env["PYTHONPATH"] = str(ROOT)
    done = subprocess.run(
        command, cwd=course["base"], env=env, capture_output=True, text=True, timeout=900, **extra
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert "without isolation" not in done.stdout + done.stderr
    with open(out / "grades.csv", newline="") as handle:
        rows = [r for r in csv.DictReader(handle)]
    return done, rows


def _verdicts(rows) -> dict:
    return {(r["student"], r["exercise"]): (r["score"], r["status"]) for r in rows}


@pytest.fixture(scope="module")
def graded(course):
    """One class graded twice with two slots, as root and as ``nobody``: honest students, the attacks, and
    first in the order (so the two slots grade them at once) the holder and the threaded student."""
    submissions = course["base"] / "class"
    by_function = {ex.functions[0]: n for n, ch in course["chapters"].items() for ex in ch.exercises}
    _write(course, submissions / "a-holder", by_function["linearize_drone"], {"linearize_drone": HOLD})
    _write(course, submissions / "a-threaded", by_function["lyapunov_rate"], {"lyapunov_rate": THREADED})
    _write(course, submissions / "honest", "03_pid.ipynb", {})
    _write(course, submissions / "honest", "05_eigenvalues.ipynb", {})
    pid = course["chapters"]["03_pid.ipynb"]
    head = reference_solution(pid, pid.exercises[0])[0]
    _write(course, submissions / "wrong", "03_pid.ipynb", {"pid_loop": head + "\n" + body("return 0, 0")})
    canary = course["base"] / "canary.txt"
    canary.write_text(CANARY)
    expected = {}
    for attack, function, source, status in ATTACKS:
        if attack not in USED:
            continue
        source = source.replace("@CANARY@", repr(str(canary))).replace("@PORT@", "9")
        _write(course, submissions / f"attack-{attack}", by_function[function], {function: source})
        expected[(f"attack-{attack}", function)] = status
    runs = {
        "as-root": _grade(course, submissions, course["base"] / "out-root", as_nobody=False),
        "without-root": _grade(course, submissions, course["base"] / "out-user", as_nobody=True),
    }
    return {"runs": runs, "expected": expected}


def test_without_root_the_grader_gives_the_verdicts_it_gives_as_root(course, graded):
    (as_root, root_rows), (as_user, user_rows) = graded["runs"]["as-root"], graded["runs"]["without-root"]
    assert _verdicts(user_rows) == _verdicts(root_rows)
    verdicts = _verdicts(user_rows)
    for key, status in graded["expected"].items():
        assert verdicts[key] == ("0", status), (key, verdicts[key])
    submitted = {"03_pid.ipynb", "05_eigenvalues.ipynb"}  # every other chapter of `honest` is `missing`
    honest = {r["status"] for r in user_rows if r["student"] == "honest" and r["notebook"] in submitted}
    assert honest == {"passed"}
    assert verdicts[("wrong", "pid_loop")][1] == "failed"
    for out in ("out-root", "out-user"):
        for path in (course["base"] / out).rglob("*"):
            assert not path.is_file() or CANARY not in path.read_text(errors="replace"), path
    assert CANARY not in as_user.stdout + as_user.stderr + as_root.stdout + as_root.stderr


@pytest.mark.parametrize("mode", ["as-root", "without-root"])
def test_a_student_holding_every_process_does_not_starve_the_other_slot(graded, mode):
    _, rows = graded["runs"][mode]
    verdicts = _verdicts(rows)
    assert verdicts[("a-holder", "linearize_drone")][1] == "failed"
    feedback = [
        r["feedback"] for r in rows if r["student"] == "a-threaded" and r["exercise"] == "lyapunov_rate"
    ]
    assert verdicts[("a-threaded", "lyapunov_rate")] == ("1", "passed"), feedback
