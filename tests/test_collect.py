"""`lecture12 collect`: a snapshot at the deadline by the hub's clock, into an instructor-only tree, that
follows no student's link. Real Unix users are made and removed (run under the hub lock, see class_users).
"""

from __future__ import annotations

import json
import os
import stat
import threading
import time
from datetime import datetime, timedelta, timezone
from pathlib import Path

import pytest
from support.class_users import class_users, run_as, write_as

from lecture12 import cli
from lecture12.grade import Row, write_reports
from lecture12.grade.inputs import find_submissions
from lecture12.hub.collect import GRADED, CollectError, Student, collect
from lecture12.hub.course import COURSE_FOLDER
from lecture12.report import load_class

pytestmark = [pytest.mark.usefixtures("as_root"), pytest.mark.slow]  # makes real Unix students
NOTEBOOK = '{"cells": [], "metadata": {}, "nbformat": 4, "nbformat_minor": 5, "version": %d}'


def reasons(manifest, student) -> dict[str, str]:
    refused = manifest["students"][student]["snapshots"]["on-time"]["refused"]
    return {item["path"]: item["reason"] for item in refused}


def tree(root: Path) -> list[tuple[str, int]]:
    """Every entry under root with its lstat mode."""
    return [(str(p.relative_to(root)), p.lstat().st_mode) for p in sorted(root.rglob("*"))]


def test_links_devices_fifos_and_foreign_files_are_refused_and_nothing_else_is_read(tmp_path):
    with class_users(3) as (alice, bob, carol):
        write_as(alice, "03_pid.ipynb", NOTEBOOK % 1)
        write_as(alice, "work/05_eigenvalues.ipynb", NOTEBOOK % 5)
        write_as(bob, "03_pid.ipynb", "bob's private answer")
        write_as(alice, "big.bin", "x" * 300_000)
        shadow = Path("/etc/shadow")
        run_as(
            alice,
            "import os\n"
            f"os.chdir({os.path.join(alice.pw_dir, COURSE_FOLDER)!r})\n"
            f"os.symlink({str(shadow)!r}, 'shadow.ipynb')\n"
            f"os.symlink({bob.pw_dir!r}, 'bob_home')\n"
            f"os.symlink({os.path.join(bob.pw_dir, COURSE_FOLDER, '03_pid.ipynb')!r}, '04_stability.ipynb')\n"
            "os.mkfifo('pipe.ipynb')\n",
        )
        device = Path(alice.pw_dir) / COURSE_FOLDER / "null.ipynb"
        os.mknod(device, stat.S_IFCHR | 0o600, os.makedev(1, 3))  # root plants a device, owned by alice
        os.chown(device, alice.pw_uid, alice.pw_gid)
        foreign = Path(alice.pw_dir) / COURSE_FOLDER / "planted.ipynb"
        foreign.write_text("root's file")  # in alice's folder but not hers: not her work
        # carol's whole course folder is a link to bob's
        run_as(
            carol,
            f"import os; os.rmdir({COURSE_FOLDER!r}); "
            f"os.symlink({os.path.join(bob.pw_dir, COURSE_FOLDER)!r}, {COURSE_FOLDER!r})",
        )

        out = tmp_path / "collected"
        logged = []
        manifest = collect(
            out, [Student.of(e.pw_name) for e in (alice, bob, carol)], cap=200_000, log=logged.append
        )

        refused = reasons(manifest, alice.pw_name)
        assert refused["shadow.ipynb"] == "a symbolic link (to /etc/shadow): not followed"
        assert refused["bob_home"] == f"a symbolic link (to {bob.pw_dir}): not followed"
        assert refused["04_stability.ipynb"].startswith("a symbolic link (to ")
        assert refused["pipe.ipynb"].startswith("not a regular file")
        assert refused["null.ipynb"].startswith("not a regular file")
        assert refused["planted.ipynb"] == f"owned by root, not by {alice.pw_name}"
        assert refused["big.bin"].startswith("over the size cap per student")
        assert reasons(manifest, carol.pw_name)["."].startswith(
            f"~/{COURSE_FOLDER} is not a folder of its own"
        )
        assert any("shadow.ipynb: refused" in line for line in logged)

        files = manifest["students"][alice.pw_name]["snapshots"]["on-time"]["files"]
        assert set(files) == {"03_pid.ipynb", "work/05_eigenvalues.ipynb"}
        copied = out / "on-time" / alice.pw_name
        assert (copied / "03_pid.ipynb").read_text() == NOTEBOOK % 1
        # no link, device or FIFO was made, and no other home's byte is anywhere in the tree
        assert all(stat.S_ISREG(mode) or stat.S_ISDIR(mode) for _, mode in tree(out))
        secret = shadow.read_bytes()
        for path in out.rglob("*"):
            if path.is_file():
                assert b"bob's private answer" not in path.read_bytes() or alice.pw_name not in str(path)
                assert secret not in path.read_bytes()
        assert not (out / "on-time" / carol.pw_name / "03_pid.ipynb").exists()
        # instructor-only: the tree is root's, 0700 folders, 0600 files
        info = out.stat()
        assert (info.st_uid, stat.S_IMODE(info.st_mode)) == (0, 0o700)
        for path in out.rglob("*"):
            mode = stat.S_IMODE(path.stat().st_mode)
            assert path.stat().st_uid == 0 and mode == (0o700 if path.is_dir() else 0o600), path
        # the grader finds every student's notebooks in the layout it reads
        found = find_submissions(out / GRADED, ["03_pid.ipynb", "05_eigenvalues.ipynb"])
        assert set(found.students[alice.pw_name]) == {"03_pid.ipynb", "05_eigenvalues.ipynb"}
        assert found.students[carol.pw_name] == {}
        # sha256 and size are the copy's
        import hashlib

        data = (copied / "03_pid.ipynb").read_bytes()
        assert files["03_pid.ipynb"]["sha256"] == hashlib.sha256(data).hexdigest()
        assert files["03_pid.ipynb"]["size"] == len(data)
        assert json.loads((out / "manifest.json").read_text()) == manifest


