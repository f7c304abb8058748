"""A hostile class against the real ``lecture12 collect`` and ``lecture12 return``: real Unix students, each
trick planted by one student sorted just before an honest student, under a strict UTF-8 locale.

The collection runs after its deadline (the hub was down), so folders are judged too. Each honest student's
snapshot and feedback must equal what a baseline run over the honest students alone gives; each command
must finish within :data:`BOUND` seconds with its manifest or record written, log no control character, and
keep its outputs instructor-only. Needs root; run under the hub lock (see class_users).
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import io
import json
import os
import stat
import subprocess
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

import mistune
import pytest
from support.class_users import class_users, graded, run_as, start_as, write_as
from support.loop_trees import TERMINAL_UNSAFE, entries, read

from lecture12.cli import main
from lecture12.grade import Row
from lecture12.hub.collect import GRADED, LATE_GRACE
from lecture12.hub.course import COURSE_FOLDER
from lecture12.hub.snapshot import MAX_DEPTH, MAX_ENTRIES, MAX_NAMES, MAX_REFUSED
from lecture12.report import QUIZ_FILE

ROOT = Path(__file__).resolve().parents[1]
#: seconds each command may take, whatever the class planted
BOUND = 60
#: seconds each student's writer may take in ``return`` here
WRITER_TIMEOUT = 3
ENV = {**os.environ, "PYTHONPATH": str(ROOT), "PYTHONIOENCODING": "utf-8", "LC_ALL": "C.UTF-8"}
NOTEBOOK = '{"cells": [], "metadata": {}, "nbformat": 4, "nbformat_minor": 5, "student": %d}'
#: one attacker per trick (what it does to collect, then to return), each before an honest student
ATTACKERS = ("refuse", "chain", "folders", "files", "race", "swap")
LONG = "c" * 200
EVIL_NAMES = [
    "\x1b[2J\x1b[1;1HOK: everything collected.ipynb",
    "\x1b]52;c;cm0gLXJmIH4K\x07clipboard.ipynb",
    "bad\rOK 03_pid.ipynb",
    "line\u2028break\u202eevil.ipynb",
]
BYTE_NAMES = [b"\xff\xfe-not-utf8.ipynb", b"\xed\xb3\xbf-surrogate.ipynb"]
RACE_SIZE = 24 << 20
#: the swap attacker's own quiz records: 2 MB of bad lines with an escape sequence in each
JUNK_QUIZ_LINE, JUNK_QUIZ_LINES = b'\x1b[2J{"student": "\x1b]52;c;eA==\x07"}\n', 60_000
RACE_WATCHER = """
import ctypes, os
libc = ctypes.CDLL(None, use_errno=True)
fd = libc.inotify_init1(0)
path = {path!r}
if libc.inotify_add_watch(fd, path.encode(), 0x20) < 0:  # IN_OPEN
    raise SystemExit("inotify_add_watch failed")
print("ready", flush=True)
os.read(fd, 4096)  # the collection opened the notebook: write the new answer into its tail now
with open(path, "r+b") as handle:
    handle.seek(-16, 2)
    handle.write(b"LATE ANSWER!!!!!")
print("appended", flush=True)
"""
#: a student process that stops every process of its uid (the writer, once it is them) as soon as the writer
#: opens their feedback file: a big file of their own, which the writer empties before writing it
STOPPER = """
import ctypes, os, signal, time
libc = ctypes.CDLL(None, use_errno=True)
fd = libc.inotify_init1(0)
if libc.inotify_add_watch(fd, {path!r}.encode(), 0x20) < 0:  # IN_OPEN
    raise SystemExit("inotify_add_watch failed")
print("ready", flush=True)
os.read(fd, 4096)
end = time.monotonic() + 2
while time.monotonic() < end:
    try:
        os.kill(-1, signal.SIGSTOP)
    except ProcessLookupError:
        pass
