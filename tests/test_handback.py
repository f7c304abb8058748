"""`lecture12 return GRADED_OUT`: each student's feedback in their own course folder, owned by them, 0600,
unreadable by another student, and never written through a student's link. Real Unix users are made and
removed (run under the hub lock, see class_users).
"""

from __future__ import annotations

import os
import shutil
import stat
import tempfile
from pathlib import Path

import pytest
from support.class_users import class_users, graded, run_as

from lecture12 import cli
from lecture12.grade import Row
from lecture12.hub.course import COURSE_FOLDER
from lecture12.hub.handback import return_feedback

pytestmark = pytest.mark.usefixtures("as_root")
MESSAGE = (
    "off-by-one: positions must have 11 entries (x0 first, then one position after each step) "
    "for steps = 10, got 10"
)
HINT = "each step: u = -kp p - kd v - ki I; record u; then I <- I + p dt"


def graded_for(names, root: Path) -> Path:
    rows = []
    for name in names:
        rows += [
            Row(name, "03_pid.ipynb", "pid_loop", 0.0, 2.0, "failed", f"{MESSAGE}\nhint: {HINT}"),
            Row(name, "05_eigenvalues.ipynb", "closed_loop_matrix", 1.0, 1.0, "passed", "A - B K on 4 cases"),
            Row(
                name, "05_eigenvalues.ipynb", "is_exponentially_stable", 0.0, 1.0, "timeout", "ran past 10 s"
            ),
        ]
    return graded(rows, root / "graded")


def test_feedback_is_the_students_own_and_no_one_elses(tmp_path):
    with class_users(2) as alice_and_bob:
        alice, bob = alice_and_bob
        out = graded_for([alice.pw_name, bob.pw_name], tmp_path)
        problems = return_feedback(out, state=alice_and_bob.state, log=lambda _: None)
        assert problems == {alice.pw_name: [], bob.pw_name: []}
        path = Path(alice.pw_dir) / COURSE_FOLDER / "feedback" / "03_pid.md"
        info = path.stat()
        assert (info.st_uid, info.st_gid, stat.S_IMODE(info.st_mode)) == (alice.pw_uid, alice.pw_gid, 0o600)
        assert stat.S_IMODE(path.parent.stat().st_mode) == 0o700 and path.parent.stat().st_uid == alice.pw_uid
        # alice reads it in her own process
        text = run_as(alice, f"print(open({str(path)!r}).read())").stdout
        assert "## pid\\_loop: failed (0 / 2)" in text and "Score: 0 / 2" in text
        assert MESSAGE in text and f"hint: {HINT}" in text
        assert "The grader's cases: not all passed (their values are not shown here)." in text
        other = (Path(alice.pw_dir) / COURSE_FOLDER / "feedback" / "05_eigenvalues.md").read_text()
        assert "## closed\\_loop\\_matrix: passed (1 / 1)" in other and "all passed" in other
        assert "## is\\_exponentially\\_stable: timeout (0 / 1)" in other and "ran past 10 s" in other
        # bob's process cannot read it, even with the home made world-traversable
        os.chmod(alice.pw_dir, 0o711)
        try:
            attempt = run_as(
                bob,
                f"try:\n    open({str(path)!r}).read()\n"
                "except PermissionError:\n    print('PermissionError')",
            )
        finally:
            os.chmod(alice.pw_dir, 0o700)
        assert attempt.stdout.strip() == "PermissionError"


def test_a_students_link_cannot_redirect_the_write(tmp_path):
    shared = Path(tempfile.mkdtemp(prefix="l12-shared-"))
    shared.chmod(0o1777)  # a folder every user may write, like /tmp
    try:
        with class_users(4) as roster:
            check_links(tmp_path, shared, roster)
    finally:
        shutil.rmtree(shared)


def check_links(tmp_path, shared, roster):
    mallory, victim, linker, redirector = roster
    victim_course = Path(victim.pw_dir) / COURSE_FOLDER
    target = tmp_path / "root-owned.md"
    target.write_text("root's file\n")
    # mallory: feedback/ is a link into the victim's course folder
    run_as(mallory, f"import os; os.symlink({str(victim_course)!r}, {COURSE_FOLDER + '/feedback'!r})")
    # redirector: feedback/ is a link to a folder everyone can read and write (their feedback for all)
    run_as(redirector, f"import os; os.symlink({str(shared)!r}, {COURSE_FOLDER + '/feedback'!r})")
    # linker: feedback/03_pid.md is a link to a root-owned file
    run_as(
        linker,
        f"import os; os.mkdir({COURSE_FOLDER + '/feedback'!r}); "
        f"os.symlink({str(target)!r}, {COURSE_FOLDER + '/feedback/03_pid.md'!r})",
    )
    out = graded_for([mallory.pw_name, linker.pw_name, redirector.pw_name], tmp_path)
    problems = return_feedback(out, state=roster.state, log=lambda _: None)
    assert len(problems[mallory.pw_name]) == 1 and "feedback: refused" in problems[mallory.pw_name][0]
    assert list(victim_course.iterdir()) == []
    # O_NOFOLLOW | O_DIRECTORY on a link: ENOTDIR ("Not a directory")
    assert problems[redirector.pw_name] == [
        f"~/{COURSE_FOLDER}/feedback: refused (Not a directory: a link is not followed); nothing written"
    ]
    assert list(shared.iterdir()) == []
    assert problems[linker.pw_name] == ["feedback/03_pid.md: refused (Too many levels of symbolic links)"]
    assert target.read_text() == "root's file\n"
    assert (Path(linker.pw_dir) / COURSE_FOLDER / "feedback" / "05_eigenvalues.md").is_file()


def test_cli_return_writes_only_to_the_hubs_own_accounts(tmp_path, capsys):
    (tmp_path / "state" / "hub").mkdir(parents=True)
    out = graded_for(["no-such-user-l12", "root", "nobody"], tmp_path)
    assert cli.main(["return", str(out), f"--state={tmp_path / 'state'}"]) == 1
    said = capsys.readouterr().out
    for name in ("no-such-user-l12", "root", "nobody"):
        assert f"lecture12 return: {name}: not an account the hub made: nothing written" in said
    assert not Path("/root/lecture12/feedback/03_pid.md").exists()


def test_every_grading_status_has_a_meaning_for_the_student():
    from lecture12.grade import STATUSES
    from lecture12.hub.handback import MEANING

    assert set(MEANING) == set(STATUSES)
