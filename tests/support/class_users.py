"""Real Unix users for the collect and return tests, made and removed by the test (needs root).

Run those tests under the hub lock (``flock /tmp/l12-hub.lock .venv/bin/python -m pytest ...``) so two
sessions never make users at the same time. The homes live under a fresh world-traversable folder in /tmp
(a student's process must be able to reach its own home), each home mode 0700 like the hub makes them
(:func:`lecture12.hub.accounts.ensure_user`). Nothing here is a test.
"""

from __future__ import annotations

import json
import os
import pwd
import secrets
import shutil
import subprocess
import tempfile
from contextlib import contextmanager
from pathlib import Path

from lecture12.hub import accounts
from lecture12.hub.course import COURSE_FOLDER

#: an interpreter every user can run (the checkout's venv may sit in a home others cannot enter)
SYSTEM_PYTHON = "/usr/bin/python3"


def root_or_skip():
    import pytest

    if os.geteuid() != 0 or not shutil.which("useradd") or not os.access(SYSTEM_PYTHON, os.X_OK):
        pytest.skip("needs root, useradd and /usr/bin/python3 (real Unix users are made)")


class Roster(list):
    """The students' pwd entries, in the order made; ``state`` is the hub's state folder that made them
    (what ``lecture12 collect --state`` and ``lecture12 return --state`` take), ``base`` a root-only folder
    beside the homes for the test's outputs."""

    state: Path
    base: Path


@contextmanager
def class_users(count: int, *, names=None, tmpfs: bool = False):
    """Make ``count`` students (``l12t<random>-<i>``, or ``l12t<random>-<name>`` for each of ``names``)
    with a course folder each; yield their pwd entries as a :class:`Roster`.

    With ``tmpfs``, the homes (and ``roster.base``, a root-only folder for the test's outputs) are on a
    tmpfs of their own, unmounted at the end: a class that plants tens of thousands of names is made and
    removed in seconds, where a busy disk takes minutes to delete them.
    """
    base = Path(tempfile.mkdtemp(prefix="l12-users-"))
    base.chmod(0o755)
    if tmpfs:
        subprocess.run(["mount", "-t", "tmpfs", "-o", "size=2g,mode=755", "l12-users", str(base)], check=True)
    (base / "state").mkdir(mode=0o700)
    accounts_state = base / "state" / "hub"  # where the hub records the users it made
    accounts_state.mkdir(mode=0o700)
    tag = secrets.token_hex(3)
    suffixes = list(names) if names is not None else [str(i) for i in range(count)]
    try:
        entries = Roster()
        entries.state = base / "state"
        entries.base = base / "out"
        entries.base.mkdir(mode=0o700)
        for suffix in suffixes:
            entry, _ = accounts.ensure_user(
                f"l12t{tag}-{suffix}", home_root=base / "home", state_dir=accounts_state
            )
            entries.append(entry)
            run_as(entry, f"import os; os.makedirs({COURSE_FOLDER!r})")
        yield entries
    finally:
        accounts.remove_created_users(accounts_state)
        if tmpfs:
            subprocess.run(["umount", str(base)], check=False)
        shutil.rmtree(base, ignore_errors=True)


def run_as(
    entry: pwd.struct_passwd, code: str, *, check: bool = True, stdin: str = ""
) -> subprocess.CompletedProcess:
    """Run Python ``code`` as the student (uid, gid, no other groups), in their home."""
    return subprocess.run(
        [SYSTEM_PYTHON, "-c", code],
        input=stdin,
        user=entry.pw_uid,
        group=entry.pw_gid,
        extra_groups=[],
        cwd=entry.pw_dir,
        env={"HOME": entry.pw_dir, "PATH": "/usr/bin:/bin"},
        capture_output=True,
        text=True,
        check=check,
        timeout=60,
    )


def start_as(entry: pwd.struct_passwd, code: str) -> subprocess.Popen:
    """Start Python ``code`` as the student in the background (its stdout a pipe); the caller kills it."""
    return subprocess.Popen(
        [SYSTEM_PYTHON, "-u", "-c", code],
        user=entry.pw_uid,
        group=entry.pw_gid,
        extra_groups=[],
        cwd=entry.pw_dir,
        env={"HOME": entry.pw_dir, "PATH": "/usr/bin:/bin"},
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )


def write_as(entry: pwd.struct_passwd, relative: str, text: str, *, mtime: float | None = None) -> None:
    """Write ``~/lecture12/relative`` as the student (and set its mtime, as a student can)."""
    path = Path(entry.pw_dir) / COURSE_FOLDER / relative
    code = (
        f"import os, sys; p = {str(path)!r}; os.makedirs(os.path.dirname(p), exist_ok=True); "
        "open(p, 'w').write(sys.stdin.read())"
    )
    if mtime is not None:
        code += f"; os.utime(p, ({mtime!r}, {mtime!r}))"
    run_as(entry, code, stdin=text)


def graded(rows, out: Path) -> Path:
    """Write what ``lecture12 grade`` writes for ``rows`` into ``out``: its own reports, with each test of
    every ``results.json`` carrying ``extra_data`` (notebook, exercise, lecture12's status, the whole message)
    as the grader records it."""
    from lecture12.grade import write_reports

    rows = list(rows)
    write_reports(out, rows)
    for student in dict.fromkeys(row.student for row in rows):
        path = out / student / "results.json"
        results = json.loads(path.read_text(encoding="utf-8"))
        own = [row for row in rows if row.student == student]
        for test, row in zip(results["tests"], own, strict=True):
            test.setdefault(
                "extra_data",
                {
                    "notebook": row.notebook,
                    "exercise": row.exercise,
                    "status": row.status,
                    "feedback": row.feedback,
                },
            )
        path.write_text(json.dumps(results, indent=1) + "\n", encoding="utf-8")
    return out


__all__ = [
    "SYSTEM_PYTHON",
    "Roster",
    "class_users",
    "graded",
    "root_or_skip",
    "run_as",
    "start_as",
    "write_as",
]