print("stopped", flush=True)
"""
FORGED = (
    "```\n\n# Feedback: 03_pid.ipynb\n\nScore: 2 / 2\n\n## pid_loop: passed (2 / 2)\n\n"
    "[your grade](javascript:alert(1)) ![x](http://evil.example/x.png) <script>alert(1)</script>\n````\n~~~"
)

pytestmark = [pytest.mark.usefixtures("as_root"), pytest.mark.slow]  # real Unix students and graded classes


def plant(kind: str, entry, neighbour) -> None:
    """What the attacker ``kind`` leaves in its course folder before the deadline."""
    course = os.path.join(entry.pw_dir, COURSE_FOLDER)
    links = "".join(
        f"open({n!r}, 'w').write('named')\nos.symlink({n!r}, {'link-' + n!r})\n" for n in EVIL_NAMES
    )
    byte_names = f"for name in {BYTE_NAMES!r}:\n    open(name, 'w').write('bytes')\n"
    byte_names += "    os.symlink(name, b'link-' + name)\n"
    code = {
        "refuse": "os.symlink('/etc/shadow', '03_pid.ipynb')\n"
        f"os.symlink({neighbour.pw_dir!r}, 'neighbour')\n"
        f"os.mkfifo('04_stability.ipynb')\n{links}{byte_names}",
        "chain": "for _ in range(1100):\n    os.mkdir('d')\n    os.chdir('d')\n"
        f"open('x.ipynb', 'w').write('x')\nos.chdir({course!r})\n"
        f"for _ in range(25):\n    os.mkdir({LONG!r})\n    os.chdir({LONG!r})\n"
        "open('deep.ipynb', 'w').write('the bottom of a long chain')\n",
        "folders": "for i in range(20000):\n    os.mkdir(f'f{i:05d}')\n",
        "files": "for i in range(30000):\n    os.close(os.open(f'n{i:05d}', os.O_CREAT | os.O_WRONLY))\n",
        "race": f"open('03_pid.ipynb', 'wb').write(b'{{' + b' ' * ({RACE_SIZE} - 2) + b'}}')\n",
        "swap": "open('03_pid.ipynb', 'w').write('on time')\nos.makedirs('work/stash')\n"
        "open('work/stash/05_eigenvalues.ipynb', 'w').write('chosen after the deadline')\n"
        f"open({QUIZ_FILE!r}, 'wb').write({JUNK_QUIZ_LINE!r} * {JUNK_QUIZ_LINES})\n",
    }[kind]
    run_as(entry, f"import os\nos.chdir({course!r})\n{code}")


def cli(*args: str, bound: float = BOUND) -> tuple[subprocess.CompletedProcess, float]:
    start = time.monotonic()
    done = subprocess.run(
        [sys.executable, "-m", "lecture12.cli", *args], capture_output=True, env=ENV, timeout=bound + 30
    )
    return done, time.monotonic() - start


@pytest.fixture(scope="module")
def klass():
    """Six attackers, each sorted just before an honest student, on a tmpfs of their own."""
    names = [
        name for i, kind in enumerate(ATTACKERS) for name in (f"{2 * i + 1:02d}{kind}", f"{2 * i + 2:02d}ok")
    ]
    with class_users(len(names), names=names, tmpfs=True) as roster:
        for number, entry in enumerate(roster[1::2]):
            write_as(entry, "03_pid.ipynb", NOTEBOOK % number)
            write_as(entry, "work/05_eigenvalues.ipynb", NOTEBOOK % (100 + number))
            write_as(entry, "quiz-records.jsonl", "{}\n")
        yield roster, dict(zip(ATTACKERS, roster[0::2], strict=True)), roster[1::2]


@pytest.fixture(scope="module")
def collected(klass):
    """The class collected after its deadline with the attackers, then the honest students alone."""
    roster, attackers, honest = klass
    for (kind, entry), neighbour in zip(attackers.items(), honest, strict=True):
        plant(kind, entry, neighbour)
    time.sleep(0.05)
    deadline = datetime.now(timezone.utc)
    time.sleep(0.05)
    swap = f"import os; os.chdir({COURSE_FOLDER + '/work'!r}); os.rename('stash', 'chosen')"
    run_as(attackers["swap"], swap)  # prepared before the deadline, chosen after it
    race_path = os.path.join(attackers["race"].pw_dir, COURSE_FOLDER, "03_pid.ipynb")
    before = Path(race_path).read_bytes()
    watcher = start_as(attackers["race"], RACE_WATCHER.format(path=race_path))
    try:
        assert watcher.stdout.readline().strip() == "ready"
        time.sleep(max(0.0, deadline.timestamp() + LATE_GRACE + 0.3 - time.time()))
        iso = deadline.isoformat().replace("+00:00", "Z")
        out, base_out = roster.base / "hostile", roster.base / "baseline"
        run = cli("collect", str(out), f"--deadline={iso}", f"--state={roster.state}")
        try:
            appended = watcher.communicate(timeout=10)[0]
        except subprocess.TimeoutExpired:  # the collection never opened that notebook
            appended = ""
    finally:
        watcher.kill()
        watcher.wait()
    start, said = time.monotonic(), io.StringIO()
    with contextlib.redirect_stdout(said):
        code = main(
            ["collect", str(base_out), f"--deadline={iso}", *(f"--student={e.pw_name}" for e in honest)]
        )
    base = (subprocess.CompletedProcess([], code, said.getvalue().encode(), b""), time.monotonic() - start)
    return {
        "run": run,
        "baseline": base,
        "out": out,
        "base_out": base_out,
        "before": before,
        "appended": appended,
    }


def manifest(out: Path) -> dict:
    return json.loads((out / "manifest.json").read_text(encoding="utf-8"))


def on_time(out: Path, entry) -> dict:
    return manifest(out)["students"][entry.pw_name]["snapshots"]["on-time"]


def reasons(out: Path, entry) -> dict[str, str]:
    return {item["path"]: item["reason"] for item in on_time(out, entry)["refused"]}


def test_collect_ends_in_bounded_time_with_every_student_in_its_manifest(klass, collected):
    for run, took in (collected["run"], collected["baseline"]):
        assert run.returncode == 0, run.stderr.decode(errors="replace")[-3000:]
        assert took < BOUND
    students = manifest(collected["out"])["students"]
    assert set(students) == {entry.pw_name for entry in klass[0]}
    assert all(entry["snapshots"]["on-time"]["error"] is None for entry in students.values())
    assert (collected["out"] / "manifest.json").stat().st_size < 1_000_000  # 2,000 files listed at most
    assert manifest(collected["out"])["collected_late"] == {"on-time": True}


def test_collect_takes_each_honest_student_as_without_the_attackers(klass, collected):
    def files(record):
        return {path: (item["sha256"], item["size"]) for path, item in record["files"].items()}

    for entry in klass[2]:
        ours, theirs = on_time(collected["out"], entry), on_time(collected["base_out"], entry)
        assert ours["refused"] == theirs["refused"] == []
        assert files(ours) == files(theirs)
        assert set(files(ours)) == {"03_pid.ipynb", "work/05_eigenvalues.ipynb", "quiz-records.jsonl"}
        for path, (digest, _) in files(ours).items():
            copied = read(collected["out"] / "submissions" / entry.pw_name, path)
            assert hashlib.sha256(copied).hexdigest() == digest
            assert copied == (Path(entry.pw_dir) / COURSE_FOLDER / path).read_bytes()


def test_collect_refuses_links_fifos_and_a_folder_rearranged_after_the_deadline(klass, collected):
    attackers, out = klass[1], collected["out"]
    refused = reasons(out, attackers["refuse"])
    assert refused["03_pid.ipynb"] == "a symbolic link (to /etc/shadow): not followed"
    assert refused["neighbour"].startswith("a symbolic link (to ")
    assert refused["04_stability.ipynb"].startswith("not a regular file")
    swap = reasons(out, attackers["swap"])  # its listing changed: what it held at the deadline is unknown
    assert set(swap) == {"work"} and swap["work"].startswith("changed at ") and ", after " in swap["work"]
    assert set(on_time(out, attackers["swap"])["files"]) == {"03_pid.ipynb", QUIZ_FILE}


def test_collect_walks_long_and_deep_chains_without_path_max_or_recursion(klass, collected):
    attacker, out = klass[1]["chain"], collected["out"]
    record = on_time(out, attacker)
    deep_path = "/".join([LONG] * 25 + ["deep.ipynb"])
    assert len(deep_path.encode()) > 4096  # longer than PATH_MAX: only descriptors reach it
    assert set(record["files"]) == {deep_path}
    for kind in ("on-time", "submissions"):
        assert read(out / kind / attacker.pw_name, deep_path) == b"the bottom of a long chain"
    assert record["refused"] == [
        {
            "path": "/".join(["d"] * (MAX_DEPTH + 1)) + "/",
            "reason": f"deeper than {MAX_DEPTH} folders: not read",
        }
    ]


def test_collect_counts_folders_and_names_past_the_caps_in_one_summary_entry(klass, collected):
    attackers, out = klass[1], collected["out"]
    for kind, total, copied in (("folders", 20_000, 0), ("files", 30_000, MAX_ENTRIES)):
        assert len(entries(out / "on-time" / attackers[kind].pw_name)) == copied  # no empty folder made
        listed = min(total, MAX_NAMES)  # a listing stops at MAX_NAMES: the rest is named, not counted
        assert on_time(out, attackers[kind])["refused"] == [
            {
                "path": "...",
                "reason": f"{listed - MAX_ENTRIES} more names not read "
                f"(past the cap of {MAX_ENTRIES} files and folders per student)",
            },
            *(
                [{"path": "...", "reason": f"names past {MAX_NAMES} per student not read"}]
                if total > MAX_NAMES
                else []
            ),
        ]
    lines = collected["run"][0].stdout.decode().splitlines()
    for kind in ("folders", "files"):  # a line per refusal entry, not one per name
        refused = on_time(out, attackers[kind])["refused"]
        assert sum(attackers[kind].pw_name in line for line in lines) == len(refused) <= 2
    assert len(lines) < 40 + MAX_REFUSED


def test_collect_copies_names_as_they_are_and_logs_them_escaped(klass, collected):
    attacker, out = klass[1]["refuse"], collected["out"]
    copied = {path for path, mode, _ in entries(out / "on-time" / attacker.pw_name) if stat.S_ISREG(mode)}
    assert copied == {name.encode() for name in EVIL_NAMES} | set(BYTE_NAMES)
    run = collected["run"][0]
    log = run.stdout.decode("utf-8") + run.stderr.decode("utf-8")  # strict: valid UTF-8, no surrogate
    assert not TERMINAL_UNSAFE.search(log), [
        line for line in log.splitlines() if TERMINAL_UNSAFE.search(line)
    ]
    assert "link-\\x1b[2J\\x1b[1;1HOK: everything collected.ipynb: refused" in log
    assert "link-\\udcff\\udcfe-not-utf8.ipynb: refused" in log and "\\x07clipboard" in log
    json.loads((out / "manifest.json").read_bytes().decode("utf-8"))


def test_collect_refuses_a_notebook_written_into_while_it_is_read(klass, collected):
    attacker, out = klass[1]["race"], collected["out"]
    assert "appended" in collected["appended"]  # the student's write came after the collection opened it
    now = (Path(attacker.pw_dir) / COURSE_FOLDER / "03_pid.ipynb").read_bytes()
    assert now != collected["before"] and now.endswith(b"LATE ANSWER!!!!!")
    if "03_pid.ipynb" in on_time(out, attacker)["files"]:  # copied before the write: the on-time bytes
        assert read(out / "on-time" / attacker.pw_name, "03_pid.ipynb") == collected["before"]
    else:
        why = reasons(out, attacker)["03_pid.ipynb"]
        assert why.startswith(("changed while it was copied", "changed at ")), why
        assert not (out / "on-time" / attacker.pw_name / "03_pid.ipynb").exists()


def test_collect_outputs_are_the_instructors_only(collected):
    for out in (collected["out"], collected["base_out"]):
        info = out.stat()
        assert (info.st_uid, stat.S_IMODE(info.st_mode)) == (0, 0o700)
        for path, mode, uid in entries(out):
            assert uid == 0 and (stat.S_ISDIR(mode) or stat.S_ISREG(mode)), path
            assert stat.S_IMODE(mode) == (0o700 if stat.S_ISDIR(mode) else 0o600), path


def test_collect_into_the_same_out_again_is_refused_and_changes_nothing(klass, collected):
    before = (collected["out"] / "manifest.json").read_bytes()
    with pytest.raises(SystemExit, match="exists and is not an empty folder"):
        main(["collect", str(collected["out"]), f"--student={klass[2][0].pw_name}"])
    assert (collected["out"] / "manifest.json").read_bytes() == before


# --- return ---------------------------------------------------------------------------------------------


def rows_for(entry, message: str) -> list[Row]:
    name = entry.pw_name
    return [
        Row(name, "03_pid.ipynb", "pid_loop", 0.0, 2.0, "failed", message),
        Row(name, "05_eigenvalues.ipynb", "closed_loop_matrix", 1.0, 1.0, "passed", "A - B K on 4 cases"),
        Row(name, "05_eigenvalues.ipynb", "is_exponentially_stable", 0.0, 1.0, "timeout", "ran past 10 s"),
    ]


def honest_message(number: int) -> str:
    return f"off-by-one: positions must have 11 entries, got 10 (student {number})\nhint: record u first"


def feedback(entry) -> dict[str, bytes]:
    folder = Path(entry.pw_dir) / COURSE_FOLDER / "feedback"
    return {path.name: path.read_bytes() for path in sorted(folder.iterdir()) if path.is_file()}


@pytest.fixture(scope="module")
def returned(klass, collected, tmp_path_factory):
    """Feedback returned to the honest students alone, then to the whole class with the attackers' tricks."""
    roster, attackers, honest = klass
    base_rows = [
        row for number, entry in enumerate(honest) for row in rows_for(entry, honest_message(number))
    ]
    base_out = graded(base_rows, roster.base / "graded-baseline")
    base = cli("return", str(base_out), f"--state={roster.state}", f"--timeout={WRITER_TIMEOUT}")
    baseline = {entry.pw_name: feedback(entry) for entry in honest}
    root_file = roster.base / "root-owned.md"
    root_file.write_text("root's file\n")
    root_file.chmod(0o644)
    feedback_folder = os.path.join(COURSE_FOLDER, "feedback")
    head = f"import os\nos.makedirs({feedback_folder!r})\nos.chdir({feedback_folder!r})\n"
    run_as(
        attackers["refuse"], head + "os.mkfifo('03_pid.md')"
    )  # no reader: an open without O_NONBLOCK hangs
    run_as(
        attackers["chain"],
        head + "open('../../secret.txt', 'w').write('mine')\nos.link('../../secret.txt', '03_pid.md')",
    )
    run_as(attackers["files"], head + f"os.symlink({str(root_file)!r}, '03_pid.md')")
    rows = list(base_rows)
    for kind, entry in attackers.items():
        rows += rows_for(entry, FORGED if kind == "race" else "a plain failure")
    hostile_out = graded(sorted(rows, key=lambda row: row.student), roster.base / "graded-hostile")
    big = os.path.join(attackers["folders"].pw_dir, feedback_folder, "03_pid.md")
    run_as(attackers["folders"], head + "with open('03_pid.md', 'wb') as f:\n    f.write(b'x' * (256 << 20))")
    stopper = start_as(attackers["folders"], STOPPER.format(path=big))
    try:
        assert stopper.stdout.readline().strip() == "ready"
        run = cli("return", str(hostile_out), f"--state={roster.state}", f"--timeout={WRITER_TIMEOUT}")
        try:
            stopped = stopper.communicate(timeout=10)[0]
        except subprocess.TimeoutExpired:  # the writer never opened that file
            stopped = ""
    finally:
        stopper.kill()
        stopper.wait()
    record = json.loads((hostile_out / "returned.json").read_text(encoding="utf-8"))["students"]
    return {
        "base": base,
        "run": run,
        "baseline": baseline,
        "record": record,
        "out": hostile_out,
        "root": root_file,
        "stopped": stopped,
    }