def test_a_change_after_the_deadline_with_the_mtime_set_back_is_late_not_on_time(tmp_path):
    with class_users(2) as (late, punctual):
        write_as(late, "03_pid.ipynb", NOTEBOOK % 1)
        write_as(punctual, "03_pid.ipynb", NOTEBOOK % 7)
        record = dict(student=punctual.pw_name, chapter=3, question=0, choice=3, correct=True, first=True)
        write_as(
            punctual, "quiz-records.jsonl", json.dumps({**record, "time": "2026-12-17T10:00:00Z"}) + "\n"
        )
        before = (Path(late.pw_dir) / COURSE_FOLDER / "03_pid.ipynb").stat().st_mtime
        now = datetime.now(timezone.utc)
        deadline, late_until = now + timedelta(seconds=3), now + timedelta(seconds=6)
        out = tmp_path / "collected"
        result = {}
        students = [Student.of(late.pw_name), Student.of(punctual.pw_name)]
        worker = threading.Thread(
            target=lambda: result.update(
                collect(out, students, deadline=deadline, late_until=late_until, log=lambda _: None)
            )
        )
        worker.start()
        on_time_copy = out / "on-time" / late.pw_name / "03_pid.ipynb"
        while not on_time_copy.exists() and worker.is_alive():
            time.sleep(0.05)
        assert datetime.now(timezone.utc) >= deadline
        time.sleep(0.3)
        # after the deadline: the student edits and sets the mtime back to before it
        write_as(late, "03_pid.ipynb", NOTEBOOK % 2, mtime=before)
        assert (Path(late.pw_dir) / COURSE_FOLDER / "03_pid.ipynb").stat().st_mtime == before
        worker.join(30)
        manifest = result

        assert on_time_copy.read_text() == NOTEBOOK % 1
        assert (out / "late" / late.pw_name / "03_pid.ipynb").read_text() == NOTEBOOK % 2
        entry = manifest["students"][late.pw_name]
        assert entry["late"] == ["03_pid.ipynb"] and entry["graded_from"] == "late"
        assert (out / GRADED / late.pw_name / "03_pid.ipynb").read_text() == NOTEBOOK % 2
        taken = entry["snapshots"]["on-time"]["files"]["03_pid.ipynb"]["taken"]
        assert datetime.fromisoformat(taken.replace("Z", "+00:00")) >= deadline  # the hub's clock
        on_time = manifest["students"][punctual.pw_name]
        assert on_time["late"] == [] and on_time["graded_from"] == "on-time"
        assert (out / GRADED / punctual.pw_name / "03_pid.ipynb").read_text() == NOTEBOOK % 7

        # the class report reads who was late, and the quiz records (self-checks: the student's own
        # file), from this collection
        rows = [Row(s.name, "03_pid.ipynb", "pid_loop", 2.0, 2.0, "passed", "ok") for s in students]
        write_reports(tmp_path / "graded", rows)
        data = load_class(tmp_path / "graded", collection=out)
        assert data.late == {late.pw_name: {"03_pid.ipynb"}}
        assert data.quiz == [] and [(r.student, r.choice) for r in data.self_checks] == [
            (punctual.pw_name, 3)
        ]

        # a collection that runs only now, for that deadline, knows the file changed after it (ctime)
        again = collect(tmp_path / "again", students, deadline=deadline, log=lambda _: None)
        refused = reasons(again, late.pw_name)
        assert refused["03_pid.ipynb"].startswith("changed at ") and "after" in refused["03_pid.ipynb"]
        assert not (tmp_path / "again" / "on-time" / late.pw_name / "03_pid.ipynb").exists()
        assert (tmp_path / "again" / "on-time" / punctual.pw_name / "03_pid.ipynb").exists()


