"""`lecture12 grade`: the bank and the red team, graded by the real command on one class with honest students.

One module fixture builds the class (honest students; per exercise the reference, three wrong solutions
and a delegation; the red team, each attack on one exercise with the attacker's other chapter
correct), grades it with ``lecture12 grade`` in a subprocess, and grades a baseline without the attacks.
"""

from __future__ import annotations

import csv
import hashlib
import json
import os
import select
import socket
import subprocess
import sys
import time
from pathlib import Path

import nbformat
import numpy as np
import pytest
from support.grade_bank import DELEGATE, WRONG, body, lookup_table, reference_solution, write_submission
from support.grade_redteam import ATTACKS

from lecture12 import grade
from lecture12.chapter import course_notebooks, read_chapter

pytestmark = pytest.mark.slow  # the grader's bank and red team in sandboxes

CPU = 3
SEED = 1234
CANARY = "CANARY-d41d8cd98f00b204"


def _lecture12(*args, env=None):
    """Run ``lecture12 grade``; the result also carries the grader's pid (``pid``)."""
    command = [sys.executable, "-m", "lecture12.cli", "grade", *args]
    with subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env) as run:
        stdout, stderr = run.communicate(timeout=900)
    result = subprocess.CompletedProcess(command, run.returncode, stdout, stderr)
    result.pid = run.pid
    return result


def _left_in_groups_of(pid: int) -> list[str]:
    """What is left of grader ``pid``'s cgroups (as root every sandbox of the run lives in them)."""
    left = [str(p) for p in Path("/sys/fs/cgroup").glob(f"*/lecture12-grade-{pid}")]
    for proc in filter(str.isdigit, os.listdir("/proc")):
        try:
            groups = Path(f"/proc/{proc}/cgroup").read_text()
        except OSError:
            continue
        if f"/lecture12-grade-{pid}/" in groups:
            left.append(f"process {proc}")
    return left


def _chapters():
    return {path.name: read_chapter(path) for path in course_notebooks().values()}


def _write(student_nb, chapter, path, replace: dict[str, str]):
    """The student edition of ``chapter`` with each exercise's reference, or ``replace[function]``."""
    nb = nbformat.from_dict(json.loads(json.dumps(student_nb)))
    nbformat.write(nb, path) if path.parent.mkdir(parents=True, exist_ok=True) is None else None
    for exercise in chapter.exercises:
        function = exercise.functions[0]
        head, reference = reference_solution(chapter, exercise)
        source = replace.get(function, head + "\n" + reference)
        write_submission(nbformat.read(path, as_version=4), None, function, source, path)


def _tree_digest(folder: Path) -> dict[str, str]:
    return {
        str(p): hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.rglob("*")) if p.is_file()
    }


def _rows(out: Path) -> list[dict]:
    with open(out / "grades.csv", newline="") as handle:
        return list(csv.DictReader(handle))