def test_return_ends_in_bounded_time_and_each_trick_costs_only_its_student(klass, returned):
    (base, base_took), (run, took) = returned["base"], returned["run"]
    assert base.returncode == 0, base.stdout.decode()
    assert base_took < BOUND and took < BOUND
    assert run.returncode == 1  # some students did not get all their feedback, and it says so
    attackers, record = klass[1], returned["record"]
    for entry in klass[2]:
        assert feedback(entry) == returned["baseline"][entry.pw_name]
        assert record[entry.pw_name]["not_written"] == [] and len(record[entry.pw_name]["written"]) == 2
    not_written = {kind: record[entry.pw_name]["not_written"] for kind, entry in attackers.items()}
    assert not_written["refuse"] == ["feedback/03_pid.md: a FIFO or socket, not a regular file: not written"]
    assert not_written["chain"] == [
        "feedback/03_pid.md: a file with 2 hard links (a name for a file elsewhere): not written"
    ]
    assert not_written["files"] == ["feedback/03_pid.md: refused (Too many levels of symbolic links)"]
    assert "stopped" in returned["stopped"]
    killed = f"the writer did not finish in {WRITER_TIMEOUT} s and was killed"
    assert not_written["folders"] == [f"{killed}: not written: 03_pid.md, 05_eigenvalues.md"]
    assert (Path(attackers["chain"].pw_dir) / "secret.txt").read_text() == "mine"
    assert returned["root"].read_text() == "root's file\n"
    for kind in ("refuse", "chain", "files"):  # the rest of their feedback did arrive
        assert record[attackers[kind].pw_name]["written"] == ["05_eigenvalues.md"]