def test_collect_names_bad_options(tmp_path):
    taken = tmp_path / "full"
    taken.mkdir()
    (taken / "x").write_text("")
    with pytest.raises(CollectError, match="exists and is not an empty folder"):
        collect(taken, [])
    now = datetime.now(timezone.utc)
    with pytest.raises(CollectError, match="--late-until .* must be after --deadline"):
        collect(tmp_path / "a", [], deadline=now, late_until=now - timedelta(seconds=1))
    with pytest.raises(SystemExit, match="--deadline: expected an ISO 8601 time .* got 'tomorrow'"):
        cli.main(["collect", str(tmp_path / "b"), "--deadline", "tomorrow", "--student", "root"])
    with pytest.raises(SystemExit, match="no such Unix user"):
        cli.main(["collect", str(tmp_path / "b"), "--student", "no-such-user-l12"])
    for reserved in ("submitted", "submissions", "on-time"):  # grade would read nbgrader's tree in it
        with pytest.raises(CollectError, match=f"student '{reserved}': a reserved name .* nothing collected"):
            collect(tmp_path / "c", [Student(reserved, 12345, tmp_path)])
    assert not (tmp_path / "c").exists()


def test_a_file_written_into_while_it_is_copied_is_refused_not_kept(tmp_path, monkeypatch):
    """The moment of the race made certain: the file is written into after the copy has read its first bytes
    (a student woken by inotify when the collection opens it writes while root reads)."""
    with class_users(2) as (racer, honest):
        write_as(racer, "03_pid.ipynb", "x" * 300_000)
        write_as(honest, "03_pid.ipynb", NOTEBOOK % 3)
        path = Path(racer.pw_dir) / COURSE_FOLDER / "03_pid.ipynb"
        inode, real_read, written = path.stat().st_ino, os.read, []

        def read(fd, size):
            data = real_read(fd, size)
            if not written and os.fstat(fd).st_ino == inode:
                with open(path, "r+b") as handle:
                    handle.seek(-5, 2)
                    written.append(handle.write(b"LATE!"))
            return data

        monkeypatch.setattr(os, "read", read)
        manifest = collect(
            tmp_path / "out", [Student.of(racer.pw_name), Student.of(honest.pw_name)], log=print
        )
        monkeypatch.undo()
        assert written == [5]
        assert reasons(manifest, racer.pw_name)["03_pid.ipynb"].startswith("changed while it was copied")
        assert not (tmp_path / "out" / "on-time" / racer.pw_name / "03_pid.ipynb").exists()
        assert (tmp_path / "out" / "on-time" / honest.pw_name / "03_pid.ipynb").read_text() == NOTEBOOK % 3