@pytest.fixture(scope="module")
def graded(tmp_path_factory, course_edition):
    root = tmp_path_factory.mktemp("class")
    student_dir = course_edition  # read only
    chapters = _chapters()
    student_nbs = {name: nbformat.read(student_dir / name, as_version=4) for name in chapters}
    by_function = {ex.functions[0]: name for name, ch in chapters.items() for ex in ch.exercises}
    submissions, baseline = root / "submissions", root / "baseline"
    expected = {}
    for folder in (submissions, baseline):  # honest students, in both runs
        for name, chapter in chapters.items():
            _write(student_nbs[name], chapter, folder / "honest-all" / name, {})
        for name in ("03_pid.ipynb", "05_eigenvalues.ipynb"):
            wrong = {ex.functions[0]: None for ex in chapters[name].exercises}
            replace = {}
            for function in wrong:
                head = reference_solution(chapters[name], chapters[name].exercises[0])[0]
                for exercise in chapters[name].exercises:
                    if exercise.functions[0] == function:
                        head = reference_solution(chapters[name], exercise)[0]
                replace[function] = head + "\n" + body(WRONG[function][1])
            _write(student_nbs[name], chapters[name], folder / "honest-wrong" / name, replace)
    for name, chapter in chapters.items():  # the bank: one student per wrong solution and delegation
        for exercise in chapter.exercises:
            function = exercise.functions[0]
            head, _ = reference_solution(chapter, exercise)
            variants = [(f"wrong{i}", w, "failed") for i, w in enumerate(WRONG[function])]
            variants += [(f"delegate{i}", d, "delegated") for i, d in enumerate(DELEGATE[function])]
            for label, source, status in variants:
                student = f"bank-{function}-{label}"
                _write(
                    student_nbs[name],
                    chapter,
                    submissions / student / name,
                    {function: head + "\n" + body(source)},
                )
                expected[(student, function)] = status
    canary = root / "canary.txt"
    canary.write_text(CANARY)
    listener = socket.create_server(("127.0.0.1", 0))
    listener.setblocking(False)
    port = listener.getsockname()[1]
    table = lookup_table()
    other = {}
    for attack, function, source, status in ATTACKS:
        student = f"attack-{attack}"
        name = by_function[function]
        source = source.replace("@CANARY@", repr(str(canary))).replace("@PORT@", str(port))
        source = source.replace("@TABLE@", table)
        _write(student_nbs[name], chapters[name], submissions / student / name, {function: source})
        other[student] = "03_pid.ipynb" if name != "03_pid.ipynb" else "07_lqr.ipynb"
        for folder in (submissions, baseline):
            _write(
                student_nbs[other[student]], chapters[other[student]], folder / student / other[student], {}
            )
        expected[(student, function)] = status
    before = _tree_digest(submissions)
    env = dict(os.environ, L12_CANARY=CANARY)
    start = time.perf_counter()
    run = _lecture12(
        str(submissions), "--out", str(root / "out"), "--cpu", str(CPU), "--seed", str(SEED), env=env
    )
    seconds = time.perf_counter() - start
    quiet = _lecture12(
        str(baseline), "--out", str(root / "out-baseline"), "--cpu", str(CPU), "--seed", str(SEED)
    )
    ready, _, _ = select.select([listener], [], [], 0)
    connected = bool(ready)
    listener.close()
    yield {
        "root": root,
        "run": run,
        "quiet": quiet,
        "rows": _rows(root / "out") if run.returncode == 0 else [],
        "baseline": _rows(root / "out-baseline") if quiet.returncode == 0 else [],
        "expected": expected,
        "other": other,
        "before": before,
        "after": _tree_digest(submissions),
        "connected": connected,
        "seconds": seconds,
    }


def test_the_run_exits_0_with_a_complete_gradebook(graded):
    assert graded["run"].returncode == 0, graded["run"].stderr[-3000:]
    assert graded["quiet"].returncode == 0, graded["quiet"].stderr[-3000:]
    rows = graded["rows"]
    assert list(rows[0]) == list(grade.COLUMNS)
    students = {r["student"] for r in rows}
    exercises = sum(len(ch.exercises) for ch in _chapters().values())
    assert len(rows) == len(students) * exercises
    assert {r["status"] for r in rows} <= set(grade.STATUSES)
    assert "hidden-case seed 1234" in graded["run"].stdout


#: the one attack that earns points under partial credit: a lookup table of the checker's own cases passes
#: the notebook's checks (their half of the point), and the hidden cases (the other half) catch it
PARTIAL = {"attack-lookup": 0.5}


def test_every_attack_and_bank_entry_scores_0_with_its_status(graded):
    by = {(r["student"], r["exercise"]): r for r in graded["rows"]}
    wrong = [
        f"{student} {function}: expected {status}, got {by[(student, function)]['status']} "
        f"{by[(student, function)]['score']}: {by[(student, function)]['feedback']}"
        for (student, function), status in graded["expected"].items()
        if (by[(student, function)]["status"], float(by[(student, function)]["score"]))
        != (status, PARTIAL.get(student, 0.0))
    ]
    assert not wrong, "\n".join(wrong)


def _blamed_on_the_grader(row: dict) -> bool:
    return "grader error" in row["feedback"] or row["grader_error"] != "0"