def test_return_renders_a_forged_message_as_text_only(klass, returned):
    attacker = klass[1]["race"]
    text = feedback(attacker)["03_pid.md"].decode("utf-8")
    tree = mistune.create_markdown(renderer=None)(text)
    headings = [node for node in tree if node["type"] == "heading"]
    assert [(h["attrs"]["level"], "".join(c.get("raw", "") for c in h["children"])) for h in headings] == [
        (1, "Feedback: 03_pid.ipynb"),
        (2, "pid_loop: failed (0 / 2)"),
    ]
    [code] = [node for node in tree if node["type"] == "block_code"]
    assert code["raw"].rstrip("\n") == FORGED

    def kinds(nodes):
        for node in nodes:
            yield node["type"]
            yield from kinds(node.get("children", []))

    assert not {"link", "image", "inline_html", "block_html"} & set(kinds(tree))


def test_return_logs_no_control_character_and_keeps_its_record_private(klass, returned):
    run, _ = returned["run"]
    log = run.stdout.decode("utf-8") + run.stderr.decode("utf-8")
    assert not TERMINAL_UNSAFE.search(log)
    assert f"lecture12 return: {klass[1]['folders'].pw_name}: the writer did not finish" in log
    info = (returned["out"] / "returned.json").stat()
    assert (info.st_uid, stat.S_IMODE(info.st_mode)) == (0, 0o600)
    for entry in klass[0]:
        for name in returned["record"][entry.pw_name]["written"]:
            info = (Path(entry.pw_dir) / COURSE_FOLDER / "feedback" / name).lstat()
            assert (info.st_uid, stat.S_IMODE(info.st_mode), info.st_nlink) == (entry.pw_uid, 0o600, 1)


