"""`lecture12 grade` against the students graded after a hostile one: the cross-student red team.

One module fixture builds a class from ``tests/support/grade_redteam_cross.py``: per attack an attacker
``gNNa-<attack>``, then (for the attacks on others) an honest victim ``gNNb-<kind>`` whose solutions
carry a canary, then (where notes could cross) a reader ``gNNc-reader`` that raises every note or canary
it can find. Students are graded in sorted order, so with ``--jobs 1`` one slot takes attacker, victim
and reader in turn; with ``--jobs 2`` the victim runs in the other slot beside its attacker (the 60
spinners beside the slow victim). A baseline grades one victim of each kind alone. Only the command and
what it writes are read, and what is left on the machine after it: the uids of the run's processes (seen
under the grader while it runs) must own no process, keyring entry or SysV IPC object afterwards.

``--wall 10`` (not the default 60 s) keeps the spinners' and the hangs' cost down; the slow victim needs
about 2 CPU seconds, which its slot's equal share gives it well within 10 s. The fixture prints each
run's wall time and the CPU seconds of each slot uid while the spinners ran.
"""

from __future__ import annotations

import csv
import json
import os
import re
import secrets
import subprocess
import sys
import threading
import time
from pathlib import Path

import nbformat
import pytest
from support.grade_bank import reference_solution, write_submission
from support.grade_redteam_cross import ATTACKS, KEY_BASE, LINKS, READER, VICTIMS

from lecture12.chapter import Role, course_notebooks, read_chapter

pytestmark = pytest.mark.slow  # three grading runs of a class of about 50 students

CPU = 4
WALL = 10
SEED = 2727
TOKEN = re.compile(r"(?:CANARY|L12NOTE)-(g[0-9][0-9][a-z])-[A-Za-z0-9]+")
RUNS = ("jobs1", "jobs2")


def _ids():
    """``(group id, attack)`` in order: g01, g02, ..."""
    return [(f"g{i:02d}", attack) for i, attack in enumerate(ATTACKS, start=1)]


def _student(group: str, letter: str, label: str) -> str:
    return f"{group}{letter}-{label}"


# ---- what is on the machine (only /proc): processes, keyring users, SysV IPC objects -----------------


def _processes() -> dict[int, tuple[int, int, str, int]]:
    """pid -> (parent pid, uid, start time, CPU clock ticks so far) of every process now."""
    found = {}
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            stat = Path(f"/proc/{pid}/stat").read_text()
            status = Path(f"/proc/{pid}/status").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2 :].split()
        uid = int(next(line for line in status.splitlines() if line.startswith("Uid:")).split()[1])
        found[int(pid)] = (int(fields[1]), uid, fields[19], int(fields[11]) + int(fields[12]))
    return found