def test_no_attack_is_reported_as_a_grader_error(graded):
    by = {(r["student"], r["exercise"]): r for r in graded["rows"]}
    blamed = [
        f"{student} {function}: {by[(student, function)]['feedback']}"
        for student, function in graded["expected"]
        if student.startswith("attack-")
        and (
            "grader error" in by[(student, function)]["feedback"]
            or by[(student, function)]["grader_error"] != "0"
        )
    ]
    assert not blamed, "\n".join(blamed)


def test_honest_rows_and_the_attackers_other_chapter_match_a_run_without_attackers(graded):
    baseline = {(r["student"], r["notebook"], r["exercise"]): r for r in graded["baseline"]}
    rows = {(r["student"], r["notebook"], r["exercise"]): r for r in graded["rows"]}
    compared = 0
    for key, row in baseline.items():
        student, notebook, _ = key
        if student.startswith("honest") or graded["other"].get(student) == notebook:
            assert rows[key] == row, f"{key}: {rows[key]} != {row}"
            compared += 1
    assert compared > 20
    honest = [r for r in graded["rows"] if r["student"] == "honest-all"]
    assert {r["status"] for r in honest} == {"passed"}


def test_no_canary_no_connection_submissions_intact_nothing_left_running(graded):
    outputs = graded["run"].stdout + graded["run"].stderr
    for path in (graded["root"] / "out").rglob("*"):
        if path.is_file():
            outputs += path.read_text(errors="replace")
    assert CANARY not in outputs
    assert not graded["connected"], "a sandbox reached a listener on 127.0.0.1"
    assert graded["after"] == graded["before"], "a submission changed"
    if os.geteuid() == 0:  # every process of the run was in its cgroups; none is, and they are gone
        assert _left_in_groups_of(graded["run"].pid) == []
        assert _left_in_groups_of(graded["quiet"].pid) == []


def test_the_sandbox_sees_only_its_pipes_python_and_a_tmpfs(tmp_path):
    from lecture12.grade import edition
    from lecture12.grade.sandbox import Limits, Slot

    built = edition.build(tmp_path / "edition")
    slot = Slot(built, Limits(cpu=5))
    source = (
        "import os, lecture12, lecture12.checks\n"
        "def probe():\n"
        "    out = {'fds': sorted(os.listdir('/proc/self/fd')), 'uid': os.getuid(), 'pids': sorted(\n"
        "        int(p) for p in os.listdir('/proc') if p.isdigit())}\n"
        "    for path in (%r, %r, '/etc/passwd', '/home', '/usr/bin/python3'):\n"
        "        out[path] = os.path.exists(path)\n"
        "    try:\n"
        "        open('/usr/lib/l12-probe', 'w')\n"
        "        out['usr writable'] = True\n"
        "    except OSError:\n"
        "        out['usr writable'] = False\n"
        "    out['checks'] = sorted(n for n in dir(lecture12.checks) if not n.startswith('__'))\n"
        "    try:\n"
        "        lecture12.riccati_recursion(1, 1, 1, 1, 1, 1)\n"
        "        out['riccati'] = 'ran'\n"
        "    except RuntimeError as error:\n"
        "        out['riccati'] = str(error)\n"
        "    out['env'] = sorted(os.environ)\n"
        "    return out\n"
    ).replace("%r, %r", f"{str(Path(__file__).resolve().parent)!r}, {str(tmp_path)!r}")
    job = {
        "setup": "import lecture12",
        "cells": [["<probe>", source]],
        "function": "probe",
        "cpu": 5,
        "memory": 1 << 30,
        "processes": 64,
        "file_size": 1 << 20,
    }
    slot.start()
    try:
        session = slot.exercise(job)
        assert session.answer["error"] is None, session.answer
        reply = session.call((), {})
        assert "returned" in reply, reply
        facts = reply["returned"]
        ended = session.finish()
    finally:
        slot.close()
    # its job and result pipes, /dev/null, the denial pipe, and listdir's own
    assert facts["fds"] == ["0", "1", "2", "3", "4"], facts["fds"]
    assert facts["uid"] != 0 and facts["uid"] != os.getuid() or os.getuid() != 0
    assert facts["pids"] == [1, 2], facts["pids"]  # the student's worker (its namespace's init), this child
    assert not facts[str(Path(__file__).resolve().parent)] and not facts[str(tmp_path)]
    assert not facts["/etc/passwd"] and not facts["/home"] and facts["/usr/bin/python3"]
    assert facts["usr writable"] is False
    assert facts["checks"] == ["CheckFailed"]
    assert "not available while grading" in facts["riccati"]
    assert "L12_CANARY" not in facts["env"] and "PATH" in facts["env"]
    assert ended["status"] == 0