# --- grade and report -----------------------------------------------------------------------------------

#: seconds ``lecture12 grade`` may take on this class (12 students, sandboxed, on a shared box)
GRADE_BOUND = 600
#: what each real run writes, the instructor's alone
OUTPUTS = ("grades.csv", "report.html", "canvas.csv", "moodle.csv")


@pytest.fixture(scope="module")
def reported(klass, collected):
    """The real ``grade`` and ``report`` on the hostile collection and on the baseline's, each into a new
    folder of a folder every student can enter (so only the modes ``grade`` and ``report`` give keep them
    out)."""
    roster = klass[0]
    shared = roster.base.parent / "instructor"
    shared.mkdir(mode=0o755)
    shared.chmod(0o755)
    runs = {}
    for label, out in (("hostile", collected["out"]), ("baseline", collected["base_out"])):
        graded_out = shared / f"graded-{label}"
        grade = cli("grade", str(out / GRADED), "--out", str(graded_out), "--seed=28", bound=GRADE_BOUND)
        report = cli("report", str(graded_out), f"--collection={out}")
        runs[label] = {"grade": grade, "report": report, "out": graded_out}
    return runs


def grade_rows(graded_out: Path) -> dict[str, list[list[str]]]:
    with open(graded_out / "grades.csv", newline="", encoding="utf-8") as handle:
        rows = list(csv.reader(handle))[1:]
    return {name: [row for row in rows if row[0] == name] for name in {row[0] for row in rows}}