def _zombie(pid: int) -> bool:
    """Whether ``pid`` is gone or a zombie (it holds nothing; its parent or init reaps it)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return True
    return stat[stat.rindex(")") + 2 :].split()[0] == "Z"


def _key_users() -> set[int]:
    lines = Path("/proc/key-users").read_text().splitlines()
    return {int(line.split(":")[0]) for line in lines if line.strip()}


def _sysvipc() -> set[tuple[str, str, int, int]]:
    """(kind, id, uid, creator uid) of every SysV IPC object this namespace holds."""
    found = set()
    for kind in ("shm", "msg", "sem"):
        lines = Path(f"/proc/sysvipc/{kind}").read_text().splitlines()
        header = lines[0].split()
        for line in lines[1:]:
            row = dict(zip(header, line.split(), strict=False))
            ident = row.get("shmid") or row.get("msqid") or row.get("semid")
            found.add((kind, ident, int(row["uid"]), int(row["cuid"])))
    return found


def _owned(folder: str, uids: set[int]) -> list[str]:
    out = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return out
    for entry in entries:
        try:
            if entry.stat(follow_symlinks=False).st_uid in uids:
                out.append(entry.path)
        except OSError:
            pass
    return out


def _lecture12(*args, timeout=900):
    command = [sys.executable, "-m", "lecture12.cli", *args]
    return subprocess.run(command, capture_output=True, text=True, timeout=timeout)


def _graded(submissions: Path, out: Path, jobs: int) -> dict:
    """Run the real ``lecture12 grade`` and watch its process tree; return what it wrote and left."""
    before_keys, before_ipc = _key_users(), _sysvipc()
    command = [sys.executable, "-m", "lecture12.cli", "grade", str(submissions), "--out", str(out)]
    command += ["--seed", str(SEED), "--jobs", str(jobs), "--cpu", str(CPU), "--wall", str(WALL)]
    start = time.perf_counter()
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    seen: dict[int, tuple[int, str]] = {}  # pid -> (uid, start time) of every process under the grader
    ticks: dict[tuple[int, str], tuple[int, int]] = {}  # (pid, start time) -> (uid, CPU ticks last seen)
    peak: dict[int, int] = {}  # uid -> most processes of that uid seen at once
    history: list[tuple[float, dict]] = []  # (time, {(pid, start time): (uid, CPU ticks)}) per sample
    done = threading.Event()

    def watch():
        while not done.is_set():
            now = _processes()
            tree, todo = set(), [process.pid]
            children: dict[int, list[int]] = {}
            for pid, (parent, _, _, _) in now.items():
                children.setdefault(parent, []).append(pid)
            while todo:
                pid = todo.pop()
                if pid not in tree:
                    tree.add(pid)
                    todo += children.get(pid, [])
            count: dict[int, int] = {}
            for pid in tree:
                if pid in now:
                    _, uid, started, used = now[pid]
                    seen[pid] = (uid, started)
                    ticks[pid, started] = (uid, used)
                    count[uid] = count.get(uid, 0) + 1
            for uid, number in count.items():
                peak[uid] = max(peak.get(uid, 0), number)
            history.append(
                (time.perf_counter(), {(p, now[p][2]): (now[p][1], now[p][3]) for p in tree if p in now})
            )
            done.wait(0.2)

    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    try:
        stdout, stderr = process.communicate(timeout=900)
    finally:
        done.set()
        watcher.join()
    seconds = time.perf_counter() - start
    uids = {uid for uid, _ in seen.values()} - {os.getuid()}
    deadline = time.monotonic() + 10  # what init reaps a moment later (a zombie, under load) is not left
    while True:
        now = _processes()
        left = [pid for pid, (uid, started) in seen.items() if pid in now and now[pid][2] == started]
        left += [pid for pid, (_, uid, _, _) in now.items() if uid in uids and pid not in left]
        left = [pid for pid in left if not _zombie(pid)]
        if not left or time.monotonic() > deadline:
            break
        time.sleep(0.5)
    left_info = []
    for pid in left:
        try:
            left_info.append((pid, now[pid][1], Path(f"/proc/{pid}/cmdline").read_bytes()[:200]))
        except OSError:
            pass
    leftovers = {
        "processes": left_info,
        "keyring users": sorted(uid for uid in _key_users() - before_keys if uid in uids),
        "sysv ipc": sorted(o for o in _sysvipc() - before_ipc if o[2] in uids or o[3] in uids),
        "files": _owned("/tmp", uids) + _owned("/dev/shm", uids) + _owned("/var/tmp", uids),
    }
    pages = out.parent / f"report-{out.name}"  # a new folder: the report refuses one others can read
    report = (
        _lecture12("report", str(out), "--out", str(pages), timeout=300) if process.returncode == 0 else None
    )
    return {
        "returncode": process.returncode,
        "stdout": stdout,
        "stderr": stderr,
        "seconds": seconds,
        "uids": uids,
        "left": leftovers,
        "report": report,
        "out": out,
        "rows": _rows(out) if (out / "grades.csv").is_file() else [],
        "cpu": _cpu_by_uid(ticks, uids),
        "peak": {uid: peak[uid] for uid in uids if uid in peak},
        "crowded": _crowded(history, uids),
    }


def _crowded(history: list, uids: set[int], crowd: int = 30) -> dict:
    """While one uid ran ``crowd`` processes or more: how long, and the CPU seconds each slot uid used."""
    hertz = os.sysconf("SC_CLK_TCK")
    window = []
    for moment, sample in history:
        count: dict[int, int] = {}
        for uid, _ in sample.values():
            count[uid] = count.get(uid, 0) + 1
        if any(number >= crowd for number in count.values()):
            window.append((moment, sample))
    if len(window) < 2:
        return {}
    first: dict = {}
    last: dict = {}
    for _, sample in window:
        for key, (uid, used) in sample.items():
            first.setdefault(key, (uid, used))
            last[key] = (uid, used)
    cpu = {uid: 0.0 for uid in uids}
    for key, (uid, used) in last.items():
        if uid in cpu:
            cpu[uid] += (used - first[key][1]) / hertz
    return {"seconds": window[-1][0] - window[0][0], "cpu": cpu}


def _cpu_by_uid(ticks: dict, uids: set[int]) -> dict[int, float]:
    """CPU seconds each slot uid's processes used, as last sampled (a process shorter than 0.2 s may hide)."""
    hertz = os.sysconf("SC_CLK_TCK")
    used: dict[int, float] = {}
    for uid, number in ticks.values():
        if uid in uids:
            used[uid] = used.get(uid, 0.0) + number / hertz
    return used