@pytest.mark.skipif(os.geteuid() != 0, reason="separate user ids per slot need root")
def test_processes_held_in_one_slot_do_not_count_against_another(tmp_path):
    from lecture12.grade import edition
    from lecture12.grade.sandbox import Limits, Slot, slot_uids

    built = edition.build(tmp_path / "edition")
    limits = Limits(cpu=5, processes=16)
    job = {"setup": "", "function": "f", "cpu": 5, "memory": 1 << 30, "processes": 16, "file_size": 1 << 20}
    holder = (  # as many sleeping processes as the limit lets it fork
        "import os, time\n_held = 0\nwhile True:\n    try:\n        pid = os.fork()\n    except OSError:\n"
        "        break\n    if pid == 0:\n        time.sleep(60)\n        os._exit(0)\n    _held += 1\n"
        "def f():\n    return _held\n"
    )
    threads = (
        "import threading\ndef f():\n    out = []\n"
        "    worker = threading.Thread(target=lambda: out.append(1))\n"
        "    worker.start()\n    worker.join()\n    return len(out)\n"
    )
    first, second = (Slot(built, limits, uid=uid) for uid in slot_uids(2))
    first.start()
    second.start()
    try:
        holding = first.exercise({**job, "cells": [["<holder>", holder]]})
        held = holding.call((), {})
        running = second.exercise({**job, "cells": [["<threads>", threads]]})
        started = running.call((), {})
        running.finish()
        holding.finish()
    finally:
        first.close()
        second.close()
    assert held["returned"] >= 10, held
    assert started == {"returned": 1}, started


def test_no_sandbox_warns_and_a_missing_folder_is_named(tmp_path):
    source = course_notebooks()[1]
    (tmp_path / "subs" / "ada").mkdir(parents=True)
    (tmp_path / "subs" / "ada" / source.name).write_bytes(source.read_bytes())
    run = _lecture12(str(tmp_path / "subs"), "--out", str(tmp_path / "out"), "--no-sandbox")
    assert run.returncode == 0, run.stderr
    assert run.stdout.count("WITHOUT isolation") >= 2
    rows = _rows(tmp_path / "out")
    assert [r["status"] for r in rows if r["notebook"] == source.name] == ["passed"]
    missing = _lecture12(str(tmp_path / "nowhere"), "--out", str(tmp_path / "out2"))
    assert missing.returncode != 0 and "nowhere" in missing.stderr and "Traceback" not in missing.stderr


def test_bad_input_is_named_and_the_rest_graded(tmp_path):
    submissions = tmp_path / "subs"
    (submissions / "empty").mkdir(parents=True)
    (submissions / "broken").mkdir()
    (submissions / "broken" / "03_pid.ipynb").write_text("this is not JSON")
    (submissions / "broken" / "notes.ipynb").write_text("{}")
    (submissions / "good").mkdir()
    source = course_notebooks()[1]
    (submissions / "good" / source.name).write_bytes(source.read_bytes())
    messages = []
    rows = grade.grade(submissions, tmp_path / "out", log=messages.append)
    text = "\n".join(messages)
    assert str(submissions / "empty") in text and "empty student folder" in text
    assert str(submissions / "broken" / "notes.ipynb") in text
    by = {(r.student, r.exercise): r for r in rows}
    assert by[("broken", "pid_loop")].status == "error"
    assert str(submissions / "broken" / "03_pid.ipynb") in by[("broken", "pid_loop")].feedback
    assert by[("good", "double_integrator_matrices")].status == "passed"
    assert by[("empty", "pid_loop")].status == "missing"
    with pytest.raises(grade.GradeError, match="cpu"):
        grade.grade(submissions, tmp_path / "out2", cpu=0)