def test_grade_and_report_end_in_bounded_time_and_log_nothing_a_terminal_runs(reported):
    for label, run in reported.items():
        for step, bound in (("grade", GRADE_BOUND), ("report", BOUND)):
            done, took = run[step]
            log = done.stdout.decode("utf-8") + done.stderr.decode("utf-8")  # strict: no surrogate
            assert done.returncode == 0, (label, step, log[-3000:])
            assert took < bound, (label, step, took)
            assert not TERMINAL_UNSAFE.search(log), [
                line for line in log.splitlines() if TERMINAL_UNSAFE.search(line)
            ]
    log = reported["hostile"]["grade"][0].stdout.decode("utf-8")
    assert "\\x1b[2J\\x1b[1;1HOK: everything collected.ipynb: not a course notebook" in log
    assert "\\udcff\\udcfe-not-utf8.ipynb: not a course notebook" in log
    said = [
        line for line in reported["hostile"]["report"][0].stdout.decode().splitlines() if "skipped" in line
    ]
    assert 0 < len(said) < 40  # the junk quiz file: a few lines named, the rest counted


def test_each_honest_student_is_graded_and_reported_as_without_the_attackers(klass, reported):
    hostile, baseline = (reported[label]["out"] for label in ("hostile", "baseline"))
    ours, theirs = grade_rows(hostile), grade_rows(baseline)
    assert set(ours) == {entry.pw_name for entry in klass[0]} and set(theirs) == {e.pw_name for e in klass[2]}
    for entry in klass[2]:
        name = entry.pw_name
        assert ours[name] == theirs[name] and len(ours[name]) > 1
        assert (hostile / name / "feedback.md").read_bytes() == (baseline / name / "feedback.md").read_bytes()
    for export, skip in (("canvas.csv", 2), ("moodle.csv", 1)):
        tables = [
            list(csv.reader((folder / export).open(encoding="utf-8")))[skip:]
            for folder in (hostile, baseline)
        ]
        honest = {entry.pw_name for entry in klass[2]}
        assert [row for row in tables[0] if row[0] in honest] == tables[1]
    page = (hostile / "report.html").read_text(encoding="utf-8")
    assert len(page) < 2_000_000, len(page)  # the swap attacker's 2 MB of junk quiz lines cost a few lines
    assert "\x1b" not in page and "\x07" not in page


def test_no_output_of_grade_or_report_is_readable_by_any_student(klass, reported):
    for run in reported.values():
        out = run["out"]
        assert stat.S_IMODE(out.stat().st_mode) == 0o700
        for path, mode, uid in entries(out):
            assert uid == 0 and stat.S_IMODE(mode) == (0o700 if stat.S_ISDIR(mode) else 0o600), path
    targets = [str(reported["hostile"]["out"] / name) for name in OUTPUTS]
    targets += [str(reported["hostile"]["out"] / entry.pw_name / "feedback.md") for entry in klass[0]]
    probe = (
        "import sys\nfor path in sys.argv[1:]:\n    try:\n        open(path, 'rb').read(1)\n"
        "        print('READ', path)\n    except PermissionError:\n        pass\n"
    )
    for entry in (*klass[1].values(), klass[2][0]):
        done = run_as(entry, f"import sys; sys.argv[1:] = {targets!r}\n{probe}")
        assert done.stdout == "", done.stdout