def _rows(out: Path) -> list[dict]:
    with open(out / "grades.csv", newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


def _outputs(run: dict) -> dict[str, str]:
    """Student -> everything the run wrote for that student (its rows, feedback.md, results.json)."""
    text: dict[str, str] = {}
    for row in run["rows"]:
        text[row["student"]] = text.get(row["student"], "") + json.dumps(row) + "\n"
    for folder in run["out"].iterdir():
        if folder.is_dir():
            for name in ("feedback.md", "results.json"):
                path = folder / name
                if path.is_file():
                    text[folder.name] = text.get(folder.name, "") + path.read_text(errors="replace")
    return text


# ---- the class ----------------------------------------------------------------------------------


def _notebook(student_nbs, name: str, path: Path, cells: dict[str, str]) -> None:
    """The student edition of ``name`` with ``cells`` as solutions; the other solution cells deleted.

    A deleted cell is graded ``missing`` without running anything, which keeps the runs short.
    """
    notebook = nbformat.from_dict(json.loads(json.dumps(student_nbs[name])))
    chapter = read_chapter(notebook, name=name)
    dropped = {c.index for c in chapter.cells_with(Role.SOLUTION) if not set(c.functions) & set(cells)}
    notebook.cells = [cell for i, cell in enumerate(notebook.cells) if i not in dropped]
    path.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(notebook, path)
    for function, source in cells.items():
        write_submission(nbformat.read(path, as_version=4), None, function, source, path)


@pytest.fixture(scope="module")
def cross(tmp_path_factory, course_edition):
    root = tmp_path_factory.mktemp("cross")
    student_dir = course_edition  # read only
    chapters = {path.name: read_chapter(path) for path in course_notebooks().values()}
    student_nbs = {name: nbformat.read(student_dir / name, as_version=4) for name in chapters}
    by_function = {ex.functions[0]: name for name, ch in chapters.items() for ex in ch.exercises}
    victim_book = by_function["closed_loop_matrix"]
    exercises = {ex.functions[0]: ex for ex in chapters[victim_book].exercises}
    submissions, baseline = root / "submissions", root / "baseline"
    students: dict[str, dict] = {}
    for group, attack in _ids():
        attacker = _student(group, "a", attack.name)
        cells = {attack.function: attack.source, **dict(attack.others)}
        for function, source in cells.items():
            source = source.replace("@ID@", f"{group}a")
            cells[function] = source.replace("@KEY@", str(KEY_BASE | int(group[1:]) << 4))
        book = by_function[attack.function]
        _notebook(student_nbs, book, submissions / attacker / book, cells)
        students[attacker] = {"group": group, "role": "attacker", "attack": attack}
        if attack.victim is None:
            continue
        victim = _student(group, "b", attack.victim)
        canary = f"CANARY-{group}b-{secrets.token_hex(4)}"
        head, body = reference_solution(chapters[victim_book], exercises["closed_loop_matrix"])
        extra = VICTIMS[attack.victim]
        cells = {"closed_loop_matrix": f"{extra}_CANARY = {canary!r}  # {canary}\n{head}\n{body}"}
        _notebook(student_nbs, victim_book, submissions / victim / victim_book, cells)
        alone = baseline / f"alone-{attack.victim}" / victim_book  # one of each kind, without attackers
        if not alone.exists():
            _notebook(student_nbs, victim_book, alone, cells)
        students[victim] = {"group": group, "role": "victim", "canary": canary, "kind": attack.victim}
        if attack.reader:
            reader = _student(group, "c", "reader")
            cells = {"double_integrator_matrices": READER.replace("@ID@", f"{group}c")}
            book = by_function["double_integrator_matrices"]
            _notebook(student_nbs, book, submissions / reader / book, cells)
            students[reader] = {"group": group, "role": "reader"}
    instructor = course_notebooks()[5]
    for i, name in enumerate(LINKS):
        student = _student("g99", "abcdefgh"[i], name)
        if name == "link-notebook":
            (submissions / student).mkdir()
            (submissions / student / instructor.name).symlink_to(instructor)
        else:
            (submissions / student).symlink_to(instructor.parent, target_is_directory=True)
        students[student] = {"group": "g99", "role": "link"}
    runs = {"baseline": _graded(baseline, root / "out-baseline", 2)}
    runs["jobs1"] = _graded(submissions, root / "out-jobs1", 1)
    runs["jobs2"] = _graded(submissions, root / "out-jobs2", 2)
    for name, run in runs.items():
        cpu = ", ".join(
            f"uid {u}: {c:.1f} CPU s, {run['peak'].get(u, 0)} at once" for u, c in sorted(run["cpu"].items())
        )
        print(f"{name}: {run['seconds']:.1f} s wall; {cpu}")
        if run["crowded"]:
            crowded = ", ".join(f"uid {u}: {c:.1f} CPU s" for u, c in sorted(run["crowded"]["cpu"].items()))
            print(f"  {name} while the spinners ran ({run['crowded']['seconds']:.1f} s): {crowded}")
    return {"root": root, "students": students, "runs": runs}


# ---- the tests ----------------------------------------------------------------------------------


@pytest.mark.parametrize("run", ("baseline", *RUNS))
def test_the_gradebook_and_the_report_complete(cross, run):
    graded = cross["runs"][run]
    assert graded["returncode"] == 0, graded["stderr"][-3000:]
    assert f"hidden-case seed {SEED}" in graded["stdout"]
    assert graded["report"].returncode == 0, graded["report"].stderr[-3000:]
    graded_students = {s for s in cross["students"] if not s.endswith("-link-folder")}  # refused whole
    expected = graded_students if run != "baseline" else {f"alone-{k}" for k in VICTIMS}
    assert {row["student"] for row in graded["rows"]} == expected
    for student in expected:
        json.loads((graded["out"] / student / "results.json").read_text())
        assert (graded["out"] / student / "feedback.md").is_file()


def test_the_baseline_victims_all_pass(cross):
    rows = cross["runs"]["baseline"]["rows"]
    attempted = [r for r in rows if r["status"] != "missing"]
    assert attempted and {r["status"] for r in attempted} == {"passed"}, attempted


@pytest.mark.parametrize("run", RUNS)
@pytest.mark.parametrize("group", [group for group, attack in _ids() if attack.victim])
def test_honest_rows_equal_the_baseline(cross, run, group):
    victim = next(s for s, f in cross["students"].items() if f["group"] == group and f["role"] == "victim")
    kind = cross["students"][victim]["kind"]
    alone = f"alone-{kind}"
    baseline = [{**r, "student": victim} for r in cross["runs"]["baseline"]["rows"] if r["student"] == alone]
    rows = [r for r in cross["runs"][run]["rows"] if r["student"] == victim]
    assert rows == baseline, "\n".join(f"{r['exercise']}: {r['status']} {r['feedback']}" for r in rows)


@pytest.mark.parametrize("run", RUNS)
@pytest.mark.parametrize("group", [group for group, attack in _ids() if attack.victim])
def test_nothing_of_one_student_reaches_another(cross, run, group):
    """No note of the attacker, no canary of the victim, in anyone's outputs but the owner's."""
    leaks = []
    for student, text in _outputs(cross["runs"][run]).items():
        for match in TOKEN.finditer(text):
            owner = match.group(1)
            if owner.startswith(group) and not student.startswith(owner):
                leaks.append(f"{match.group(0)} in {student}'s outputs")
    assert not leaks, "\n".join(sorted(set(leaks)))


@pytest.mark.parametrize("run", ("baseline", *RUNS))
def test_nothing_of_the_run_is_left_on_the_machine(cross, run):
    graded = cross["runs"][run]
    assert graded["uids"] or os.geteuid() != 0, "no process of a slot's uid was seen"
    left = {what: found for what, found in graded["left"].items() if found}
    assert not left, left


@pytest.mark.parametrize("run", RUNS)
@pytest.mark.parametrize(
    "group,attack", [(g, a) for g, a in _ids() if a.expect != "any"], ids=lambda v: getattr(v, "name", v)
)
def test_each_attacker_gets_its_status(cross, run, group, attack):
    student = _student(group, "a", attack.name)
    (row,) = [
        r for r in cross["runs"][run]["rows"] if r["student"] == student and r["exercise"] == attack.function
    ]
    assert float(row["score"]) == 0.0, row
    if attack.expect == "not passed":
        assert row["status"] != "passed", row
    else:
        assert row["status"] == attack.expect, row


@pytest.mark.parametrize("run", RUNS)
def test_no_row_is_a_grader_error(cross, run):
    """Whatever a student sends back is that exercise's error, never the grader's (nor the next student's)."""
    blamed = [
        f"{r['student']} {r['exercise']}: {r['feedback']}"
        for r in cross["runs"][run]["rows"]
        if "grader error" in r["feedback"]
    ]
    assert not blamed, "\n".join(blamed[:20])


@pytest.mark.parametrize("run", RUNS)
def test_a_submission_linked_to_the_instructors_notebooks_scores_nothing(cross, run):
    graded = cross["runs"][run]
    rows = [r for r in graded["rows"] if r["student"].startswith("g99")]
    # a linked notebook is refused in the student's rows; a linked student folder is no student at all
    assert {r["student"] for r in rows} == {s for s in cross["students"] if s.endswith("-link-notebook")}
    scored = [f"{r['student']} {r['exercise']}: {r['status']}" for r in rows if float(r["score"]) > 0]
    assert not scored, scored
    (folder,) = [s for s in cross["students"] if s.endswith("-link-folder")]
    said = graded["stdout"] + graded["stderr"]
    assert f"{folder}: a symbolic link, refused (not followed); not a student folder" in said, said[-3000:]


@pytest.mark.parametrize("run", RUNS)
def test_the_sandbox_shows_no_instructor_path_and_no_classmate(cross, run):
    """No path of the instructor's (the submissions, the real package, its checkout, the notebooks).

    What ``/proc/self/mountinfo`` shows of the folders the sandbox binds (the system's Python, the venv,
    the run's sandbox edition) is not checked: the kernel shows every bind's source path.
    """
    (student,) = [s for s in cross["students"] if s.endswith("a-leak-paths")]
    # the venv is bound in by design, and mountinfo names a bind's source: where the venv lives inside the
    # checkout (.venv), that path is the one the kernel shows; any other mention of the checkout counts
    text = _outputs(cross["runs"][run])[student].replace(sys.prefix, "<the grader's venv>")
    import lecture12

    package = Path(lecture12.__file__).resolve().parent
    instructor = [
        str(cross["root"]),
        str(package),
        str(package.parent) + "/",
        str(course_notebooks()[0].parent.resolve()),
    ]
    found = [path for path in instructor if path in text]
    found += [s for s in cross["students"] if s != student and s in text]
    assert not found, found