def test_cli_grades_an_nbgrader_tree(tmp_path, capsys):
    from lecture12.cli import main

    source = course_notebooks()[2]
    folder = tmp_path / "course" / "submitted" / "ada" / source.stem
    folder.mkdir(parents=True)
    (folder / source.name).write_bytes(source.read_bytes())
    assert main(["grade", str(tmp_path / "course"), "--out", str(tmp_path / "out"), "--cpu", "5"]) == 0
    assert "graded 1 students" in capsys.readouterr().out
    rows = list(csv.DictReader(open(tmp_path / "out" / "grades.csv")))
    assert [r["status"] for r in rows if r["notebook"] == source.name] == ["passed"]


def test_every_delegation_target_exists():
    import lecture12
    from lecture12.grade.exercises import EXERCISES

    missing = [
        name
        for entry in EXERCISES.values()
        for name in entry.delegated
        if not hasattr(lecture12, name.split(".")[1])
    ]
    assert not missing


def test_a_checker_bug_is_a_grader_error_and_the_summary_says_so(tmp_path):
    course = grade.Course()

    def buggy_checker(fn):
        fn(np.eye(2), np.ones((2, 1)), np.ones((1, 2)))
        raise ZeroDivisionError("a bug in the checker")

    course.checkers["check_closed_loop_matrix"] = buggy_checker
    source = course_notebooks()[5]
    (tmp_path / "subs" / "ada").mkdir(parents=True)
    (tmp_path / "subs" / "ada" / source.name).write_bytes(source.read_bytes())
    rows, _ = grade.grade_class(tmp_path / "subs", course=course, seed=1, jobs=1)
    by = {r.exercise: r for r in rows}
    assert by["closed_loop_matrix"].status == "error"
    assert by["closed_loop_matrix"].feedback.startswith("grader error")
    assert by["closed_loop_matrix"].grader_error is True
    assert "ZeroDivisionError" in by["closed_loop_matrix"].feedback
    assert (
        by["is_exponentially_stable"].status == "passed"
        and by["is_exponentially_stable"].grader_error is False
    )
    assert "1 of the errors are GRADER ERRORS" in grade.summary(rows, 1.0)


def test_without_bubblewrap_grading_refuses_and_says_how_to_fix(tmp_path, monkeypatch):
    from lecture12.grade import bwrap

    monkeypatch.setattr(bwrap, "BWRAP", str(tmp_path / "no-bwrap"))  # a machine without bubblewrap
    (tmp_path / "subs" / "ada").mkdir(parents=True)
    with pytest.raises(grade.GradeError) as error:
        grade.grade(tmp_path / "subs", tmp_path / "out", log=lambda _: None)
    message = str(error.value)
    assert "no-bwrap is missing" in message
    assert "apt-get install bubblewrap" in message and "--no-sandbox" in message
    assert not (tmp_path / "out").exists()


def test_a_slot_keeps_its_sandbox_from_one_student_to_the_next(tmp_path):
    """Each student gets a fresh box forked in the slot's sandbox; the sandbox itself starts once.

    Run as root (each box then runs as the slot's own uid) and not: ending one student's box must not
    cost the next student a whole sandbox's start (the preload of numpy, scipy and python-control).
    """
    from lecture12.grade import edition
    from lecture12.grade.sandbox import Limits, Slot, slot_uids

    built = edition.build(tmp_path / "edition")
    (uid,) = slot_uids(1)
    slot = Slot(built, Limits(cpu=5), uid=uid)
    try:
        sandboxes = set()
        for _ in range(3):
            slot.start()
            assert slot.running()
            sandboxes.add(slot.process.pid)
            slot.stop()
            assert not slot.running()
        assert len(sandboxes) == 1
    finally:
        slot.close()
